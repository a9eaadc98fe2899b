"""Helpers of the tests of the lab scripts in ``tools/``, which are scripts, not a package."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

TOOLS = Path(__file__).parents[2] / "tools"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def load_tool() -> Callable[[str], ModuleType]:
    """``load_tool("queue_plan")``: the script ``tools/queue_plan.py`` as a module."""
    return _load


def _finish(runs: Path, *names: str) -> None:
    for name in names:
        (runs / name).mkdir(parents=True)
        (runs / name / "done.json").write_text("{}")


@pytest.fixture(scope="session")
def finish() -> Callable[..., None]:
    """``finish(folder, "uniform/seed0", ...)``: those runs' folders, each with a done.json."""
    return _finish
