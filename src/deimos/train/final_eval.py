"""A run's final evaluation, kept cell by cell so that a stopped one resumes where it was.

The final evaluation runs every cell at several times the usual env-steps, minutes each, after
the last iteration. Each finished cell is added to ``final_eval.partial.jsonl`` (rewritten
atomically, under a header line with what the records depend on besides the policy); a
resume evaluates only the cells still missing, then writes
``final_eval.jsonl`` and removes the partial file. Every cell starts a fresh environment
from the evaluation's seed with the deterministic policy, so a cell's record does not depend
on the cells before it, and a resumed evaluation writes what an uninterrupted one would.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from deimos.atomic import write_text_atomic
from deimos.train.config import EvalConfig

__all__ = ["FINAL", "PARTIAL", "CellCallback", "kept_cells", "kept_count", "record_lines",
           "run_final_evaluation"]

FINAL = "final_eval.jsonl"
PARTIAL = "final_eval.partial.jsonl"

Record = dict[str, Any]
CellCallback = Callable[[int, int, Record], None]
Cells = Callable[[Sequence[tuple[str, float]], CellCallback], object]
"""Evaluates the given cells in order, calling back after each with (index, count, record)."""


def kept_cells(path: Path, identity: Mapping[str, Any],
               grid: Sequence[tuple[str, float]]) -> list[Record]:
    """The records of ``path`` that begin this evaluation of ``grid``, in its cell order.

    ``identity`` is what the records depend on besides the policy (the iteration, the
    evaluation's settings, the task's, the thread count); a file headed by another one keeps
    nothing. A record out of the grid's order ends what is kept; a line that is not JSON
    (the file is written atomically, so something else damaged it) too, with a warning.
    """
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return []
    if not lines or _parsed(lines[0]) != {"evaluation": _plain(identity)}:
        return []
    kept: list[Record] = []
    for number, line in enumerate(lines[1:], start=2):
        rec = _parsed(line)
        if rec is None:
            print(f"final evaluation: {path}, line {number}, is not JSON: the cells from there "
                  "are evaluated again", file=sys.stderr, flush=True)
            break
        expected = grid[len(kept)] if len(kept) < len(grid) else None
        if (not isinstance(rec, dict) or expected is None
                or rec.get("terrain") != expected[0]
                or rec.get("goal_period") != float(expected[1])):
            break
        kept.append(rec)
    return kept


def kept_count(path: Path) -> int | None:
    """How many cells ``path`` holds after its header, unchecked (None without the file)."""
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return None
    return max(0, sum(1 for line in lines if line.strip()) - 1)


def run_final_evaluation(out: Path, identity: Mapping[str, Any], cfg: EvalConfig,
                         cells: Cells, report: CellCallback | None = None) -> None:
    """Evaluate ``cfg``'s cells not yet in ``out``'s partial file, then write ``final_eval.jsonl``.

    ``identity`` (with its ``iteration``, which each record carries) heads the partial file;
    ``report`` is called after each cell with its index among all of ``cfg``'s cells.
    """
    path = out / PARTIAL
    done = kept_cells(path, identity, cfg.grid)
    if done:
        print(f"final evaluation: {len(done)} of {len(cfg.grid)} cell(s) kept from {path}",
              file=sys.stderr, flush=True)
    header = json.dumps({"evaluation": _plain(identity)}) + "\n"

    def after_cell(_index: int, _count: int, rec: Record) -> None:
        done.append(rec)
        write_text_atomic(path, header + record_lines(identity["iteration"], done))
        if report is not None:
            report(len(done) - 1, len(cfg.grid), rec)

    if len(done) < len(cfg.grid):
        cells(cfg.grid[len(done):], after_cell)
    write_text_atomic(out / FINAL, record_lines(identity["iteration"], done))
    path.unlink(missing_ok=True)


def _plain(value: Mapping[str, Any]) -> Any:
    """``value`` as it reads back from JSON (tuples as lists, other objects as strings)."""
    return json.loads(json.dumps(value, default=str))


def _parsed(line: str) -> Any:
    """A JSON line's value; None where it is not JSON."""
    try:
        return json.loads(line)
    except json.JSONDecodeError:
        return None


def record_lines(iteration: int, records: Sequence[Record]) -> str:
    """One JSON line per record, led by ``iteration``: the lines of ``eval.jsonl`` and ``FINAL``.

    A record that already carries its iteration (one kept from the partial file) keeps it first.
    """
    return "".join(json.dumps({"iteration": iteration, **rec}) + "\n" for rec in records)
