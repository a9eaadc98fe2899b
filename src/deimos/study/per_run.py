"""The report's per-run section: each run's crashes beside its goal reward.

A mean over seeds cannot tell a safer policy from a slower one: a run that tracks its goals less
moves less and may crash less. This section lists every run's paper aggregates
(``table_runs.csv``: one row per run and cell) and plots, per cell and goal group, crashes
against goal reward with one point per run, so that a method that crashes less at the same
tracking stands apart from one that trades tracking for fewer crashes. Beside them: each run's
training terrain level (a run whose curriculum stalled trained on easier ground), and per method,
cell and group the Pearson correlation of crashes with goal reward over the runs
(``table_correlations.csv``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from deimos.study.evaluations import Cell, Run
from deimos.study.figures import colours, pyplot, save
from deimos.study.tables import write_csv
from deimos.study.training_logs import terrain_level

__all__ = ["pearson", "report_section"]


def report_section(study: str | Path, crashes: Mapping[Cell, Mapping[Run, float]],
                   rewards: Mapping[str, Mapping[Cell, Mapping[Run, float]]]) -> list[str]:
    """Markdown lines of the per-run table and figure; writes ``table_runs.csv`` and the PNG.

    ``crashes`` and ``rewards[group]`` map a cell to each run's paper aggregate, as
    :mod:`deimos.study.report` computes them. The table shows crashes per cell and each
    group's reward as the run's mean over the cells it has; no lines without runs.
    """
    study = Path(study)
    cells = sorted(crashes)
    runs = sorted({run for cell in cells for run in crashes[cell]})
    if not runs:
        return []
    groups = sorted(rewards)
    level: dict[Run, float] = {}
    turn: dict[Run, int | None] = {}
    for run in runs:
        level[run], turn[run] = terrain_level(study / run[0] / f"seed{run[1]}")
    write_csv(study / "table_runs.csv", [
        {"terrain": cell[0], "goal_period": cell[1], "method": run[0], "seed": run[1],
         "crashes": crashes[cell][run],
         **{f"reward_{g}": rewards[g].get(cell, {}).get(run, float("nan")) for g in groups},
         "train_terrain_level": level[run], "train_lowest_level_iteration": turn[run]}
        for cell in cells for run in runs if run in crashes[cell]])
    lines = ["## Per run: crashes against goal reward", "",
             "Each run's paper aggregate of crashes per cell, and of each group's goal reward "
             "(0 to 10) as the run's mean over the cells (all rows: `table_runs.csv`). A method "
             "whose runs crash less only where they also track less is slower, not safer; the "
             "figure plots crashes against goal reward per cell, one point per run. The last "
             "columns: the run's training terrain level (0 to 9), its mean over the last 10 % "
             "of iterations, and the iteration of its lowest level (when the run started to "
             "walk its goals: see the terrain section).", "",
             "| method | seed | " + " | ".join(f"crashes {c[0]}, T = {c[1]} s" for c in cells)
             + " | " + " | ".join(f"{g} reward (0–10)" for g in groups)
             + " | terrain level (train) | lowest level at |",
             "|---|---|" + "---|" * (len(cells) + len(groups) + 2)]
    for run in runs:
        counts = [f"{crashes[c][run]:.1f}" if run in crashes[c] else "-" for c in cells]
        means = []
        for g in groups:
            vals = [rewards[g][c][run] for c in cells if run in rewards[g].get(c, {})]
            means.append(f"{sum(vals) / len(vals):.2f}" if vals else "-")
        terrain = "-" if math.isnan(level[run]) else f"{level[run]:.2f}"
        lowest = "-" if turn[run] is None else str(turn[run])
        lines.append(f"| {run[0]} | {run[1]} | " + " | ".join([*counts, *means, terrain, lowest])
                     + " |")
    if groups:
        name = _figure(study, crashes, rewards)
        lines += ["", f"![{name}]({name})"]
        lines += _correlation_lines(study, crashes, rewards)
    return [*lines, ""]


def pearson(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Pearson's correlation of paired values; None for fewer than 3 pairs or a constant side."""
    if len(x) != len(y):
        raise ValueError(f"pearson: {len(x)} x values but {len(y)} y values")
    n = len(x)
    if n < 3 or max(x) == min(x) or max(y) == min(y):
        return None
    mx, my = sum(x) / n, sum(y) / n
    sxy = sum((a - mx) * (b - my) for a, b in zip(x, y, strict=True))
    sxx, syy = sum((a - mx) ** 2 for a in x), sum((b - my) ** 2 for b in y)
    return sxy / math.sqrt(sxx * syy)


def _correlation_lines(study: Path, crashes: Mapping[Cell, Mapping[Run, float]],
                       rewards: Mapping[str, Mapping[Cell, Mapping[Run, float]]]) -> list[str]:
    """Per method, group and cell: Pearson r of crashes with goal reward over the runs."""
    cells = sorted(crashes)
    methods = sorted({run[0] for cell in cells for run in crashes[cell]})
    rows, lines = [], ["", "Pearson r of crashes with goal reward over each method's runs, per "
                       "cell (`table_correlations.csv`; needs 3 runs). Near +1: the method's "
                       "runs that track more crash more.", "",
                       "| method | group | runs (most in a cell) | " + " | ".join(
                           f"{c[0]}, T = {c[1]} s" for c in cells) + " |",
                       "|---|---|---|" + "---|" * len(cells)]
    for m in methods:
        for g in sorted(rewards):
            values, n_runs = [], 0
            for cell in cells:
                pairs = [(c, rewards[g][cell][run]) for run, c in sorted(crashes[cell].items())
                         if run[0] == m and run in rewards[g].get(cell, {})]
                r = pearson([p[0] for p in pairs], [p[1] for p in pairs])
                n_runs = max(n_runs, len(pairs))
                rows.append({"method": m, "group": g, "terrain": cell[0],
                             "goal_period": cell[1], "runs": len(pairs),
                             "pearson_r": float("nan") if r is None else r})
                values.append("-" if r is None else f"{r:.2f}")
            lines.append(f"| {m} | {g} | {n_runs} | " + " | ".join(values) + " |")
    write_csv(study / "table_correlations.csv", rows)
    return lines


def _figure(study: Path, crashes: Mapping[Cell, Mapping[Run, float]],
            rewards: Mapping[str, Mapping[Cell, Mapping[Run, float]]]) -> str:
    """One panel per goal group (rows) and cell (columns): crashes against reward per run."""
    plt = pyplot()
    cells, groups = sorted(crashes), sorted(rewards)
    colour = colours({run[0] for cell in cells for run in crashes[cell]})
    fig, axes = plt.subplots(len(groups), len(cells), figsize=(3.2 * len(cells),
                                                               3.0 * len(groups)),
                             squeeze=False)
    for row, g in zip(axes, groups, strict=True):
        for ax, cell in zip(row, cells, strict=True):
            for m in sorted(colour):
                points = [(rewards[g][cell][run], c) for run, c in crashes[cell].items()
                          if run[0] == m and run in rewards[g].get(cell, {})]
                if points:
                    x, y = zip(*points, strict=True)
                    ax.scatter(x, y, label=m, color=colour[m], s=18)
            ax.set_title(f"{cell[0]}, T={cell[1]} s", fontsize=9)
            ax.set_xlabel(f"{g} goal reward (0–10)")
            ax.set_ylabel("crashes (paper aggregate)")
            ax.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, study / "crashes_vs_reward.png")
