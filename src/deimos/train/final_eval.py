"""A run's final evaluation, kept cell by cell so that a stopped one resumes where it was.

The final evaluation runs every cell at several times the usual env-steps, minutes each, after
the last iteration. Each finished cell is added to ``final_eval.partial.jsonl`` (rewritten
atomically); a resume evaluates only the cells still missing, then writes
``final_eval.jsonl`` and removes the partial file. Every cell starts a fresh environment
from the evaluation's seed with the deterministic policy, so a cell's record does not depend
on the cells before it, and a resumed evaluation writes what an uninterrupted one would.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from deimos.atomic import write_text_atomic
from deimos.train.config import EvalConfig

__all__ = ["FINAL", "PARTIAL", "CellCallback", "kept_cells", "run_final_evaluation"]

FINAL = "final_eval.jsonl"
PARTIAL = "final_eval.partial.jsonl"

Record = dict[str, Any]
CellCallback = Callable[[int, int, Record], None]
Cells = Callable[[Sequence[tuple[str, float]], CellCallback], object]
"""Evaluates the given cells in order, calling back after each with (index, count, record)."""


def kept_cells(path: Path, iteration: int, cfg: EvalConfig) -> list[Record]:
    """The records of ``path`` that begin this evaluation: the same iteration, cells and budget.

    Records from another evaluation (another iteration, cell order or env-steps) and all that
    follow them are left out, to be evaluated again; a line that is not JSON is an error.
    """
    if not path.exists():
        return []
    steps = math.ceil(cfg.env_steps / cfg.num_envs) * cfg.num_envs
    kept: list[Record] = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}, line {number}, is not JSON ({exc}): delete the file to "
                             "run the final evaluation again from its first cell") from None
        expected = cfg.grid[len(kept)] if len(kept) < len(cfg.grid) else None
        if (not isinstance(rec, dict) or expected is None or rec.get("iteration") != iteration
                or rec.get("terrain") != expected[0]
                or rec.get("goal_period") != float(expected[1])
                or rec.get("env_steps") != float(steps)):
            break
        kept.append(rec)
    return kept


def run_final_evaluation(out: Path, iteration: int, cfg: EvalConfig, cells: Cells,
                         report: CellCallback | None = None) -> None:
    """Evaluate ``cfg``'s cells not yet in ``out``'s partial file, then write ``final_eval.jsonl``.

    ``report`` is called after each cell with its index among all of ``cfg``'s cells.
    """
    done = kept_cells(out / PARTIAL, iteration, cfg)
    if done:
        print(f"final evaluation: {len(done)} of {len(cfg.grid)} cell(s) kept from "
              f"{out / PARTIAL}", file=sys.stderr, flush=True)

    def after_cell(index: int, _count: int, rec: Record) -> None:
        done.append({"iteration": iteration, **rec})
        write_text_atomic(out / PARTIAL, _lines(done))
        if report is not None:
            report(len(done) - 1, len(cfg.grid), rec)

    if len(done) < len(cfg.grid):
        cells(cfg.grid[len(done):], after_cell)
    write_text_atomic(out / FINAL, _lines(done))
    (out / PARTIAL).unlink(missing_ok=True)


def _lines(records: Sequence[Record]) -> str:
    """One JSON line per record, as ``final_eval.jsonl`` holds them."""
    return "".join(json.dumps(rec) + "\n" for rec in records)
