"""Training and evaluation: PPO with a goal-choosing Director, and the paper's protocol."""

from deimos.train.evaluate import EvalConfig, evaluate
from deimos.train.ppo import PPOConfig
from deimos.train.trainer import (
    TrainConfig,
    initial_policy,
    latest_checkpoint,
    load_policy,
    train,
)

__all__ = ["EvalConfig", "PPOConfig", "TrainConfig", "evaluate", "initial_policy",
           "latest_checkpoint", "load_policy", "train"]
