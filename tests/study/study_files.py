"""Studies written from hand-made evaluation records, for the study tests (not a test module)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterable
from pathlib import Path


def write_evals(root: Path, rows: Iterable[dict]) -> Path:
    """Write records (each with ``sampler`` and ``seed``) as a study's ``eval.jsonl`` files.

    What ``root`` held before (method directories, report tables) is removed first.
    """
    root.mkdir(parents=True, exist_ok=True)
    for old in root.iterdir():
        if old.is_dir():
            shutil.rmtree(old)
        elif old.name.startswith("table_"):
            old.unlink()
    for r in rows:
        run = root / r["sampler"] / f"seed{r['seed']}"
        run.mkdir(parents=True, exist_ok=True)
        record = {k: v for k, v in r.items() if k not in ("sampler", "seed")}
        with (run / "eval.jsonl").open("a") as f:
            f.write(json.dumps(record) + "\n")
    return root


def report_section(root: Path, rows: Iterable[dict], name: str, **analysis: object,
                   ) -> list[str]:
    """One section of the report of a study of ``rows``: its lines; its tables as CSV files."""
    from deimos.study.analysis.analyse import analyse
    from deimos.study.report import sections
    from deimos.study.report.tables import write_csv

    found = getattr(sections, name)(analyse(write_evals(root, rows), **analysis))
    for table, table_rows in found.tables.items():
        write_csv(root / f"{table}.csv", table_rows)
    return found.lines
