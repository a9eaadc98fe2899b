"""The golden runs: today's code must reproduce the logs of the committed fixtures bit for bit.

Both were written with ``tests/train/fixtures/make_golden.py``: task v1's by the v1 study's code
(commit 813c5b8), task v2's by the code of the task-v2 runs (20c4a90). A pass here means a
refactor moved no number, and that those runs stand for the current code.
"""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import pytest

from deimos.train import train

FIXTURES = Path(__file__).parent / "fixtures"
WALL_CLOCK = {"time"}
GROUPS = {"quad": ("base",), "quad-arm": ("base", "arm")}


def _added_since(version: str, task: str) -> set[str]:
    """Columns today's code logs that the fixture's code did not (813c5b8's, for v1); every
    fixture column must match."""
    if version == "v2":
        return set()
    return ({f"director/goal_{stat}/{group}" for stat in ("size", "jump")
             for group in GROUPS[task]}
            | {f"train/{group}_tracking" for group in GROUPS[task]})


def _make_golden():
    spec = importlib.util.spec_from_file_location("make_golden", FIXTURES / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def _records(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.parametrize("version", ["v1", "v2"])
@pytest.mark.parametrize("task", ["quad", "quad-arm"])
@pytest.mark.usefixtures("fixture_versions")
def test_train_reproduces_the_golden_logs(version: str, task: str, tmp_path: Path) -> None:
    golden = _make_golden()
    out = train(golden.golden_config(task, str(tmp_path / "run"), version))
    want_dir = golden.FIXTURE_DIRS[version] / task

    want_header, want_rows = _rows(want_dir / "progress.csv")
    got_header, got_rows = _rows(out / "progress.csv")
    added = _added_since(version, task)
    assert [c for c in got_header if c not in added] == want_header
    assert set(got_header) - set(want_header) == added
    assert len(got_rows) == len(want_rows) == 6
    for want, got in zip(want_rows, got_rows, strict=True):
        # The CSV holds each float's repr, so equal strings are equal bits.
        differing = {k: (want[k], got[k]) for k in want_header
                     if k not in WALL_CLOCK and want[k] != got[k]}
        assert not differing, f"iteration {want['iteration']}: {differing}"

    for name in ("eval.jsonl", "final_eval.jsonl"):
        assert _records(out / name) == _records(want_dir / name), name


@pytest.mark.parametrize("version", ["v1", "v2"])
def test_golden_fixture_has_signal(version: str) -> None:
    # Guards the comparison above: the fixture must hold values that a changed env, PPO or
    # fear network would move (a trained fear network, crashes, goal rewards, evaluations).
    folder = _make_golden().FIXTURE_DIRS[version]
    for task in ("quad", "quad-arm"):
        _, rows = _rows(folder / task / "progress.csv")
        assert rows[-1]["sampler/trained"] == "1.0"
        assert float(rows[-1]["sampler/loss"]) > 0
        assert sum(float(r["director/crash_fraction"]) for r in rows) > 0
        assert all(float(r["director/goal_changes"]) > 0 for r in rows)
        records = _records(folder / task / "eval.jsonl")
        assert {r["iteration"] for r in records} == {1, 3, 4, 5}
        assert all(r["goal_reward/base"] > 0 for r in records)
