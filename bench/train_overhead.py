"""PPO training throughput on quad-arm for uniform, deimos and rnd, against the env-only bound.

Run:  python bench/train_overhead.py [--num-envs 512] [--iterations 8] [--quick]

Prints training env-steps/s (rollout + PPO update + the director's update, no evaluation) for
each sampler at the CPU default configuration, the DEIMOS / uniform wall-time ratio (target
<= 1.03) and training env-steps/s over the env-only bound (``env.step`` with the uniform sampler
and the same actions, no policy; target >= 0.6).
"""

from __future__ import annotations

import sys
from pathlib import Path

# bench/select.py shadows the standard-library module `select` for scripts run from bench/.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import argparse  # noqa: E402
import contextlib  # noqa: E402
import io  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402

import deimos  # noqa: E402
from deimos.train import TrainConfig, train  # noqa: E402


def train_rate(sampler: str, num_envs: int, iterations: int, out: str) -> float:
    """Training env-steps/s over ``iterations`` PPO iterations (one warm-up excluded)."""
    per_it = num_envs * 24
    cfg = TrainConfig(task="quad-arm", sampler=sampler, num_envs=num_envs, seed=0,
                      steps=per_it * (iterations + 1), out=out, eval_every=0,
                      checkpoint_every=10_000, progress=False)
    stamps: list[float] = []
    import deimos.train.trainer as trainer

    append = trainer._append_progress

    def stamp(*args, **kwargs):  # type: ignore[no-untyped-def]
        stamps.append(time.perf_counter())
        return append(*args, **kwargs)
    trainer._append_progress = stamp
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            train(cfg)
    finally:
        trainer._append_progress = append
    return per_it * (len(stamps) - 1) / (stamps[-1] - stamps[0])


def env_rate(num_envs: int, steps: int) -> float:
    """env.step env-steps/s with random actions and the uniform sampler."""
    env = deimos.make_env("quad-arm", num_envs, sampler="uniform", terrain="curriculum")
    gen = torch.Generator().manual_seed(0)
    actions = [torch.randn((num_envs, env.num_actions), generator=gen) for _ in range(steps)]
    for a in actions[:4]:
        env.step(a)
    t0 = time.perf_counter()
    for a in actions[4:]:
        env.step(a)
    return num_envs * (steps - 4) / (time.perf_counter() - t0)


def main() -> None:
    """Print the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--num-envs", type=int, default=512)
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--quick", action="store_true", help="tiny smoke run")
    args = ap.parse_args()
    e, its = (16, 2) if args.quick else (args.num_envs, args.iterations)
    with tempfile.TemporaryDirectory() as tmp:
        rates = {s: train_rate(s, e, its, f"{tmp}/{s}") for s in ("uniform", "deimos", "rnd")}
    bound = env_rate(e, 24 * its)
    print(f"quad-arm, {e} envs, {its} iterations of 24 steps (after one warm-up iteration)")
    for s, r in rates.items():
        print(f"  train {s:<8} {r:>8.0f} env-steps/s   / env-only bound {r / bound:.2f}")
    print(f"  env-only bound  {bound:>8.0f} env-steps/s")
    ratio = rates["uniform"] / rates["deimos"]
    print(f"  DEIMOS / uniform wall time: {ratio:.3f} (target <= 1.03)")


if __name__ == "__main__":
    main()
