"""A study's training logs: each run's ``progress.csv`` as columns by iteration.

The report's training curves, terrain levels and fear diagnostics all read these columns. A
run that was resumed repeats the iterations after its last checkpoint; the later row of an
iteration wins. Runs differ in length while they run or after a failure, so every curve over
runs is a mean over the runs that reached each iteration.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from deimos.study.stats import mean_se
from deimos.train.progress import progress_number, read_progress

__all__ = ["Runs", "fear_methods", "lowest_level_iteration", "run_columns", "stack", "tail_mean",
           "tail_mean_se", "terrain_level", "training_curves"]

Runs = list[dict[str, np.ndarray]]
"""One ``{column: values by iteration}`` per run of a method, as :func:`training_curves` gives."""


def run_columns(path: Path) -> dict[str, np.ndarray]:
    """One run's ``progress.csv`` as ``{column: values by iteration}`` (NaN where empty).

    Rows repeated by a resume (same iteration) keep the last one, a row cut mid-write is left
    out (:func:`deimos.train.progress.read_progress`); ``{}`` without rows. ValueError, naming the
    file, at a field that is not a number.
    """
    by_it = read_progress(path)
    if not by_it:
        return {}
    n = max(by_it) + 1
    cols: dict[str, np.ndarray] = {}
    for it, r in by_it.items():
        for k, v in r.items():
            if k in ("iteration", "time") or v == "":
                continue
            cols.setdefault(k, np.full(n, np.nan))[it] = progress_number(path, it, k, v)
    return cols


def training_curves(study: Path) -> dict[str, Runs]:
    """Sampler -> one :func:`run_columns` per run that logged an iteration."""
    out: dict[str, Runs] = defaultdict(list)
    for path in sorted(study.glob("*/seed*/progress.csv")):
        cols = run_columns(path)
        if cols:
            out[path.parent.parent.name].append(cols)
    return out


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


def terrain_level(run_dir: Path) -> tuple[float, int | None]:
    """A run's training terrain level over its last 10 % of iterations, and where it was lowest.

    NaN and None where the run (its ``progress.csv``) did not log the level.
    """
    path = run_dir / "progress.csv"
    cols = run_columns(path) if path.exists() else {}
    level = tail_mean(cols["train/terrain_level"]) if "train/terrain_level" in cols else None
    return float("nan") if level is None else level, lowest_level_iteration(cols)


def fear_methods(study: Path) -> list[str]:
    """The study's methods whose runs train a DEIMOS variant (a sampler named ``deimos*``).

    A method is its directory; its sampler is the one its runs' ``config.json`` names, so a
    labelled variant (``tau0.3=deimos``) counts too. A method without a readable config counts
    by its directory's name.
    """
    methods = []
    for method in sorted(p for p in study.iterdir() if p.is_dir()):
        sampler = method.name
        for config in sorted(method.glob("seed*/config.json")):
            try:
                named = json.loads(config.read_text()).get("sampler")
            except (OSError, ValueError, AttributeError):
                continue
            if isinstance(named, str):
                sampler = named
                break
        if sampler.startswith("deimos"):
            methods.append(method.name)
    return methods
