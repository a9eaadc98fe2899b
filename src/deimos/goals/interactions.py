"""Batches of closed interactions ⟨s_t, g_t, g_{t+1}⟩ with their outcomes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import torch
from torch import Tensor

__all__ = ["Interactions"]


@dataclass(frozen=True)
class Interactions:
    """A batch of ``B`` closed interactions.

    An interaction opens when a goal changes from ``g_t`` to ``g_{t+1}`` in state ``s_t`` and
    closes ``T`` control steps later (survived, label 0), at a crash within those ``T`` steps
    (label 1), or at a time-out before ``T`` elapsed (censored: its label is unknown, so it is not
    training data for the fear network).

    Attributes:
        states: ``(B, S)`` float, the state ``s_t`` the director saw at the goal change.
        goals: ``(B, G)`` float, the goal ``g_t`` before the change.
        next_goals: ``(B, G)`` float, the goal ``g_{t+1}`` chosen at the change.
        crashed: ``(B,)`` bool, the robot crashed within ``T`` steps of the change.
        censored: ``(B,)`` bool, the window was cut by a time-out before ``T`` elapsed.
        goal_reward: ``(B, n_groups)`` float, mean goal-matching reward per group over the window.

    """

    states: Tensor
    goals: Tensor
    next_goals: Tensor
    crashed: Tensor
    censored: Tensor
    goal_reward: Tensor

    def __post_init__(self) -> None:
        for f in fields(self):
            if not isinstance(getattr(self, f.name), Tensor):
                raise ValueError(f"Interactions.{f.name} must be a torch.Tensor")
        b = self.states.shape[0] if self.states.ndim >= 1 else -1
        expected_ndim = {"states": 2, "goals": 2, "next_goals": 2, "crashed": 1, "censored": 1,
                         "goal_reward": 2}
        for name, nd in expected_ndim.items():
            t: Tensor = getattr(self, name)
            if t.ndim != nd or t.shape[0] != b:
                raise ValueError(
                    f"Interactions.{name} has shape {tuple(t.shape)}; expected {nd}-D with "
                    f"{b} rows (the batch size of states)"
                )
        if self.goals.shape != self.next_goals.shape:
            raise ValueError(
                f"Interactions.goals {tuple(self.goals.shape)} and next_goals "
                f"{tuple(self.next_goals.shape)} must have the same shape"
            )
        for name in ("crashed", "censored"):
            if getattr(self, name).dtype != torch.bool:
                raise ValueError(f"Interactions.{name} must be a bool tensor")
        if bool((self.crashed & self.censored).any()):
            rows = (self.crashed & self.censored).nonzero().flatten().tolist()
            raise ValueError(f"Interactions rows {rows[:20]} are both crashed and censored")

    # ------------------------------------------------------------------ sizes
    def __len__(self) -> int:
        return int(self.states.shape[0])

    @property
    def state_dim(self) -> int:
        """``S``."""
        return int(self.states.shape[1])

    @property
    def goal_dim(self) -> int:
        """``G``."""
        return int(self.goals.shape[1])

    @property
    def n_groups(self) -> int:
        """Number of goal groups (columns of ``goal_reward``)."""
        return int(self.goal_reward.shape[1])

    @property
    def labelled(self) -> Tensor:
        """``(B,)`` bool, the interactions with a known label (not censored)."""
        return ~self.censored

    @property
    def labels(self) -> Tensor:
        """``(B,)`` float, 1.0 where crashed (meaningful for labelled rows only)."""
        return self.crashed.float()

    # ------------------------------------------------------------------ construction
    @classmethod
    def empty(cls, state_dim: int, goal_dim: int, n_groups: int,
              device: torch.device | str = "cpu") -> Interactions:
        """A batch with no rows."""
        z = torch.zeros
        return cls(
            states=z((0, state_dim), device=device),
            goals=z((0, goal_dim), device=device),
            next_goals=z((0, goal_dim), device=device),
            crashed=z(0, dtype=torch.bool, device=device),
            censored=z(0, dtype=torch.bool, device=device),
            goal_reward=z((0, n_groups), device=device),
        )

    @classmethod
    def cat(cls, batches: Sequence[Interactions]) -> Interactions:
        """Concatenate batches row-wise (at least one batch)."""
        if not batches:
            raise ValueError("Interactions.cat needs at least one batch")
        if len(batches) == 1:
            return batches[0]
        return cls(**{f.name: torch.cat([getattr(b, f.name) for b in batches])
                      for f in fields(cls)})

    def select(self, index: Tensor | slice) -> Interactions:
        """Rows picked by a bool mask, an index tensor or a slice."""
        return Interactions(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def to(self, device: torch.device | str) -> Interactions:
        """A copy on ``device`` whose floating fields are float32 (the samplers' dtype)."""
        def move(t: Tensor) -> Tensor:
            return t.to(device, torch.float32) if t.is_floating_point() else t.to(device)
        return Interactions(**{f.name: move(getattr(self, f.name)) for f in fields(self)})

    def detach_clone(self) -> Interactions:
        """A copy that owns its memory, safe to keep after rollout/inference tensors change."""
        return Interactions(**{f.name: getattr(self, f.name).detach().clone()
                               for f in fields(self)})

    def as_dict(self) -> dict[str, Tensor]:
        """Field name -> tensor, for ``state_dict`` storage."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
