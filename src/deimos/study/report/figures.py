"""The report's figures: matplotlib off-screen, one colour per method, mean ± SE bands.

Paper aggregates per run (box plots, crashes against reward) and training curves from the
runs' logs (training, terrain level, fear diagnostics); columns an older run lacks are left out.

matplotlib loads only when a figure is drawn, so that the CLI stays fast. Every figure is
written atomically as PNG beside ``report.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from deimos.atomic import write_atomic
from deimos.study.analysis.load import Cell, Run
from deimos.study.analysis.stats import nan_mean_se
from deimos.study.analysis.training import LEVEL, Runs, stack
from deimos.study.definition import BASELINE

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["Curve", "Panel", "colours", "crashes_boxplot", "crashes_vs_reward", "fear_figure",
           "image", "panel_figure", "pyplot", "save", "terrain_figure", "training_figure"]

Curve = tuple[Runs, str, str, dict[str, Any]]
"""Runs, progress column, legend label, line style: one mean ± SE band."""

Panel = tuple[str, str, list[Curve]]
"""Title, y label and the curves of one subplot."""


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the file-only Agg backend (imported late: the CLI stays fast)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def colours(methods: Iterable[str]) -> dict[str, str]:
    """One colour per method (name, or a dict keyed by name), the same in every figure."""
    return {s: f"C{i % 10}" for i, s in enumerate(sorted(methods))}


def panel_figure(panels: list[Panel]) -> Figure | None:
    """One subplot per panel with data, each curve a mean ± SE band over the runs per iteration.

    Curves whose column no run has are left out, then panels without curves; None if none is
    left.
    """
    kept = [(title, ylabel, [c for c in cs if any(c[1] in run for run in c[0])])
            for title, ylabel, cs in panels]
    kept = [p for p in kept if p[2]]
    if not kept:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, len(kept), figsize=(3.8 * len(kept), 3.4), squeeze=False)
    for ax, (title, ylabel, cs) in zip(axes[0], kept, strict=True):
        for runs, key, label, style in cs:
            arr = stack(runs, key)
            mean, se = nan_mean_se(arr)
            x = np.arange(arr.shape[1])
            (line,) = ax.plot(x, mean, label=label, **style)
            ax.fill_between(x, mean - se, mean + se, alpha=0.25, color=line.get_color())
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("iteration")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def save(fig: Figure, path: Path) -> str:
    """Write ``fig`` as PNG to ``path`` atomically, close it, and return the file name."""
    write_atomic(path, lambda p: fig.savefig(p, dpi=120, format="png"))
    pyplot().close(fig)
    return path.name


def image(name: str) -> str:
    """The markdown line showing the figure ``name`` (beside report.md)."""
    return f"![{name}]({name})"


def crashes_boxplot(crashes: Mapping[Cell, Mapping[Run, float]], methods: list[str],
                    path: Path) -> str:
    """Per cell, the paper aggregate of crashes per seed as one box per method."""
    plt = pyplot()
    cells = sorted(crashes)
    fig, axes = plt.subplots(1, len(cells), figsize=(3.2 * len(cells), 3.2), squeeze=False)
    for ax, cell in zip(axes[0], cells, strict=True):
        data = [[v for (n, _), v in crashes[cell].items() if n == s] for s in methods]
        ax.boxplot(data)
        ax.set_xticks(range(1, len(methods) + 1), methods, rotation=45, ha="right")
        ax.set_title(f"{cell[0]}, T={cell[1]} s", fontsize=9)
        ax.set_ylabel("total evaluation crashes")
    fig.tight_layout()
    return save(fig, path)


def crashes_vs_reward(crashes: Mapping[Cell, Mapping[Run, float]],
                      rewards: Mapping[str, Mapping[Cell, Mapping[Run, float]]],
                      path: Path) -> str:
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
    return save(fig, path)


def training_figure(curves: Mapping[str, Runs]) -> Figure | None:
    """Crashes per 1 000 env-steps and goal reward per group, one line per method."""
    colour = colours(curves)
    groups = sorted({k[len("director/goal_reward/"):] for runs in curves.values()
                     for run in runs for k in run if k.startswith("director/goal_reward/")})
    keys = [("training crashes", "crashes per 1 000 env-steps", "train/crashes_per_1k_steps"),
            *((f"training goal reward: {g}", "goal reward", f"director/goal_reward/{g}")
              for g in groups)]
    return panel_figure([(title, ylabel, [(runs, key, s, {"color": colour[s]})
                                           for s, runs in sorted(curves.items())])
                          for title, ylabel, key in keys])


def terrain_figure(curves: Mapping[str, Runs]) -> Figure | None:
    """The training curriculum's mean terrain level, one line per method."""
    colour = colours(curves)
    return panel_figure([("training terrain level", "mean curriculum level (0–9)",
                           [(runs, LEVEL, s, {"color": colour[s]})
                            for s, runs in sorted(curves.items())])])


def fear_figure(curves: Mapping[str, Runs], variants: list[str]) -> Figure | None:
    """Panels (a)-(d) of the fear diagnostics for the fear methods ``variants``."""
    if not variants:
        return None
    colour = colours(curves)

    def pair(first: str, second: str, label_first: str, label_second: str) -> list[Curve]:
        return [c for v in variants for c in (
            (curves[v], first, f"{v} {label_first}", {"color": colour[v]}),
            (curves[v], second, f"{v} {label_second}", {"color": colour[v], "linestyle": "--"}))]

    crash = [(curves[v], "director/crash_fraction", v, {"color": colour[v]}) for v in variants]
    if BASELINE in curves:
        crash.append((curves[BASELINE], "director/crash_fraction", BASELINE,
                      {"color": colour[BASELINE], "linestyle": ":"}))
    return panel_figure([
        ("(a) fear-network ROC AUC", "AUC",
         pair("sampler/buffer_auc", "sampler/heldout_auc", "buffer", "held-out")),
        ("(b) threshold", "fraction",
         pair("sampler/pass_fraction", "sampler/fallback_fraction", "pass", "fallback")),
        ("(c) mean fear", "fear (ranking score)",
         pair("director/mean_chosen_score", "sampler/mean_candidate_score", "chosen",
              "candidates")),
        ("(d) crash fraction of chosen interactions", "crash fraction", crash)])
