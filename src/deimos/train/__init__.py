"""Training and evaluation: PPO with a goal-choosing Director, and the paper's protocol.

The configurations (:mod:`deimos.train.config`, :mod:`deimos.train.ppo`) import without the
tasks extra; the rest loads on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["EvalConfig", "PPOConfig", "TrainConfig", "evaluate", "initial_policy",
           "latest_checkpoint", "load_policy", "train"]

_HOME = {"EvalConfig": "config", "TrainConfig": "config", "PPOConfig": "ppo",
         "evaluate": "evaluate", "initial_policy": "trainer", "latest_checkpoint": "trainer",
         "load_policy": "trainer", "train": "trainer"}


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'deimos.train' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"deimos.train.{_HOME[name]}"), name)
    # Bind it here: loading a submodule of the same name (deimos.train.evaluate) set the
    # package's attribute to the module, which must not shadow the function.
    globals()[name] = value
    return value
