"""The ``uniform`` baseline: next goals drawn from U(G)."""

from __future__ import annotations

from torch import Tensor

from deimos.goals.samplers.base import GoalSampler

__all__ = ["UniformSampler"]


class UniformSampler(GoalSampler):
    """Draws every next goal uniformly from the goal space, ignoring state and history.

    This is also the evaluation distribution of the paper's protocol.
    """

    name = "uniform"

    def _sample(self, states: Tensor, goals: Tensor) -> tuple[Tensor, None]:
        return self.space.sample_uniform(states.shape[0], generator=self.generator,
                                         device=self.device), None
