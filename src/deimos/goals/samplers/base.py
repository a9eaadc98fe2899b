"""The interface every goal sampler implements, and the checks they share."""

from __future__ import annotations

import copy
import math
import numbers
import warnings
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import torch
from torch import Tensor

from deimos.goals.checks import nonfinite_rows
from deimos.goals.interactions import Interactions
from deimos.goals.space import GoalSpace

__all__ = ["GoalSampler", "check_states", "is_int", "is_real", "require"]


def is_int(value: object) -> bool:
    """True for a Python int that is not a bool (``True`` is no valid count)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_real(value: object) -> bool:
    """True for a finite real number that is not a bool."""
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(float(value)))


def require(ok: bool, message: str) -> None:
    """Raise ``ValueError(message)`` unless ``ok``: the hyper-parameter and input check."""
    if not ok:
        raise ValueError(message)


def check_states(states: Tensor, state_dim: int, what: str = "states",
                 rows: int | None = None) -> Tensor:
    """Validate a ``(B, S)`` state batch; a NaN/inf names the offending env ids (rows).

    Returns the states as a floating tensor.
    """
    if not isinstance(states, Tensor):
        raise ValueError(f"{what} must be a torch.Tensor, got {type(states).__name__}")
    if states.ndim != 2 or states.shape[1] != state_dim:
        raise ValueError(f"{what} has shape {tuple(states.shape)}; expected (B, {state_dim})")
    if rows is not None and states.shape[0] != rows:
        raise ValueError(f"{what} has {states.shape[0]} rows; expected {rows}")
    states = states.float()  # networks and buffers are float32; float64 input is converted
    bad = nonfinite_rows(states)
    if bad:
        raise ValueError(
            f"{what} contains NaN/inf for env ids {bad[:50]}{' ...' if len(bad) > 50 else ''} "
            "(a blown-up simulation?)"
        )
    return states


_VARIABLE_LENGTH = ("buffer.", "pending.")
"""State entries whose first dimension is a count of stored rows, free to differ."""


_OPTIONAL_KEYS = frozenset({"space", "drawn", "updates"})
"""State keys that older states lack (the goal space's bounds, cl's fresh goals, the learned
samplers' update count, absent from 813c5b8's checkpoints); every other key of a sampler's
:meth:`~GoalSampler.state_dict` must be there to load it."""


def _shape_mismatches(saved: Any, current: Any, path: str = "") -> list[str]:
    """Where tensors of ``saved`` and ``current`` (nested dicts) differ in shape."""
    if isinstance(saved, dict) and isinstance(current, dict):
        return [m for k in saved.keys() & current.keys()
                for m in _shape_mismatches(saved[k], current[k], f"{path}{k}.")]
    if not (isinstance(saved, Tensor) and isinstance(current, Tensor)) or path == "generator.":
        return []
    a, b = tuple(saved.shape), tuple(current.shape)
    if path.startswith(_VARIABLE_LENGTH):
        a, b = a[1:], b[1:]
    return [] if a == b else [f"{path[:-1]} is {tuple(saved.shape)} in the state, "
                              f"{tuple(current.shape)} here"]


class GoalSampler(ABC):
    """Chooses the next goal ``g_{t+1}`` for envs whose goal changes.

    Subclasses implement :meth:`_sample`; learned ones also override :meth:`update`,
    :meth:`scores` and the state-dict hooks. All randomness comes from ``self.generator``
    (seeded by ``seed``), so a seed fixes the goals a sampler draws.

    Args:
        space: The goal space; every returned goal lies inside it.
        state_dim: Size ``S`` of the state vector ``s_t`` the director hands over.
        device: Torch device of inputs, outputs and networks.
        seed: Seed of the sampler's private random generator.

    """

    name: ClassVar[str] = ""
    """Registry name, e.g. ``"uniform"``."""
    learned: ClassVar[bool] = False
    """Whether :meth:`scores` is available (the sampler learns a score over interactions)."""

    def __init__(self, space: GoalSpace, state_dim: int, *, device: torch.device | str = "cpu",
                 seed: int = 0) -> None:
        require(isinstance(space, GoalSpace), f"space must be a GoalSpace, got {type(space)}")
        require(is_int(state_dim) and state_dim >= 1,
                f"state_dim={state_dim!r} must be a positive int")
        require(is_int(seed) and seed >= 0, f"seed={seed!r} must be a non-negative int")
        self.space = space
        self.state_dim = int(state_dim)
        self.device = torch.device(device)
        self.seed = int(seed)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(self.seed)
        self._observed = 0
        self._observed_crashed = 0
        self._observed_labelled = 0

    # ------------------------------------------------------------------ sampling
    def sample(self, states: Tensor, goals: Tensor) -> Tensor:
        """Next goals ``(B, G)`` for envs in ``states (B, S)`` now pursuing ``goals (B, G)``."""
        return self.sample_with_scores(states, goals)[0]

    def sample_with_scores(self, states: Tensor, goals: Tensor) -> tuple[Tensor, Tensor | None]:
        """Like :meth:`sample`, also returning the score of each chosen goal (or ``None``).

        The score is the fear (deimos variants) or novelty (rnd) of the chosen goal once the
        sampler is warm; ``None`` while it samples without a score.
        """
        states, goals = self._check_inputs(states, goals)
        if states.shape[0] == 0:
            return torch.zeros((0, self.space.dim), device=self.device), None
        chosen, scores = self._sample(states, goals)
        low, high = self.space._bounds(chosen)
        return torch.clamp(chosen, low, high), scores

    @abstractmethod
    def _sample(self, states: Tensor, goals: Tensor) -> tuple[Tensor, Tensor | None]:
        """Choose next goals for validated inputs; return ``(goals (B, G), scores (B,) | None)``."""

    def scores(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        """Score candidate next goals ``(B, N, G)`` -> ``(B, N)``; learned samplers only."""
        raise NotImplementedError(f"sampler {self.name!r} does not score goals")

    def _check_inputs(self, states: Tensor, goals: Tensor) -> tuple[Tensor, Tensor]:
        states = check_states(states, self.state_dim)
        goals = self.space.check(goals, "goals", batch_shape=(states.shape[0],))
        # The current goal g_t is part of an interaction: one outside the box is no goal
        # this sampler could have chosen, and the fear network never saw its like.
        self.space.check_inside(goals, "current goals")
        return states.to(self.device), goals.to(self.device)

    # ------------------------------------------------------------------ learning
    def observe(self, batch: Interactions) -> None:
        """Record interactions that closed; learning from them waits for :meth:`update`."""
        if not isinstance(batch, Interactions):
            raise ValueError(f"observe() needs an Interactions batch, got {type(batch).__name__}")
        require(batch.state_dim == self.state_dim and batch.goal_dim == self.space.dim,
                f"observe(): batch has S={batch.state_dim}, G={batch.goal_dim}; this sampler "
                f"expects S={self.state_dim}, G={self.space.dim}")
        require(batch.n_groups == self.space.n_groups,
                f"observe(): goal_reward has {batch.n_groups} columns; the space has "
                f"{self.space.n_groups} groups {list(self.space.group_names)}")
        if len(batch) == 0:
            return
        check_states(batch.states, self.state_dim, "observe(): batch.states")
        self.space.check(batch.goals, "observe(): batch.goals")
        self.space.check(batch.next_goals, "observe(): batch.next_goals")
        bad = nonfinite_rows(batch.goal_reward)
        require(not bad, f"observe(): batch.goal_reward is NaN/inf in rows {bad[:20]}")
        self._observed += len(batch)
        self._observed_labelled += int(batch.labelled.sum())
        self._observed_crashed += int(batch.crashed.sum())
        self._observe(batch.to(self.device).detach_clone())

    def _observe(self, batch: Interactions) -> None:
        """Hook for subclasses that keep observed data (validated, on ``self.device``)."""

    def update(self) -> dict[str, float]:
        """Learn from what was observed since the last call; return statistics to log.

        Called once per PPO iteration. The base statistics are ``observed`` (interactions since
        the last update), ``crash_fraction`` (crashed among the labelled ones) and ``warm``
        (1.0 once the sampler's choice depends on what it learned).
        """
        stats = {
            "observed": float(self._observed),
            "crash_fraction": (self._observed_crashed / self._observed_labelled
                               if self._observed_labelled else 0.0),
        }
        self._observed = self._observed_crashed = self._observed_labelled = 0
        stats.update(self._update())
        stats.setdefault("warm", 1.0)
        return stats

    def _update(self) -> dict[str, float]:
        """Subclass learning step; returns extra statistics."""
        return {}

    def statistic_names(self) -> tuple[str, ...]:
        """Every key :meth:`update` can return, so that logs can have a fixed set of columns."""
        return ("observed", "crash_fraction", "warm")

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: RNG, counters and subclass state.

        The result is a deep copy: it does not change as the sampler goes on learning.
        """
        return copy.deepcopy({
            "name": self.name,
            "space": {"low": self.space.low.tolist(), "high": self.space.high.tolist()},
            "generator": self.generator.get_state(),
            "counters": [self._observed, self._observed_crashed, self._observed_labelled],
            **self._extra_state(),
        })

    def check_state_dict(self, state: dict[str, Any]) -> None:
        """Raise ``ValueError`` unless ``state`` fits this sampler: its name and every shape.

        Called by :meth:`load_state_dict` before it changes anything, so a refused state leaves
        the sampler as it was.
        """
        require(isinstance(state, dict) and state.get("name") == self.name,
                f"state_dict is for sampler "
                f"{state.get('name') if isinstance(state, dict) else state!r}, not {self.name!r}")
        current = self.state_dict()
        missing = [k for k in current if k not in state and k not in _OPTIONAL_KEYS]
        require(not missing, f"state_dict for sampler {self.name!r} lacks {', '.join(missing)} "
                "(it is not a whole sampler state)")
        problems = _shape_mismatches(state, current)
        require(not problems, f"state_dict does not fit this {self.name!r} sampler "
                f"(G={self.space.dim}, S={self.state_dim}, groups "
                f"{list(self.space.group_names)}): " + "; ".join(problems[:6]))
        saved_space = state.get("space")  # absent in states written before it was stored
        require(saved_space is None or saved_space == current["space"],
                f"state_dict comes from a goal space with bounds {saved_space}; this sampler's "
                f"are {current['space']}: its scores and ranges would mean other goals")

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (from a sampler of the same name)."""
        self.check_state_dict(state)
        state = copy.deepcopy(state)  # the sampler must not share tensors with the caller's dict
        saved = state["generator"].cpu()
        if saved.numel() == self.generator.get_state().numel():
            self.generator.set_state(saved)
        else:  # saved on another device type: the exact stream cannot continue here
            warnings.warn(f"sampler {self.name!r}: state_dict's RNG state comes from another "
                          f"device type than {self.device}; re-seeding the generator from "
                          f"seed={self.seed}", RuntimeWarning, stacklevel=2)
            self.generator.manual_seed(self.seed + 1)
        self._observed, self._observed_crashed, self._observed_labelled = (
            int(v) for v in state["counters"])
        self._load_extra_state(state)

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        """Restore subclass state."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, G={self.space.dim}, S={self.state_dim})"
