"""Cheap input checks shared by the goal space, the samplers, the director and the configs."""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = ["count_problems", "nonfinite_rows"]


def nonfinite_rows(x: Tensor) -> list[int]:
    """Indices of the rows of ``x`` (flattened to ``(rows, -1)``) holding a NaN or inf.

    The common all-finite case costs one reduction: the sum is finite unless some entry is
    non-finite (or the sum overflows, which the exact pass below then rules out).
    """
    if x.numel() == 0 or math.isfinite(float(x.sum())):
        return []
    rows = x.reshape(x.shape[0], -1) if x.ndim > 1 else x.reshape(-1, 1)
    return (~torch.isfinite(rows).all(dim=1)).nonzero().flatten().tolist()


def count_problems(obj: object, lows: dict[str, int]) -> list[str]:
    """``"name=value (an int >= low)"`` for each attribute of ``obj`` that is not such an int.

    Bools are not counts. Configs raise one error listing all of them.
    """
    out = []
    for name, low in lows.items():
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            out.append(f"{name}={value!r} (an int >= {low})")
    return out
