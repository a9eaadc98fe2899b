"""A vector env's batched observations and infos as numpy, across a same-step autoreset.

Gymnasium 1.x batches a vector env's observations as arrays, or dicts and tuples of them, and
its infos as dicts of ``(E, ...)`` arrays with a boolean ``_key`` mask per entry. Under
``AutoresetMode.SAME_STEP`` a done env's entries are already those of its reset; the step's own
observation and info sit in ``info["final_obs"]`` / ``info["final_info"]``. These helpers
flatten such observations into rows and rebuild the step's own observation and info; they
need numpy only (no Gymnasium).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["FINAL_KEYS", "flatten", "merge_info", "replace_rows", "same_step_info"]

FINAL_KEYS = ("final_obs", "_final_obs", "final_info", "_final_info")
"""The info keys a same-step autoreset adds for the envs that ended."""


def flatten(obs: Any, n: int) -> np.ndarray:
    """A batched observation (array, dict or tuple of them) as a float32 ``(n, -1)`` array."""
    if isinstance(obs, Mapping):
        parts = [flatten(v, n) for v in obs.values()]
    elif isinstance(obs, tuple | list):
        parts = [flatten(v, n) for v in obs]
    else:
        return np.asarray(obs, dtype=np.float32).reshape(n, -1)
    return (np.concatenate(parts, axis=1) if parts
            else np.zeros((n, 0), dtype=np.float32))


def replace_rows(obs: Any, finals: Mapping[int, Any]) -> Any:
    """A copy of batched ``obs`` whose row ``i`` is the single observation ``finals[i]``."""
    if isinstance(obs, Mapping):
        return {k: replace_rows(v, {i: f[k] for i, f in finals.items()})
                for k, v in obs.items()}
    if isinstance(obs, tuple):
        return tuple(replace_rows(v, {i: f[j] for i, f in finals.items()})
                     for j, v in enumerate(obs))
    out = np.array(obs, copy=True)
    for i, f in finals.items():
        out[i] = f
    return out


def same_step_info(info: dict[str, Any], done: np.ndarray) -> dict[str, Any]:
    """The info of the step itself under same-step autoreset.

    A done env's entries in ``info`` are its *reset* info; its step info sits in
    ``info["final_info"]``. The result takes a done env's entries (and masks) from there.
    """
    final = info.get("final_info")
    if not isinstance(final, Mapping) or not done.any():
        return info
    return merge_info(info, final, done)


def merge_info(info: Mapping[str, Any], final: Mapping[str, Any],
                done: np.ndarray) -> dict[str, Any]:
    """``info`` with the ``done`` envs' entries (and masks) taken from ``final``, recursively."""
    out = dict(info)
    for key in info:  # a done env's reset-only entries are not its step's
        if key.startswith("_") or key in FINAL_KEYS or key in final:
            continue
        mask = info.get(f"_{key}")
        if isinstance(mask, np.ndarray) and mask.shape == done.shape:
            out[f"_{key}"] = mask & ~done
    for key, value in final.items():
        if key.startswith("_"):
            continue
        has = final.get(f"_{key}")
        has = (np.asarray(has, dtype=bool) if has is not None
               else np.ones_like(done)) & done
        if isinstance(value, Mapping):
            sub = info.get(key)
            out[key] = merge_info(sub if isinstance(sub, Mapping) else {}, value, done)
        else:
            value = np.asarray(value)
            old = info.get(key)
            if isinstance(old, np.ndarray) and old.shape[1:] == value.shape[1:]:
                merged = old.astype(np.result_type(old, value), copy=True)
            else:
                merged = np.zeros_like(value)
            merged[has] = value[has]
            out[key] = merged
        old_mask = info.get(f"_{key}")
        old_mask = (np.asarray(old_mask, dtype=bool) if old_mask is not None
                    else np.zeros_like(done))
        out[f"_{key}"] = (old_mask & ~done) | has
    return out
