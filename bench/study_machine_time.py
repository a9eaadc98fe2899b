"""Print how much machine time a study's finished runs took, from their own clocks.

Run:  python bench/study_machine_time.py STUDY [--max-gap 7.5]

How the clocks are read, and what counts as a stop, is :mod:`deimos.study.grid.machine_time`'s: a
gap of more than ``--max-gap`` minutes between two of a run's rows is left out, the final
evaluation always counts. Per run it prints the minutes it ran; then the run-hours and the
machine time, the hours in which at least one run was running (a pair at once counts once),
and the final evaluations long enough to hold a stop that no clock shows.
The README's Results block quotes the same figures at the default gap.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from deimos.study.grid.machine_time import MAX_GAP_MIN, machine_time, union_seconds
from deimos.study.report.phrases import long_final_note


def main() -> None:
    """Parse the arguments and print each run's minutes and the machine time."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path)
    parser.add_argument("--max-gap", type=float, default=MAX_GAP_MIN,
                        help="minutes between two readings that count as a stop")
    args = parser.parse_args()
    if not args.max_gap > 0:
        parser.error(f"--max-gap {args.max_gap} must be > 0")
    try:
        found = machine_time(args.study, args.max_gap)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    for name, spans in found.spans.items():
        print(f"{name}: {union_seconds(spans) / 60:.0f} min"
              + (f" in {len(spans)} stretches" if len(spans) > 1 else ""))
    print(f"{len(found.spans)} finished run(s): {found.run_hours:.1f} run-hours, "
          f"{found.machine_hours:.1f} h of machine time (gaps over {args.max_gap:g} min left out)")
    note = long_final_note(found).strip()
    if note:
        print(note)


if __name__ == "__main__":
    main()
