"""PPO training throughput on quad-arm for uniform, deimos and rnd, against the env-only bound.

Run:  python bench/train_overhead.py [--num-envs 2048] [--iterations 8] [--repeats 2] [--quick]

Prints training env-steps/s (rollout + PPO update + the director's update, no evaluation) for
each sampler at the CPU default configuration, the DEIMOS / uniform wall-time ratio (target
<= 1.03) and training env-steps/s over the env-only bound (target >= 0.6).

The env-only bound is measured inside the same training runs: the env-steps divided by the
time spent in ``env.step`` of the uniform run (physics, rewards, observations, resets and the
uniform director; no policy, no PPO). It is the rate the same states and actions would step at
without learning, unlike an env driven by random actions, which crashes and resets far more
often than a policy does after its first iterations.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time

from deimos.train import TrainConfig, train


def train_rate(sampler: str, num_envs: int, iterations: int, out: str) -> tuple[float, float]:
    """Training env-steps/s over ``iterations`` PPO iterations (one warm-up excluded), and the
    env-steps/s of ``env.step`` alone over the same iterations."""
    per_it = num_envs * 24
    cfg = TrainConfig(task="quad-arm", sampler=sampler, num_envs=num_envs, seed=0,
                      steps=per_it * (iterations + 1), out=out, eval_every=0, eval_tail=0,
                      final_eval_factor=0,
                      checkpoint_every=10_000, progress=False)
    stamps: list[float] = []
    in_step = [0.0]
    step_at_stamp: list[float] = []
    import deimos.train.trainer as trainer
    from deimos.tasks.env import GoalTrackingEnv

    append, step = trainer.append_progress, GoalTrackingEnv.step

    def stamp(*args, **kwargs):  # type: ignore[no-untyped-def]
        stamps.append(time.perf_counter())
        step_at_stamp.append(in_step[0])
        return append(*args, **kwargs)

    def timed_step(self, actions):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        try:
            return step(self, actions)
        finally:
            in_step[0] += time.perf_counter() - t0
    trainer.append_progress = stamp
    GoalTrackingEnv.step = timed_step  # type: ignore[method-assign]
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            train(cfg)
    finally:
        trainer.append_progress = append
        GoalTrackingEnv.step = step  # type: ignore[method-assign]
    steps = per_it * (len(stamps) - 1)
    return (steps / (stamps[-1] - stamps[0]),
            steps / (step_at_stamp[-1] - step_at_stamp[0]))


def main() -> None:
    """Print the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--num-envs", type=int, default=2048)
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2,
                    help="interleaved runs per sampler; the fastest counts (machine drift)")
    ap.add_argument("--quick", action="store_true", help="tiny smoke run")
    args = ap.parse_args()
    e, its, reps = (16, 2, 1) if args.quick else (args.num_envs, args.iterations, args.repeats)
    samplers = ("uniform", "deimos", "rnd")
    runs: dict[str, list[tuple[float, float]]] = {s: [] for s in samplers}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(reps):
            for s in samplers:
                runs[s].append(train_rate(s, e, its, f"{tmp}/{s}-{k}"))
    rates = {s: max(r) for s, r in runs.items()}
    bound = max(own for _, own in runs["uniform"])
    print(f"quad-arm, {e} envs, {its} iterations of 24 steps (after one warm-up iteration), "
          f"best of {reps} interleaved runs per sampler")
    for s, r in runs.items():
        print(f"  {s:<8} runs: " + ", ".join(f"{x:.0f}" for x, _ in r) + " env-steps/s")
    for s, (r, own) in rates.items():
        print(f"  train {s:<8} {r:>8.0f} env-steps/s   / env-only bound {r / bound:.2f}   "
              f"(its own env.step: {own:.0f} env-steps/s)")
    print(f"  env-only bound  {bound:>8.0f} env-steps/s (env.step of the uniform run, "
          "target: train / bound >= 0.6)")
    ratio = rates["uniform"][0] / rates["deimos"][0]
    print(f"  DEIMOS / uniform wall time: {ratio:.3f} (target <= 1.03)")


if __name__ == "__main__":
    main()
