"""The terrain curriculum: each env's tile (level x type), its spawn origin and its walk.

legged_gym's rule, with the walk measured along the commands: at a reset, a robot that made
more than half a tile of *progress* (its planar velocity projected on the commanded direction,
integrated) moves up a level; one that made less than half of its *commanded distance* over the
time it lived moves down, so a robot that walks as commanded keeps its level even if it falls.
Robots that pass the top level go to a random level.

Two switches (task v2's defaults; v1 had neither): with ``demote_on_timeout=False`` only a robot
that crashed can move down, so robots that stand before they walk keep their levels instead of
sinking to 0; and a ``random_share`` of the envs (the last ones) respawn on a uniformly random
level at every reset, legged_gym's random mode for a part of the population. Why these differ
from legged_gym: docs/measurements.md. On a fixed preset (evaluation) levels never move.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from deimos.tasks.terrain import Terrain

__all__ = ["TerrainCurriculum"]


class TerrainCurriculum:
    """Tiles, origins and the walk bookkeeping of ``num_envs`` robots.

    Attributes:
        levels: ``(E,)`` terrain level (row of the tile grid) of each env.
        random_envs: ``(E,)`` bool, the envs on random levels (the random share).
        types: ``(E,)`` terrain type (column).
        origins: ``(E, 3)`` centre of each env's tile, where it spawns.
        progress: ``(E,)`` metres walked along the commanded direction this episode.
        commanded_distance: ``(E,)`` metres the commands asked for this episode.
        moves: Whether levels move at resets (``terrain="curriculum"``).

    """

    def __init__(self, terrain: Terrain, num_envs: int, moves: bool, max_init_level: int,
                 generator: torch.Generator, device: torch.device,
                 demote_on_timeout: bool = True, random_share: float = 0.0) -> None:
        self.terrain, self.moves, self.gen = terrain, moves, generator
        self.demote_on_timeout = demote_on_timeout
        n_random = round(random_share * num_envs) if moves else 0
        self.random_envs = torch.arange(num_envs) >= num_envs - n_random
        """``(E,)`` bool: the envs that respawn on a random level (the last ones)."""
        rows, cols = terrain.tile_centres.shape[:2]
        self.tile_centres = torch.as_tensor(terrain.tile_centres, dtype=torch.float32,
                                            device=device)
        envs = torch.arange(num_envs)
        if moves:
            top = min(max_init_level, rows - 1)
            self.levels = torch.randint(0, top + 1, (num_envs,), generator=generator)
            self.types = envs % cols
        else:
            self.levels = envs % rows
            self.types = (envs // rows) % cols
        if bool(self.random_envs.any()):
            self.levels[self.random_envs] = torch.randint(
                0, rows, (int(self.random_envs.sum()),), generator=generator)
        self.origins = self.tile_centres[self.levels, self.types].clone()
        self.progress = torch.zeros(num_envs, device=device)
        self.commanded_distance = torch.zeros(num_envs, device=device)

    def record_walk(self, commands: Tensor, base_lin_vel: Tensor, dt: float) -> None:
        """Add one control step of commanded distance and of progress along the commands."""
        speed = torch.linalg.norm(commands[:, :2], dim=1)
        self.commanded_distance += speed * dt
        along = (base_lin_vel[:, :2] * commands[:, :2]).sum(dim=1) / speed.clamp(min=1e-6)
        self.progress += along * dt

    def update(self, ids: Tensor, crashed: Tensor | None = None) -> None:
        """Move envs ``ids`` (ending an episode) up or down a level, and their origins.

        ``crashed`` (``(len(ids),)`` bool, whether each episode ended in a crash) is needed
        when time-outs do not demote; None counts every episode as a crash.
        """
        if not self.moves:
            return
        walked = self.progress[ids].cpu()
        # Judged over the time the robot lived: a crash is not by itself a demotion.
        commanded = self.commanded_distance[ids].cpu()
        up = walked > self.terrain.tile_size / 2
        down = (walked < commanded * 0.5) & ~up
        if not self.demote_on_timeout and crashed is not None:
            down &= crashed.cpu()
        levels = self.levels[ids] + up.long() - down.long()
        top = self.tile_centres.shape[0]
        levels = torch.where(levels >= top, torch.randint(0, top, levels.shape,
                                                          generator=self.gen), levels)
        rand = self.random_envs[ids]
        if bool(rand.any()):
            levels[rand] = torch.randint(0, top, (int(rand.sum()),), generator=self.gen)
        self.levels[ids] = levels.clamp(min=0)
        self.origins[ids] = self.tile_centres[self.levels[ids], self.types[ids]]

    def reset_walk(self, ids: Tensor) -> None:
        """Zero the walk of envs ``ids`` (a new episode)."""
        self.commanded_distance[ids] = 0.0
        self.progress[ids] = 0.0

    @property
    def mean_level(self) -> float:
        """The mean level over envs."""
        return float(self.levels.float().mean())

    def state_dict(self) -> dict[str, Any]:
        """The levels (a checkpoint's ``terrain_levels``); origins follow from them."""
        return {"terrain_levels": self.levels.clone()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output of a curriculum with as many envs."""
        levels = torch.as_tensor(state["terrain_levels"])
        if levels.shape != self.levels.shape:
            raise ValueError(f"terrain_levels has shape {tuple(levels.shape)}; this curriculum "
                             f"has {tuple(self.levels.shape)} envs")
        rows = self.tile_centres.shape[0]
        integer = not levels.is_floating_point() and levels.dtype != torch.bool
        if not integer or (levels.numel() and (int(levels.min()) < 0
                                                or int(levels.max()) >= rows)):
            raise ValueError(f"terrain_levels must be integer levels in [0, {rows - 1}] (this "
                             f"terrain's rows), got {levels.dtype} values in "
                             f"[{levels.min().item()}, {levels.max().item()}]")
        self.levels[:] = levels
        self.origins[:] = self.tile_centres[self.levels, self.types]
