"""What the optional ``tasks`` extra installs, as the modules the code imports.

pyproject.toml names distributions (``rsl-rl-lib``); the code imports modules (``rsl_rl``).
This module maps one to the other, and a test checks it against pyproject.toml's extra.
"""

from __future__ import annotations

import importlib.util

__all__ = ["TASK_MODULES", "missing_task_modules"]

TASK_MODULES: dict[str, str] = {
    "mujoco": "mujoco",
    "rsl-rl-lib": "rsl_rl",
    "tensordict": "tensordict",
    "matplotlib": "matplotlib",
    "tensorboard": "tensorboard",
    "scipy": "scipy",
}
"""The ``tasks`` extra's distributions -> the module each installs."""


def missing_task_modules() -> list[str]:
    """The modules of the ``tasks`` extra that cannot be imported here."""
    return [m for m in TASK_MODULES.values() if importlib.util.find_spec(m) is None]
