"""It must learn: PPO with uniform goals on quad and quad-arm against the untrained policy.

Run:  python bench/learning.py [--task quad|quad-arm|both] [--steps N] [--out DIR] [--quick]
                                [--ppo K=V ...] [--reward-scales TERM=S ...]

For each task, trains the ``uniform`` sampler at the CPU default configuration (``deimos
train``'s defaults: 2048 envs, T = 10 s, terrain curriculum) for ``--steps`` env-steps, then runs
the evaluation protocol (deterministic actor, no randomisation, uniform goals) on the trained
policy and on a freshly initialised one, and prints per cell: goal-matching reward per group as
a fraction of its maximum, and crashes. Targets (issue 4):

- base tracking >= 0.6 of its maximum on flat and on easy terrain (T = 10 s),
- arm tracking >= 0.5 of its maximum (quad-arm; flat and easy, T = 10 s),
- at least 5x fewer crashes than the untrained policy on medium terrain at T = 10 s. The
  reference is the untrained policy as PPO's first rollouts run it (actions sampled with the
  initial std); its deterministic mean action is near zero, a robot that stands still and
  barely crashes, which is printed too.

The run directory is kept (default ``bench_runs/learning/<task>``): re-running resumes an
interrupted training and re-evaluates a finished one. Figures are also written to
``<out>/<task>/learning.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.cli_types import parse_setting_pairs
from deimos.tasks import TASKS
from deimos.tasks.rewards import reward_scale_problems
from deimos.train import (
    EvalConfig,
    TrainConfig,
    evaluate,
    initial_policy,
    latest_checkpoint,
    load_policy,
    train,
)
from deimos.train.ppo import PPOConfig

CELLS = (("flat", 10.0), ("easy", 10.0), ("medium", 10.0))
REFERENCE_SEEDS = (0, 1, 2)
"""Initialisation seeds of the untrained sampled policy; its crash count moves with the random
network (quad, medium: 46 / 53 / 80 crashes for these three), so the reference is their mean."""
DEFAULT_STEPS = {"quad": 12_000_000, "quad-arm": 13_000_000}
"""Env-steps per task: quad-arm's is the least that met all its targets (docs/measurements.md)."""


def run_task(task: str, steps: int, out: Path, num_envs: int, eval_cfg: EvalConfig,
             progress: bool, ppo: PPOConfig | None = None,
             reward_scales: dict[str, float] | None = None) -> dict:
    """Train (or resume) one task, evaluate trained and untrained; return the figures.

    ``ppo`` and ``reward_scales`` replace ``deimos train``'s defaults (for experiments)."""
    cfg = TrainConfig(task=task, sampler="uniform", seed=0, steps=steps, num_envs=num_envs,
                      out=str(out), resume=True, eval_every=0, eval_tail=0,
                      final_eval_factor=0, checkpoint_every=50,
                      progress=progress, ppo=ppo or PPOConfig(),
                      reward_scales=dict(reward_scales or {}))
    t0 = time.perf_counter()
    train(cfg)
    train_s = time.perf_counter() - t0
    ckpt = latest_checkpoint(out)
    if ckpt is None:
        raise RuntimeError(f"{task}: training wrote no checkpoint into {out}/checkpoints")
    trained = evaluate(load_policy(ckpt), task, eval_cfg, cells=CELLS)
    untrained = evaluate(initial_policy(task, seed=0, ppo=cfg.ppo), task, eval_cfg, cells=CELLS)
    sampled = mean_records([evaluate(initial_policy(task, seed=s, ppo=cfg.ppo, stochastic=True),
                                     task, eval_cfg, cells=CELLS) for s in REFERENCE_SEEDS])
    return {"task": task, "steps": cfg.iterations * num_envs * cfg.ppo.num_steps_per_env,
            "ppo": asdict(cfg.ppo), "reward_scales": cfg.reward_scales,
            "checkpoint": str(ckpt), "train_seconds_this_call": train_s,
            "trained": trained, "untrained": untrained, "untrained-sampled": sampled}


def mean_records(runs: list[list[dict]]) -> list[dict]:
    """Cell-wise means of several evaluations of the same cells; ``crashes_per_seed`` keeps
    each run's crash count."""
    out = []
    for cells in zip(*runs, strict=True):
        rec = dict(cells[0])
        for key, value in cells[0].items():
            if isinstance(value, float):
                rec[key] = sum(float(c[key]) for c in cells) / len(cells)
        rec["crashes_per_seed"] = [c["crashes"] for c in cells]
        out.append(rec)
    return out


def verdicts(result: dict) -> list[tuple[str, float, float, bool]]:
    """(target, measured, required, met) for the issue's targets."""
    by_cell = {(r["terrain"], r["goal_period"]): r for r in result["trained"]}
    # The crash reference is the untrained policy as PPO starts it (sampling actions with the
    # initial std): its mean action is near zero, so the deterministic untrained actor mostly
    # stands still and hardly ever crashes (both are printed).
    base = {(r["terrain"], r["goal_period"]): r for r in result["untrained-sampled"]}
    out = []
    for terrain in ("flat", "easy"):
        r = by_cell[(terrain, 10.0)]
        out.append((f"base tracking on {terrain}", r["goal_reward/base"], 0.6,
                    r["goal_reward/base"] >= 0.6))
        if "goal_reward/arm" in r:
            out.append((f"arm tracking on {terrain}", r["goal_reward/arm"], 0.5,
                        r["goal_reward/arm"] >= 0.5))
    trained_c = by_cell[("medium", 10.0)]["crashes"]
    untrained_c = base[("medium", 10.0)]["crashes"]
    factor = untrained_c / max(trained_c, 1.0)
    out.append(("untrained (sampled) / trained crashes on medium", factor, 5.0,
                untrained_c >= 5.0 * trained_c and untrained_c > 0))
    return out


def print_result(result: dict) -> None:
    """The per-cell table and the verdicts."""
    print(f"\n{result['task']}: uniform sampler, {result['steps']:,} env-steps "
          f"({result['checkpoint']})")
    groups = [k for k in result["trained"][0] if k.startswith("goal_reward/")]
    head = "  cell             policy             crashes  ep. length  " + "  ".join(
        f"{g[len('goal_reward/'):]:>6}" for g in groups)
    defaults = asdict(PPOConfig())
    changed = {k: v for k, v in result["ppo"].items() if v != defaults[k]}
    if changed or result["reward_scales"]:
        print(f"  not the defaults: PPO {changed or '-'}, reward scales "
              f"{result['reward_scales'] or '-'}")
    print(head)
    print(f"  (untrained-sampled: mean over init seeds {', '.join(map(str, REFERENCE_SEEDS))})")
    for name in ("untrained", "untrained-sampled", "trained"):
        for r in result[name]:
            cell = f"{r['terrain']}, T={r['goal_period']:g}s"
            seeds = r.get("crashes_per_seed")
            each = f"  (crashes per init seed: {', '.join(f'{c:g}' for c in seeds)})" \
                if seeds else ""
            print(f"  {cell:<16} {name:<18} {r['crashes']:>7.1f}  {r['episode_length_s']:>8.1f} s  "
                  + "  ".join(f"{r[g]:>6.3f}" for g in groups) + each)
    for target, value, required, met in verdicts(result):
        print(f"  {'PASS' if met else 'MISS'}  {target}: {value:.3f} (target >= {required:g})")


def main() -> None:
    """Train, evaluate and print."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--task", choices=(*TASKS, "both"), default="both")
    ap.add_argument("--steps", type=float, default=None,
                    help=f"env-steps per task (default: {DEFAULT_STEPS})")
    ap.add_argument("--num-envs", type=int, default=2048)
    ap.add_argument("--out", default="bench_runs/learning")
    ap.add_argument("--quick", action="store_true", help="tiny smoke run (checks the pipeline)")
    ap.add_argument("--ppo", nargs="*", default=[], metavar="K=V",
                    help="PPOConfig overrides, e.g. gamma=0.995 (deimos train's --ppo.gamma)")
    ap.add_argument("--reward-scales", nargs="*", default=[], metavar="TERM=SCALE",
                    help="reward-scale overrides, e.g. orientation=-2.5")
    args = ap.parse_args()
    try:
        ppo = PPOConfig(**parse_setting_pairs(args.ppo, "PPO setting"))
        scales = parse_setting_pairs(args.reward_scales, "reward scale")
        problems = reward_scale_problems(scales)
        if problems:
            raise ValueError("; ".join(problems))
    except (TypeError, ValueError) as exc:
        raise SystemExit(f"error: {exc}") from None
    tasks = TASKS if args.task == "both" else (args.task,)
    eval_cfg = EvalConfig()
    num_envs = args.num_envs
    if args.quick:
        num_envs, eval_cfg = 16, EvalConfig(num_envs=4, env_steps=4 * 600)
    for task in tasks:
        steps = int(args.steps) if args.steps else (num_envs * 24 * 2 if args.quick
                                                     else DEFAULT_STEPS[task])
        out = Path(args.out) / task
        result = run_task(task, steps, out, num_envs, eval_cfg, progress=not args.quick,
                          ppo=ppo, reward_scales=scales)
        result["verdicts"] = verdicts(result)
        write_text_atomic(out / "learning.json", json.dumps(result, indent=2))
        print_result(result)


if __name__ == "__main__":
    main()
