"""How a policy's evaluation crashes end: which body touched, or the tilt, and on what terrain.

Run:  python bench/crash_causes.py CKPT [--cell medium:2] [--env-steps 64000]
      python bench/crash_causes.py --quick        (random actions, 150 steps: a smoke run)

It runs the evaluation protocol's cell (``deimos.train.evaluate``: uniform goals, no
randomisation, noise or pushes, the run's evaluation envs and seed) with the checkpoint's task,
so that it counts the crashes that evaluation counts, and it counts each crash by
its cause: the crash bodies that touched the terrain in that control step, ``tilt`` where the
trunk passed the task's ``max_tilt_deg``, and the tile type under the base (the six types of
``deimos.tasks.terrain``), split into roll and pitch by the larger tilt component. A seed fixes
every number.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter

import numpy as np
import torch

from deimos.tasks import evaluation_overrides, make_env, run_settings
from deimos.train.checkpoints import checkpoint_config, load_policy


def tile_type(env, y: float) -> str:  # type: ignore[no-untyped-def]
    """The terrain type of the tile column under world ``y`` (``border`` off the tiles)."""
    terrain = env.terrain
    hs, n = terrain.horizontal_scale, round(terrain.tile_size / terrain.horizontal_scale)
    border = (terrain.heights.shape[1] - 1 - n * len(terrain.types)) // 2
    column = int(((y - terrain.origin[1]) / hs - border) // n)
    return terrain.types[column] if 0 <= column < len(terrain.types) else "border"


def random_policy(num_actions: int, std: float = 2.0, seed: int = 0):  # type: ignore[no-untyped-def]
    """Gaussian actions from a private seeded generator, whatever the observation."""
    gen = torch.Generator().manual_seed(seed)
    return lambda obs: std * torch.randn(obs.shape[0], num_actions, generator=gen)


def crash_causes(policy, task: str, settings: dict, terrain: str, period: float,  # type: ignore[no-untyped-def]
                 env_steps: int, envs: int = 64, seed: int = 0) -> dict:
    """Crashes of one evaluation cell, counted by cause and by tile type and tilt axis."""
    env = make_env(task, envs, sampler="uniform", terrain=terrain, goal_period=period, seed=seed,
                   nthread=1, **{**settings, **evaluation_overrides()})
    sim, judge = env.sim, env.terminations
    causes: Counter[str] = Counter()
    where: Counter[str] = Counter()

    def recorded(state, episode_length, max_length):  # type: ignore[no-untyped-def]
        crashed, timed_out = judge(state, episode_length, max_length)
        touched = (sim.record["sensordata"] > 0).any(axis=1)
        gravity = state["projected_gravity"]
        for i in np.flatnonzero(crashed.numpy()):
            parts = [b for b, a in zip(sim.spec.crash_bodies, sim._crash_sensors, strict=True)
                     if touched[i, a]]
            if float(gravity[i, 2]) > judge.min_gravity_z:
                parts.append("tilt")
            causes["+".join(parts)] += 1
            axis = "pitch" if abs(float(gravity[i, 0])) > abs(float(gravity[i, 1])) else "roll"
            where[f"{tile_type(env, float(state['base_pos'][i, 1]))} ({axis})"] += 1
        return crashed, timed_out

    env.terminations = recorded
    obs = env.get_observations()["policy"]
    with torch.inference_mode():
        for _ in range(math.ceil(env_steps / envs)):
            td, _, _, _ = env.step(policy(obs))
            obs = td["policy"]
    return {"crashes": sum(causes.values()), "causes": dict(causes.most_common()),
            "where": dict(where.most_common())}


def main() -> None:
    """Parse the command line and print the cell's crashes by cause as one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", nargs="?", help="a training run's model_<it>.pt")
    ap.add_argument("--cell", default="medium:2", help="TERRAIN:T, an evaluation cell")
    ap.add_argument("--env-steps", type=int, default=64_000, help="the protocol's 64 000")
    ap.add_argument("--quick", action="store_true", help="random quad-arm actions, 150 steps")
    args = ap.parse_args()
    if not args.checkpoint and not args.quick:
        ap.error("give a checkpoint, or --quick")
    terrain, _, period = args.cell.partition(":")
    torch.set_num_threads(1)
    envs, seed = 64, 0
    if args.quick:
        num_actions = make_env("quad-arm", 1, terrain="flat").num_actions
        policy, task, settings, args.env_steps = random_policy(num_actions), "quad-arm", {}, \
            64 * 150
    else:
        config = checkpoint_config(args.checkpoint)
        policy, task, settings = load_policy(args.checkpoint), config["task"], run_settings(config)
        envs, seed = config["eval"]["num_envs"], config["eval"]["seed"]
    counts = crash_causes(policy, task, settings, terrain, float(period or 2.0), args.env_steps,
                          envs, seed)
    print(json.dumps({"checkpoint": args.checkpoint or "untrained", "cell": args.cell,
                      **counts}))


if __name__ == "__main__":
    main()
