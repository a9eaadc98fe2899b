"""tools/watch.sh collects a session's finished study runs and commits them, README aside."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
FIXTURE = ROOT / "tests" / "study" / "fixtures" / "tiny_study"
README = "# x\n\n<!-- results: begin -->\nold numbers\n<!-- results: end -->\n\nhand text\n"


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout


@pytest.fixture
def layout(tmp_path: Path) -> tuple[Path, Path, dict[str, str]]:
    """A checkout ``main/`` with ``tools/watch.sh`` and ``../study-runs/quad-arm`` beside it."""
    main = tmp_path / "main"
    (main / "results" / "quad-arm").mkdir(parents=True)
    (main / "tools").mkdir()
    shutil.copy(ROOT / "tools" / "watch.sh", main / "tools" / "watch.sh")
    (main / "README.md").write_text(README)
    env = {**os.environ, "WATCH_ONCE": "1", "LAB_DIR": str(main.parent),
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}
    subprocess.run(["git", "init", "-q", str(main)], check=True)
    _git(main, "add", ".")
    _git(main, "commit", "-q", "-m", "start")
    runs = tmp_path / "study-runs" / "quad-arm"
    runs.mkdir(parents=True)
    return main, runs, env


def test_the_watcher_needs_the_lab_folder_named(layout: tuple[Path, Path, dict]) -> None:
    main, _, env = layout
    done = subprocess.run(["bash", "tools/watch.sh"], cwd=main, capture_output=True, text=True,
                          env={k: v for k, v in env.items() if k != "LAB_DIR"})
    assert done.returncode == 1 and "error: set LAB_DIR to the folder" in done.stderr


def _watch(main: Path, env: dict[str, str]) -> str:
    done = subprocess.run(["bash", "tools/watch.sh"], cwd=main, env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout


def _log(main: Path) -> list[str]:
    return _git(main, "log", "--format=%s").splitlines()


def test_finished_runs_are_committed_with_their_commit_and_the_block_where_it_can(
        layout: tuple[Path, Path, dict[str, str]]) -> None:
    main, runs, env = layout
    for name in ("uniform/seed0", "uniform/seed1", "deimos/seed0", "deimos/seed1"):
        shutil.copytree(FIXTURE / name, runs / name, ignore=shutil.ignore_patterns("done.json"))
    for name in ("uniform/seed0", "uniform/seed1", "deimos/seed0"):  # deimos/seed1 still runs
        shutil.copy(FIXTURE / name / "done.json", runs / name / "done.json")
    # One deimos run cannot be judged (it needs 2 at medium:2): the runs are committed with the
    # commit each ran from (the fixture's 000...), and README's block says the study is under way.
    _watch(main, env)
    assert _log(main)[0] == ("Study: deimos/seed0 (0000000) uniform/seed0 (0000000) "
                             "uniform/seed1 (0000000) finished (collected by tools/watch.sh); "
                             "report regenerated")
    assert "Under way: the runs evaluated at medium, T = 2 s so far are `uniform` 2, " \
        "`deimos` 1" in (main / "README.md").read_text()
    assert "results/v1/quad-arm/uniform/seed1/eval.jsonl" in _git(main, "ls-files")
    assert _git(main, "status", "--short") == ""
    # Once it finishes, the next pass commits it and README's block, and nothing else of README.
    shutil.copy(FIXTURE / "deimos/seed1/done.json", runs / "deimos/seed1/done.json")
    _watch(main, env)
    assert _log(main)[0] == ("Study: deimos/seed1 (0000000) finished (collected by "
                             "tools/watch.sh); report regenerated")
    text = (main / "README.md").read_text()
    assert "old numbers" not in text and "| 2 s | 40.0 ± 10.0 (2) | 15.0 ± 5.0 (2) |" in text
    assert text.startswith("# x\n\n<!-- results: begin") and text.endswith("end -->\n\nhand text\n")
    assert _git(main, "status", "--short") == ""
    # Nothing new: no commit.
    _watch(main, env)
    assert len(_log(main)) == 3
    # A hand edit of README is neither overwritten nor committed with a new run.
    shutil.copytree(FIXTURE / "uniform/seed0", runs / "rnd/seed0")
    (main / "README.md").write_text(text + "a hand edit\n")
    out = _watch(main, env)
    assert "README.md has uncommitted edits" in out
    assert _log(main)[0].startswith("Study: rnd/seed0 (0000000) finished")
    assert _git(main, "status", "--short") == " M README.md\n"
    assert (main / "README.md").read_text() == text + "a hand edit\n"
    # With README edited and the report failing (a damaged run), the runs are still committed.
    shutil.copytree(FIXTURE / "uniform/seed1", runs / "rnd/seed1")
    (runs / "rnd/seed1/progress.csv").write_text("iteration,time,train/terrain_level\n0,1,high\n")
    out = _watch(main, env)
    assert "the report failed" in out
    assert _log(main)[0].endswith("rnd/seed1 (0000000) finished (collected by tools/watch.sh); "
                                  "the report failed")
    assert _git(main, "status", "--short") == " M README.md\n"
