"""TaskCommands: the one map from the paper's unit box to physical commands."""

from __future__ import annotations

import pytest
import torch

from deimos.tasks.commands import TaskCommands
from deimos.tasks.config import EnvConfig


def test_quad_goals_map_to_velocities_and_the_observation_block() -> None:
    cfg = EnvConfig(task="quad", lin_vel_range=0.8, yaw_rate_range=1.5)
    tc = TaskCommands(cfg, has_arm=False, device=torch.device("cpu"))
    assert tc.goal_space.names == ("vx", "vy", "yaw_rate")
    goals = torch.tensor([[1.0, -1.0, 0.5], [0.0, 0.25, -1.0]])
    torch.testing.assert_close(tc.to_commands(goals),
                               torch.tensor([[0.8, -0.8, 0.75], [0.0, 0.2, -1.5]]))
    # Observation block: velocities x lin_vel_scale (2.0), yaw rate x ang_vel_scale (0.25).
    torch.testing.assert_close(tc.block(goals),
                               torch.tensor([[1.6, -1.6, 0.1875], [0.0, 0.4, -0.375]]))


def test_arm_goals_span_the_end_effector_box() -> None:
    cfg = EnvConfig(task="quad-arm")
    tc = TaskCommands(cfg, has_arm=True, device=torch.device("cpu"))
    assert tc.goal_space.groups == {"base": [0, 1, 2], "arm": [3, 4, 5]}
    goals = torch.zeros(3, 6)
    goals[0, 3:], goals[1, 3:] = -1.0, 1.0
    ee = tc.to_commands(goals)[:, 3:]
    low, high = torch.tensor(cfg.ee_low), torch.tensor(cfg.ee_high)
    assert ee[0].tolist() == pytest.approx(low.tolist())
    assert ee[1].tolist() == pytest.approx(high.tolist())
    assert ee[2].tolist() == pytest.approx(((low + high) / 2).tolist())
    torch.testing.assert_close(tc.block(goals)[:, 3:], ee)  # metres as they are


@pytest.mark.parametrize("task", ["quad", "quad-arm"])
def test_task_goal_space_is_the_envs(task: str) -> None:
    from deimos.tasks import make_env
    from deimos.tasks.commands import task_goal_space
    space, env = task_goal_space(task), make_env(task, 1, terrain="flat")
    assert (space.names, space.groups) == (env.goal_space.names, env.goal_space.groups)
    assert torch.equal(space.low, env.goal_space.low)
    assert torch.equal(space.high, env.goal_space.high)
