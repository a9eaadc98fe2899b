"""The task's goals: the paper's unit box, and the same goals as physical commands.

The director samples in :attr:`TaskCommands.goal_space` (``[-1, 1]^G``); the robot tracks
:attr:`TaskCommands.command_space` (m/s, rad/s, m). ``GoalSpace.to_unit`` / ``from_unit`` is the
one map between them, and :meth:`TaskCommands.block` scales commands into the observation
(legged_gym's ``commands_scale``).
"""

from __future__ import annotations

import torch
from torch import Tensor

from deimos.goals.space import GoalSpace
from deimos.tasks.config import EnvConfig

__all__ = ["TaskCommands", "task_goal_space"]


class TaskCommands:
    """Goal space, command space and observation scale of a task (``vx, vy, yaw_rate[, ee]``).

    Args:
        cfg: The env config (its velocity ranges, end-effector box and observation scales).
        has_arm: Whether the robot carries an arm: adds ``ee_x, ee_y, ee_z`` (group ``arm``).
        device: Where the observation scale lives.

    """

    def __init__(self, cfg: EnvConfig, has_arm: bool, device: torch.device) -> None:
        v, w = cfg.lin_vel_range, cfg.yaw_rate_range
        names, low, high = ["vx", "vy", "yaw_rate"], [-v, -v, -w], [v, v, w]
        groups = {"base": [0, 1, 2]}
        obs_scale = [cfg.lin_vel_scale, cfg.lin_vel_scale, cfg.ang_vel_scale]
        if has_arm:
            names += ["ee_x", "ee_y", "ee_z"]
            low, high = low + list(cfg.ee_low), high + list(cfg.ee_high)
            groups["arm"] = [3, 4, 5]
            obs_scale += [1.0, 1.0, 1.0]
        self.goal_space = GoalSpace.symmetric(len(names), names=names, groups=groups)
        self.command_space = GoalSpace(low, high, names=names, groups=groups)
        self.obs_scale = torch.tensor(obs_scale, dtype=torch.float32, device=device)
        """Factor from physical commands to the observation's command block."""

    def to_commands(self, goals: Tensor) -> Tensor:
        """Physical commands of goals of :attr:`goal_space` (``(..., G)``)."""
        return self.command_space.from_unit(self.goal_space.to_unit(goals))

    def block(self, goals: Tensor) -> Tensor:
        """The observation's command block for goals."""
        return self.to_commands(goals) * self.obs_scale


def task_goal_space(task: str) -> GoalSpace:
    """The goal space of ``task`` (``quad`` or ``quad-arm``), without building its env."""
    from deimos.tasks.models import robot_spec

    return TaskCommands(EnvConfig(task=task), robot_spec(task).has_arm,
                        torch.device("cpu")).goal_space
