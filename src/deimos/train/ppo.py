"""PPO hyper-parameters: legged_gym's, adapted to a 2-core CPU, as an rsl_rl runner config."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["PPOConfig"]

_ACTIVATIONS = ("elu", "selu", "relu", "crelu", "lrelu", "tanh", "sigmoid", "softplus", "gelu",
                "swish", "mish", "identity")
"""rsl_rl's activation names (``rsl_rl.utils.resolve_nn_activation``)."""


@dataclass(frozen=True)
class PPOConfig:
    """legged_gym's ``LeggedRobotCfgPPO`` values, except where noted.

    CPU change: hidden layers ``(256, 128, 64)`` instead of ``(512, 256, 128)``: on a CPU the
    network's size, not physics, bounds training speed (docs/measurements.md).
    """

    num_steps_per_env: int = 24
    """Rollout length per env and iteration."""
    actor_hidden_dims: tuple[int, ...] = (256, 128, 64)
    critic_hidden_dims: tuple[int, ...] = (256, 128, 64)
    activation: str = "elu"
    init_noise_std: float = 1.0
    learning_rate: float = 1e-3
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.01
    max_grad_norm: float = 1.0
    desired_kl: float = 0.01
    schedule: str = "adaptive"

    def __post_init__(self) -> None:
        from deimos.goals.checks import count_problems

        v = self.__dict__
        problems = count_problems(self, dict.fromkeys(
            ("num_steps_per_env", "num_learning_epochs", "num_mini_batches"), 1))
        reals = ("gamma", "lam", "init_noise_std", "learning_rate", "clip_param", "max_grad_norm",
                 "desired_kl", "value_loss_coef", "entropy_coef")
        numbers = {k for k in reals
                   if isinstance(v[k], int | float) and not isinstance(v[k], bool)}
        problems += [f"{k}={v[k]!r} (a number)" for k in reals if k not in numbers]
        finite = {k for k in numbers if math.isfinite(v[k])}
        problems += [f"{k}={v[k]!r} is not finite" for k in numbers if k not in finite]
        problems += [f"{k}={v[k]!r} (in (0, 1])" for k in ("gamma", "lam")
                     if k in finite and not 0.0 < v[k] <= 1.0]
        problems += [f"{k}={v[k]!r} (> 0)"
                     for k in ("init_noise_std", "learning_rate", "clip_param", "max_grad_norm",
                               "desired_kl") if k in finite and not v[k] > 0]
        problems += [f"{k}={v[k]!r} (>= 0)" for k in ("value_loss_coef", "entropy_coef")
                     if k in finite and not v[k] >= 0]
        problems += [f"{k}={v[k]!r} (one or more positive layer widths)"
                     for k in ("actor_hidden_dims", "critic_hidden_dims")
                     if not v[k] or not all(isinstance(w, int) and not isinstance(w, bool)
                                            and w >= 1 for w in v[k])]
        if self.activation not in _ACTIVATIONS:
            problems.append(f"activation={self.activation!r} (one of {', '.join(_ACTIVATIONS)})")
        if self.schedule not in ("adaptive", "fixed"):
            problems.append(f"schedule={self.schedule!r} ('adaptive' or 'fixed')")
        if problems:
            raise ValueError("invalid PPOConfig: " + "; ".join(problems))

    def runner_config(self, save_interval: int, seed: int) -> dict[str, Any]:
        """The ``train_cfg`` dict of rsl_rl 5's ``OnPolicyRunner``."""
        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": save_interval,
            "seed": seed,
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": {
                "class_name": "PPO", "learning_rate": self.learning_rate,
                "num_learning_epochs": self.num_learning_epochs,
                "num_mini_batches": self.num_mini_batches, "clip_param": self.clip_param,
                "gamma": self.gamma, "lam": self.lam, "value_loss_coef": self.value_loss_coef,
                "entropy_coef": self.entropy_coef, "max_grad_norm": self.max_grad_norm,
                "desired_kl": self.desired_kl, "schedule": self.schedule,
            },
            "actor": {
                "class_name": "MLPModel", "hidden_dims": list(self.actor_hidden_dims),
                "activation": self.activation,
                "distribution_cfg": {"class_name": "GaussianDistribution",
                                     "init_std": self.init_noise_std},
            },
            "critic": {"class_name": "MLPModel", "hidden_dims": list(self.critic_hidden_dims),
                       "activation": self.activation},
        }
