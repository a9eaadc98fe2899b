"""``deimos study``: a grid of samplers x seeds, one run directory each, resumable.

Layout: ``<out>/<sampler>/seed<k>/`` holds a run (config.json, progress.csv, eval.jsonl,
checkpoints/, tb/) and, once it finished, ``done.json``. Re-running the same study skips runs
with ``done.json`` and resumes the others from their newest checkpoint. A failing run is
reported, retried once, and then recorded in ``<out>/failures.jsonl``; it never stops the
study.
"""

from __future__ import annotations

import json
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.goals.samplers.registry import SAMPLERS
from deimos.train.evaluate import EvalConfig
from deimos.train.ppo import PPOConfig
from deimos.train.trainer import TrainConfig, train

__all__ = ["RunSpec", "StudyConfig", "parse_seeds", "run_study"]


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"0-29"``, ``"0,3,7"`` or ``"0-4,10"`` -> seeds."""
    seeds: list[int] = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, sep, hi = part.partition("-")
        try:
            seeds += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
        except ValueError:
            raise ValueError(f"seeds {text!r}: {part!r} is not an int or a range a-b") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds {text!r} must name distinct non-negative ints")
    return tuple(seeds)


@dataclass(frozen=True)
class StudyConfig:
    """A grid of training runs."""

    task: str = "quad-arm"
    samplers: tuple[str, ...] = ("uniform", "deimos")
    seeds: tuple[int, ...] = (0, 1)
    steps: int = 3_000_000
    num_envs: int = 2048
    goal_period: float = 10.0
    out: str = "runs/study"
    backend: str = "local"
    """``local`` (in this process, one run after the other) or ``ray``."""
    workers: int = 1
    """Runs at once (ray backend)."""
    address: str | None = None
    """Ray cluster address (ray backend); None starts a local Ray."""
    checkpoint_every: int = 12
    eval_every: int = 12
    eval: EvalConfig = field(default_factory=EvalConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)

    def __post_init__(self) -> None:
        unknown = [s for s in self.samplers if s not in SAMPLERS]
        if unknown or not self.samplers:
            raise ValueError(f"unknown sampler(s) {unknown}; known: {', '.join(SAMPLERS)}")
        if self.backend not in ("local", "ray"):
            raise ValueError(f"backend={self.backend!r}: use 'local' or 'ray'")


@dataclass(frozen=True)
class RunSpec:
    """One cell of the grid."""

    sampler: str
    seed: int
    train: TrainConfig

    @property
    def out(self) -> Path:
        """The run directory."""
        return Path(self.train.out)


def _runs(cfg: StudyConfig) -> list[RunSpec]:
    return [RunSpec(s, k, TrainConfig(
        task=cfg.task, sampler=s, seed=k, steps=cfg.steps, num_envs=cfg.num_envs,
        goal_period=cfg.goal_period, out=str(Path(cfg.out) / s / f"seed{k}"), resume=True,
        checkpoint_every=cfg.checkpoint_every, eval_every=cfg.eval_every, eval=cfg.eval,
        ppo=cfg.ppo, progress=False)) for s in cfg.samplers for k in cfg.seeds]


def _run_once(spec: RunSpec) -> None:
    train(spec.train)
    write_text_atomic(spec.out / "done.json", json.dumps(
        {"finished": time.time(), "iterations": spec.train.iterations}))


def _attempt(spec: RunSpec, report: Callable[[str], None]) -> str | None:
    """Run with one retry; return None on success, else the last error's traceback."""
    error = None
    for attempt in (1, 2):
        try:
            _run_once(spec)
            return None
        except Exception:  # a failing run must not take the study down
            error = traceback.format_exc()
            report(f"{spec.sampler} seed {spec.seed}: attempt {attempt} failed: "
                   f"{error.strip().splitlines()[-1]}")
    return error


def run_study(cfg: StudyConfig, report: Callable[[str], None] = print) -> dict[str, list]:
    """Run every unfinished run of the grid; return ``{"done", "skipped", "failed"}`` lists."""
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    specs = _runs(cfg)
    todo = [s for s in specs if not (s.out / "done.json").exists()]
    result: dict[str, list] = {"done": [], "skipped": [(s.sampler, s.seed) for s in specs
                                                        if s not in todo], "failed": []}
    report(f"study {out}: {len(specs)} runs, {len(result['skipped'])} finished before, "
           f"{len(todo)} to run on the {cfg.backend} backend")
    if cfg.backend == "ray":
        from deimos.study.ray_backend import run_on_ray

        errors = run_on_ray(todo, cfg.workers, cfg.address, _attempt, report)
    else:
        errors = []
        for i, spec in enumerate(todo, 1):
            report(f"[{i}/{len(todo)}] {spec.sampler} seed {spec.seed} -> {spec.out}")
            errors.append(_attempt(spec, report))
    for spec, err in zip(todo, errors, strict=True):
        if err is None:
            result["done"].append((spec.sampler, spec.seed))
        else:
            result["failed"].append((spec.sampler, spec.seed))
            with (out / "failures.jsonl").open("a") as f:
                f.write(json.dumps({"sampler": spec.sampler, "seed": spec.seed,
                                    "time": time.time(), "error": err}) + "\n")
    report(f"study {out}: {len(result['done'])} done, {len(result['skipped'])} skipped, "
           f"{len(result['failed'])} failed")
    return result
