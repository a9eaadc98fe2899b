"""A synthetic crash world: batched envs whose crash probability is a known function of (s, g').

It stands in for a robot task so that the director and the samplers can be exercised, tested
and compared without a simulator. The "policy" is fixed; what differs between samplers is only
which goals they choose, and because the true crash probability is known, their choices can be
judged exactly.

The world: each env has a state ``s`` of ``state_dim`` features; ``s[0]`` is a "roughness" in
``[0, 1]`` drawn at every episode start and held for the episode, the others drift as a random
walk. Goals live in ``[-1, 1]^G``. An interaction that changes the goal to ``g'`` in state
``s`` crashes within ``T`` steps with probability

    p(s, g') = sigmoid(sharpness * (|g'_0| + roughness_weight * s[0] - offset)),

realised as a constant per-step hazard ``1 - (1 - p)^(1/T)`` over the window. The goal-matching
reward of group ``k`` is ``exp(-||g'_k||^2 / dim_k)`` per step (easy goals near the centre pay
more), which gives the curriculum baseline something to climb.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from deimos.goals.director import Director
from deimos.goals.space import GoalSpace

__all__ = ["CrashWorldConfig", "SyntheticCrashWorld", "crash_probability"]


@dataclass(frozen=True)
class CrashWorldConfig:
    """Parameters of the synthetic crash world."""

    num_envs: int = 256
    """Number of batched envs."""
    state_dim: int = 4
    """Size of the state vector (``s[0]`` is the roughness)."""
    goal_dim: int = 3
    """Size of the goal vector; the first ``goal_dim // 2`` dims form group ``base``."""
    goal_period_steps: int = 10
    """Goal period ``T`` in steps."""
    episode_steps: int = 60
    """Episode time limit in steps (time-outs censor open windows)."""
    sharpness: float = 8.0
    """Slope of the crash probability."""
    roughness_weight: float = 0.6
    """How much roughness adds to the danger of fast goals."""
    offset: float = 1.0
    """Danger level at which the crash probability is 0.5."""


def crash_probability(states: Tensor, next_goals: Tensor, cfg: CrashWorldConfig) -> Tensor:
    """True probability of a crash within ``T`` steps after changing to ``next_goals``."""
    danger = next_goals[..., 0].abs() + cfg.roughness_weight * states[..., 0]
    return torch.sigmoid(cfg.sharpness * (danger - cfg.offset))


class SyntheticCrashWorld:
    """Batched envs driven by a :class:`~deimos.goals.director.Director`, like a real task.

    Args:
        director: Chooses every goal; its sampler's space must have ``cfg.goal_dim`` dims and
            its state size must be ``cfg.state_dim``.
        cfg: World parameters (``num_envs`` and ``goal_period_steps`` must match the director).
        seed: Seed of the world's own randomness (states, crash draws).

    """

    def __init__(self, director: Director, cfg: CrashWorldConfig, seed: int = 0) -> None:
        if director.num_envs != cfg.num_envs or director.goal_period_steps != cfg.goal_period_steps:
            raise ValueError(
                f"director has num_envs={director.num_envs}, goal_period_steps="
                f"{director.goal_period_steps}; the world needs {cfg.num_envs}, "
                f"{cfg.goal_period_steps}")
        if director.space.dim != cfg.goal_dim or director.sampler.state_dim != cfg.state_dim:
            raise ValueError(f"director works on G={director.space.dim}, S="
                             f"{director.sampler.state_dim}; the world has G={cfg.goal_dim}, "
                             f"S={cfg.state_dim}")
        self.director = director
        self.cfg = cfg
        self.generator = torch.Generator().manual_seed(seed)
        e = cfg.num_envs
        self.states = torch.zeros((e, cfg.state_dim))
        self.episode_step = torch.zeros(e, dtype=torch.long)
        self.hazard = torch.zeros(e)
        self.chosen_p: list[Tensor] = []
        """True crash probability of every goal chosen since :meth:`clear_log`."""
        self.chosen_goals: list[Tensor] = []
        """Every goal chosen since :meth:`clear_log`."""
        all_envs = torch.arange(e)
        self._reset_envs(all_envs)

    @staticmethod
    def make_space(goal_dim: int) -> GoalSpace:
        """The world's goal space: ``[-1, 1]^G`` with groups ``base`` and (if G > 1) ``arm``."""
        split = (goal_dim + 1) // 2
        groups = {"base": list(range(split))}
        if goal_dim > split:
            groups["arm"] = list(range(split, goal_dim))
        return GoalSpace.symmetric(goal_dim, groups=groups)

    def _random_states(self, n: int) -> Tensor:
        s = torch.randn((n, self.cfg.state_dim), generator=self.generator) * 0.5
        s[:, 0] = torch.rand(n, generator=self.generator)
        return s

    def _set_goals(self, ids: Tensor, goals: Tensor) -> None:
        p = crash_probability(self.states[ids], goals, self.cfg)
        self.hazard[ids] = 1.0 - (1.0 - p).clamp(min=1e-12) ** (1.0 / self.cfg.goal_period_steps)
        self.chosen_p.append(p)
        self.chosen_goals.append(goals)

    def _reset_envs(self, ids: Tensor) -> None:
        self.states[ids] = self._random_states(ids.numel())
        self.episode_step[ids] = 0
        goals = self.director.reset(ids, self.states[ids]).cpu()
        self._set_goals(ids, goals)

    def clear_log(self) -> None:
        """Forget the chosen goals logged so far."""
        self.chosen_p.clear()
        self.chosen_goals.clear()

    def step(self) -> tuple[Tensor, Tensor]:
        """One control step for every env; returns ``(crashed, timed_out)``."""
        cfg = self.cfg
        self.episode_step += 1
        drift = torch.randn((cfg.num_envs, cfg.state_dim - 1), generator=self.generator) * 0.05
        self.states[:, 1:] = (self.states[:, 1:] + drift).clamp(-3, 3)
        crashed = torch.rand(cfg.num_envs, generator=self.generator) < self.hazard
        timed_out = (self.episode_step >= cfg.episode_steps) & ~crashed
        goals = self.director.goals.cpu()
        reward = torch.stack([torch.exp(-goals[:, idx].square().mean(dim=1))
                              for idx in self.director.space.groups.values()], dim=1)
        goals, changed = self.director.step(self.states, crashed, timed_out, reward)
        goals, changed = goals.cpu(), changed.cpu()
        if bool(changed.any()):
            ids = changed.nonzero().flatten()
            self._set_goals(ids, goals[ids])
        done = crashed | timed_out
        if bool(done.any()):
            self._reset_envs(done.nonzero().flatten())
        return crashed, timed_out
