"""Pass and fallback fractions of a DEIMOS run's fear networks at other thresholds.

Run:  python bench/fear_thresholds.py RUN_DIR [--thresholds 0.1 0.2 ...] [--last 0.25] [--quick]

``deimos`` picks a random candidate whose fear is at least τ and falls back to a uniform one
where none is; ``deimos-min-threshold`` applies the same rule to the fear minus each decision's
minimum. Where nearly every candidate passes, or almost none does, both choose like Uniform.
For each checkpoint of a run, its fear network scores ``N`` uniform candidates at the decision
points ``(s_t, g_t)`` of the interactions in its FIFO, and the sampler's own rule gives, for
every τ, the share of candidates that pass, of decision points that fall back, and of decision
points where some candidates pass and some do not (``mixed``: only there does the choice differ
from a uniform one), and the share of the fear's variance that lies between decision points
rather than between the candidates of one; the last line averages them over the last part of
training. Beside them,
the run's logged fractions at its own τ over the next iteration (the one that network chose
for) are a rough check: they cover every goal change of that rollout, the FIFO only the
uncensored ones of several.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path
from typing import Any, NamedTuple

import torch

from deimos import make_sampler
from deimos.tasks.commands import TaskCommands
from deimos.tasks.config import EnvConfig
from deimos.train.checkpoints import list_checkpoints

THRESHOLDS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
FEAR_SAMPLERS = ("deimos", "deimos-min-threshold")


def fractions(sampler: Any, scores: torch.Tensor, thresholds: tuple[float, ...],
              ) -> dict[float, tuple[float, float, float]]:
    """``{τ: (pass, fallback, mixed)}`` of ``(B, N)`` fears under the sampler's threshold rule.

    ``pass``: candidates at or above τ (after the sampler's ``_thresholded``, the fear itself or
    fear minus the row's minimum); ``fallback``: decision points where none passes; ``mixed``:
    decision points where some pass and some do not, the only ones where the choice is not
    uniform over all candidates.
    """
    values, out = sampler._thresholded(scores), {}
    for t in thresholds:
        passed = values >= t
        n = passed.sum(dim=1)
        out[t] = (float(passed.float().mean()), float((n == 0).float().mean()),
                  float(((n > 0) & (n < scores.shape[1])).float().mean()))
    return out


def state_share(scores: torch.Tensor) -> float:
    """The share of the fears' variance that lies between decision points, not within them.

    By the law of total variance over equal-sized rows: the variance of the row means over the
    variance of all ``(B, N)`` fears. Near 1, the fear says where the robot is in danger but
    hardly which next goal is the dangerous one.
    """
    total = float(scores.var(unbiased=False))
    return float(scores.mean(dim=1).var(unbiased=False)) / total if total > 0 else 0.0


class Rescored(NamedTuple):
    """One checkpoint's fear at other thresholds."""

    fractions: dict[float, tuple[float, float, float]]
    """``{τ: (pass, fallback, mixed)}`` (see :func:`fractions`)."""
    state_share: float
    """See :func:`state_share`."""


def rescore(run: Path, thresholds: tuple[float, ...], seed: int = 0, limit: int = 0,
            ) -> dict[int, Rescored]:
    """:class:`Rescored` per warm checkpoint's iteration (``limit``: the first that many only;
    0: all)."""
    cfg = json.loads((run / "config.json").read_text())
    if cfg["sampler"] not in FEAR_SAMPLERS:
        raise SystemExit(f"error: {run} ran {cfg['sampler']!r}; this reads {FEAR_SAMPLERS}")
    space = TaskCommands(EnvConfig(task=cfg["task"]), cfg["task"] == "quad-arm",
                         torch.device("cpu")).goal_space
    gen = torch.Generator().manual_seed(seed)
    out = {}
    for ckpt in list_checkpoints(run):
        state = torch.load(ckpt, map_location="cpu", weights_only=False)
        sd = state["infos"]["director"]["sampler"]
        fifo = sd["buffer"]
        if fifo["labels"].numel() == 0:
            continue
        sampler = make_sampler(cfg["sampler"], space, fifo["states"].shape[1], seed=0,
                               **cfg["sampler_kwargs"])
        sampler.load_state_dict(sd)
        if not sampler.warm:
            continue
        states, goals = fifo["states"], fifo["goals"]
        cands = space.sample_uniform((states.shape[0], sampler.num_candidates), generator=gen)
        scores = sampler.scores(states, goals, cands)
        out[int(state["iter"])] = Rescored(fractions(sampler, scores, thresholds),
                                           state_share(scores))
        if limit and len(out) >= limit:
            break
    return out


def logged(run: Path) -> dict[int, tuple[float, float]]:
    """The run's own ``(pass_fraction, fallback_fraction)`` per iteration."""
    rows = csv.DictReader((run / "progress.csv").open())
    return {int(r["iteration"]): (float(r["sampler/pass_fraction"]),
                                  float(r["sampler/fallback_fraction"]))
            for r in rows if r.get("sampler/pass_fraction")}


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
    table = rescore(args.run, thresholds, limit=3 if args.quick else 0)
    if not table:
        raise SystemExit(f"error: {args.run} has no checkpoint with a warm fear network")
    own = json.loads((args.run / "config.json").read_text())["sampler_kwargs"].get(
        "threshold", 0.5)
    log = logged(args.run)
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
