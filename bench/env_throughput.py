"""Env throughput against the raw physics bound, for quad and quad-arm on flat and medium terrain.

Run:  python bench/env_throughput.py [--envs 256 1024] [--steps 30] [--versions v2 v1] [--quick]

For each task version x task x terrain x E it prints control steps per second (env-steps/s) of

- ``raw``: the same MuJoCo model stepped by ``mujoco.batch.Batch.rollout`` (the env's own
  stepping call) for ``decimation`` substeps with the same PD targets, and nothing else: no
  observations, rewards, resets or goal selection;
- ``uniform`` / ``deimos``: ``env.step`` with that sampler (the director choosing goals every
  T = 10 s), with the director's ``update()`` amortised once per 24 steps as in PPO;

measured in interleaved rounds (raw, uniform, deimos, raw, ...) keeping each one's best, since
this shared machine's speed drifts by tens of percent between seconds; and, robust to that
drift, ``phys%``: the share of ``env.step`` wall time spent in its physics call (the raw
bound's work) on the very same steps, which is what env / raw would be on a quiet machine;

and the ratios env / raw (target >= 0.85). Actions are ``0.1 · N(0, 1)`` around the default
pose, the same stream for every row, so the robots move alike in both measurements.
"""

from __future__ import annotations

import argparse
import itertools
import time

import mujoco
import mujoco.batch
import numpy as np
import torch

import deimos
from deimos.tasks import evaluation_overrides

ACTION_STD = 0.1
"""Small actions keep the robots standing in both measurements, so that both simulate the same
kind of contact state (fallen robots lie still in the raw run but respawn in the env)."""


class RawPhysics:
    """The bare physics of ``env``'s model: same E, decimation, stepping call and records."""

    def __init__(self, env: deimos.tasks.GoalTrackingEnv) -> None:
        m, e = env.mj_model, env.num_envs
        self.env = env
        self.batch = mujoco.batch.Batch(m, nsim=e, nthread=env.sim.batch.nthread)
        self.qpos, self.qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self.qpos[:] = env.sim.qpos
        self.qvel[:] = env.sim.qvel
        self.batch.forward()
        self.record = {"sensordata": np.zeros((e, env.cfg.decimation, m.nsensordata))}

    def step(self, action: torch.Tensor) -> None:
        """One control step of physics only."""
        spec = self.env.spec
        self.ctrl[:] = action.numpy() * np.asarray(spec.action_scale) + spec.default_pos
        self.batch.rollout(self.env.cfg.decimation, record=("sensordata",), out=self.record)


class PhysicsTimer:
    """Accumulates the wall time an env spends in its physics call (``sim.simulate``)."""

    def __init__(self, env: deimos.tasks.GoalTrackingEnv) -> None:
        self.seconds = 0.0
        inner = env.sim.simulate

        def timed() -> None:
            t0 = time.perf_counter()
            inner()
            self.seconds += time.perf_counter() - t0
        env.sim.simulate = timed  # type: ignore[method-assign]


def rate(step: object, actions: list[torch.Tensor], num_envs: int,
         update: object | None = None) -> float:
    """Env-steps/s of calling ``step(a)`` for each action (``update()`` every 24 steps)."""
    t0 = time.perf_counter()
    for i, a in enumerate(actions):
        step(a)  # type: ignore[operator]
        if update is not None and (i + 1) % 24 == 0:
            update()  # type: ignore[operator]
    return num_envs * len(actions) / (time.perf_counter() - t0)


def main() -> None:
    """Print the throughput table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--envs", type=int, nargs="+", default=[256, 1024])
    ap.add_argument("--steps", type=int, default=24, help="control steps per round")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds; best is kept")
    ap.add_argument("--versions", nargs="+", default=["v2"],
                    help="task versions to measure (v1: legged_gym's gains, no noslip pass)")
    ap.add_argument("--quick", action="store_true", help="one small cell (smoke run)")
    args = ap.parse_args()
    cells = [("quad", "flat"), ("quad", "medium"), ("quad-arm", "flat"), ("quad-arm", "medium")]
    envs, steps, rounds = args.envs, args.steps, args.rounds
    if args.quick:
        cells, envs, steps, rounds = [("quad-arm", "medium")], [32], 8, 1
    print(f"deimos {deimos.__version__}, mujoco {mujoco.__version__}, torch {torch.__version__}; "
          f"env-steps/s, best of {rounds} interleaved rounds of {steps} control steps")
    print(f"{'version':<8}{'task':<10}{'terrain':<8}{'E':>6}{'raw':>10}{'uniform':>10}"
          f"{'deimos':>10}{'uni/raw':>9}{'dei/raw':>9}{'phys% uni':>10}{'phys% dei':>10}"
          f"{'crashes':>9}")
    for version, (task, terrain), e in itertools.product(args.versions, cells, envs):
        gen = torch.Generator().manual_seed(0)
        envs_by = {s: deimos.make_env(task, e, terrain=terrain, sampler=s, version=version,
                                      **evaluation_overrides())
                   for s in ("uniform", "deimos")}
        nu = envs_by["uniform"].num_actions
        actions = [torch.randn((e, nu), generator=gen) * ACTION_STD
                   for _ in range(steps * rounds + 4)]
        for env in envs_by.values():
            for a in actions[:4]:  # warm-up: first-touch allocations
                env.step(a)
        raw = RawPhysics(envs_by["uniform"])
        timers = {s: PhysicsTimer(env) for s, env in envs_by.items()}
        best = {"raw": 0.0, "uniform": 0.0, "deimos": 0.0}
        total = {"uniform": 0.0, "deimos": 0.0}
        for r in range(rounds):
            chunk = actions[4 + r * steps:4 + (r + 1) * steps]
            best["raw"] = max(best["raw"], rate(raw.step, chunk, e))
            for s, env in envs_by.items():
                r_s = rate(env.step, chunk, e, env.update_director)
                best[s] = max(best[s], r_s)
                total[s] += e * len(chunk) / r_s
        share = {s: timers[s].seconds / total[s] for s in total}
        crashes = sum(env.crash_count for env in envs_by.values())
        print(f"{version:<8}{task:<10}{terrain:<8}{e:>6}{best['raw']:>10.0f}"
              f"{best['uniform']:>10.0f}{best['deimos']:>10.0f}"
              f"{best['uniform'] / best['raw']:>9.2f}"
              f"{best['deimos'] / best['raw']:>9.2f}{100 * share['uniform']:>9.0f}%"
              f"{100 * share['deimos']:>9.0f}%{crashes:>9}")


if __name__ == "__main__":
    main()
