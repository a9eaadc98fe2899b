"""Print a DEIMOS run's pass, fallback and mixed fractions at other thresholds, per checkpoint.

Run:  python bench/fear_thresholds.py RUN_DIR [--thresholds 0.1 0.2 ...] [--last 0.25] [--quick]

The rescoring is :mod:`deimos.study.grid.rescore` (whose docstring says what each fraction
means); a run directory with its checkpoints is needed, and ``deimos collect`` keeps the same
table as ``fear_thresholds.csv``. Beside each checkpoint, the run's logged fractions at its own
τ over the next iteration (the one that network chose for) are a rough check: they cover every
goal change of that rollout, the FIFO only the uncensored ones of several.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import Any

from deimos.study.grid.rescore import THRESHOLDS, rescore
from deimos.train.progress import progress_column


def logged(run: Path) -> dict[int, tuple[float, float]]:
    """The run's own ``(pass_fraction, fallback_fraction)`` per iteration."""
    path = run / "progress.csv"
    passed = progress_column(path, "sampler/pass_fraction")
    fell_back = progress_column(path, "sampler/fallback_fraction")
    return {it: (p, fell_back[it]) for it, p in passed.items() if it in fell_back}


def main() -> None:
    """Rescore every checkpoint and print the table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run", type=Path, help="a deimos run directory with checkpoints")
    ap.add_argument("--thresholds", type=float, nargs="+", default=list(THRESHOLDS))
    ap.add_argument("--last", type=float, default=0.25,
                    help="the share of training the summary line averages over")
    ap.add_argument("--quick", action="store_true", help="the first 3 checkpoints only")
    args = ap.parse_args()
    if not (0 < args.last <= 1):
        raise SystemExit(f"error: --last {args.last} must be in (0, 1]")
    if any(not 0 <= t <= 1 for t in args.thresholds):
        raise SystemExit(f"error: --thresholds {args.thresholds} must lie in [0, 1]")
    thresholds = tuple(args.thresholds)
    try:
        table = rescore(args.run, thresholds, limit=3 if args.quick else 0)
        if not table:
            raise SystemExit(f"error: {args.run} has no checkpoint with a warm fear network")
        log = logged(args.run)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"error: {exc}") from None
    own = json.loads((args.run / "config.json").read_text())["sampler_kwargs"].get(
        "threshold", 0.5)
    print(f"{args.run}: pass / fallback / mixed fraction per threshold (its own τ = {own})")
    head = " ".join(f"{'τ=' + format(t, 'g'):>14}" for t in thresholds)
    print(f"{'iteration':>9} {head}  state share   logged pass/fallback at τ={own:g}, next it.")
    for it, row in table.items():
        mine = log.get(it + 1)
        print(f"{it:>9} {_cells(row.fractions.values())}  {row.state_share:11.2f}   "
              + (f"{mine[0]:4.2f}/{mine[1]:4.2f}" if mine else "-"))
    last = max(table)
    tail = [row for it, row in table.items() if it >= last * (1 - args.last)]
    means = [tuple(statistics.fmean(r.fractions[t][k] for r in tail) for k in range(3))
             for t in thresholds]
    share = statistics.fmean(r.state_share for r in tail)
    print(f"{'last ' + format(args.last, '.0%'):>9} {_cells(means)}  {share:11.2f}   "
          f"(mean over {len(tail)} checkpoints)")


def _cells(rows: Any) -> str:
    return " ".join(f"{p:4.2f}/{f:4.2f}/{m:4.2f}" for p, f, m in rows)

if __name__ == "__main__":
    main()
