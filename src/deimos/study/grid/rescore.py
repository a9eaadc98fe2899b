"""What other thresholds would have done with a DEIMOS run's fear networks, kept by collect.

``deimos`` picks a random candidate whose fear is at least τ and falls back to a uniform one
where none is; ``deimos-min-threshold`` applies that rule to the fear minus each decision's
minimum (``deimos-minmax-threshold``: rescaled to [0, 1] by its minimum and maximum). Where
nearly every candidate passes, or almost none does, both choose like Uniform, and
the paper does not give τ. Each checkpoint's fear network scores ``N`` uniform candidates at
the decision points ``(s_t, g_t)`` of the interactions in its FIFO, and the sampler's own rule
gives, per τ, the share of candidates that pass, of decision points that fall back, and of
decision points where some pass and some do not (``mixed``: only there does the choice differ
from a uniform one). The state share of the fear's variance says whether the fear tells which
next goal is dangerous or mostly where the robot is. Checkpoints are not kept in results, so
``deimos collect`` writes each fear run's table as ``fear_thresholds.csv``, which the
analysis loads as one of the run's files (:mod:`deimos.study.analysis.fear_thresholds`).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import torch

from deimos.atomic import write_text_atomic
from deimos.goals.samplers.registry import THRESHOLD_SAMPLERS

__all__ = ["CSV_NAME", "THRESHOLDS", "ChoosingCheckpoint", "Rescored", "choosing_checkpoints",
           "fractions", "read_threshold_csv", "rescore", "state_share", "write_threshold_csv"]

THRESHOLDS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
"""The thresholds a collected run is rescored at."""
CSV_NAME = "fear_thresholds.csv"
"""A collected fear run's table, beside its progress.csv."""


def fractions(sampler: Any, scores: torch.Tensor, thresholds: tuple[float, ...],
              ) -> dict[float, tuple[float, float, float]]:
    """``{τ: (pass, fallback, mixed)}`` of ``(B, N)`` fears under the sampler's threshold rule.

    ``pass``: candidates at or above τ (after the sampler's ``_thresholded``: the fear itself,
    or the fear minus the row's minimum); ``fallback``: decision points where none passes;
    ``mixed``: decision points where some pass and some do not.
    """
    values, out = sampler._thresholded(scores), {}
    for t in thresholds:
        passed = values >= t
        n = passed.sum(dim=1)
        out[t] = (float(passed.float().mean()), float((n == 0).float().mean()),
                  float(((n > 0) & (n < scores.shape[1])).float().mean()))
    return out


def state_share(scores: torch.Tensor) -> float:
    """The share of the fears' variance that lies between decision points, not within them.

    By the law of total variance over equal-sized rows: the variance of the row means over the
    variance of all ``(B, N)`` fears. Near 1, the fear says where the robot is in danger but
    hardly which next goal is the dangerous one.
    """
    total = float(scores.var(unbiased=False))
    return float(scores.mean(dim=1).var(unbiased=False)) / total if total > 0 else 0.0


class Rescored(NamedTuple):
    """One checkpoint's fear at other thresholds."""

    fractions: dict[float, tuple[float, float, float]]
    """``{τ: (pass, fallback, mixed)}`` (see :func:`fractions`)."""
    state_share: float
    """See :func:`state_share`."""


class ChoosingCheckpoint(NamedTuple):
    """One checkpoint's learned sampler, choosing goals, and the decision points of its FIFO."""

    iteration: int
    sampler: Any
    """The run's sampler, restored from the checkpoint."""
    states: torch.Tensor
    """``(B, S)``: ``s_t`` of the FIFO's interactions."""
    goals: torch.Tensor
    """``(B, G)``: their ``g_t``."""


def choosing_checkpoints(run: str | Path, samplers: tuple[str, ...] = THRESHOLD_SAMPLERS,
                         ) -> Iterator[ChoosingCheckpoint]:
    """Each checkpoint of ``run`` whose sampler chooses goals, in iteration order.

    Choosing: warm and past its ``warmup_updates``. A checkpoint in a warm-up has a trained
    network but its run drew uniform goals, so it says nothing of the run's choices.

    Raises:
        ValueError: If the run's sampler is not one of ``samplers``.

    """
    from deimos import make_sampler
    from deimos.tasks.commands import task_goal_space
    from deimos.train.checkpoints import list_checkpoints

    run = Path(run)
    cfg = json.loads((run / "config.json").read_text())
    if cfg["sampler"] not in samplers:
        raise ValueError(f"{run} ran {cfg['sampler']!r}; only {samplers} apply")
    space = task_goal_space(cfg["task"])
    for ckpt in list_checkpoints(run):
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
        sd = state["infos"]["director"]["sampler"]
        fifo = sd["buffer"]
        if fifo["labels"].numel() == 0:
            continue
        sampler = make_sampler(cfg["sampler"], space, fifo["states"].shape[1], seed=0,
                               **cfg["sampler_kwargs"])
        sampler.load_state_dict(sd)
        if sampler.choosing:
            yield ChoosingCheckpoint(int(state["iter"]), sampler, fifo["states"], fifo["goals"])


def rescore(run: str | Path, thresholds: tuple[float, ...] = THRESHOLDS, seed: int = 0,
            limit: int = 0) -> dict[int, Rescored]:
    """:class:`Rescored` per iteration of each checkpoint whose fear network chooses goals.

    ``limit``: the first that many only (0: all). ``seed`` draws the candidates.

    Raises:
        ValueError: If the run's sampler has no threshold rule.

    """
    gen = torch.Generator().manual_seed(seed)
    out: dict[int, Rescored] = {}
    for point in choosing_checkpoints(run):
        sampler = point.sampler
        cands = sampler.space.sample_uniform((point.states.shape[0], sampler.num_candidates),
                                             generator=gen)
        scores = sampler.scores(point.states, point.goals, cands)
        out[point.iteration] = Rescored(fractions(sampler, scores, thresholds),
                                        state_share(scores))
        if limit and len(out) >= limit:
            break
    return out


_COLUMNS = ("iteration", "threshold", "pass", "fallback", "mixed", "state_share")


def write_threshold_csv(table: dict[int, Rescored], path: str | Path) -> Path:
    """Write :func:`rescore`'s table as CSV (one row per iteration and threshold), atomically."""
    lines = [",".join(_COLUMNS)]
    for it, r in table.items():
        for t, (p, f, m) in r.fractions.items():
            lines.append(",".join(repr(v) for v in (it, t, p, f, m, r.state_share)))
    path = Path(path)
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


def read_threshold_csv(path: str | Path) -> dict[int, Rescored]:
    """Read :func:`write_threshold_csv`'s file back.

    Raises:
        ValueError: Naming the file, if its header is not the expected one or a value is bad.

    """
    path = Path(path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != _COLUMNS:
            raise ValueError(f"{path}: header {reader.fieldnames} is not {list(_COLUMNS)}")
        out: dict[int, Rescored] = {}
        try:
            for row in reader:
                it = int(row["iteration"])
                r = out.setdefault(it, Rescored({}, float(row["state_share"])))
                r.fractions[float(row["threshold"])] = (
                    float(row["pass"]), float(row["fallback"]), float(row["mixed"]))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}, line {reader.line_num}: {exc}") from exc
    return out
