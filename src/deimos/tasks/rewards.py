"""Reward terms with legged_gym's formulas, as pure functions of batched tensors.

Each returns the *unscaled* per-env term ``(E,)``; the env multiplies it by ``scale · dt``.
``tracking_lin_vel_arm`` is the paper's arm term: ``exp(-||p_target - p_ee||² / σ_ee)`` with
both positions in the trunk frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = ["RewardInputs", "compute_terms", "quat_rotate_inverse"]


def quat_rotate_inverse(q: Tensor, v: Tensor) -> Tensor:
    """Rotate world vectors ``v (E, 3)`` into the frames of unit quaternions ``q (E, 4)``.

    Quaternions are (w, x, y, z), MuJoCo's order; the result is ``R(q)^T v``.
    """
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * torch.linalg.cross(u, v, dim=1)
    return v - w * t + torch.linalg.cross(u, t, dim=1)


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


def compute_terms(x: RewardInputs, dt: float, tracking_sigma: float,
                  ee_tracking_sigma: float, base_height_target: float,
                  terms: tuple[str, ...]) -> dict[str, Tensor]:
    """The unscaled reward terms named in ``terms``."""
    out: dict[str, Tensor] = {}
    cmd = x.commands
    moving = torch.linalg.norm(cmd[:, :2], dim=1) > 0.1
    for name in terms:
        if name == "tracking_lin_vel":
            err = (cmd[:, :2] - x.base_lin_vel[:, :2]).square().sum(dim=1)
            out[name] = torch.exp(-err / tracking_sigma)
        elif name == "tracking_ang_vel":
            out[name] = torch.exp(-(cmd[:, 2] - x.base_ang_vel[:, 2]).square() / tracking_sigma)
        elif name == "tracking_lin_vel_arm":
            if x.ee_pos is None:
                out[name] = torch.zeros_like(cmd[:, 0])
            else:
                err = (cmd[:, 3:6] - x.ee_pos).square().sum(dim=1)
                out[name] = torch.exp(-err / ee_tracking_sigma)
        elif name == "lin_vel_z":
            out[name] = x.base_lin_vel[:, 2].square()
        elif name == "ang_vel_xy":
            out[name] = x.base_ang_vel[:, :2].square().sum(dim=1)
        elif name == "orientation":
            out[name] = x.projected_gravity[:, :2].square().sum(dim=1)
        elif name == "base_height":
            out[name] = (x.base_height - base_height_target).square()
        elif name == "torques":
            out[name] = x.torques.square().sum(dim=1)
        elif name == "dof_vel":
            out[name] = x.dof_vel.square().sum(dim=1)
        elif name == "dof_acc":
            out[name] = ((x.last_dof_vel - x.dof_vel) / dt).square().sum(dim=1)
        elif name == "action_rate":
            out[name] = (x.last_actions - x.actions).square().sum(dim=1)
        elif name == "collision":
            out[name] = x.penalised_contacts.float().sum(dim=1)
        elif name == "termination":
            out[name] = x.terminated.float()
        elif name == "dof_pos_limits":
            lo, hi = x.dof_pos_soft_limits[:, 0], x.dof_pos_soft_limits[:, 1]
            below = -(x.dof_pos - lo).clamp(max=0.0)
            above = (x.dof_pos - hi).clamp(min=0.0)
            out[name] = (below + above).sum(dim=1)
        elif name == "feet_air_time":
            air = ((x.feet_air_time - 0.5) * x.first_contact.float()).sum(dim=1)
            out[name] = air * moving.float()
        elif name == "stand_still":
            dev = (x.dof_pos - x.default_dof_pos).abs().sum(dim=1)
            out[name] = dev * (~moving).float()
        elif name == "feet_stumble":
            # Needs horizontal foot contact forces, which the contact sensors do not report;
            # its paper scale is 0.
            out[name] = torch.zeros_like(cmd[:, 0])
        else:
            raise ValueError(f"unknown reward term {name!r}")
    return out
