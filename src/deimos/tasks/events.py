"""Randomisation events of training: spawn states, ground friction and pushes.

Each draws from the env's own generator, in a fixed order, so a seed fixes a run. Every switch
is in :class:`~deimos.tasks.config.RandomizationConfig` and is off in evaluation.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from deimos.tasks.config import RandomizationConfig
from deimos.tasks.models import RobotSpec
from deimos.tasks.terrain import Terrain

__all__ = ["Pushes", "draw_friction", "spawn_states"]

_FOOTPRINT = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 3), np.linspace(-0.25, 0.25, 3),
                                  indexing="ij")).reshape(2, -1)
"""x, y offsets (m) around the base where the ground is probed for the spawn height."""


def spawn_states(origins: np.ndarray, model: mujoco.MjModel, spec: RobotSpec, terrain: Terrain,
                 rnd: RandomizationConfig, generator: torch.Generator,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, qvel)`` of robots spawned upright at ``origins (n, 3)``.

    With ``rnd.init_state``: the position ``U(-1, 1)`` m around the origin, joints
    ``q0 · U(0.5, 1.5)`` (within their ranges) and root velocities ``U(-0.5, 0.5)``. The trunk
    stands on the highest ground under its footprint (rough tiles are not flat).
    """
    n = origins.shape[0]
    qpos = np.zeros((n, model.nq))
    qvel = np.zeros((n, model.nv))
    qpos[:, :2] = origins[:, :2]
    qpos[:, 3] = 1.0
    qpos[:, 7:] = spec.default_pos
    if rnd.init_state:
        u = torch.rand((n, 2 + spec.num_joints + 6), generator=generator).numpy()
        qpos[:, :2] += u[:, :2] * 2 - 1
        qpos[:, 7:] = spec.default_pos * (0.5 + u[:, 2:2 + spec.num_joints])
        qvel[:, :6] = u[:, 2 + spec.num_joints:] - 0.5
        lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
        qpos[:, 7:] = np.clip(qpos[:, 7:], lo, hi)
    fx = qpos[:, :1] + _FOOTPRINT[0]
    fy = qpos[:, 1:2] + _FOOTPRINT[1]
    qpos[:, 2] = terrain.height_at(fx, fy).max(axis=1) + spec.trunk_height + 0.03
    return qpos, qvel


def draw_friction(n: int, rnd: RandomizationConfig,
                  generator: torch.Generator) -> np.ndarray | None:
    """Ground friction coefficients of ``n`` spawning robots, or None if not randomised."""
    if not rnd.friction:
        return None
    lo, hi = rnd.friction_range
    return lo + (hi - lo) * torch.rand(n, generator=generator).numpy()


class Pushes:
    """legged_gym's pushes: every ``push_interval_s`` the bases get a random planar velocity."""

    def __init__(self, rnd: RandomizationConfig, control_dt: float, num_envs: int,
                 generator: torch.Generator) -> None:
        self.rnd, self.control_dt, self.num_envs, self.gen = rnd, control_dt, num_envs, generator
        self._steps = 0

    def maybe_push(self, qvel: np.ndarray) -> None:
        """Count a control step; on the due one, set every base's ``vx, vy`` in ``qvel``."""
        if not self.rnd.push_robots:
            return
        self._steps += 1
        if self._steps * self.control_dt < self.rnd.push_interval_s:
            return
        self._steps = 0
        v = (torch.rand((self.num_envs, 2), generator=self.gen) * 2 - 1) * self.rnd.max_push_vel_xy
        qvel[:, :2] = v.numpy()
