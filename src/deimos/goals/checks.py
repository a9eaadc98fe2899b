"""Cheap input checks shared by the goal space, the samplers and the director."""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = ["nonfinite_rows"]


def nonfinite_rows(x: Tensor) -> list[int]:
    """Indices of the rows of ``x`` (flattened to ``(rows, -1)``) holding a NaN or inf.

    The common all-finite case costs one reduction: the sum is finite unless some entry is
    non-finite (or the sum overflows, which the exact pass below then rules out).
    """
    if x.numel() == 0 or math.isfinite(float(x.sum())):
        return []
    rows = x.reshape(x.shape[0], -1) if x.ndim > 1 else x.reshape(-1, 1)
    return (~torch.isfinite(rows).all(dim=1)).nonzero().flatten().tolist()
