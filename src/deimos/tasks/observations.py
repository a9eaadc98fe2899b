"""The policy's observation: one layout table, legged_gym's scales and noise, the height scan.

The layout table sizes the observation, orders its blocks and gives each block's noise; every
reader (the env, the export metadata, the fear map, the tests) takes column ranges from it.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from deimos.tasks.config import EnvConfig
from deimos.tasks.models import RobotSpec
from deimos.tasks.terrain import Terrain

__all__ = ["ObservationBuilder"]


class ObservationBuilder:
    """Builds ``(E, num_obs)`` observations from the simulator's state.

    Attributes:
        layout: ``(block, width, noise)`` per block in column order; ``noise`` is the half-width
            of the uniform noise per element in observation units (legged_gym's
            ``noise_scales`` times the block's scale), before ``noise.level``.
        num_obs: Total width.

    """

    def __init__(self, cfg: EnvConfig, spec: RobotSpec, goal_dim: int, terrain: Terrain,
                 default_dof_pos: Tensor, device: torch.device) -> None:
        self.cfg, self.terrain, self.device = cfg, terrain, device
        self._default_dof_pos = default_dof_pos
        gx, gy = torch.meshgrid(torch.tensor(cfg.height_scan_x), torch.tensor(cfg.height_scan_y),
                                indexing="ij")
        self._scan_np = torch.stack([gx.flatten(), gy.flatten()], dim=0).float().numpy().copy()
        n, nj = cfg.noise, spec.num_joints
        self.layout: list[tuple[str, int, float]] = [
            ("base_lin_vel", 3, n.lin_vel * cfg.lin_vel_scale),
            ("base_ang_vel", 3, n.ang_vel * cfg.ang_vel_scale),
            ("projected_gravity", 3, n.gravity),
            ("commands", goal_dim, 0.0),
            ("dof_pos", nj, n.dof_pos * cfg.dof_pos_scale),
            ("dof_vel", nj, n.dof_vel * cfg.dof_vel_scale),
            ("actions", nj, 0.0)]
        if spec.has_arm:
            self.layout.append(("ee_pos", 3, n.ee_pos))
        self.layout.append(("height_scan", self._scan_np.shape[1], n.height * cfg.height_scale))
        if cfg.gait_clock_hz > 0:
            self.layout.append(("gait_clock", 2, 0.0))
        self.num_obs = sum(width for _, width, _ in self.layout)
        per_column = [noise for _, width, noise in self.layout for _ in range(width)]
        self._noise = torch.tensor(per_column, device=device) * cfg.noise.level

    def columns(self, block: str) -> slice:
        """The observation columns of ``block`` (e.g. ``"commands"``)."""
        start = 0
        for name, width, _ in self.layout:
            if name == block:
                return slice(start, start + width)
            start += width
        raise KeyError(f"no observation block {block!r} (blocks: "
                       f"{', '.join(name for name, _, _ in self.layout)})")

    def height_scan(self, st: dict[str, Tensor]) -> Tensor:
        """legged_gym's height measurements, ``clip(z_base - 0.5 - h, -1, 1) · scale``.

        Sampled on the 17 x 11 grid turned by the base's yaw, in numpy float32 (small
        elementwise torch ops cost more here than the lookups themselves).
        """
        q = st["quat"].cpu().numpy()
        pos = st["base_pos"].cpu().numpy()
        yaw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]),
                         1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        px, py = self._scan_np[0], self._scan_np[1]
        wx = pos[:, :1] + c * px - s * py
        wy = pos[:, 1:2] + s * px + c * py
        h = self.terrain.height_at(wx, wy)
        scan = np.clip(pos[:, 2:3] - 0.5 - h, -1.0, 1.0) * np.float32(self.cfg.height_scale)
        return torch.from_numpy(scan).to(self.device)

    def build(self, st: dict[str, Tensor], commands: Tensor, actions: Tensor,
              episode_steps: Tensor, generator: torch.Generator) -> Tensor:
        """The observation of the envs whose state is ``st`` (rows of every argument align).

        Args:
            st: :meth:`~deimos.tasks.sim.BatchSim.read_state` output (or rows of it).
            commands: The command block as the policy sees it (scaled physical commands).
            actions: The last actions.
            episode_steps: Control steps into the episode (the gait clock's time).
            generator: Draws the observation noise.

        """
        cfg = self.cfg
        blocks = {"base_lin_vel": st["base_lin_vel"] * cfg.lin_vel_scale,
                  "base_ang_vel": st["base_ang_vel"] * cfg.ang_vel_scale,
                  "projected_gravity": st["projected_gravity"],
                  "commands": commands,
                  "dof_pos": (st["dof_pos"] - self._default_dof_pos) * cfg.dof_pos_scale,
                  "dof_vel": st["dof_vel"] * cfg.dof_vel_scale, "actions": actions,
                  "ee_pos": st["ee_pos"], "height_scan": self.height_scan(st)}
        if cfg.gait_clock_hz > 0:
            phase = (2 * math.pi * cfg.gait_clock_hz * cfg.control_dt) * episode_steps.float()
            blocks["gait_clock"] = torch.stack([phase.sin(), phase.cos()], dim=1)
        obs = torch.cat([blocks[block] for block, _, _ in self.layout], dim=1)
        if cfg.noise.enabled:
            u = torch.rand(obs.shape, generator=generator).to(self.device) * 2 - 1
            obs = obs + u * self._noise
        return obs.clamp(-cfg.clip_observations, cfg.clip_observations)
