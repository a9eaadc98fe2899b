"""The README stays short, and keeps the two Quick-start commands that CI runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[2]
README = (ROOT / "README.md").read_text()
DEMO = 'pip install torch==2.13.0 -c constraints.txt -e ".[tasks]" && deimos demo'
TESTS = 'pip install torch==2.13.0 -c constraints.txt -e ".[dev]" && python -m pytest -q'


def _quick_start() -> list[str]:
    """The lines of the first code block under the README's ``## Quick start``."""
    match = re.search(r"^## Quick start\n.*?^```bash\n(.*?)^```", README, re.M | re.S)
    assert match is not None, "README.md has no ```bash block under ## Quick start"
    return match.group(1).splitlines()


def test_the_readme_has_at_most_150_lines() -> None:
    assert len(README.splitlines()) <= 150


def test_quick_start_is_the_demo_and_the_test_suite() -> None:
    assert _quick_start() == [DEMO, TESTS]


def test_ci_runs_the_readmes_test_command_with_its_pins() -> None:
    # .ci/run installs more extras, but with the same torch and constraints, then runs the
    # README's test command as it stands.
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    command = TESTS.split(" && ")[1]
    assert command in [line.strip() for line in ci]
    assert any('"torch==2.13.0"' in line for line in ci)
    assert any("-c constraints.txt" in line and ".[dev," in line for line in ci)
    assert '"deimos demo"' not in README  # what the demo promises is in prose, not quoted
    for promise in ("11–22 min on 2 cores", "4–10 min on 2 cores"):  # docs/measurements.md
        assert promise in README
