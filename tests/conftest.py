"""Fixtures shared by every test folder."""

from __future__ import annotations

from collections.abc import Callable

import pytest


@pytest.fixture
def cli_error(capsys: pytest.CaptureFixture[str]) -> Callable[[], str]:
    """What the CLI printed to stderr as one line: tyro's error box without frame or wrapping."""
    def read() -> str:
        lines = capsys.readouterr().err.splitlines()
        return " ".join(line.strip("│╭╮╰╯─ ") for line in lines).replace("  ", " ")
    return read
