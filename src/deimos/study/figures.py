"""The report's figures: matplotlib off-screen, one colour per method, mean ± SE bands.

matplotlib loads only when a figure is drawn, so that the CLI stays fast. Every figure is
written atomically as PNG beside ``report.md``.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from deimos.atomic import write_atomic
from deimos.study.stats import nan_mean_se
from deimos.study.training_logs import Runs, stack

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["Curve", "Panel", "colours", "image", "panel_figure", "pyplot", "save"]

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
