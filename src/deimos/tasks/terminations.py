"""How an episode ends: a crash (the policy's failure) or a time-out (censored).

A crash is a trunk or arm link touching the terrain, or the trunk tilting past
``max_tilt_deg``. A time-out is the episode's length running out, or the base coming within
1 m of the heightfield's edge: leaving the map is not the policy's failure, so PPO bootstraps
it and the director censors it.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from deimos.tasks.terrain import Terrain

__all__ = ["EpisodeEndCounts", "Terminations"]


class Terminations:
    """Crash and time-out flags of every env from its state.

    Args:
        terrain: The heightfield (its size and origin bound the map).
        max_tilt_deg: Tilt of the trunk from upright that counts as a crash.
        device: Where the map bounds live.

    """

    def __init__(self, terrain: Terrain, max_tilt_deg: float, device: torch.device) -> None:
        nx, ny = terrain.heights.shape
        hs = terrain.horizontal_scale
        ox, oy = terrain.origin
        f32 = {"dtype": torch.float32, "device": device}
        self.map_low = torch.tensor([ox + 1.0, oy + 1.0], **f32)
        self.map_high = torch.tensor([ox + (nx - 1) * hs - 1.0, oy + (ny - 1) * hs - 1.0],
                                     **f32)
        self.min_gravity_z = -math.cos(math.radians(max_tilt_deg))

    def __call__(self, state: dict[str, Tensor], episode_length: Tensor,
                 max_episode_length: int) -> tuple[Tensor, Tensor]:
        """``(crashed, timed_out)``, both ``(E,)`` bool and never both true.

        ``episode_length`` counts each env's control steps; it times out at
        ``max_episode_length`` (the env's, which rsl_rl also reads).
        """
        crashed = state["crash_contact"] | (state["projected_gravity"][:, 2] > self.min_gravity_z)
        xy = state["base_pos"][:, :2]
        off_map = ((xy < self.map_low) | (xy > self.map_high)).any(dim=1)
        timed_out = ((episode_length >= max_episode_length) | off_map) & ~crashed
        return crashed, timed_out


class EpisodeEndCounts:
    """Control steps, crashes and episode ends, in all and since the last :meth:`statistics`."""

    NAMES = ("train/crashes_per_1k_steps", "train/crash_share")
    """The keys :meth:`statistics` can return."""

    def __init__(self) -> None:
        self.total_crashes = 0
        self._since = {"steps": 0, "crashes": 0, "episode_ends": 0}

    def record(self, crashed: Tensor, done: Tensor) -> None:
        """Count one control step of every env."""
        n_crashed = int(crashed.sum())
        self.total_crashes += n_crashed
        self._since["steps"] += crashed.numel()
        self._since["crashes"] += n_crashed
        self._since["episode_ends"] += int(done.sum())

    def statistics(self) -> dict[str, float]:
        """Crashes per 1 000 env-steps and the crash share of episode ends since the last call.

        A rate whose denominator is still zero is left out; the counts then start again.
        """
        since, stats = self._since, {}
        if since["steps"]:
            stats["train/crashes_per_1k_steps"] = 1000.0 * since["crashes"] / since["steps"]
        if since["episode_ends"]:
            stats["train/crash_share"] = since["crashes"] / since["episode_ends"]
        self._since = dict.fromkeys(since, 0)
        return stats
