"""What other thresholds would have done: pass and fallback fractions of a DEIMOS run's fear.

Run:  python bench/fear_thresholds.py RUN_DIR [--thresholds 0.1 0.2 ...] [--last 0.25] [--quick]

The threshold τ of ``deimos`` is not given by the paper, and its fear is uncalibrated, so a τ
sweep must pick values where DEIMOS differs from Uniform: if nearly every candidate passes, or
none does (then the fallback draws a uniform goal), DEIMOS is Uniform. For each checkpoint of a
finished run (``deimos`` or ``deimos-min-threshold``), its fear network scores ``N`` uniform
candidates at the states and goals of the interactions in its FIFO (the decision points ``s_t,
g_t`` the policy met most recently); for every τ it prints the fraction of candidates at or
above τ (``pass``) and of decision points where none is (``fallback``), then their mean over
the last part of training. The run's own τ is printed with its logged fractions beside the
rescored ones, as a check. Nothing here looks at evaluation crashes.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

import torch

from deimos import make_sampler
from deimos.tasks.commands import TaskCommands
from deimos.tasks.config import EnvConfig
from deimos.train.checkpoints import list_checkpoints

THRESHOLDS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
FEAR_SAMPLERS = ("deimos", "deimos-min-threshold")


def rescore(run: Path, thresholds: tuple[float, ...], seed: int = 0,
            ) -> dict[int, dict[float, tuple[float, float]]]:
    """``{iteration: {τ: (pass fraction, fallback fraction)}}`` for each warm checkpoint."""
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
        if cfg["sampler"] == "deimos-min-threshold":
            scores = scores - scores.min(dim=1, keepdim=True).values
        out[int(state["iter"])] = {
            t: (float((scores >= t).float().mean()),
                float((~(scores >= t).any(dim=1)).float().mean())) for t in thresholds}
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
    table = rescore(args.run, thresholds)
    if not table:
        raise SystemExit(f"error: {args.run} has no checkpoint with a warm fear network")
    if args.quick:
        table = dict(list(table.items())[:3])
    own = json.loads((args.run / "config.json").read_text())["sampler_kwargs"].get(
        "threshold", 0.5)
    log = logged(args.run)
    print(f"{args.run}: pass / fallback fraction per threshold (its own τ = {own})")
    head = " ".join(f"{'τ=' + format(t, 'g'):>11}" for t in thresholds)
    print(f"{'iteration':>9} {head}   logged at τ={own:g}")
    for it, row in table.items():
        cells = " ".join(f"{p:5.2f}/{f:5.2f}" for p, f in row.values())
        mine = log.get(it)
        print(f"{it:>9} {cells}   " + (f"{mine[0]:5.2f}/{mine[1]:5.2f}" if mine else "-"))
    last = max(table)
    tail = [row for it, row in table.items() if it >= last * (1 - args.last)]
    means = " ".join(f"{statistics.fmean(r[t][0] for r in tail):5.2f}/"
                     f"{statistics.fmean(r[t][1] for r in tail):5.2f}" for t in thresholds)
    print(f"{'last ' + format(args.last, '.0%'):>9} {means}   (mean over {len(tail)} checkpoints)")


if __name__ == "__main__":
    main()
