"""Training and evaluation: PPO with a goal-choosing Director, and the paper's protocol."""

from deimos.train.evaluate import EvalConfig, evaluate
from deimos.train.ppo import PPOConfig
from deimos.train.trainer import TrainConfig, latest_checkpoint, train

__all__ = ["EvalConfig", "PPOConfig", "TrainConfig", "evaluate", "latest_checkpoint", "train"]
