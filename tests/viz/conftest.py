"""A tiny trained quad-arm DEIMOS run shared by the play, fear-map and export tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from deimos.train import PPOConfig, TrainConfig, train

PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,),
                num_learning_epochs=1, num_mini_batches=1)


def tiny_config(out: Path, sampler: str = "deimos", iterations: int = 6) -> TrainConfig:
    return TrainConfig(task="quad-arm", sampler=sampler, num_envs=16, out=str(out),
                       checkpoint_every=2, eval_every=0, eval_tail=0, final_eval_factor=0,
                       ppo=PPO, progress=False, steps=16 * 8 * iterations, goal_period=0.1,
                       sampler_kwargs={"min_samples": 4, "num_candidates": 8},
                       task_version="v1")  # v1's robot crashes enough to warm the fear up


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """6 PPO iterations of 16 envs, checkpoints model_0, 2, 4, 5; warm from iteration 1."""
    return train(tiny_config(tmp_path_factory.mktemp("viz") / "run"))
