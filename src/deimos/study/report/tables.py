"""The report's tables: CSV files written atomically and the markdown cells beside them."""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

from deimos.atomic import write_atomic
from deimos.tasks.terrain_presets import PRESETS

__all__ = ["md_row", "md_rule", "pm", "preset_levels", "readme_path", "write_csv"]


def write_csv(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` (dicts with the first row's keys) as CSV, atomically; nothing if empty."""
    if not rows:
        return
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, lambda p: p.write_text(buf.getvalue(), newline=""))


def pm(mean: float, se: float, digits: int, sign: bool = False) -> str:
    """``"mean ± se"`` with ``digits`` decimals (``sign``: with the mean's sign, -0 as +0).

    ``"-"`` for a missing (NaN) mean; the mean alone where the SE is NaN (a single run has
    none).
    """
    if math.isnan(mean):
        return "-"
    head = f"{round(mean, digits) + 0.0:+.{digits}f}" if sign else f"{mean:.{digits}f}"
    return head if math.isnan(se) else f"{head} ± {se:.{digits}f}"


def md_row(*cells: object) -> str:
    """One row of a Markdown table: ``"| a | b |"`` for the cells ``a``, ``b``."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def md_rule(columns: int) -> str:
    """The rule under a Markdown table's header of ``columns`` columns: ``"|---|---|"``."""
    return "|" + "---|" * columns


def readme_path(path: Path, readme: Path) -> str:
    """``path`` relative to the folder of ``readme``, with ``/``: how a README links or runs it."""
    return Path(os.path.relpath(path.resolve(), readme.resolve().parent)).as_posix()


def preset_levels() -> dict[str, str]:
    """The curriculum levels of each evaluation preset, ``"4–6"`` (``deimos.tasks.terrain``)."""
    return {p: f"{min(levels)}–{max(levels)}" for p, levels in PRESETS.items() if levels}
