"""Fixtures shared by every test folder."""

from __future__ import annotations

import os
import platform
from collections.abc import Callable
from pathlib import Path

import pytest

# torch picks its CPU kernels by the CPU's vector instructions, and AVX-512 ones round float32
# sums differently from AVX2 ones: the bit-for-bit fixtures were made with AVX2 kernels, so on
# an x86 machine every test uses them (read once, at torch's import, which comes after this).
if platform.machine().lower() in ("x86_64", "amd64"):
    os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")


@pytest.fixture
def cli_error(capsys: pytest.CaptureFixture[str]) -> Callable[[], str]:
    """What the CLI printed to stderr as one line: tyro's error box without frame or wrapping."""
    def read() -> str:
        lines = capsys.readouterr().err.splitlines()
        return " ".join(line.strip("│╭╮╰╯─ ") for line in lines).replace("  ", " ")
    return read


def _tiny_fear_run(out: Path, sampler: str = "deimos", **sampler_kwargs: object) -> Path:
    """8 iterations of quad, 16 envs, T = 0.1 s, a FIFO of 64, checkpoints every 2 iterations.

    Short goal periods close interactions every iteration, and the small FIFO makes some
    2-iteration windows hold more than it keeps. Task v1, whose robot falls often, so that the
    fear network warms up and chooses (task v2's robot rarely falls in 8 iterations).
    """
    from deimos.train import EvalConfig, PPOConfig, TrainConfig, train

    return train(TrainConfig(task="quad", sampler=sampler, num_envs=16, steps=16 * 8 * 8,
                             goal_period=0.1, out=str(out), checkpoint_every=2, eval_every=0,
                             eval_tail=0, final_eval_factor=0, progress=False,
                             task_version="v1",
                             ppo=PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,),
                                           critic_hidden_dims=(16,)),
                             sampler_kwargs={"min_samples": 4, "buffer_size": 64,
                                             **sampler_kwargs},
                             eval=EvalConfig(env_steps=64, num_envs=4)))


def _copy_study(src: Path, dest: Path) -> Path:
    """The study's ``PLAN.md`` and its runs' own files (no report, no policies) into ``dest``."""
    import shutil

    from deimos.study.analysis.plan import PLAN_FILE
    from deimos.study.grid.collect import RESULT_FILES
    from deimos.study.grid.rescore import CSV_NAME

    keep = {*RESULT_FILES, "done.json", CSV_NAME}
    runs = [p for p in src.glob("*/seed*/*") if p.name in keep]
    for path in [src / PLAN_FILE, *runs]:
        if path.is_file():
            target = dest / path.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
    return dest


@pytest.fixture
def copy_study() -> Callable[[Path, Path], Path]:
    """``copy_study(src, dest)``: a study's plan and run files copied, for its report to redo."""
    return _copy_study


@pytest.fixture
def tiny_fear_run() -> Callable[..., Path]:
    """``tiny_fear_run(out, sampler="deimos", **sampler_kwargs)``: a tiny fear-sampler run."""
    return _tiny_fear_run
