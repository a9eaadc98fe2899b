"""The ``cl`` baseline: legged_gym's command curriculum, generalised to goal groups."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch import Tensor

from deimos.goals.interactions import Interactions
from deimos.goals.samplers.base import GoalSampler, is_int, is_real, require
from deimos.goals.space import GoalSpace

__all__ = ["CurriculumSampler"]


class CurriculumSampler(GoalSampler):
    """Uniform goals within per-group ranges that widen as the policy tracks them well.

    Each group ``k`` (e.g. ``"base"``, ``"arm"``) has a range fraction ``f_k`` in ``(0, 1]``: its
    dimensions are drawn uniformly from ``centre ± f_k · half_width`` of the box. At every
    :meth:`update`, a group whose mean goal reward over the interactions observed since the last
    update exceeds ``reward_threshold[k] · max_goal_reward[k]`` widens by ``step`` (capped at
    1). legged_gym does the same for its velocity command ranges with a threshold of 0.8 of the
    tracking reward's maximum, judged at episode ends; here it is judged per group, over closed
    interactions (crashed and censored ones included, with the reward they collected). The
    paper widens the base's and the arm's goals independently "above some threshold"; a group
    whose competent policy earns less of its maximum (a sharp reward kernel) gets its own.

    Only goals drawn from the current ranges are judged: after a widening, an interaction whose
    goal was drawn before it (a window of T = 10 s spans about 20 PPO iterations) says how the
    policy tracks the narrower range, and judging by it would widen again and again on stale
    evidence, to the full box before the robot walks. With ``fresh_only=False`` (task v1's
    rule) every closed interaction counts.

    Args:
        space: The goal space.
        state_dim: Size of ``s_t`` (unused by this sampler beyond input checks).
        device: Torch device.
        seed: Seed of the sampler's generator.
        initial_fraction: Starting range fraction of every group, in ``(0, 1]``.
        step: Fraction added to a group's range when it passes the threshold, in ``(0, 1]``.
        reward_threshold: Fraction of the maximum goal reward a group must exceed, in ``[0, 1]``:
            one for all groups, one per group in order, or ``{group: fraction}`` naming each.
        max_goal_reward: Maximum of the mean per-step goal reward per group (the task's tracking
            reward scale; one float for all groups or one per group).
        min_interactions: Fewest interactions since the last update needed to judge a group.
        fresh_only: Judge only interactions whose goal was drawn since the last widening.

    """

    name = "cl"

    def __init__(
        self,
        space: GoalSpace,
        state_dim: int,
        *,
        device: torch.device | str = "cpu",
        seed: int = 0,
        initial_fraction: float = 0.2,
        step: float = 0.1,
        reward_threshold: float | Sequence[float] | Mapping[str, float] = 0.8,
        max_goal_reward: float | Sequence[float] = 1.0,
        min_interactions: int = 16,
        fresh_only: bool = True,
    ) -> None:
        super().__init__(space, state_dim, device=device, seed=seed)
        require(is_real(initial_fraction) and 0.0 < initial_fraction <= 1.0,
                f"initial_fraction={initial_fraction!r} must be in (0, 1]")
        require(is_real(step) and 0.0 < step <= 1.0, f"step={step!r} must be in (0, 1]")
        require(is_int(min_interactions) and min_interactions >= 1,
                f"min_interactions={min_interactions!r} must be an int >= 1")
        try:
            values = torch.as_tensor(max_goal_reward, dtype=torch.float64).flatten().tolist()
        except (TypeError, ValueError, RuntimeError):
            values = []
        maxima = values * space.n_groups if len(values) == 1 else values
        require(len(maxima) == space.n_groups and all(is_real(m) and m > 0 for m in maxima),
                f"max_goal_reward={max_goal_reward!r} must be positive, one value or one per "
                f"group {list(space.group_names)}")
        self.step = float(step)
        self.reward_threshold = self._per_group(reward_threshold, space)
        self.min_interactions = int(min_interactions)
        self.max_goal_reward = torch.tensor(maxima, device=self.device)
        self.fractions = torch.full((space.n_groups,), float(initial_fraction),
                                    device=self.device)
        # Column k of this (G,) index says which group dimension k belongs to.
        self._dim_group = torch.empty(space.dim, dtype=torch.long, device=self.device)
        for k, idx in enumerate(space.groups.values()):
            self._dim_group[idx] = k
        self._reward_sum = torch.zeros(space.n_groups, device=self.device)
        self._reward_count = 0
        require(isinstance(fresh_only, bool), f"fresh_only={fresh_only!r} must be a bool")
        self.fresh_only = fresh_only
        self._drawn: Tensor | None = None
        """Goals drawn since the last widening (None: no widening yet, every goal is fresh)."""

    def _per_group(self, threshold: Any, space: GoalSpace) -> Tensor:
        """``reward_threshold`` as a ``(n_groups,)`` tensor, refusing what does not fit."""
        names = list(space.group_names)
        if isinstance(threshold, Mapping):
            unknown = sorted(set(threshold) - set(names))
            missing = [g for g in names if g not in threshold]
            require(not unknown and not missing,
                    f"reward_threshold={dict(threshold)!r} must name each group {names} once"
                    + (f" (unknown: {unknown})" if unknown else "")
                    + (f" (missing: {missing})" if missing else ""))
            values = [threshold[g] for g in names]
        elif isinstance(threshold, Sequence) and not isinstance(threshold, str):
            values = list(threshold)
        else:
            values = [threshold] * len(names)
        require(len(values) == len(names)
                and all(is_real(v) and 0.0 <= v <= 1.0 for v in values),
                f"reward_threshold={threshold!r} must be in [0, 1], one value or one per group "
                f"{names}")
        return torch.tensor([float(v) for v in values], device=self.device)

    MAX_DRAWN = 1 << 16
    """Most goals kept to recognise fresh ones (the oldest are dropped beyond it)."""

    def sample_with_scores(self, states: Tensor, goals: Tensor) -> tuple[Tensor, Tensor | None]:
        """Uniform goals within the current ranges, remembered to tell fresh interactions."""
        chosen, scores = super().sample_with_scores(states, goals)
        if self._drawn is not None:
            self._drawn = torch.cat([self._drawn, chosen])[-self.MAX_DRAWN:]
        return chosen, scores

    def _fresh(self, next_goals: Tensor) -> Tensor:
        """``(B,)`` bool: which goals were drawn since the last widening."""
        if self._drawn is None:
            return torch.ones(next_goals.shape[0], dtype=torch.bool, device=self.device)
        fresh = torch.zeros(next_goals.shape[0], dtype=torch.bool, device=self.device)
        for start in range(0, self._drawn.shape[0], 4096):  # bounded memory per comparison
            block = self._drawn[start:start + 4096]
            fresh |= (next_goals[:, None, :] == block[None]).all(dim=2).any(dim=1)
        return fresh

    @property
    def ranges(self) -> dict[str, tuple[list[float], list[float]]]:
        """Current ``(low, high)`` per group, in goal units."""
        lo, hi = self._box()
        return {g: (lo[idx].tolist(), hi[idx].tolist()) for g, idx in self.space.groups.items()}

    def _box(self) -> tuple[Tensor, Tensor]:
        frac = self.fractions[self._dim_group]
        centre = self.space.centre.to(self.device)
        half = (self.space.high - self.space.low).to(self.device) / 2 * frac
        return centre - half, centre + half

    def _sample(self, states: Tensor, goals: Tensor) -> tuple[Tensor, None]:
        lo, hi = self._box()
        u = torch.rand((states.shape[0], self.space.dim), generator=self.generator,
                       device=self.device)
        return lo + u * (hi - lo), None

    def _observe(self, batch: Interactions) -> None:
        reward = batch.goal_reward
        if self.fresh_only:
            reward = reward[self._fresh(batch.next_goals)]
        self._reward_sum += reward.sum(dim=0)
        self._reward_count += reward.shape[0]

    def _update(self) -> dict[str, float]:
        stats: dict[str, float] = {}
        judged = self._reward_count >= self.min_interactions
        mean = self._reward_sum / max(self._reward_count, 1)
        if judged:
            passed = mean > self.reward_threshold * self.max_goal_reward
            widened = (self.fractions + self.step).clamp(max=1.0)
            if self.fresh_only and bool((passed & (widened > self.fractions)).any()):
                self._drawn = torch.zeros((0, self.space.dim), device=self.device)
            self.fractions = torch.where(passed, widened, self.fractions)
            if bool((self.fractions >= 1.0).all()):
                self._drawn = None  # the full box: nothing left to judge
        for k, g in enumerate(self.space.group_names):
            stats[f"range/{g}"] = float(self.fractions[k])
            if judged:
                stats[f"goal_reward/{g}"] = float(mean[k])
        self._reward_sum.zero_()
        self._reward_count = 0
        return stats

    def statistic_names(self) -> tuple[str, ...]:
        """The base statistics plus ``range/<group>`` and ``goal_reward/<group>``."""
        return (*super().statistic_names(),
                *(f"{key}/{g}" for key in ("range", "goal_reward")
                  for g in self.space.group_names))

    def _extra_state(self) -> dict[str, Any]:
        return {"fractions": self.fractions.clone(), "reward_sum": self._reward_sum.clone(),
                "reward_count": self._reward_count,
                "drawn": None if self._drawn is None else self._drawn.clone()}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        self.fractions = state["fractions"].to(self.device).clone()
        self._reward_sum = state["reward_sum"].to(self.device).clone()
        self._reward_count = int(state["reward_count"])
        drawn = state.get("drawn")  # absent in checkpoints of v1's rule
        self._drawn = None if drawn is None else drawn.to(self.device).clone()
