"""A study's evaluation records: reading them and ordering each run's series by iteration.

Every run of a study writes ``<method>/seed<k>/eval.jsonl`` (the evaluations during training)
and ``final_eval.jsonl`` (the final policy). A run killed between an evaluation and its next
checkpoint repeats that evaluation after ``--resume``: everywhere, the later record of an
iteration replaces the earlier one (:func:`by_iteration`).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TypeVar

from deimos.study.stats import PAPER_POINTS, paper_aggregate

__all__ = ["Cell", "Run", "aggregates", "by_iteration", "goal_groups", "load_evals", "number",
           "series", "short_series"]

Cell = tuple[str, float]
"""(terrain, goal period in s)."""

Run = tuple[str, int]
"""(method, seed)."""

V = TypeVar("V")


def load_evals(study: str | Path, name: str = "eval.jsonl",
               warnings: list[str] | None = None) -> list[dict]:
    """Every record of every run's ``name`` under ``study`` (``<method>/seed<k>/<name>``).

    ``name`` is ``eval.jsonl`` (the evaluations during training) or ``final_eval.jsonl``. A line
    that is not a JSON record (e.g. cut mid-write) is skipped; ``file:line`` and why are
    appended to ``warnings``.
    """
    rows = []
    for path in sorted(Path(study).glob(f"*/seed*/{name}")):
        sampler, seed = path.parent.parent.name, int(path.parent.name[4:])
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                if not isinstance(record, dict):
                    raise ValueError("not an object")
            except ValueError as exc:
                if warnings is not None:
                    warnings.append(f"{path}:{number}: skipped, not a JSON record ({exc})")
                continue
            rows.append({"sampler": sampler, "seed": seed, **record})
    return rows


def goal_groups(records: Iterable[dict]) -> list[str]:
    """The goal groups named by ``goal_reward/<group>`` keys, sorted."""
    return sorted({k[len("goal_reward/"):] for r in records for k in r
                   if k.startswith("goal_reward/")})


def by_iteration(rows: Iterable[dict], keys: Sequence[str], value: Callable[[dict], V],
                 ) -> dict[Cell, dict[Run, list[V]]]:
    """Cell -> run -> ``value(record)`` by iteration, one per iteration (the later record wins).

    Only the records that have every one of ``keys`` count.
    """
    points: dict[Cell, dict[Run, dict[int, V]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if all(k in r for k in keys):
            points[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])][
                int(r["iteration"])] = value(r)
    return {cell: {run: [pts[i] for i in sorted(pts)] for run, pts in runs.items()}
            for cell, runs in points.items()}


def number(value: float | None) -> float:
    """A record's value as a float; a JSON null (a value the writer could not give) is NaN."""
    return math.nan if value is None else float(value)


def series(rows: Iterable[dict], metric: str) -> dict[Cell, dict[Run, list[float]]]:
    """Cell -> run -> ``metric`` by iteration, from the records that have it."""
    return by_iteration(rows, [metric], lambda r: number(r[metric]))


def aggregates(rows: Iterable[dict], metric: str) -> dict[Cell, dict[Run, float]]:
    """Cell -> run -> the paper aggregate of ``metric``, by :func:`paper_aggregate`."""
    return {cell: {run: paper_aggregate(values) for run, values in runs.items()}
            for cell, runs in series(rows, metric).items()}


def short_series(rows: list[dict], min_points: int,
                 warnings: list[str]) -> set[tuple[Cell, Run]]:
    """Warn where a cell's series differ in length or are shorter than :data:`PAPER_POINTS`.

    Returns the ``(cell, run)`` pairs with fewer than ``min_points`` points, to leave out.
    """
    excluded = set()
    for cell, runs in sorted(series(rows, "crashes").items()):
        lengths = {run: len(v) for run, v in runs.items()}
        short = sorted(f"{s} seed {k} ({n})" for (s, k), n in lengths.items()
                       if n < PAPER_POINTS)
        if len(set(lengths.values())) > 1 or short:
            warnings.append(
                f"{cell[0]}, T = {cell[1]} s: evaluation series of {min(lengths.values())}"
                f"-{max(lengths.values())} points; shorter than the paper's {PAPER_POINTS}: "
                f"{', '.join(short) or 'none'}")
        excluded |= {(cell, run) for run, n in lengths.items() if n < min_points}
    return excluded
