"""Whether two runs at once finish a study grid sooner than one run at a time on this machine.

Run:  python bench/study_workers.py [--runs 2] [--iterations 6] [--num-envs 2048] [--quick]

Trains the same grid of quad-arm runs (uniform and deimos, alternating, seeds 0, 1, ...) twice
with ``deimos study``'s local backend: ``--workers 1`` (one run after the other, each with every
core) and ``--workers 2`` (two worker processes, each run with half the cores). Evaluation is
off; both grids train the same runs. Prints the wall time of each and their ratio; the two
grids' progress files are compared too (same seeds, so the same runs).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from deimos.study import StudyConfig, run_study
from deimos.train import TrainConfig
from deimos.train.ppo import PPOConfig


def grid_seconds(workers: int, runs: int, iterations: int, num_envs: int, out: Path,
                 ppo: PPOConfig) -> float:
    """Wall time of a study of ``runs`` runs at ``workers`` runs at once."""
    samplers = ("uniform", "deimos") if runs > 1 else ("uniform",)
    seeds = tuple(range((runs + len(samplers) - 1) // len(samplers)))
    run = TrainConfig(task="quad-arm", num_envs=num_envs, steps=num_envs * ppo.num_steps_per_env
                      * iterations, eval_every=0, eval_tail=0, final_eval_factor=0,
                      checkpoint_every=10_000, progress=False, ppo=ppo)
    cfg = StudyConfig(samplers=samplers, seeds=seeds, out=str(out), train=run, workers=workers)
    t0 = time.perf_counter()
    result = run_study(cfg, report=lambda _m: None)
    if result["failed"]:
        raise RuntimeError(f"runs failed: {result['failed']} (see {out}/failures.jsonl)")
    return time.perf_counter() - t0


def progress_without_time(run: Path) -> list[str]:
    """progress.csv without its wall-clock column."""
    lines = (run / "progress.csv").read_text().splitlines()
    col = lines[0].split(",").index("time")
    return [",".join(v for i, v in enumerate(line.split(",")) if i != col) for line in lines]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--num-envs", type=int, default=2048)
    parser.add_argument("--quick", action="store_true", help="a tiny grid (a smoke test)")
    args = parser.parse_args()
    ppo = PPOConfig()
    if args.quick:
        args.runs, args.iterations, args.num_envs = 2, 2, 64
        ppo = PPOConfig(actor_hidden_dims=(32,), critic_hidden_dims=(32,))
    print(f"{os.cpu_count()} cores; grid of {args.runs} quad-arm runs x {args.iterations} "
          f"iterations x {args.num_envs} envs ({args.iterations * args.num_envs * 24:,} "
          "env-steps each), no evaluation")
    with tempfile.TemporaryDirectory() as tmp:
        seconds = {}
        for workers in (1, 2):
            seconds[workers] = grid_seconds(workers, args.runs, args.iterations, args.num_envs,
                                            Path(tmp) / f"w{workers}", ppo)
            steps = args.runs * args.iterations * args.num_envs * 24
            print(f"workers={workers}: {seconds[workers]:7.1f} s  "
                  f"({steps / seconds[workers]:,.0f} env-steps/s over the grid)")
        same = all(progress_without_time(run) == progress_without_time(
            Path(tmp) / "w2" / run.relative_to(Path(tmp) / "w1"))
            for run in (Path(tmp) / "w1").glob("*/seed*"))
    print(f"two at once / one at a time: {seconds[2] / seconds[1]:.3f} of the wall time "
          f"({seconds[1] / seconds[2]:.2f}x the throughput); identical progress files: {same}")


if __name__ == "__main__":
    main()
