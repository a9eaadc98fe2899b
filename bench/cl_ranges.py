"""What ``cl``'s ranges pay a policy: the goal reward per group at each range fraction.

Run:  python bench/cl_ranges.py CKPT [CKPT ...] [--fractions 0.2 0.3 0.5 0.7 0.9 1.0]
      python bench/cl_ranges.py --quick          (an untrained policy, a few steps: a smoke run)

For each checkpoint (a quad-arm or quad run's ``model_<it>.pt``) and range fraction it runs
``--envs`` robots of the run's own task for ``--steps`` control steps on the training curriculum
map with the training randomisation, goals drawn by ``cl`` held at that fraction (it never
widens), and prints the mean per-step goal reward of each group over its maximum. A standing
policy's row says which starting fraction standing already pays; a walking policy's row says
which thresholds a competent policy can pass up to the full box. A seed fixes every number.
"""

from __future__ import annotations

import argparse
import json

import torch

from deimos.tasks import make_env, run_settings
from deimos.train.checkpoints import checkpoint_config, initial_policy, load_policy


def range_rewards(policy, task: str, settings: dict, fraction: float, envs: int,  # type: ignore[no-untyped-def]
                  steps: int, seed: int) -> dict[str, float]:
    """Goal reward per group over its maximum, with ``cl`` held at ``fraction`` of the box."""
    env = make_env(task, envs, sampler="cl", terrain="curriculum", goal_period=10.0, seed=seed,
                   nthread=1, sampler_kwargs={"initial_fraction": fraction,
                                              "reward_threshold": 1.0}, **settings)
    obs = env.get_observations()["policy"]
    total = torch.zeros(env.goal_space.n_groups)
    with torch.inference_mode():
        for _ in range(steps):
            td, _, _, _ = env.step(policy(obs))
            obs = td["policy"]
            total += env.last_goal_reward.sum(dim=0).cpu()
    fraction_of_max = total / (steps * envs) / env.max_goal_reward.cpu()
    return dict(zip(env.goal_space.group_names, fraction_of_max.tolist(), strict=True))


def main() -> None:
    """Parse the command line and print one JSON line per checkpoint and fraction."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="*", help="model_<it>.pt files of training runs")
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.2, 0.3, 0.5, 0.7, 0.9, 1.0])
    ap.add_argument("--envs", type=int, default=128)
    ap.add_argument("--steps", type=int, default=600, help="control steps (600: 12 s)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="an untrained quad-arm policy, 8 envs")
    args = ap.parse_args()
    if not args.checkpoints and not args.quick:
        ap.error("give one or more checkpoints, or --quick")
    torch.set_num_threads(1)
    runs = [(c, load_policy(c), checkpoint_config(c)) for c in args.checkpoints]
    runs = [(name, policy, config["task"], run_settings(config)) for name, policy, config in runs]
    if args.quick:
        runs = [("untrained", initial_policy("quad-arm"), "quad-arm", {})]
        args.envs, args.steps, args.fractions = 8, 20, args.fractions[:2]
    for name, policy, task, settings in runs:
        for f in args.fractions:
            rewards = range_rewards(policy, task, settings, f, args.envs, args.steps, args.seed)
            print(json.dumps({"checkpoint": str(name), "fraction": f,
                              **{g: round(v, 3) for g, v in rewards.items()}}), flush=True)


if __name__ == "__main__":
    main()
