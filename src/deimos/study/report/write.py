"""``deimos report``: a study analysed once, rendered as ``report.md``, CSVs, figures, README.

:func:`~deimos.study.analysis.analyse.analyse` computes every number; here they are only
written: ``report.md`` (:mod:`deimos.study.report.sections`, in order), one ``table_<name>.csv``
per table it shows, its PNG figures, and with ``readme`` the README's Results block from the
same analysis (:mod:`deimos.study.report.readme`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.study.analysis.analyse import analyse
from deimos.study.definition import METHOD
from deimos.study.report.sections import render
from deimos.study.report.tables import write_csv

__all__ = ["REPORT_OUTPUTS", "write_report"]

REPORT_OUTPUTS = ("table_*.csv", "crashes_boxplot.png", "crashes_vs_reward.png",
                  "training_curves.png", "terrain_levels.png", "fear_diagnostics.png",
                  "fear_maps_*.png")
"""Glob patterns of the files a report writes beside ``report.md``; any it does not rewrite
this time are an earlier report's and are removed."""


def write_report(study: str | Path, reference: str = METHOD, min_points: int = 0,
                 readme: str | Path | None = None, beside: str | Path | None = None) -> Path:
    """Write ``report.md``, CSV tables and PNG figures into the study directory.

    Runs whose evaluation series in a cell has fewer than ``min_points`` points are left out of
    that cell. Skipped lines and unequal or short series are listed under "Warnings" and
    printed to standard error. ``readme``: also rewrite that file's Results block, with the
    main cell of the study ``beside`` (an earlier version of it) next to this one's. ValueError
    where ``beside`` is given without ``readme`` or is not a study's folder.
    """
    study = Path(study)
    if beside is not None and readme is None:
        raise ValueError("--beside only changes the README block: give --readme too")
    if beside is not None:
        from deimos.study.report.readme import check_beside

        check_beside(study, Path(beside))  # before anything is written
    # Tables and figures from an earlier report that this one does not rewrite (a section
    # without data now) are removed at the end, so that no reader (the README block, someone
    # browsing the folder) takes them for new.
    earlier = {p: _identity(p) for pattern in REPORT_OUTPUTS for p in study.glob(pattern)}
    a = analyse(study, reference=reference, min_points=min_points)
    for warning in a.data.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    lines, tables = render(a)
    for name, rows in tables.items():
        write_csv(study / f"{name}.csv", rows)
    write_text_atomic(study / "report.md", "\n".join(lines).rstrip("\n") + "\n")
    for path, identity in earlier.items():
        if path.exists() and _identity(path) == identity:  # written atomically: a new inode
            path.unlink()
    if readme is not None:
        from deimos.study.report.readme import update_readme

        update_readme(a, readme, beside)
    return study / "report.md"


def _identity(path: Path) -> tuple[int, int]:
    """A file's inode and modification time: an atomic rewrite changes both."""
    st = path.stat()
    return st.st_ino, st.st_mtime_ns
