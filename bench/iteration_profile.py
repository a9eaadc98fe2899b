"""Where one PPO iteration's time goes: physics, observation, rewards, director, inference, update.

Run:  python bench/iteration_profile.py [--task quad-arm] [--sampler uniform] [--num-envs 2048]
                                        [--iterations 6] [--quick]

Trains with the defaults (no evaluation, no checkpoints after the first) and times each part of
every iteration after the first (a warm-up) by wrapping the methods that do it:

- rollout: ``env.step`` (split into physics ``BatchSim.simulate``, state read-back,
  observations, rewards and the director's ``step``; the rest of ``env.step`` is "env other"),
  the policy's inference (``PPO.act``) and rsl_rl's storage (``process_env_step``);
- update: returns (``compute_returns``), the PPO update (``PPO.update`` less the director's
  update) and the director's ``update`` (the fear network's training);
- "other": what none of these covers (rsl_rl's logger, progress.csv, the loop itself).

Prints seconds per iteration and the share of the iteration for each. Take figures with nothing
else running: the parts share the two cores.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from deimos.tasks import TASKS
from deimos.train import TrainConfig, train

Timings = dict[str, float]


def _wrap(owner: Any, name: str, key: str, totals: Timings) -> Callable[[], None]:
    """Time ``owner.name`` into ``totals[key]``; return the function that undoes it."""
    inner = getattr(owner, name)

    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[key] += time.perf_counter() - t0
    setattr(owner, name, timed)
    return lambda: setattr(owner, name, inner)


def profile(task: str, sampler: str, num_envs: int, iterations: int) -> tuple[list[Timings], int]:
    """Per-iteration timings (the warm-up dropped) and env-steps per iteration."""
    from rsl_rl.algorithms import PPO

    import deimos.train.trainer as trainer
    from deimos.goals.director import Director
    from deimos.tasks.env import GoalTrackingEnv
    from deimos.tasks.observations import ObservationBuilder
    from deimos.tasks.rewards import RewardLedger
    from deimos.tasks.sim import BatchSim

    totals: Timings = defaultdict(float)
    parts = [(GoalTrackingEnv, "step", "env.step"), (BatchSim, "simulate", "physics"),
             (BatchSim, "read_state", "state read-back"),
             (ObservationBuilder, "build", "observations"), (RewardLedger, "step", "rewards"),
             (Director, "step", "director step"), (PPO, "act", "inference"),
             (PPO, "process_env_step", "storage"), (PPO, "compute_returns", "returns"),
             (PPO, "update", "PPO update"),
             (GoalTrackingEnv, "update_director", "director update")]
    undo = [_wrap(owner, name, key, totals) for owner, name, key in parts]
    per_iteration: list[Timings] = []
    marks = [time.perf_counter()]
    append = trainer.append_progress

    def stamp(*args: Any, **kwargs: Any) -> Any:
        now = time.perf_counter()
        per_iteration.append({**totals, "iteration": now - marks[-1]})
        totals.clear()
        marks.append(now)
        return append(*args, **kwargs)
    trainer.append_progress = stamp
    try:
        with tempfile.TemporaryDirectory(prefix="deimos-profile-") as out, \
                contextlib.redirect_stdout(io.StringIO()):
            train(TrainConfig(task=task, sampler=sampler, num_envs=num_envs, seed=0,
                              steps=num_envs * 24 * (iterations + 1), eval_every=0,
                              eval_tail=0, final_eval_factor=0, checkpoint_every=10_000,
                              progress=False, out=out))
    finally:
        trainer.append_progress = append
        for u in reversed(undo):
            u()
    return per_iteration[1:], num_envs * 24


def main() -> None:
    """Print the split."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--task", default="quad-arm", choices=TASKS)
    ap.add_argument("--sampler", default="uniform")
    ap.add_argument("--num-envs", type=int, default=2048)
    ap.add_argument("--iterations", type=int, default=6)
    ap.add_argument("--quick", action="store_true", help="16 envs, 2 iterations (smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.num_envs, args.iterations = 16, 2
    rows, steps = profile(args.task, args.sampler, args.num_envs, args.iterations)
    mean = {k: sum(r.get(k, 0.0) for r in rows) / len(rows) for k in rows[0]}
    # The director's update runs inside PPO.update (DirectedPPO's hook): report them apart.
    mean["PPO update"] -= mean.get("director update", 0.0)
    inside = ("physics", "state read-back", "observations", "rewards", "director step")
    mean["env other"] = mean["env.step"] - sum(mean.get(k, 0.0) for k in inside)
    covered = ("env.step", "inference", "storage", "returns", "PPO update", "director update")
    mean["other"] = mean["iteration"] - sum(mean.get(k, 0.0) for k in covered)
    total = mean["iteration"]
    print(f"{args.task}, {args.sampler}, {args.num_envs} envs x 24 steps, mean of "
          f"{len(rows)} iterations after a warm-up: {total:.2f} s per iteration, "
          f"{steps / total:.0f} env-steps/s; env.step alone {steps / mean['env.step']:.0f}")
    order = ("physics", "state read-back", "observations", "rewards", "director step",
             "env other", "inference", "storage", "returns", "PPO update", "director update",
             "other")
    for key in order:
        indent = "    " if key in (*inside, "env other") else "  "
        seconds = mean.get(key, 0.0)
        print(f"{indent}{key:<18}{seconds:>7.3f} s {100 * seconds / total:>5.1f} %")


if __name__ == "__main__":
    main()
