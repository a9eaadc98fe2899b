"""Can the robot stand? Zero-action and noisy-action stands on flat ground, per physics setting.

Run:  python bench/stand.py [--task quad-arm] [--envs 20] [--seconds 20] [--kp 20 30] ...

For each leg-gain / contact setting it prints, over ``--seconds`` of one episode on flat ground:

- ``still``: evaluation settings (no randomisation, noise or pushes), zero action: crashes, the
  trunk height over the last 5 s as a share of the nominal standing height, |pitch| (deg) and
  the front hips' splay (rad from their default) at the end;
- ``noisy``: the task's training randomisation (spawn, friction, pushes) and Gaussian actions of
  std ``--noise``: the share of robots that crashed at least once, and which body touched first;
- the physics cost: env-steps/s of the still stand (a rough figure; ``bench/env_throughput.py``
  is the careful one).

A seed fixes every number. The settings are :class:`~deimos.tasks.config.PhysicsConfig` fields.
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import replace

import mujoco
import torch

import deimos
from deimos.tasks import TASKS, evaluation_overrides
from deimos.tasks.config import PhysicsConfig, RandomizationConfig


def still(task: str, envs: int, seconds: float, physics: PhysicsConfig) -> dict[str, float]:
    """Zero-action stand with evaluation settings: crashes, height share, pitch, hip splay."""
    env = deimos.make_env(task, envs, terrain="flat", physics=physics, episode_length_s=seconds,
                          **evaluation_overrides())
    steps = env.max_episode_length - 1
    tail = round(5.0 / env.cfg.control_dt)
    zero = torch.zeros(envs, env.num_actions)
    heights, crashed = [], torch.zeros(envs, dtype=torch.bool)
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, done, extras = env.step(zero)
        crashed |= done & ~extras["time_outs"]
        if k >= steps - tail:
            heights.append(env.state["base_height"])
    rate = envs * steps / (time.perf_counter() - t0)
    g = env.state["projected_gravity"]
    pitch = torch.rad2deg(torch.atan2(g[:, 0], -g[:, 2])).abs()
    splay = (env.state["dof_pos"][:, [0, 3]] - env.default_dof_pos[[0, 3]]).abs()
    h = torch.stack(heights)
    return {"crashed": int(crashed.sum()), "height": float(h.mean() / env.spec.trunk_height),
            "height_min": float(h.min() / env.spec.trunk_height),
            "pitch": float(pitch.max()), "splay": float(splay.max()), "rate": rate}


def noisy(task: str, envs: int, seconds: float, physics: PhysicsConfig, std: float,
          seed: int, push: float | None = None) -> dict[str, object]:
    """Random actions of std ``std`` under training randomisation: who crashed, and how.

    ``push`` replaces the pushes' top speed (m/s; 0: no pushes); None keeps the task's.
    """
    rnd = RandomizationConfig()
    if push is not None:
        rnd = replace(rnd, push_robots=push > 0, max_push_vel_xy=push or rnd.max_push_vel_xy)
    env = deimos.make_env(task, envs, terrain="flat", physics=physics, episode_length_s=seconds,
                          seed=seed, noise=replace(deimos.tasks.NoiseConfig(), enabled=False),
                          randomization=rnd)
    gen = torch.Generator().manual_seed(seed)
    ever = torch.zeros(envs, dtype=torch.bool)
    first_body: dict[str, int] = {}
    sim, names, judge = env.sim, env.spec.crash_bodies, env.terminations

    def attributed(state, *args):  # which body touched, read before the crashed envs reset
        crashed, timed_out = judge(state, *args)
        touched = sim.record["sensordata"][:, :, sim._crash_sensors].max(axis=1) > 0
        for i in (crashed & ~ever).nonzero().flatten().tolist():
            body = next((n for n, t in zip(names, touched[i], strict=True) if t), "tilt")
            first_body[body] = first_body.get(body, 0) + 1
        ever.logical_or_(crashed)
        return crashed, timed_out
    env.terminations = attributed
    for _ in range(env.max_episode_length - 1):
        env.step(torch.randn(envs, env.num_actions, generator=gen) * std)
    return {"share": float(ever.float().mean()), "first": first_body}


def main() -> None:
    """Print one row per physics setting."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--task", default="quad-arm", choices=TASKS)
    ap.add_argument("--envs", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--noise", type=float, default=0.5, help="action noise std of the noisy stand")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kp", type=float, nargs="+", default=[PhysicsConfig.leg_kp])
    ap.add_argument("--kd", type=float, nargs="+", default=[PhysicsConfig.leg_kd])
    ap.add_argument("--noslip", type=int, nargs="+", default=[PhysicsConfig.noslip_iterations])
    ap.add_argument("--cone", nargs="+", default=[PhysicsConfig.cone])
    ap.add_argument("--impratio", type=float, nargs="+", default=[PhysicsConfig.impratio])
    ap.add_argument("--push", type=float, nargs="+", default=[None],
                    help="the noisy stand's push speed (m/s; 0: none); default: the task's")
    ap.add_argument("--quick", action="store_true", help="4 envs, 2 s (smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.envs, args.seconds = 4, 2.0
    print(f"{args.task}, {args.envs} envs, {args.seconds:g} s, noise std {args.noise}, "
          f"seed {args.seed}; mujoco {mujoco.__version__}")
    header = (f"{'kp':>5}{'kd':>5}{'noslip':>7}{'cone':>10}{'imp':>5} | {'crash':>5}{'h/h0':>6}"
              f"{'h min':>6}{'pitch':>6}{'splay':>6}{'steps/s':>8} | {'push':>5}{'noisy':>6}"
              "  first contact")
    print(header)
    for kp, kd, ns, cone, imp, push in itertools.product(
            args.kp, args.kd, args.noslip, args.cone, args.impratio, args.push):
        physics = PhysicsConfig(leg_kp=kp, leg_kd=kd, noslip_iterations=ns, cone=cone,
                                impratio=imp)
        s = still(args.task, args.envs, args.seconds, physics)
        n = noisy(args.task, args.envs, args.seconds, physics, args.noise, args.seed, push)
        print(f"{kp:>5g}{kd:>5g}{ns:>7}{cone:>10}{imp:>5g} | {s['crashed']:>5}"
              f"{s['height']:>6.2f}{s['height_min']:>6.2f}{s['pitch']:>6.1f}{s['splay']:>6.2f}"
              f"{s['rate']:>8.0f} | {'task' if push is None else push:>5}"
              f"{n['share']:>6.0%}  {n['first']}")


if __name__ == "__main__":
    main()
