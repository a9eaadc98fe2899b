"""The lab scripts name no commit and no folder of their own: those come from the caller."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

TOOLS = Path(__file__).parents[2] / "tools"
SCRIPTS = sorted([*TOOLS.glob("*.sh"), *TOOLS.glob("*.py")])
HASH = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b")


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_no_commit_hash_or_sibling_folder_is_written_in(script: Path) -> None:
    text = script.read_text()
    assert HASH.findall(text) == []  # commits: STUDY_COMMIT_PAPER and STUDY_COMMIT_LATER
    assert "../" not in text  # folders: LAB_DIR


def test_the_scripts_are_found() -> None:
    assert {"plan_next.py", "queue.sh", "queue_plan.py", "watch.sh"} <= {p.name for p in SCRIPTS}
