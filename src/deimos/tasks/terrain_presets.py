"""The evaluation terrain presets: which curriculum levels each one holds.

A leaf module (it imports nothing), so that a report can name the levels without building a
terrain or loading MuJoCo.
"""

from __future__ import annotations

__all__ = ["PRESETS"]

PRESETS: dict[str, tuple[int, ...]] = {
    "flat": (),
    "easy": (1, 2, 3),
    "medium": (4, 5, 6),
    "hard": (7, 8, 9),
}
"""Evaluation preset -> the levels it contains (every type at each; ``flat`` is a plane)."""
