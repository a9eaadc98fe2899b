"""The configuration of a study: a grid of methods x seeds from one training run's config.

A method is a sampler with its hyper-parameters, and one directory of the study. Most methods
are a registered sampler under its own name; a sweep names variants ``label=sampler`` (e.g.
``deimos-tau0.3=deimos`` with ``--sampler-args deimos-tau0.3:threshold=0.3``), so that one
study holds every threshold beside the paper's methods. Importable without the tasks extra;
``deimos study`` is :class:`StudyConfig` on the command line, its runs' settings under
``--train.*`` (e.g. ``--train.steps 13e6``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from deimos.cli_types import Names, SamplerArgs, Seeds
from deimos.goals.samplers.registry import SAMPLERS, hyperparameters
from deimos.study.definition import BASELINE, METHOD
from deimos.train.config import TrainConfig

__all__ = ["StudyConfig", "split_method"]

_LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
"""A method label: a directory name without separators, spaces or a leading dot."""
_FILE_SUFFIXES = (".json", ".jsonl", ".csv", ".md", ".png", ".lock", ".log")
"""What the study's and the report's own files end in; a method's directory may not."""


def split_method(entry: str) -> tuple[str, str]:
    """A method entry's ``(label, sampler)``: ``"deimos-tau0.3=deimos"``, or ``"cl"`` for both."""
    label, sep, sampler = entry.partition("=")
    return (label.strip(), sampler.strip()) if sep else (entry.strip(), entry.strip())


@dataclass(frozen=True)
class StudyConfig:
    """A grid of training runs: every method x every seed, from one run configuration."""

    samplers: Names = (BASELINE, METHOD)
    """The methods: sampler names (see ``deimos samplers``), e.g. ``uniform,deimos``, or
    ``label=sampler`` for a variant in its own directory, e.g. ``deimos-tau0.3=deimos``."""
    seeds: Seeds = (0, 1)
    """Seeds: a range ``0-29``, a list ``0,3,7`` or both."""
    out: str = "runs/study"
    """The study's directory, one run directory per ``<method>/seed<k>``."""
    train: TrainConfig = field(default_factory=lambda: TrainConfig(progress=False))
    """Every run's configuration (task, steps, PPO, reward scales, evaluation, ...); each run
    replaces its ``sampler``, ``seed``, ``out``, ``sampler_kwargs`` and sets ``resume``."""
    sampler_args: SamplerArgs = field(default_factory=dict)
    """Hyper-parameters per method (its label), e.g. ``{"deimos": {"threshold": 0.6}}``
    (``deimos:threshold=0.6`` on the command line)."""
    backend: str = "local"
    """``local`` (processes on this machine) or ``ray``."""
    workers: int = 1
    """Runs at once. On the local backend each of ``W`` worker processes trains with
    ``cores // W`` threads (unless ``train.threads`` says otherwise)."""
    address: str | None = None
    """Ray cluster address (ray backend); None starts a local Ray."""

    def __post_init__(self) -> None:
        if not self.samplers:
            raise ValueError(f"no samplers; known: {', '.join(SAMPLERS)}")
        methods = [split_method(entry) for entry in self.samplers]
        for entry, (_, sampler) in zip(self.samplers, methods, strict=True):
            if not sampler:
                raise ValueError(f"method {entry!r}: no sampler after '='; use label=sampler, "
                                 "e.g. deimos-tau0.3=deimos")
        unknown = [sampler for _, sampler in methods if sampler not in SAMPLERS]
        if unknown:
            raise ValueError(f"unknown sampler(s) {unknown}; known: {', '.join(SAMPLERS)}")
        for entry, (label, sampler) in zip(self.samplers, methods, strict=True):
            if not _LABEL.fullmatch(label) or label.lower().endswith(_FILE_SUFFIXES):
                raise ValueError(f"method {entry!r}: its label {label!r} must be a directory "
                                 "name of letters, digits, '.', '_' and '-', not ending like "
                                 f"the study's files ({', '.join(_FILE_SUFFIXES)})")
            if label in SAMPLERS and label != sampler:
                raise ValueError(f"method {entry!r}: {label!r} is the name of another sampler; "
                                 "label the variant otherwise, e.g. "
                                 f"{sampler}-variant={sampler}")
        labels = [label for label, _ in methods]
        folded = [label.lower() for label in labels]  # one directory on a case-blind disk
        repeated = sorted({s for s in labels if folded.count(s.lower()) > 1})
        if repeated:
            raise ValueError(f"method(s) {repeated} named twice: each method is one directory "
                             "(labels differing only in case count as one)")
        if self.backend not in ("local", "ray"):
            raise ValueError(f"backend={self.backend!r}: use 'local' or 'ray'")
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise ValueError(f"workers={self.workers!r} must be an int >= 1")
        for name, kwargs in self.sampler_args.items():
            if name not in labels:
                raise ValueError(f"sampler arguments for {name!r}, which is not in the study's "
                                 f"methods {labels}")
            sampler = dict(methods)[name]
            bad = sorted(set(kwargs) - set(hyperparameters(sampler)))
            if bad:
                raise ValueError(f"unknown hyper-parameter(s) {bad} for sampler {sampler!r} "
                                 f"(method {name!r}); it takes: "
                                 f"{', '.join(hyperparameters(sampler)) or 'none'}")

    @property
    def methods(self) -> list[tuple[str, str]]:
        """``(label, sampler)`` per method, in order; the label names its directory."""
        return [split_method(entry) for entry in self.samplers]
