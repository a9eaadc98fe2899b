"""Reward terms with legged_gym's formulas, as pure functions of batched tensors.

Each returns the *unscaled* per-env term ``(E,)``; the env multiplies it by ``scale · dt``.
``tracking_lin_vel_arm`` is the paper's arm term: ``exp(-||p_target - p_ee||² / σ_ee)`` with
both positions in the trunk frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import torch
from torch import Tensor

from deimos.tasks.goal_terms import GOAL_TERMS
from deimos.tasks.quaternion import quat_rotate_inverse  # re-exported: it was defined here

__all__ = ["REWARD_TERMS", "RewardInputs", "RewardLedger", "RewardParams", "RewardTerm",
           "compute_terms", "quat_rotate_inverse", "reward_scale_problems", "unknown_terms"]


@dataclass
class RewardInputs:
    """What the reward terms read, all batched over envs."""

    base_lin_vel: Tensor
    """(E, 3) base-frame linear velocity."""
    base_ang_vel: Tensor
    """(E, 3) base-frame angular velocity."""
    projected_gravity: Tensor
    """(E, 3) gravity direction in the base frame."""
    base_height: Tensor
    """(E,) trunk height above the ground below it."""
    commands: Tensor
    """(E, 3 or 6) physical commands: vx, vy, yaw rate [, ee x, y, z]."""
    ee_pos: Tensor | None
    """(E, 3) end-effector position in the trunk frame (quad-arm) or None."""
    dof_pos: Tensor
    dof_vel: Tensor
    last_dof_vel: Tensor
    default_dof_pos: Tensor
    """(J,)."""
    dof_pos_soft_limits: Tensor
    """(J, 2) soft lower/upper limits."""
    torques: Tensor
    actions: Tensor
    last_actions: Tensor
    penalised_contacts: Tensor
    """(E, P) bool: terrain contact of each penalised body (thighs, calves)."""
    foot_contact: Tensor
    """(E, 4) bool: feet touching the terrain this step."""
    first_contact: Tensor
    """(E, 4) bool: feet touching down this step after being in the air."""
    feet_air_time: Tensor
    """(E, 4) seconds in the air before this step's touch-down."""
    terminated: Tensor
    """(E,) bool: crashed this step (not time-outs)."""


@dataclass(frozen=True)
class RewardParams:
    """The constants the reward terms read (from :class:`~deimos.tasks.config.EnvConfig`)."""

    dt: float
    """Seconds per control step (``dof_acc`` differentiates with it)."""
    tracking_sigma: float
    ee_tracking_sigma: float
    base_height_target: float
    feet_air_time_threshold: float = 0.5
    """Swing time (s) above which ``feet_air_time`` pays; shorter swings cost."""


RewardTerm = Callable[[RewardInputs, RewardParams], Tensor]


def _moving(x: RewardInputs) -> Tensor:
    return torch.linalg.norm(x.commands[:, :2], dim=1) > 0.1


def _tracking_lin_vel(x: RewardInputs, p: RewardParams) -> Tensor:
    err = (x.commands[:, :2] - x.base_lin_vel[:, :2]).square().sum(dim=1)
    return torch.exp(-err / p.tracking_sigma)


def _tracking_ang_vel(x: RewardInputs, p: RewardParams) -> Tensor:
    return torch.exp(-(x.commands[:, 2] - x.base_ang_vel[:, 2]).square() / p.tracking_sigma)


def _tracking_lin_vel_arm(x: RewardInputs, p: RewardParams) -> Tensor:
    if x.ee_pos is None:
        return torch.zeros_like(x.commands[:, 0])
    err = (x.commands[:, 3:6] - x.ee_pos).square().sum(dim=1)
    return torch.exp(-err / p.ee_tracking_sigma)


def _dof_pos_limits(x: RewardInputs, p: RewardParams) -> Tensor:
    lo, hi = x.dof_pos_soft_limits[:, 0], x.dof_pos_soft_limits[:, 1]
    below = -(x.dof_pos - lo).clamp(max=0.0)
    above = (x.dof_pos - hi).clamp(min=0.0)
    return (below + above).sum(dim=1)


def _feet_air_time(x: RewardInputs, p: RewardParams) -> Tensor:
    air = ((x.feet_air_time - p.feet_air_time_threshold) * x.first_contact.float()).sum(dim=1)
    return air * _moving(x).float()


def _stand_still(x: RewardInputs, p: RewardParams) -> Tensor:
    return (x.dof_pos - x.default_dof_pos).abs().sum(dim=1) * (~_moving(x)).float()


REWARD_TERMS: dict[str, RewardTerm] = {
    "action_rate": lambda x, p: (x.last_actions - x.actions).square().sum(dim=1),
    "ang_vel_xy": lambda x, p: x.base_ang_vel[:, :2].square().sum(dim=1),
    "base_height": lambda x, p: (x.base_height - p.base_height_target).square(),
    "collision": lambda x, p: x.penalised_contacts.float().sum(dim=1),
    "dof_acc": lambda x, p: ((x.last_dof_vel - x.dof_vel) / p.dt).square().sum(dim=1),
    "dof_vel": lambda x, p: x.dof_vel.square().sum(dim=1),
    "feet_air_time": _feet_air_time,
    # Needs horizontal foot contact forces, which the contact sensors do not report; its
    # paper scale is 0.
    "feet_stumble": lambda x, p: torch.zeros_like(x.commands[:, 0]),
    "lin_vel_z": lambda x, p: x.base_lin_vel[:, 2].square(),
    "orientation": lambda x, p: x.projected_gravity[:, :2].square().sum(dim=1),
    "stand_still": _stand_still,
    "termination": lambda x, p: x.terminated.float(),
    "torques": lambda x, p: x.torques.square().sum(dim=1),
    "dof_pos_limits": _dof_pos_limits,
    "tracking_ang_vel": _tracking_ang_vel,
    "tracking_lin_vel": _tracking_lin_vel,
    "tracking_lin_vel_arm": _tracking_lin_vel_arm,
}
"""Every reward term, ``name -> term(inputs, params) -> (E,)`` unscaled: the only list of terms."""


def unknown_terms(names: Iterable[str]) -> list[str]:
    """The names among ``names`` that are no reward term, sorted."""
    return sorted(set(names) - set(REWARD_TERMS))


def compute_terms(x: RewardInputs, params: RewardParams,
                  terms: tuple[str, ...]) -> dict[str, Tensor]:
    """The unscaled reward terms named in ``terms``, in that order."""
    bad = unknown_terms(terms)
    if bad:
        raise ValueError(f"unknown reward terms {bad} (known: {', '.join(sorted(REWARD_TERMS))})")
    return {name: REWARD_TERMS[name](x, params) for name in terms}


class RewardLedger:
    """An env's reward bookkeeping: which terms it computes, their weights, the episode sums.

    Terms with a non-zero scale are computed, and the goal terms of the task's goal groups even
    at scale 0 (the director and the evaluation read them). Each term is weighted
    ``scale · dt``.

    Attributes:
        terms: The computed terms, in summation order.
        weights: ``term -> scale · dt``.
        episode_sums: ``term -> (E,)`` weighted sum over the current episode.
        groups: The goal groups, in the goal space's order.

    """

    def __init__(self, scales: dict[str, float], groups: tuple[str, ...], dt: float,
                 num_envs: int, device: torch.device) -> None:
        problems = reward_scale_problems(scales)
        if problems:
            raise ValueError("; ".join(problems))
        terms = tuple(t for t, s in scales.items() if s != 0.0)
        for group, goal_terms in GOAL_TERMS.items():
            if group in groups:
                terms += tuple(t for t in goal_terms if t not in terms)
        self.terms, self.groups = terms, groups
        self.weights = {t: scales.get(t, 0.0) * dt for t in terms}
        self.episode_sums = {t: torch.zeros(num_envs, device=device) for t in terms}

    def step(self, x: RewardInputs, params: RewardParams,
             only_positive: bool) -> tuple[Tensor, Tensor]:
        """``(reward (E,), goal_reward (E, n_groups))`` of one control step; adds to the sums.

        ``only_positive`` clips the total at 0 (legged_gym's ``only_positive_rewards``); the
        goal reward is each group's weighted goal terms.
        """
        values = compute_terms(x, params, self.terms)
        reward = torch.zeros(x.commands.shape[0], device=x.commands.device)
        for name, value in values.items():
            weighted = value * self.weights[name]
            reward += weighted
            self.episode_sums[name] += weighted
        if only_positive:
            reward = reward.clamp(min=0.0)
        goal_reward = torch.stack(
            [sum(values[t] * self.weights[t] for t in GOAL_TERMS[g]) for g in self.groups],
            dim=1)
        return reward, goal_reward

    def max_goal_reward(self) -> list[float]:
        """The largest per-step goal reward of each group (perfect tracking)."""
        return [sum(self.weights[t] for t in GOAL_TERMS[g]) for g in self.groups]

    def reset(self, ids: Tensor) -> None:
        """Zero the episode sums of envs ``ids``."""
        for s in self.episode_sums.values():
            s[ids] = 0.0

    def episode_means(self, ids: Tensor, episode_length_s: float) -> dict[str, float]:
        """legged_gym's ``Episode_Reward/<term>``: mean sum over ``ids`` per episode second."""
        return {f"Episode_Reward/{t}": float(s[ids].mean()) / episode_length_s
                for t, s in self.episode_sums.items()}


def reward_scale_problems(scales: dict[str, object]) -> list[str]:
    """What is wrong with a ``term -> scale`` mapping: unknown terms, non-finite numbers."""
    problems = []
    bad_names = unknown_terms(scales)
    if bad_names:
        problems.append(f"reward_scales has unknown terms {bad_names} (known: "
                        f"{', '.join(sorted(REWARD_TERMS))})")
    bad = sorted(t for t, v in scales.items() if t in REWARD_TERMS and (
        isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)))
    if bad:
        problems.append("reward_scales must be finite numbers, got "
                        + ", ".join(f"{t}={scales[t]!r}" for t in bad))
    return problems
