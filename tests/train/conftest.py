"""Shared by the bit-for-bit tests, which hold only with the versions their fixtures were made with.

The fixtures under ``fixtures/`` (the golden logs and the old checkpoint) were written by the
study's commit, 813c5b8, in one environment; ``checkpoint_813c5b8/config.json`` records its
versions, and the repository's ``constraints.txt`` installs them. Another mujoco (or torch, or
rsl_rl) moves the numbers in their last bits, so there the comparison says nothing about the
code: it is skipped, naming the versions, or fails where ``DEIMOS_REQUIRE_FIXTURE_VERSIONS`` is
set (CI, which must run it).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from deimos import provenance

FIXTURE_CODE = json.loads((Path(__file__).parent / "fixtures" / "checkpoint_813c5b8"
                           / "config.json").read_text())["code"]
"""The fixtures' ``code`` record: commit and the torch, mujoco and rsl_rl versions."""


def _public(version: str | None) -> str | None:
    """A version without its local label: torch's CPU wheel is ``2.13.0+cpu``, PyPI's ``2.13.0``."""
    return None if version is None else version.split("+")[0]


@pytest.fixture
def fixture_versions() -> None:
    """Skip (or fail) the test unless torch, mujoco and rsl_rl are the fixtures' versions."""
    installed = provenance.code_version()
    differ = [f"{name} {FIXTURE_CODE[name]} (installed: {installed[name]})"
              for name in ("torch", "mujoco", "rsl_rl")
              if _public(installed[name]) != _public(FIXTURE_CODE[name])]
    if not differ:
        return
    why = ("bit for bit only with the fixtures' " + ", ".join(differ)
           + "; `pip install torch==2.13.0 -c constraints.txt -e .[dev]` installs them")
    if os.environ.get("DEIMOS_REQUIRE_FIXTURE_VERSIONS"):
        pytest.fail(why)
    pytest.skip(why)
