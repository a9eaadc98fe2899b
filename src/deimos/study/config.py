"""The configuration of a study: a grid of samplers x seeds from one training run's config.

Importable without the tasks extra; ``deimos study`` is :class:`StudyConfig` on the command
line, its runs' settings under ``--train.*`` (e.g. ``--train.steps 13e6``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from deimos.cli_types import Names, SamplerArgs, Seeds
from deimos.goals.samplers.registry import SAMPLERS, hyperparameters
from deimos.train.config import TrainConfig

__all__ = ["StudyConfig"]


@dataclass(frozen=True)
class StudyConfig:
    """A grid of training runs: every sampler x every seed, from one run configuration."""

    samplers: Names = ("uniform", "deimos")
    """Sampler names (see ``deimos samplers``), e.g. ``uniform,deimos``."""
    seeds: Seeds = (0, 1)
    """Seeds: a range ``0-29``, a list ``0,3,7`` or both."""
    out: str = "runs/study"
    """The study's directory, one run directory per ``<sampler>/seed<k>``."""
    train: TrainConfig = field(default_factory=lambda: TrainConfig(progress=False))
    """Every run's configuration (task, steps, PPO, reward scales, evaluation, ...); each run
    replaces its ``sampler``, ``seed``, ``out``, ``sampler_kwargs`` and sets ``resume``."""
    sampler_args: SamplerArgs = field(default_factory=dict)
    """Hyper-parameters per sampler, e.g. ``{"deimos": {"threshold": 0.6}}``
    (``deimos:threshold=0.6`` on the command line)."""
    backend: str = "local"
    """``local`` (processes on this machine) or ``ray``."""
    workers: int = 1
    """Runs at once. On the local backend each of ``W`` worker processes trains with
    ``cores // W`` threads (unless ``train.threads`` says otherwise)."""
    address: str | None = None
    """Ray cluster address (ray backend); None starts a local Ray."""

    def __post_init__(self) -> None:
        unknown = [s for s in self.samplers if s not in SAMPLERS]
        if unknown or not self.samplers:
            raise ValueError(f"unknown sampler(s) {unknown}; known: {', '.join(SAMPLERS)}")
        repeated = sorted({s for s in self.samplers if self.samplers.count(s) > 1})
        if repeated:
            raise ValueError(f"sampler(s) {repeated} named twice: each method is one directory")
        if self.backend not in ("local", "ray"):
            raise ValueError(f"backend={self.backend!r}: use 'local' or 'ray'")
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise ValueError(f"workers={self.workers!r} must be an int >= 1")
        for name, kwargs in self.sampler_args.items():
            if name not in self.samplers:
                raise ValueError(f"sampler arguments for {name!r}, which is not in the study's "
                                 f"samplers {list(self.samplers)}")
            bad = sorted(set(kwargs) - set(hyperparameters(name)))
            if bad:
                raise ValueError(f"unknown hyper-parameter(s) {bad} for sampler {name!r}; it "
                                 f"takes: {', '.join(hyperparameters(name)) or 'none'}")
