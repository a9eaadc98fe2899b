"""Print how much machine time a study's finished runs took, from their own clocks.

Run:  python bench/study_machine_time.py STUDY [--max-gap 10]

A run's clock is its ``progress.csv`` ``time`` column (one row per iteration, written as the
iteration ends) and ``done.json``'s ``finished`` (after the final evaluation). A gap of more
than ``--max-gap`` minutes between two of them is a stop (a session's end, or the study paused
while CI ran), and is left out; shorter pauses count. Each process's set-up before its first
row (about a minute) is not in it. Per run it prints the minutes it ran; then the machine time:
the minutes in which at least one run was running, which counts a pair of runs at once once.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from deimos.train.progress import progress_column

MAX_GAP_MIN = 10.0


def stretches(times: list[float], max_gap_s: float) -> list[tuple[float, float]]:
    """The spans of a sorted clock in which no two readings are more than ``max_gap_s`` apart."""
    spans: list[tuple[float, float]] = []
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


def run_clock(run: Path) -> list[float]:
    """A finished run's clock: its rows' times by iteration, then ``done.json``'s ``finished``."""
    try:
        finished = float(json.loads((run / "done.json").read_text())["finished"])
    except (ValueError, KeyError, TypeError) as err:
        raise SystemExit(f"error: {run / 'done.json'}: no 'finished' time ({err})") from None
    try:
        times = progress_column(run / "progress.csv", "time")
    except (OSError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None
    if not times:
        raise SystemExit(f"error: {run / 'progress.csv'} has no rows")
    return [times[it] for it in sorted(times)] + [finished]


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
        try:
            spans = stretches(run_clock(run), args.max_gap * 60)
        except ValueError as err:
            raise SystemExit(f"error: {run}: {err}") from None
        every += spans
        print(f"{run.parent.name}/{run.name}: {union_seconds(spans) / 60:.0f} min"
              + (f" in {len(spans)} stretches" if len(spans) > 1 else ""))
    print(f"{len(runs)} finished run(s): {sum(b - a for a, b in every) / 3600:.1f} run-hours, "
          f"{union_seconds(every) / 3600:.1f} h of machine time "
          f"(gaps over {args.max_gap:g} min left out)")


if __name__ == "__main__":
    main()
