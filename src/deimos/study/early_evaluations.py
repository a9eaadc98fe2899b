"""The report's early-evaluation section: when each run's policy starts to walk.

The paper's aggregate reads only a run's last 14 evaluations, so it cannot say whether two
methods' policies are at the same stage of learning. The sparse evaluations before that tail
can: a policy that still stands has few crashes and a low goal reward, one that has begun to
walk its goals has more of both. This section lists them per run in one cell (medium terrain at
T = 2 s where the study has it, the paper's Table 2 cell) and writes every cell's to
``table_early.csv``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from deimos.study.evaluations import Cell, Run, by_iteration, number
from deimos.study.stats import PAPER_POINTS
from deimos.study.tables import write_csv

__all__ = ["SHOWN_CELL", "early_points", "report_section"]

SHOWN_CELL: Cell = ("medium", 2.0)
"""The cell the section's table shows where the study has it; else its first cell."""

Point = tuple[int, float, list[float]]
"""(iteration, crashes, goal reward per group)."""


def early_points(rows: Iterable[dict], groups: Sequence[str]) -> dict[Cell, dict[Run, list[Point]]]:
    """Cell -> run -> its evaluations before the cell's tail, in order.

    The tail is the last :data:`PAPER_POINTS` iterations evaluated in the cell by any run, so
    that a run stopped early still shows the points it has before it.
    """
    keys = [f"goal_reward/{g}" for g in groups]
    points = by_iteration(rows, ["crashes", *keys], lambda r: (
        int(r["iteration"]), number(r["crashes"]), [number(r[k]) for k in keys]))
    early = {}
    for cell, runs in points.items():
        tail = set(sorted({p[0] for pts in runs.values() for p in pts})[-PAPER_POINTS:])
        early[cell] = {run: [p for p in pts if p[0] not in tail] for run, pts in runs.items()}
    return early


def report_section(study: str | Path, rows: Iterable[dict], groups: Sequence[str]) -> list[str]:
    """Markdown lines of the section, and ``table_early.csv``; none without goal groups or points.

    ``rows``: the evaluation records (:func:`deimos.study.evaluations.load_evals`).
    """
    points = early_points(rows, groups)
    shown = [cell for cell in sorted(points) if any(points[cell].values())]
    if not groups or not shown:
        return []
    write_csv(Path(study) / "table_early.csv", [
        {"terrain": cell[0], "goal_period": cell[1], "method": run[0], "seed": run[1],
         "iteration": it, "crashes": crashes,
         **{f"reward_{g}": r for g, r in zip(groups, rewards, strict=True)}}
        for cell in sorted(points) for run in sorted(points[cell])
        for it, crashes, rewards in points[cell][run]])
    cell = SHOWN_CELL if SHOWN_CELL in shown else shown[0]
    runs = points[cell]
    iterations = sorted({p[0] for pts in runs.values() for p in pts})
    lines = [f"## Before the tail: when the runs start to walk (terrain {cell[0]}, "
             f"T = {cell[1]} s)", "",
             f"Each run's evaluations before the last {PAPER_POINTS}, which the paper's "
             "aggregate reads, at each iteration: crashes, then each group's goal reward as a "
             f"fraction of its maximum (0 to 1; {', '.join(groups)}). A policy that still "
             "stands has few crashes and a low reward; one that has begun to walk its goals "
             "has more of both. Every cell: `table_early.csv`.", "",
             "| method | seed | " + " | ".join(f"iteration {it}" for it in iterations) + " |",
             "|---|---|" + "---|" * len(iterations)]
    for run in sorted(runs):
        at = {it: (crashes, rewards) for it, crashes, rewards in runs[run]}
        shown = ["-" if it not in at else f"{at[it][0]:.0f} ("
                 + ", ".join(f"{r:.2f}" for r in at[it][1]) + ")" for it in iterations]
        lines.append(f"| {run[0]} | {run[1]} | " + " | ".join(shown) + " |")
    return [*lines, ""]
