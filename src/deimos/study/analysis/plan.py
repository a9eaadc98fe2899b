"""A study's pre-registered plan (``PLAN.md``) and where the analysis departs from it.

The plan is Markdown for people with one fenced block for the report, opened by a line
```` ```plan ```` and holding ``key: value`` lines (``#`` starts a comment; lists are separated
by ``;``). Its keys, all required (``docs/study_plan_template.md`` is a filled-in template):

- ``primary_cell``: ``medium, 2`` (terrain, goal period in s);
- ``primary_test``: ``welch`` (two-sided Welch on the paper aggregate), with
  ``beside_primary``: ``exact permutation``;
- ``alpha``: ``0.05``;
- ``secondary_cells``: ``easy, 2; medium, 0.5; medium, 10``, ``secondary_correction``:
  ``holm``;
- ``equal_tracking``: ``line fit; ancova`` (the two models) and ``equal_tracking_rule``:
  ``safer if the interval excludes 0; no lead if it excludes the raw lead and holds 0; else
  not resolved``;
- ``seeds``: ``uniform 10; deimos 10; ...`` (runs per method);
- ``read_at``: ``planned counts`` (verdicts are read once every method has its planned runs).

:func:`departures` compares a plan with what the analysis does and has.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from deimos.study.definition import PRIMARY_CELL, SECONDARY_CELLS, Cell

__all__ = ["ANALYSIS", "PLAN_FILE", "Plan", "departures", "parse_plan", "provisional"]

PLAN_FILE = "PLAN.md"
"""The plan's name in the study's folder."""

ANALYSIS = {"primary_test": "welch", "beside_primary": "exact permutation",
            "secondary_correction": "holm", "equal_tracking": "line fit; ancova",
            "equal_tracking_rule": ("safer if the interval excludes 0; no lead if it excludes "
                                    "the raw lead and holds 0; else not resolved"),
            "read_at": "planned counts"}
"""What this code does, in the plan's words: a plan that says otherwise is departed from."""

_KEYS = ("primary_cell", "alpha", "secondary_cells", "seeds", *ANALYSIS)


@dataclass(frozen=True)
class Plan:
    """The machine-readable block of a ``PLAN.md``."""

    primary_cell: Cell
    alpha: float
    secondary_cells: tuple[Cell, ...]
    seeds: Mapping[str, int]
    """Planned runs per method."""
    words: Mapping[str, str]
    """The other keys (:data:`ANALYSIS`'s), as written (whitespace collapsed, lower case)."""


def _cell(text: str, line: int) -> Cell:
    try:
        terrain, period = (p.strip() for p in text.split(","))
        return terrain, float(period)
    except ValueError:
        raise ValueError(f"PLAN.md block line {line}: '{text}' is not 'terrain, period'") from None


def parse_plan(text: str) -> Plan:
    """The plan in a ``PLAN.md``'s text; ValueError, naming the line, where it is malformed."""
    lines = text.splitlines()
    try:
        start = next(i for i, x in enumerate(lines) if x.strip() == "```plan")
        end = next(i for i in range(start + 1, len(lines)) if lines[i].strip() == "```")
    except StopIteration:
        raise ValueError("PLAN.md has no fenced ```plan block (closed by ```)") from None
    found: dict[str, tuple[str, int]] = {}
    for no in range(start + 1, end):
        body = lines[no].split("#", 1)[0].strip()
        if not body:
            continue
        key, sep, value = body.partition(":")
        key = key.strip()
        if not sep or key not in _KEYS:
            raise ValueError(f"PLAN.md block line {no - start}: '{body}' is not one of "
                             f"{', '.join(_KEYS)} followed by ':'")
        found[key] = (" ".join(value.split()), no - start)
    missing = [k for k in _KEYS if k not in found]
    if missing:
        raise ValueError(f"PLAN.md block lacks {', '.join(missing)}")
    seeds = {}
    for item in filter(None, (x.strip() for x in found["seeds"][0].split(";"))):
        name, _, count = item.rpartition(" ")
        if not name or not count.isdigit():
            raise ValueError(f"PLAN.md block line {found['seeds'][1]}: '{item}' is not "
                             "'method count'")
        seeds[name.strip()] = int(count)
    try:
        alpha = float(found["alpha"][0])
    except ValueError:
        raise ValueError(f"PLAN.md block line {found['alpha'][1]}: alpha "
                         f"'{found['alpha'][0]}' is not a number") from None
    return Plan(primary_cell=_cell(*found["primary_cell"]), alpha=alpha,
                secondary_cells=tuple(_cell(x.strip(), found["secondary_cells"][1])
                                      for x in found["secondary_cells"][0].split(";")
                                      if x.strip()),
                seeds=seeds, words={k: found[k][0].lower() for k in ANALYSIS})


def provisional(plan: Plan | None, counts: Mapping[str, int], method: str) -> str | None:
    """``"n = 3 of the planned 10: provisional"`` where ``method`` has fewer runs than planned."""
    if plan is None or method not in plan.seeds or counts.get(method, 0) >= plan.seeds[method]:
        return None
    return f"n = {counts.get(method, 0)} of the planned {plan.seeds[method]}: provisional"


def _cells(cells: Sequence[Cell]) -> str:
    return "; ".join(f"{t}, {p:g}" for t, p in cells)


def departures(plan: Plan, counts: Mapping[str, int], alpha: float,
               secondary_cells: Sequence[Cell] = SECONDARY_CELLS) -> list[str]:
    """Where the analysis (and the runs in the primary cell, ``counts``) departs from ``plan``.

    ``secondary_cells``: the analysis' (those of the paper's study of the task).
    """
    out = []
    if plan.primary_cell != PRIMARY_CELL:
        out.append(f"the plan's primary cell is {_cells((plan.primary_cell,))}, the analysis' "
                   f"{_cells((PRIMARY_CELL,))}")
    if not math.isclose(plan.alpha, alpha):
        out.append(f"the plan's α is {plan.alpha:g}, the analysis' {alpha:g}")
    if set(plan.secondary_cells) != set(secondary_cells):
        out.append(f"the plan's secondary cells are {_cells(plan.secondary_cells)}, the "
                   f"analysis' {_cells(secondary_cells)}")
    for key, done in ANALYSIS.items():
        if plan.words[key] != done:
            out.append(f"the plan's {key.replace('_', ' ')} is '{plan.words[key]}', the "
                       f"analysis' '{done}'")
    for method, planned in plan.seeds.items():
        n = counts.get(method, 0)
        if n < planned:
            out.append(f"`{method}`: n = {n} of the planned {planned}: provisional"
                       if n else f"`{method}`: none of the planned {planned} runs yet")
        elif n > planned:
            out.append(f"`{method}`: n = {n}, more than the planned {planned}")
    out += [f"`{m}`: not in the plan ({counts[m]} runs)" for m in sorted(counts)
            if m not in plan.seeds]
    return out
