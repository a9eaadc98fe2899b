"""The report's per-run section: each run's crashes beside its goal reward.

A mean over seeds cannot tell a safer policy from a slower one: a run that tracks its goals less
moves less and may crash less. This section lists every run's paper aggregates
(``table_runs.csv``: one row per run and cell) and plots, per cell and goal group, crashes
against goal reward with one point per run, so that a method that crashes less at the same
tracking stands apart from one that trades tracking for fewer crashes.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

__all__ = ["report_section"]

Cell = tuple[str, float]
"""(terrain, goal period in s)."""

Run = tuple[str, int]
"""(method, seed)."""


def report_section(study: str | Path, crashes: Mapping[Cell, Mapping[Run, float]],
                   rewards: Mapping[str, Mapping[Cell, Mapping[Run, float]]]) -> list[str]:
    """Markdown lines of the per-run table and figure; writes ``table_runs.csv`` and the PNG.

    ``crashes`` and ``rewards[group]`` map a cell to each run's paper aggregate, as
    :mod:`deimos.study.report` computes them. The table shows crashes per cell and each
    group's reward as the run's mean over the cells it has; no lines without runs.
    """
    from deimos.study.report import _write_csv

    study = Path(study)
    cells = sorted(crashes)
    runs = sorted({run for cell in cells for run in crashes[cell]})
    if not runs:
        return []
    groups = sorted(rewards)
    _write_csv(study / "table_runs.csv", [
        {"terrain": cell[0], "goal_period": cell[1], "method": run[0], "seed": run[1],
         "crashes": crashes[cell][run],
         **{f"reward_{g}": rewards[g].get(cell, {}).get(run, float("nan")) for g in groups}}
        for cell in cells for run in runs if run in crashes[cell]])
    lines = ["## Per run: crashes against goal reward", "",
             "Each run's paper aggregate of crashes per cell, and of each group's goal reward "
             "(0 to 10) as the run's mean over the cells (all rows: `table_runs.csv`). A method "
             "whose runs crash less only where they also track less is slower, not safer; the "
             "figure plots crashes against goal reward per cell, one point per run.", "",
             "| method | seed | " + " | ".join(f"crashes {c[0]}, T = {c[1]} s" for c in cells)
             + " | " + " | ".join(f"{g} reward (0–10)" for g in groups) + " |",
             "|---|---|" + "---|" * (len(cells) + len(groups))]
    for run in runs:
        counts = [f"{crashes[c][run]:.1f}" if run in crashes[c] else "-" for c in cells]
        means = []
        for g in groups:
            vals = [rewards[g][c][run] for c in cells if run in rewards[g].get(c, {})]
            means.append(f"{sum(vals) / len(vals):.2f}" if vals else "-")
        lines.append(f"| {run[0]} | {run[1]} | " + " | ".join(counts + means) + " |")
    if groups:
        name = _figure(study, crashes, rewards)
        lines += ["", f"![{name}]({name})"]
    return [*lines, ""]


def _figure(study: Path, crashes: Mapping[Cell, Mapping[Run, float]],
            rewards: Mapping[str, Mapping[Cell, Mapping[Run, float]]]) -> str:
    """One panel per goal group (rows) and cell (columns): crashes against reward per run."""
    from deimos.study.report import _colours, _pyplot, _save

    plt = _pyplot()
    cells, groups = sorted(crashes), sorted(rewards)
    colour = _colours({run[0] for cell in cells for run in crashes[cell]})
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
    return _save(fig, study / "crashes_vs_reward.png")
