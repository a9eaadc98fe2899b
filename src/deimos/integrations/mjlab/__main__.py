"""``python -m deimos.integrations.mjlab train TASK [...]``: mjlab training with DEIMOS goals.

``tasks`` lists the registered tasks that have a velocity command; ``train`` mirrors mjlab's
``train`` script (task id, ``--num-envs``, ``--max-iterations``, ``--seed``, ``--device``)
and adds ``--sampler``, ``--sampler-args k=v,...``, ``--goal-period`` and ``--ranges``;
``bench`` times a control step with mjlab's command and with the DEIMOS term.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import torch

from deimos.cli_types import parse_setting_pairs
from deimos.goals.samplers.registry import SAMPLERS

__all__ = ["main", "parse_kv", "parse_ranges"]


def parse_kv(text: str) -> dict[str, object]:
    """``"threshold=0.6,hidden_dims=(32, 32)"`` -> ``{"threshold": 0.6, ...}`` (literals)."""
    return parse_setting_pairs([text])


def parse_ranges(text: str) -> dict[str, tuple[float, float]]:
    """``"lin_vel_x=(-1.5, 2),ang_vel_z=(-1, 1)"`` -> name -> ``(low, high)``."""
    out = {}
    for key, value in parse_kv(text).items():
        if not (isinstance(value, tuple | list) and len(value) == 2):
            raise ValueError(f"range {key}={value!r} must be a (low, high) pair")
        out[key] = (float(value[0]), float(value[1]))
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m deimos.integrations.mjlab",
                                description="Train mjlab velocity tasks with DEIMOS goals.")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("tasks", help="list the registered tasks that have a velocity command")
    t = sub.add_parser("train", help="train a task with a DEIMOS velocity command",
                       description="mjlab's train script with a DEIMOS velocity command. Real "
                       "training needs an NVIDIA GPU (see docs/mjlab.md for costs).")
    t.add_argument("task", help="registered task id, e.g. Mjlab-Velocity-Rough-Unitree-Go1")
    t.add_argument("--sampler", default="deimos", help=f"one of {', '.join(SAMPLERS)}")
    t.add_argument("--sampler-args", default="", metavar="K=V,...",
                   help="sampler hyper-parameters, e.g. threshold=0.6,num_candidates=64")
    t.add_argument("--goal-period", type=float, default=10.0, metavar="SECONDS",
                   help="goal period T (default 10, the paper's)")
    t.add_argument("--ranges", default="", metavar="NAME=(LOW, HIGH),...",
                   help="physical goal ranges of lin_vel_x, lin_vel_y, ang_vel_z "
                        "(default ±1 m/s, ±1 rad/s)")
    t.add_argument("--num-envs", type=int, default=None, help="parallel envs (e.g. 4096)")
    t.add_argument("--max-iterations", type=int, default=None,
                   help="PPO iterations (default: the task's)")
    t.add_argument("--num-steps-per-env", type=int, default=None,
                   help="rollout steps per iteration (default: the task's, 24)")
    t.add_argument("--seed", type=int, default=None, help="seed (default: the task's)")
    t.add_argument("--device", default=None,
                   help="cuda:0, cpu, ... (default: cuda:0 if available, else cpu)")
    t.add_argument("--log-root", default="logs/rsl_rl", help="root of the run directories")
    t.add_argument("--run-name", default=None, help="default <sampler>-seed<seed>")
    t.add_argument("--logger", default="tensorboard", choices=("tensorboard", "wandb"))
    t.add_argument("--state-group", default="actor", help="observation group used as s_t")
    t.add_argument("--resume", default=None, metavar="CHECKPOINT",
                   help="continue from a model_<it>.pt of an earlier run")
    b = sub.add_parser("bench", help="time a control step with mjlab's command and with DEIMOS")
    b.add_argument("task", help="registered task id with a velocity command")
    b.add_argument("--num-envs", type=int, default=4)
    b.add_argument("--steps", type=int, default=100)
    b.add_argument("--device", default="cpu")
    b.add_argument("--sampler", default="deimos", help=f"one of {', '.join(SAMPLERS)}")
    b.add_argument("--goal-period", type=float, default=10.0, metavar="SECONDS")
    return p


def main(argv: Sequence[str] | None = None) -> None:
    """Parse ``argv`` and run the command; bad input exits with a one-line error."""
    parser = _parser()
    args = parser.parse_args(argv)
    from deimos.integrations.mjlab.train import prepare_training, run_training, velocity_tasks

    if args.command == "tasks":
        print("\n".join(velocity_tasks()))
        return
    if args.command == "bench":
        _bench(parser, args)
        return
    if args.sampler not in SAMPLERS:
        parser.error(f"unknown sampler {args.sampler!r}; known samplers: {', '.join(SAMPLERS)}")
    try:
        sampler_args = parse_kv(args.sampler_args)
        ranges = parse_ranges(args.ranges) if args.ranges else None
    except ValueError as exc:
        parser.error(str(exc))
    try:
        plan = prepare_training(
            args.task, sampler=args.sampler, sampler_args=sampler_args,
            goal_period=args.goal_period, ranges=ranges, num_envs=args.num_envs,
            max_iterations=args.max_iterations, num_steps_per_env=args.num_steps_per_env,
            seed=args.seed, device=args.device, log_root=args.log_root, run_name=args.run_name,
            logger=args.logger, state_group=args.state_group, resume=args.resume)
    except ValueError as exc:  # a bad argument: nothing was built or written
        parser.exit(2, f"error: {exc}\n")
    run_training(plan)


def _bench(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    from deimos.integrations.mjlab.bench import time_steps

    runs = {}
    try:
        for label, kw in (("mjlab command", {"deimos": False}),
                          (f"DEIMOS term ({args.sampler}, T = {args.goal_period} s)",
                           {"sampler": args.sampler, "goal_period": args.goal_period})):
            runs[label] = time_steps(args.task, num_envs=args.num_envs, steps=args.steps,
                                     device=args.device, **kw)
    except ValueError as exc:
        parser.exit(2, f"error: {exc}\n")
    print(f"{args.task}, {args.num_envs} envs, {args.steps} steps on {args.device}, "
          f"torch threads {torch.get_num_threads()}:")
    for label, r in runs.items():
        print(f"  {label:<40} {1000 * r['s_per_step']:8.1f} ms/step "
              f"{r['env_steps_per_s']:8.1f} env-steps/s   (build {r['build_s']:.1f} s)")


if __name__ == "__main__":
    main()
