"""The report's tables: CSV files written atomically and the markdown cells beside them."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from deimos.atomic import write_atomic

__all__ = ["pm", "write_csv"]


def write_csv(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` (dicts with the first row's keys) as CSV, atomically; nothing if empty."""
    if not rows:
        return
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, lambda p: p.write_text(buf.getvalue(), newline=""))


def pm(mean: float, se: float, digits: int) -> str:
    """``"mean ± se"`` with ``digits`` decimals; ``"-"`` for a missing (NaN) value."""
    return "-" if math.isnan(mean) else f"{mean:.{digits}f} ± {se:.{digits}f}"
