"""Shared by the bit-for-bit tests, which hold only with the versions their fixtures were made with.

The fixtures under ``fixtures/`` (the golden logs and the old checkpoint) were written by the
study's commit, 813c5b8, in one environment; ``checkpoint_813c5b8/config.json`` records its
versions. Another mujoco (or torch, or rsl_rl) moves the numbers in their last bits, so there
the comparison says nothing about the code and is skipped, naming the versions.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from deimos.provenance import code_version

FIXTURE_CODE = json.loads((Path(__file__).parent / "fixtures" / "checkpoint_813c5b8"
                           / "config.json").read_text())["code"]
"""The fixtures' ``code`` record: commit and the torch, mujoco and rsl_rl versions."""


@pytest.fixture
def fixture_versions() -> None:
    """Skip the test unless torch, mujoco and rsl_rl are the fixtures' versions."""
    installed = code_version()
    differ = [f"{name} {FIXTURE_CODE[name]} (installed: {installed[name]})"
              for name in ("torch", "mujoco", "rsl_rl") if installed[name] != FIXTURE_CODE[name]]
    if differ:
        pytest.skip("bit for bit only with the fixtures' " + ", ".join(differ)
                    + "; the README's test command installs them")
