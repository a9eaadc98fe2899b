"""Quaternion math on MuJoCo's (w, x, y, z) unit quaternions: frames and headings.

A leaf module (torch only): the simulation, the rewards and the viewer share it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

__all__ = ["quat_rotate_inverse", "quat_yaw"]


def quat_rotate_inverse(q: Tensor, v: Tensor) -> Tensor:
    """Rotate world vectors ``v (E, 3)`` into the frames of unit quaternions ``q (E, 4)``.

    Quaternions are (w, x, y, z), MuJoCo's order; the result is ``R(q)^T v``.
    """
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * torch.linalg.cross(u, v, dim=1)
    return v - w * t + torch.linalg.cross(u, t, dim=1)


def quat_yaw(quat: Sequence[float]) -> float:
    """The heading (rad, about world z) of one unit quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
