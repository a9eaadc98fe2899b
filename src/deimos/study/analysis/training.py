"""The training diagnostics: each run's ``progress.csv`` columns reduced over iterations.

Curves, terrain levels and fear diagnostics all read these columns (:func:`~deimos.study.
analysis.load.run_columns`). A run that was resumed repeats the iterations after its last
checkpoint; the later row of an iteration wins. Runs differ in length while they run or after a
failure, so every curve over runs is a mean over the runs that reached each iteration. Per
method, ``table_terrain`` holds the curriculum's level and turn, ``table_fear`` the fear
network's diagnostics: each run's mean over its last 10 % of iterations, then mean ± SE.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from deimos.study.analysis.stats import mean_se
from deimos.study.definition import BASELINE, FEAR_SAMPLERS, WALK_TRACKING

__all__ = ["FEAR_QUANTITIES", "LEVEL", "Runs", "fear_methods", "fear_table",
           "lowest_level_iteration", "stack", "tail_mean", "tail_mean_se", "terrain_table",
           "walk_start"]

Runs = list[dict[str, np.ndarray]]
"""One ``{column: values by iteration}`` per run of a method (``StudyData.curves``)."""

LEVEL = "train/terrain_level"
"""The progress column of the training curriculum's mean terrain level."""
BASE_TRACKING = "train/base_tracking"
"""The progress column of the training base goal reward over its maximum (task v2 on)."""
BASE_RANGE = "sampler/range/base"
"""The share of the box a narrowing sampler (``cl``) draws base goals from, per iteration."""

FEAR_QUANTITIES: tuple[tuple[str, str], ...] = (
    ("sampler/buffer_auc", "buffer AUC"),
    ("sampler/heldout_auc", "held-out AUC"),
    ("sampler/pass_fraction", "pass fraction"),
    ("sampler/fallback_fraction", "fallback fraction"),
    ("director/mean_chosen_score", "fear of chosen goals"),
    ("sampler/mean_candidate_score", "fear of all candidates"),
    ("director/crash_fraction", "crash fraction of chosen"),
)
"""Progress columns of the fear diagnostics and their table headers, in the figure's order."""


def stack(runs: Runs, key: str) -> np.ndarray:
    """Runs x iterations of column ``key`` from the runs that have it.

    A run shorter than the longest (still running, or failed) is NaN past its end, so each
    iteration's mean is over the runs that reached it.
    """
    series = [run[key] for run in runs if key in run]
    arr = np.full((len(series), max((x.size for x in series), default=0)), np.nan)
    for row, x in zip(arr, series, strict=True):
        row[:x.size] = x
    return arr


def tail_mean(values: np.ndarray) -> float | None:
    """A run's mean over the last ``ceil(n / 10)`` of its ``n`` values, ignoring NaN.

    None where the tail holds no value.
    """
    tail = values[-math.ceil(values.size / 10):]
    return None if np.isnan(tail).all() else float(np.nanmean(tail))


def tail_mean_se(runs: Runs, key: str) -> tuple[float, float, int] | None:
    """Each run's :func:`tail_mean` of ``key``, then mean ± SE over runs.

    Runs with no value there are left out. Returns (mean, SE, runs counted), or None if no run
    counts.
    """
    per_run = [m for run in runs if key in run and (m := tail_mean(run[key])) is not None]
    if not per_run:
        return None
    m, se = mean_se(per_run)
    return m, se, len(per_run)


def walk_start(run: Mapping[str, np.ndarray]) -> int | None:
    """The iteration a run begins to walk (None: not yet).

    The first iteration whose ``train/base_tracking`` passes
    :data:`~deimos.study.definition.WALK_TRACKING`. The threshold is calibrated on goals from
    the whole box, so a run that logs a base range (``cl``) counts only iterations whose range
    is the whole box: on its narrowed goals standing already earns more than 0.36. (A fear
    sampler's goals are drawn from the whole box and then chosen, so its tracking is on the
    goals it chose.) A run that did not log base tracking (task v1's) falls back on its
    curriculum turn (:func:`lowest_level_iteration`), the definition v1's study was read with.
    """
    tracking = run.get(BASE_TRACKING)
    if tracking is None or np.isnan(tracking).all():
        return lowest_level_iteration(dict(run))
    tracking = np.nan_to_num(tracking, nan=-1.0)
    if (box := run.get(BASE_RANGE)) is not None:
        tracking = np.where(np.nan_to_num(box, nan=0.0) >= 1.0 - 1e-9, tracking, -1.0)
    above = np.flatnonzero(tracking > WALK_TRACKING)
    return int(above[0]) if above.size else None


def lowest_level_iteration(run: dict[str, np.ndarray]) -> int | None:
    """The iteration of the run's lowest training terrain level (the first, if tied).

    None where the run did not log the level, or where its last logged level is still the
    lowest (still falling, or stuck at its lowest since: the run has not turned).
    """
    level = run.get("train/terrain_level")
    if level is None or np.isnan(level).all():
        return None
    lowest = int(np.nanargmin(level))
    return None if level[np.flatnonzero(~np.isnan(level))[-1]] <= level[lowest] else lowest


def fear_methods(samplers: Mapping[str, str]) -> list[str]:
    """The methods (directories) whose runs train a fear sampler, a labelled variant's too."""
    return sorted(m for m, sampler in samplers.items() if sampler in FEAR_SAMPLERS)


def terrain_table(curves: Mapping[str, Runs]) -> list[dict]:
    """``table_terrain``: per method, the level over the last 10 % and the curriculum's turn."""
    table = []
    for s in sorted(curves):
        tail = tail_mean_se(curves[s], LEVEL)
        turns = [t for run in curves[s] if (t := lowest_level_iteration(run)) is not None]
        if tail is not None:
            turn = mean_se(turns) if turns else (math.nan, math.nan)
            table.append({"method": s, "seeds": tail[2], "terrain_level_mean": tail[0],
                          "terrain_level_se": tail[1], "turned_runs": len(turns),
                          "turn_mean": turn[0], "turn_se": turn[1],
                          "turn_min": min(turns, default=math.nan),
                          "turn_max": max(turns, default=math.nan)})
    return table


def fear_table(curves: Mapping[str, Runs], variants: list[str]) -> list[dict]:
    """``table_fear``: the fear ``variants``' diagnostics and the baseline's crash fraction.

    Per method, each run's tail mean of every :data:`FEAR_QUANTITIES` column some method has,
    then mean ± SE over runs (NaN where the method has none).
    """
    methods = [*variants, *([BASELINE] if BASELINE in curves else [])]
    tails = {s: {key: tail_mean_se(curves[s], key) for key, _ in FEAR_QUANTITIES}
             for s in methods}
    shown = [key for key, _ in FEAR_QUANTITIES if any(tails[s][key] is not None for s in methods)]
    table = []
    for s in methods:
        row: dict[str, object] = {"method": s, "seeds": len(curves[s])}
        for key in shown:
            t = tails[s][key] or (math.nan, math.nan, 0)
            row[f"{key}_mean"], row[f"{key}_se"] = t[0], t[1]
        table.append(row)
    return table
