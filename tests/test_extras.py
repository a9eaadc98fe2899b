import importlib.util
import re
import tomllib
from pathlib import Path

import pytest

from deimos.extras import TASK_MODULES, missing_task_modules

PYPROJECT = Path(__file__).parents[1] / "pyproject.toml"


def _name(requirement: str) -> str:
    """A requirement's distribution name, normalised as pip compares them."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9._-]+", requirement)[0]).lower()


def test_the_modules_are_those_of_the_tasks_extra_in_pyproject() -> None:
    extra = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]["tasks"]
    assert list(TASK_MODULES) == [_name(r) for r in extra]


def test_missing_modules_are_named_in_the_extras_order(monkeypatch: pytest.MonkeyPatch) -> None:
    absent = ("scipy", "rsl_rl")
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name: None if name in absent else object())
    assert missing_task_modules() == ["rsl_rl", "scipy"]
