"""Print how much machine time a study's finished runs took, from their own clocks.

Run:  python bench/study_machine_time.py STUDY [--max-gap 7.5]

A run's clock is its ``progress.csv`` ``time`` column (one row per iteration, written as the
iteration ends) and ``done.json``'s ``finished``. A gap of more than ``--max-gap`` minutes
between two rows is a stop (a session's end, or the study paused while tests or CI ran) and is
left out; shorter ones count. The default lies between the longest gaps of the committed runs'
iterations with their evaluations (6.5 min) and their shortest pauses (8.5). The time from the
last row to ``finished`` (the final evaluation, 4.5-7.6 min) always counts. Left out too: each
process's set-up before its first row (about a minute), and work redone after a resume cut a
run's logs back, or spent on runs thrown away. Per run it prints the minutes it ran; then the
machine time, the minutes in which at least one run was running (a pair of runs at once counts
once).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from deimos.train.progress import progress_column

MAX_GAP_MIN = 7.5


def stretches(times: list[float], max_gap_s: float) -> list[tuple[float, float]]:
    """The spans of a clock (one reading or more) in which no two are over ``max_gap_s`` apart.

    ValueError where a reading is not finite or the clock goes back.
    """
    spans: list[tuple[float, float]] = []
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


def union_seconds(spans: list[tuple[float, float]]) -> float:
    """The length of the union of ``spans`` (overlapping spans count once)."""
    total, end = 0.0, float("-inf")
    for a, b in sorted(spans):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def run_spans(run: Path, max_gap_s: float) -> list[tuple[float, float]]:
    """A finished run's running spans: its rows' :func:`stretches`, the last one to ``finished``.

    SystemExit naming the file where ``done.json`` or ``progress.csv`` is unreadable, empty,
    not finite, or goes back in time.
    """
    done, progress = run / "done.json", run / "progress.csv"
    try:
        finished = float(json.loads(done.read_text())["finished"])
    except (ValueError, KeyError, TypeError) as err:
        raise SystemExit(f"error: {done}: no 'finished' time ({err})") from None
    try:
        times = progress_column(progress, "time")
    except (OSError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None
    if not times:
        raise SystemExit(f"error: {progress} has no rows")
    try:
        spans = stretches([times[it] for it in sorted(times)], max_gap_s)
    except ValueError as err:
        raise SystemExit(f"error: {progress}: {err}") from None
    if not (math.isfinite(finished) and finished >= spans[-1][1]):
        raise SystemExit(f"error: {done}: finished {finished} is not after the last row of "
                         f"{progress} ({spans[-1][1]})")
    return [*spans[:-1], (spans[-1][0], finished)]


def main() -> None:
    """Parse the arguments and print each run's minutes and the machine time."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path)
    parser.add_argument("--max-gap", type=float, default=MAX_GAP_MIN,
                        help="minutes between two readings that count as a stop")
    args = parser.parse_args()
    if not args.max_gap > 0:
        parser.error(f"--max-gap {args.max_gap} must be > 0")
    runs = sorted(p.parent for p in args.study.glob("*/seed*/done.json"))
    if not runs:
        raise SystemExit(f"error: {args.study} holds no finished run (<method>/seed<k>/done.json)")
    every: list[tuple[float, float]] = []
    for run in runs:
        spans = run_spans(run, args.max_gap * 60)
        every += spans
        print(f"{run.parent.name}/{run.name}: {union_seconds(spans) / 60:.0f} min"
              + (f" in {len(spans)} stretches" if len(spans) > 1 else ""))
    print(f"{len(runs)} finished run(s): {sum(b - a for a, b in every) / 3600:.1f} run-hours, "
          f"{union_seconds(every) / 3600:.1f} h of machine time "
          f"(gaps over {args.max_gap:g} min left out)")


if __name__ == "__main__":
    main()
