"""Print how many seeds a study needs to detect a difference in crashes between two methods.

Run:  python bench/study_power.py STUDY [--cell medium:2] [--baseline uniform] [--method deimos]
      [--effect 0.4244] [--seeds 5,10,15,20]

Reads the study's runs (:func:`deimos.study.analysis.load.load_study`) and takes the two
methods' standard deviations of the paper aggregate of crashes in one cell as the spread of a
future run. For each number of seeds per method it prints the smallest difference a two-sided
test at alpha = 0.05 finds with 80 % power, and the power for a relative effect (default: the
paper's relative difference in that cell for the study's task, from
:mod:`deimos.study.definition`; negative where the paper's method crashes more). Normal
approximation: with few seeds a t-test needs somewhat more.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from deimos.cli_types import parse_cells
from deimos.study.analysis.claims import check_task
from deimos.study.analysis.load import load_study
from deimos.study.analysis.paper import Aggregates, aggregate
from deimos.study.analysis.stats import detectable_difference, power_for
from deimos.study.definition import BASELINE, METHOD, PRIMARY_CELL, Cell, PaperStudy

ALPHA = 0.05
POWER = 0.8


def cell_crashes(agg: Aggregates, study: Path, terrain: str, period: float,
                 method: str) -> list[float]:
    """The per-seed paper aggregates of crashes of ``method`` in one cell of the study."""
    crashes = agg.values((terrain, period), method)
    if len(crashes) < 2:
        raise SystemExit(f"error: {study} has {len(crashes)} run(s) of "
                         f"{method!r} at {terrain}:{period:g}; a spread needs at least 2")
    return crashes


def paper_effect(paper: PaperStudy, cell: Cell, baseline: str, method: str) -> float:
    """The paper's relative difference of ``method`` from ``baseline`` in ``cell`` (1 − ratio).

    ValueError, naming what is missing, where the paper's table has no such cell or method.
    """
    try:
        table = paper.cell(cell)[1]
        return 1 - table[method][0] / table[baseline][0]
    except KeyError as exc:
        raise ValueError(f"no paper value to default --effect to ({exc.args[0]}); give "
                         "--effect") from None


def main() -> None:
    """Parse the arguments and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path)
    parser.add_argument("--cell", default=f"{PRIMARY_CELL[0]}:{PRIMARY_CELL[1]:g}",
                        help="terrain:goal_period")
    parser.add_argument("--baseline", default=BASELINE)
    parser.add_argument("--method", default=METHOD)
    parser.add_argument("--effect", type=float, default=None,
                        help="relative difference to find, as a fraction of the baseline's mean "
                             "(default: the paper's in that cell for the study's task)")
    parser.add_argument("--seeds", default="5,10,15,20", help="seeds per method, comma-separated")
    args = parser.parse_args()
    try:
        cells = parse_cells(args.cell)
        seeds = [int(n) for n in args.seeds.split(",")]
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    if len(cells) != 1 or min(seeds) < 1:
        raise SystemExit(f"error: give one --cell (got {args.cell!r}) and seed counts >= 1 "
                         f"(got {args.seeds!r})")
    ((terrain, period),) = cells
    try:
        data = load_study(args.study)
        agg = aggregate(data.evals)
        base = cell_crashes(agg, args.study, terrain, period, args.baseline)
        other = cell_crashes(agg, args.study, terrain, period, args.method)
        if args.effect is None:
            args.effect = paper_effect(check_task(args.study, data.configs), (terrain, period),
                                       args.baseline, args.method)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    sd_base, sd_other = statistics.stdev(base), statistics.stdev(other)
    mean_base = statistics.fmean(base)
    effect = args.effect * mean_base
    print(f"{args.cell}: {args.baseline} {mean_base:.1f} crashes (SD {sd_base:.1f}, "
          f"n = {len(base)}), {args.method} {statistics.fmean(other):.1f} "
          f"(SD {sd_other:.1f}, n = {len(other)})")
    print(f"seeds per method | smallest difference found with {POWER:.0%} power "
          f"| power for {args.effect:.0%} ({effect:.0f} crashes)")
    for n in seeds:
        detectable = detectable_difference(sd_base, sd_other, n, ALPHA, POWER)
        power = power_for(effect, sd_base, sd_other, n, ALPHA)
        share = (f"{detectable / mean_base:4.0%} of {args.baseline}'s mean" if mean_base
                 else f"{args.baseline} never crashed")
        print(f"{n:16d} | {detectable:6.0f} ({share}) | {power:.0%}")


if __name__ == "__main__":
    main()
