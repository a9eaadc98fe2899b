"""Cost of goal selection: µs per sample() and seconds per update(), for every sampler.

Run:  python bench/selection.py [--state-dim 280] [--goal-dim 6] [--threads 2] [--quick]

Prints, per sampler, the wall time of one ``sample()`` for B ∈ {16, 256, 4096} envs changing
goal at once × N ∈ {64, 128 (the default), 256} candidates (learned samplers warm, i.e. on
their scoring path), and of one ``update()`` over 10 000 freshly observed interactions (FIFO
sized to hold them).
It then checks the budget of a 1024-env CPU run with T = 10 s: about 5 goal changes per control
step (1024 / 500 steps, plus resets), one update per 24-step PPO iteration; sampling plus the
amortised update must add < 3 % to one batched control step (0.05 s on these machines, the
fast end of 0.05-0.1 s).
"""

from __future__ import annotations

import argparse
import time

import torch

import deimos
from deimos import GoalSpace, Interactions, make_sampler

STEP_SECONDS = 0.05
"""One batched control step of a 1024-env CPU run (fast end of the 0.05-0.1 s range)."""
CHANGES_PER_STEP = 5
STEPS_PER_ITERATION = 24
N_UPDATE = 10_000


def interactions(n: int, s: int, space: GoalSpace, gen: torch.Generator) -> Interactions:
    """Random interactions whose crash label depends on the next goal (both classes present)."""
    next_goals = space.sample_uniform(n, generator=gen)
    return Interactions(
        states=torch.randn((n, s), generator=gen), goals=space.sample_uniform(n, generator=gen),
        next_goals=next_goals, crashed=next_goals[:, 0] > 0.3,
        censored=torch.zeros(n, dtype=torch.bool),
        goal_reward=torch.rand((n, space.n_groups), generator=gen))


def best_of(fn: object, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls, in seconds."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    """Run the benchmark and print its tables."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--state-dim", type=int, default=280, help="S (quad-arm obs ≈ 280)")
    ap.add_argument("--goal-dim", type=int, default=6, help="G (quad-arm: 6)")
    ap.add_argument("--threads", type=int, default=2, help="torch intra-op threads")
    ap.add_argument("--quick", action="store_true", help="fewer repeats (smoke run)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    s, g = args.state_dim, args.goal_dim
    space = GoalSpace.symmetric(g, groups={"base": list(range(min(3, g))),
                                           **({"arm": list(range(3, g))} if g > 3 else {})})
    gen = torch.Generator().manual_seed(0)
    reps = 2 if args.quick else 5
    per_iteration = CHANGES_PER_STEP * STEPS_PER_ITERATION
    print(f"deimos {deimos.__version__}, torch {torch.__version__}, threads {args.threads}, "
          f"S={s}, G={g}; learned samplers at their default hyper-parameters but N")
    print("\nsample(): µs per call, B envs changing goal at once, N candidates")
    print(f"{'sampler':<22}{'N':>5}" + "".join(f"{f'B={b}':>11}" for b in (16, 256, 4096))
          + f"{f'B={CHANGES_PER_STEP}':>9}")
    rows = []
    for name in deimos.SAMPLERS:
        learned = make_sampler(name, space, s).learned
        for n_cand in (64, 128, 256) if learned else (0,):
            hp = {"num_candidates": n_cand} if learned else {}
            sampler = make_sampler(name, space, s, **hp)
            # Fill the FIFO to capacity, as in a long run, and warm the sampler up.
            sampler.observe(interactions(N_UPDATE, s, space, gen))
            sampler.update()
            cells = []
            for b in (16, 256, 4096, CHANGES_PER_STEP):
                st = torch.randn((b, s), generator=gen)
                gl = space.sample_uniform(b, generator=gen)
                cells.append(best_of(lambda st=st, gl=gl, smp=sampler: smp.sample(st, gl),
                                     reps if b >= 4096 else 5 * reps) * 1e6)
            print(f"{name:<22}{n_cand or '-':>5}" + "".join(f"{c:>11.0f}" for c in cells[:3])
                  + f"{cells[3]:>9.0f}")
            load = interactions(per_iteration, s, space, gen)
            t_load = best_of(lambda smp=sampler, b=load: (smp.observe(b), smp.update()), reps)
            big = make_sampler(name, space, s, **hp, **({"buffer_size": N_UPDATE}
                                                        if learned else {}))
            big_batch = interactions(N_UPDATE, s, space, gen)
            t_big = best_of(lambda smp=big, b=big_batch: (smp.observe(b), smp.update()), 1)
            rows.append((name, n_cand, cells[3] * 1e-6, t_load, t_big))
    print(f"\nupdate(): seconds for {N_UPDATE} new interactions (FIFO sized {N_UPDATE}), and "
          f"for one iteration at the 1024-env load ({per_iteration} new, default FIFO full).")
    print(f"Per-step overhead = sample(B={CHANGES_PER_STEP}) + load update / "
          f"{STEPS_PER_ITERATION} steps, against a {STEP_SECONDS} s control step; target < 3 %.")
    print(f"{'sampler':<22}{'N':>5}{'10k update s':>14}{'load update s':>15}"
          f"{'per-step ms':>13}{'overhead':>10}")
    for name, n_cand, t_sample, t_load, t_big in rows:
        per_step = t_sample + t_load / STEPS_PER_ITERATION
        pct = 100 * per_step / STEP_SECONDS
        print(f"{name:<22}{n_cand or '-':>5}{t_big:>14.3f}{t_load:>15.4f}{per_step * 1e3:>13.2f}"
              f"{pct:>9.2f}% {'ok' if pct < 3 else 'OVER'}")


if __name__ == "__main__":
    main()
