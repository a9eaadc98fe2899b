"""The names of the MuJoCo goal-tracking tasks: the one list every check and command reads.

A leaf module (it imports nothing), importable without the tasks extra.
"""

from __future__ import annotations

__all__ = ["TASKS"]

TASKS: tuple[str, ...] = ("quad", "quad-arm")
"""``"quad"`` (goals vx, vy, yaw rate) and ``"quad-arm"`` (plus an end-effector target x, y, z)."""
