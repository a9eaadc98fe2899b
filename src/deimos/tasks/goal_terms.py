"""The goal-matching reward terms of each goal group: what the director and the evaluation read.

A leaf module (it imports nothing of the package), so that the reward scales in
:mod:`deimos.tasks.config` and the reward ledger in :mod:`deimos.tasks.rewards` both read it.
"""

from __future__ import annotations

__all__ = ["GOAL_TERMS"]

GOAL_TERMS: dict[str, tuple[str, ...]] = {
    "base": ("tracking_lin_vel", "tracking_ang_vel"),
    "arm": ("tracking_lin_vel_arm",),
}
"""Goal-matching reward terms per goal group (what the director and the evaluation report)."""
