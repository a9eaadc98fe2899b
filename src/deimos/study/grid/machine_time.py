"""How much machine time a study's finished runs took, from their own clocks.

A run's clock is its ``progress.csv`` ``time`` column (one row per iteration, written as the
iteration ends) and ``done.json``'s ``finished``. A gap of more than ``max_gap_min`` minutes
between two rows is a stop (a session's end, or the study paused while tests or CI ran) and is
left out; shorter ones count. The default lies between the longest gaps of the committed runs'
iterations with their evaluations and their shortest pauses (docs/measurements.md). The time
from the last row to ``finished`` (the final evaluation) always counts: nothing in it carries a
clock, so a stop within it cannot be told apart, and :func:`long_final_evaluations` names the
final evaluations far longer than the others'. Left out too: each
process's set-up before its first row, and work redone after a resume cut a run's logs back.
Machine time is the union of all runs' spans: a pair of runs at once counts once.
"""

from __future__ import annotations

import json
import math
import statistics
from dataclasses import dataclass
from pathlib import Path

from deimos.train.progress import progress_column

__all__ = ["LONG_FINAL_FACTOR", "MAX_GAP_MIN", "MachineTime", "clock_spans",
           "long_final_evaluations", "machine_time", "run_spans", "stretches", "union_seconds"]

MAX_GAP_MIN = 7.5
"""Minutes between two clock readings from which on the gap counts as a stop."""

LONG_FINAL_FACTOR = 3.0
"""A final evaluation over this many times the runs' median may hold a stop."""

Span = tuple[float, float]


@dataclass(frozen=True)
class MachineTime:
    """A study's finished runs' running spans, their sum and their union."""

    spans: dict[str, list[Span]]
    """Per run (``<method>/seed<k>``), the spans in which it ran, in seconds of the clock."""
    run_hours: float
    """The runs' spans added up."""
    machine_hours: float
    """The union of every run's spans: the hours in which at least one run ran."""
    final_minutes: dict[str, float]
    """Per run, the minutes from its last ``progress.csv`` row to ``finished``."""


def stretches(times: list[float], max_gap_s: float) -> list[Span]:
    """The spans of a clock (one reading or more) in which no two are over ``max_gap_s`` apart.

    ValueError where a reading is not finite or the clock goes back.
    """
    spans: list[Span] = []
    bad = [t for t in times if not math.isfinite(t)]
    if bad:
        raise ValueError(f"a time is not finite: {bad[0]}")
    start = prev = times[0]
    for t in times[1:]:
        if t < prev:
            raise ValueError(f"the clock goes back from {prev} to {t}")
        if t - prev > max_gap_s:
            spans.append((start, prev))
            start = t
        prev = t
    return [*spans, (start, prev)]


def union_seconds(spans: list[Span]) -> float:
    """The length of the union of ``spans`` (overlapping spans count once)."""
    total, end = 0.0, float("-inf")
    for a, b in sorted(spans):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def clock_spans(progress: Path, max_gap_s: float) -> list[Span]:
    """The :func:`stretches` of a run's ``progress.csv`` rows so far, finished or not.

    ValueError naming the file where it is unreadable, has no rows, is not finite, or goes
    back in time.
    """
    try:
        times = progress_column(progress, "time")
    except OSError as err:
        raise ValueError(f"{progress}: cannot be read ({err})") from None
    if not times:
        raise ValueError(f"{progress} has no rows")
    try:
        return stretches([times[it] for it in sorted(times)], max_gap_s)
    except ValueError as err:
        raise ValueError(f"{progress}: {err}") from None


def run_spans(run: Path, max_gap_s: float) -> list[Span]:
    """A finished run's running spans: its :func:`clock_spans`, the last one to ``finished``.

    ValueError naming the file where ``done.json`` or ``progress.csv`` is unreadable, empty,
    not finite, or goes back in time.
    """
    return _finished_clock(run, max_gap_s)[0]


def _finished_clock(run: Path, max_gap_s: float) -> tuple[list[Span], float]:
    """:func:`run_spans`, and the seconds from the last row to ``finished``."""
    done, progress = run / "done.json", run / "progress.csv"
    try:
        finished = float(json.loads(done.read_text())["finished"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{done}: no 'finished' time ({err})") from None
    spans = clock_spans(progress, max_gap_s)
    if not (math.isfinite(finished) and finished >= spans[-1][1]):
        raise ValueError(f"{done}: finished {finished} is not after the last row of "
                         f"{progress} ({spans[-1][1]})")
    return [*spans[:-1], (spans[-1][0], finished)], finished - spans[-1][1]


def machine_time(study: str | Path, max_gap_min: float = MAX_GAP_MIN) -> MachineTime:
    """The machine time of the study's finished runs (``<method>/seed<k>/done.json``).

    ValueError where ``max_gap_min`` is not > 0, no run has finished, or a run's clock is
    damaged (naming its file).
    """
    study = Path(study)
    if not max_gap_min > 0:
        raise ValueError(f"the longest gap that is not a stop, {max_gap_min} min, must be > 0")
    runs = sorted(p.parent for p in study.glob("*/seed*/done.json"))
    if not runs:
        raise ValueError(f"{study} holds no finished run (<method>/seed<k>/done.json)")
    clocks = {f"{r.parent.name}/{r.name}": _finished_clock(r, max_gap_min * 60) for r in runs}
    spans = {name: run for name, (run, _) in clocks.items()}
    every = [s for run in spans.values() for s in run]
    return MachineTime(spans, sum(b - a for a, b in every) / 3600, union_seconds(every) / 3600,
                       {name: final / 60 for name, (_, final) in clocks.items()})


def long_final_evaluations(found: MachineTime, factor: float = LONG_FINAL_FACTOR,
                           max_gap_min: float = MAX_GAP_MIN
                           ) -> tuple[dict[str, float], float | None]:
    """The runs whose final evaluation may hold a stop, and the runs' median (minutes).

    A stop within a final evaluation counts as machine time (no clock shows it). Named: one
    over ``factor`` times the median and longer than the median by more than a stop
    (``max_gap_min``), so short evaluations are not. Judged from 3 finished runs on (median
    None before).
    """
    if len(found.final_minutes) < 3:
        return {}, None
    median = statistics.median(found.final_minutes.values())
    bound = max(factor * median, median + max_gap_min)
    return {name: m for name, m in found.final_minutes.items() if m > bound}, median
