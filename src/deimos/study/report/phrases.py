"""Phrases that the claims' lines and the block of a study under way share.

Each renders one sentence or name from an :class:`~deimos.study.analysis.analyse.Analysis`;
:mod:`.claims` and :mod:`.main_cell` both read them, so neither imports the other's module.
"""

from __future__ import annotations

from deimos.study.analysis.analyse import Analysis
from deimos.study.definition import PRIMARY_CELL, Cell
from deimos.study.grid.machine_time import (
    LONG_FINAL_FACTOR,
    MAX_GAP_MIN,
    MachineTime,
    long_final_evaluations,
)
from deimos.study.report import templates as t

__all__ = ["cell_text", "long_final_note", "machine_time_lines", "unfinished_note"]


def cell_text(cell: Cell) -> str:
    """``"medium, T = 2 s"``."""
    return f"{cell[0]}, T = {cell[1]:g} s"


def unfinished_note(a: Analysis) -> str:
    """``"; `deimos` seed 1 has not finished ..."`` for counted runs without ``done.json``."""
    done = set(a.data.finished)
    late = sorted(r for r in a.agg.crashes.get(PRIMARY_CELL, {}) if r not in done)
    if not late:
        return ""
    return t.UNFINISHED.format(runs=", ".join(f"`{m}` seed {s}" for m, s in late),
                               verb="has" if len(late) == 1 else "have",
                               pronoun="its" if len(late) == 1 else "their")


def machine_time_lines(a: Analysis, study: str) -> list[str]:
    """The finished runs' machine time, and the command that measures it (none: no lines)."""
    found = a.machine_time()
    if found is None:
        return []
    return [t.MACHINE_TIME.format(
        runs=len(found.spans), machine=found.machine_hours, run=found.run_hours,
        command=f"python bench/study_machine_time.py {study}", gap=MAX_GAP_MIN)
        + long_final_note(found), ""]


def long_final_note(found: MachineTime) -> str:
    """``" The final evaluation of `m/seed3` (25.0 min) took over 3 times ..."``; "" for none."""
    long, median = long_final_evaluations(found)
    if not long:
        return ""
    names = [f"`{name}` ({m:.1f} min)" for name, m in long.items()]
    runs = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return t.LONG_FINAL.format(s="" if len(long) == 1 else "s", runs=runs,
                               factor=LONG_FINAL_FACTOR, median=median,
                               pronoun="it" if len(long) == 1 else "each")
