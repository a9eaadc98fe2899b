"""Shared pieces of the bench scripts' tests: loading a script, a tiny DEIMOS run."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from deimos.train import EvalConfig, PPOConfig, TrainConfig, train

BENCH = Path(__file__).parents[2] / "bench"


def _load_bench(name: str) -> ModuleType:
    """Import ``bench/<name>.py`` (the bench scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _tiny_fear_run(out: Path, sampler: str = "deimos") -> Path:
    """8 iterations of quad, 16 envs, T = 0.1 s, a FIFO of 64, checkpoints every 2 iterations.

    Short goal periods close interactions every iteration, and the small FIFO makes some
    2-iteration windows hold more than it keeps.
    """
    return train(TrainConfig(task="quad", sampler=sampler, num_envs=16, steps=16 * 8 * 8,
                             goal_period=0.1, out=str(out), checkpoint_every=2, eval_every=0,
                             eval_tail=0, final_eval_factor=0, progress=False,
                             ppo=PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,),
                                           critic_hidden_dims=(16,)),
                             sampler_kwargs={"min_samples": 4, "buffer_size": 64},
                             eval=EvalConfig(env_steps=64, num_envs=4)))


@pytest.fixture
def load_bench() -> Callable[[str], ModuleType]:
    """``load_bench(name)`` imports ``bench/<name>.py``."""
    return _load_bench


@pytest.fixture
def tiny_fear_run() -> Callable[..., Path]:
    """``tiny_fear_run(out, sampler="deimos")`` trains the tiny fear run into ``out``."""
    return _tiny_fear_run
