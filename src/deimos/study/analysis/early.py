"""The early evaluations: when each run's policy starts to walk.

The paper's aggregate reads only a run's last 14 evaluations, so it cannot say whether two
methods' policies are at the same stage of learning. The sparse evaluations before that tail
can: a policy that still stands has few crashes and a low goal reward, one that has begun to
walk its goals has more of both. They are kept per run and cell (``table_early``).
"""

from __future__ import annotations

from collections.abc import Sequence

from deimos.study.analysis.load import Cell, Observations, Run
from deimos.study.analysis.stats import PAPER_POINTS

__all__ = ["Point", "early_points", "early_table"]

Point = tuple[int, float, list[float]]
"""(iteration, crashes, goal reward per group)."""


def early_points(evals: Observations, groups: Sequence[str],
                 ) -> dict[Cell, dict[Run, list[Point]]]:
    """Cell -> run -> its evaluations before the cell's tail, in order.

    The tail is the last :data:`PAPER_POINTS` iterations evaluated in the cell by any run, so
    that a run stopped early still shows the points it has before it.
    """
    keys = [f"goal_reward/{g}" for g in groups]
    points = evals.by_iteration(["crashes", *keys], lambda r: (
        int(r["iteration"]), r["crashes"], [r[k] for k in keys]))
    early = {}
    for cell, runs in points.items():
        tail = set(sorted({p[0] for pts in runs.values() for p in pts})[-PAPER_POINTS:])
        early[cell] = {run: [p for p in pts if p[0] not in tail] for run, pts in runs.items()}
    return early


def early_table(points: dict[Cell, dict[Run, list[Point]]], groups: Sequence[str]) -> list[dict]:
    """``table_early``: every cell's early evaluations, one row per run and iteration."""
    return [{"terrain": cell[0], "goal_period": cell[1], "method": run[0], "seed": run[1],
             "iteration": it, "crashes": crashes,
             **{f"reward_{g}": r for g, r in zip(groups, rewards, strict=True)}}
            for cell in sorted(points) for run in sorted(points[cell])
            for it, crashes, rewards in points[cell][run]]
