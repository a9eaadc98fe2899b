"""The bench scripts' tests load a script as a module, or run its ``main()`` as the shell would."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).parents[2] / "bench"


def _load_bench(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def load_bench() -> Callable[[str], ModuleType]:
    """``load_bench(name)`` imports ``bench/<name>.py`` (the bench scripts are not a package)."""
    return _load_bench


@pytest.fixture
def run_bench(capsys: pytest.CaptureFixture[str],
              monkeypatch: pytest.MonkeyPatch) -> Callable[..., list[str]]:
    """``run_bench(name, *args)`` runs ``python bench/<name>.py *args`` in-process.

    It returns the lines the script printed; a refusal propagates as the script's ``SystemExit``.
    """
    def run(name: str, *args: str | Path) -> list[str]:
        monkeypatch.setattr(sys, "argv", [f"{name}.py", *map(str, args)])
        capsys.readouterr()  # drop what the test printed before
        _load_bench(name).main()
        return capsys.readouterr().out.splitlines()

    return run
