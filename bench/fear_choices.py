"""Print which goals a learned sampler's rule chooses against its candidates, per checkpoint.

Run:  python bench/fear_choices.py RUN_DIR [--up-to ITERATION] [--decisions N] [--quick]

At the decision points ``(s_t, g_t)`` of each checkpoint's FIFO, the run's restored sampler
scores ``num_candidates`` uniform candidates and picks one with its own rule (``deimos``: a
random candidate at or above τ, else a uniform one). Per goal dimension, in the unit box
``[-1, 1]``: the mean ``|g|`` of the chosen goals against all candidates' (0.5 for uniform
goals), and the mean jump ``|g_{t+1} - g_t|`` likewise; then the mean norm of goal dimensions 0
and 1 (the tasks' planar base velocity), also in unit-box units. Where the chosen column equals
the candidates', the rule chose goals of the same size as Uniform would. The FIFO's ``g_t``
include episodes' first windows, whose ``g_t`` is the initial goal (the box's centre), so these
jumps are not quite the director's ``director/goal_jump/<group>``, which counts goal changes
within episodes only. Needs a run directory with its checkpoints; runs since 769b4e4 also log
``director/goal_size/<group>`` and ``director/goal_jump/<group>`` per iteration.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from deimos.study.grid.rescore import choosing_checkpoints

LEARNED = ("deimos", "deimos-canonical", "deimos-min-threshold", "deimos-minmax-threshold",
           "rnd")
"""The samplers that score candidates with a network and choose among them."""


def choices(sampler: object, states: torch.Tensor, goals: torch.Tensor,
            generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """``(chosen (B, G), candidates (B, N, G))`` under the sampler's own rule.

    The rule is the sampler's private ``_choose``; for ``deimos`` it also adds to the counts
    behind its pass and fallback fractions, which this restored copy never logs.
    """
    b = states.shape[0]
    cands = sampler.space.sample_uniform((b, sampler.num_candidates), generator=generator)
    pick = sampler._choose(sampler.scores(states, goals, cands))
    return cands[torch.arange(b), pick], cands


def main() -> None:
    """Rescore every checkpoint up to ``--up-to`` and print one line each."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run", type=Path, help="a run directory with checkpoints")
    ap.add_argument("--up-to", type=int, default=0, help="the last iteration (0: all)")
    ap.add_argument("--decisions", type=int, default=2048,
                    help="decision points per checkpoint, drawn from its FIFO")
    ap.add_argument("--quick", action="store_true", help="the first 2 checkpoints only")
    args = ap.parse_args()
    if args.decisions < 1 or args.up_to < 0:
        raise SystemExit(f"error: --decisions {args.decisions} must be >= 1 and --up-to "
                         f"{args.up_to} >= 0")
    gen = torch.Generator().manual_seed(0)
    printed = 0
    try:
        for point in choosing_checkpoints(args.run, LEARNED):
            if args.up_to and point.iteration > args.up_to:
                break
            sampler, space = point.sampler, point.sampler.space
            if printed == 0:
                names = " ".join(f"{n:>11}" for n in space.names)
                print(f"{args.run} (unit box; each cell: chosen/candidates)")
                print(f"{'':>9} | {'mean |g|':<{len(names)}} | "
                      f"{'mean |g_next - g|':<{len(names)}} | planar speed")
                print(f"{'iteration':>9} | {names} | {names} |")
            idx = torch.randperm(point.states.shape[0], generator=gen)[:args.decisions]
            sampler.generator.manual_seed(1)
            chosen, cands = choices(sampler, point.states[idx], point.goals[idx], gen)
            unit_c, unit_k = space.to_unit(chosen), space.to_unit(cands)
            prev = space.to_unit(point.goals[idx])
            size = zip(unit_c.abs().mean(0).tolist(), unit_k.abs().mean((0, 1)).tolist(),
                       strict=True)
            jump = zip((unit_c - prev).abs().mean(0).tolist(),
                       (unit_k - prev.unsqueeze(1)).abs().mean((0, 1)).tolist(), strict=True)
            speed = (unit_c[:, :2].norm(dim=1).mean(), unit_k[..., :2].norm(dim=2).mean())
            print(f"{point.iteration:>9} | " + " | ".join(
                " ".join(f"{f'{a:.2f}/{b:.2f}':>11}" for a, b in pairs) for pairs in (size, jump))
                + f" | {speed[0]:.3f}/{speed[1]:.3f}", flush=True)
            printed += 1
            if args.quick and printed >= 2:
                break
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    if not printed:
        raise SystemExit(f"error: {args.run} has no checkpoint whose sampler chooses goals"
                         + (f" up to iteration {args.up_to}" if args.up_to else ""))


if __name__ == "__main__":
    main()
