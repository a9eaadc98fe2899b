"""Reading training checkpoints: a run's checkpoints, the sampler's saved state."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["checkpoints_in", "load_sampler_state", "spread"]


def load_sampler_state(checkpoint: Path) -> tuple[int, dict[str, Any] | None]:
    """``(iteration, sampler state)`` saved in a checkpoint (state None if it holds none)."""
    from deimos.train.checkpoints import read_checkpoint

    saved = read_checkpoint(checkpoint)
    infos = saved.get("infos") or {}
    return int(saved.get("iter", -1)), (infos.get("director") or {}).get("sampler")


def checkpoints_in(path: Path) -> list[Path]:
    """``path`` itself if it is a file, else every ``checkpoints/model_<i>.pt`` by iteration.

    Raises:
        ValueError: If ``path`` does not exist or a run directory holds no checkpoint.

    """
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise ValueError(f"checkpoint or run directory {path} does not exist")
    from deimos.train.checkpoints import list_checkpoints

    found = list_checkpoints(path)
    if not found:
        raise ValueError(f"{path} holds no checkpoints (checkpoints/model_<i>.pt)")
    return found


def spread(items: list[Path], count: int) -> list[Path]:
    """At most ``count`` items evenly spread over ``items``, the first and the last included."""
    if count >= len(items) or count < 1:
        return list(items)
    if count == 1:
        return [items[-1]]
    step = (len(items) - 1) / (count - 1)
    return [items[round(i * step)] for i in range(count)]
