"""tools/queue.sh starts the quad-arm study's remaining runs, each from its method's commit.

The script is run on a scratch layout like the session machine's: a checkout ``main/`` with its
``results/``, and beside it (``LAB_DIR``) the two worktrees and venvs it sets up. The two
commits are tagged ``paper-commit`` and ``later-commit`` in the scratch repository and named by
``STUDY_COMMIT_PAPER`` and ``STUDY_COMMIT_LATER``; each venv's ``deimos`` is a stand-in that
logs the study it was asked for and marks its runs finished, so the test needs no training.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from queue_plan import LATER, PAPER, QUEUE  # noqa: E402

TAGS = {PAPER: "paper-commit", LATER: "later-commit"}
VARIABLES = {PAPER: "STUDY_COMMIT_PAPER", LATER: "STUDY_COMMIT_LATER"}

FAKE_DEIMOS = """#!{python}
import json, os, sys, time
from pathlib import Path

args = sys.argv[1:]
with open({log!r}, "a") as f:
    f.write(json.dumps({{"venv": {venv!r}, "cwd": os.getcwd(), "args": args}}) + "\\n")
if os.environ.get("FAKE_FAIL"):
    sys.exit(3)
out = Path(args[args.index("--out") + 1])
for label in (s.split("=")[0] for s in args[args.index("--samplers") + 1].split(",")):
    for seed in args[args.index("--seeds") + 1].split(","):
        run = out / label / f"seed{{seed}}"
        run.mkdir(parents=True, exist_ok=True)
        (run / "done.json").write_text(json.dumps({{"finished": time.time(), "iterations": 1}}))
"""

FAKE_PYTHON = """#!/bin/sh
if [ "$1" = "-m" ] && [ "$2" = "pip" ]; then echo "{venv} $*" >> {log}; exit 0; fi
exec {python} "$@"
"""


def _git(repo: Path, *args: str) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("GIT_DIR", "GIT_INDEX_FILE",
                                                             "GIT_WORK_TREE")}
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True, env=env).stdout


def _short(main: Path, group: str) -> str:
    """The short hash of a group's commit, which names its worktree and venv."""
    return _git(main, "rev-parse", TAGS[group]).strip()[:7]


@pytest.fixture
def layout(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """``main/`` with the queue's scripts, a tag per study commit, and fake venvs beside it."""
    main = tmp_path / "main"
    (main / "results" / "v1" / "quad-arm").mkdir(parents=True)
    (main / "tools").mkdir()
    for name in ("tools/queue.sh", "tools/queue_plan.py", "constraints.txt"):
        shutil.copy(ROOT / name, main / name)
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t",
           "LAB_DIR": str(main.parent),
           "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t",
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    env.update({VARIABLES[group]: tag for group, tag in TAGS.items()})
    for name in ("FAKE_FAIL", "QUEUE_STOP_AT", "QUEUE_PAIR_MINUTES", "QUEUE_DRY_RUN", "GIT_DIR",
                 "GIT_INDEX_FILE", "GIT_WORK_TREE"):  # neither the caller's queue nor its repo
        env.pop(name, None)
    subprocess.run(["git", "init", "-q", str(main)], check=True, env=env)
    _git(main, "add", ".")
    for group, tag in TAGS.items():  # two commits, so that a swapped worktree shows
        subprocess.run(["git", "-C", str(main), "-c", "commit.gpgsign=false", "commit", "-q",
                        "--allow-empty", "-m", tag], check=True, env=env)
        _git(main, "tag", tag)
        venv = f"venv-study-{_short(main, group)}"
        bin_ = tmp_path / venv / "bin"
        bin_.mkdir(parents=True)
        for name, text in (("deimos", FAKE_DEIMOS), ("python", FAKE_PYTHON)):
            (bin_ / name).write_text(text.format(python=sys.executable, venv=venv,
                                                 log=str(tmp_path / f"{name}.log")))
            (bin_ / name).chmod(0o755)
    return main, env


def _queue(main: Path, env: dict[str, str], **extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "tools/queue.sh"], cwd=main, env={**env, **extra},
                          capture_output=True, text=True, timeout=300)


def _finish(where: Path, runs: list) -> None:
    for run in runs:
        (where / run.name / f"seed{run.seed}").mkdir(parents=True, exist_ok=True)
        (where / run.name / f"seed{run.seed}" / "done.json").write_text("{}")


def _studies(tmp_path: Path) -> list[dict]:
    path = tmp_path / "deimos.log"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def test_the_queue_copies_finished_runs_cuts_back_and_starts_the_rest_from_their_commits(
        tmp_path: Path, layout: tuple[Path, dict[str, str]]) -> None:
    main, env = layout
    runs = tmp_path / "study-runs" / "quad-arm"
    # Every run finished but seed 9 of uniform and deimos (the paper group's) and the last four
    # (the later group's); the committed ones only in results/, one more (uniform seed 0) also
    # already in the study directory, with a checkpoint before its last rows that must stay.
    old = [r for r in QUEUE if r.seed == 9 and r.name in ("uniform", "deimos")]
    _finish(main / "results" / "v1" / "quad-arm", [r for r in QUEUE[:-4] if r not in old])
    _finish(runs, [r for r in QUEUE if (r.name, r.seed) == ("uniform", 0)])
    kept = runs / "uniform" / "seed0"
    (kept / "checkpoints").mkdir()
    (kept / "checkpoints" / "model_2.pt").write_bytes(b"")
    rows = "iteration,time\n" + "".join(f"{i},{100 + i}\n" for i in range(5))
    (kept / "progress.csv").write_text(rows)
    # deimos-warm60 seed 3 was cut off at iteration 4 with its newest checkpoint at 2.
    cut = runs / "deimos-warm60" / "seed3"
    (cut / "checkpoints").mkdir(parents=True)
    (cut / "checkpoints" / "model_2.pt").write_bytes(b"")
    (cut / "progress.csv").write_text(rows)
    done = _queue(main, env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("copied the finished run") == len(QUEUE) - 4 - 2 - 1
    assert f"{cut}: cut back to model_2.pt" in done.stdout and "cut back" not in \
        done.stdout.replace(f"{cut}: cut back", "")
    assert (cut / "progress.csv").read_text() == "iteration,time\n0,100\n1,101\n2,102\n"
    assert (kept / "progress.csv").read_text() == rows  # a finished run is never cut back
    assert done.stdout.rstrip().endswith("queue done")
    assert not [r for r in QUEUE if not (r.directory(runs) / "done.json").exists()]
    # The seed-9 pair is one grid of the paper's commit, from its worktree with its CLI; the
    # four left are two pairs of one grid each of the later commit: one process per seed.
    paper, later = _short(main, PAPER), _short(main, LATER)
    first, *studies = _studies(tmp_path)
    assert first["venv"] == f"venv-study-{paper}"
    assert first["cwd"] == str(tmp_path / f"study-wt-{paper}")
    assert " ".join(first["args"]).startswith(
        "study --task quad-arm --steps 13e6 --cells medium:0.5,medium:2,medium:10,easy:2,hard:2 "
        f"--samplers uniform,deimos --seeds 9 --workers 2 --out {runs}")
    assert [s["venv"] for s in studies] == [f"venv-study-{later}"] * 2
    assert {s["cwd"] for s in studies} == {str(tmp_path / f"study-wt-{later}")}
    for seed, study in zip((3, 4), studies, strict=True):
        args = " ".join(study["args"])
        assert args.startswith("study --train.task quad-arm --train.steps 13e6 ")
        assert (f"--samplers deimos-minmax-threshold,deimos-warm60=deimos --seeds {seed} "
                "--sampler-args deimos-warm60:warmup_updates=60 --workers 2 --out "
                f"{runs}") in args
    for group, tag in TAGS.items():  # each worktree at its commit, each venv pinned
        short = _short(main, group)
        assert _git(tmp_path / f"study-wt-{short}", "rev-parse", "HEAD") == _git(
            main, "rev-parse", tag)
        assert (f"venv-study-{short} -m pip install --quiet -c {main}/constraints.txt mujoco "
                "rsl-rl-lib") in (tmp_path / "python.log").read_text()
    again = _queue(main, env)  # nothing is left: no study, and nothing copied again
    assert again.returncode == 0 and "copied" not in again.stdout
    assert len(_studies(tmp_path)) == 3


def test_the_queue_stops_when_a_unit_finishes_nothing(
        tmp_path: Path, layout: tuple[Path, dict[str, str]]) -> None:
    main, env = layout
    _finish(main / "results" / "v1" / "quad-arm", QUEUE[:-2])
    done = _queue(main, env, FAKE_FAIL="1")
    assert done.returncode == 1
    assert "study (deimos-minmax-threshold-deimos-warm60-seed4) exited with 3" in done.stdout
    assert "the last unit finished no run" in done.stdout
    assert len(_studies(tmp_path)) == 1  # not retried for ever


def test_bad_settings_and_a_running_study_are_refused(
        tmp_path: Path, layout: tuple[Path, dict[str, str]]) -> None:
    main, env = layout
    done = _queue(main, env, QUEUE_STOP_AT="half past never")
    assert done.returncode == 1
    assert "QUEUE_STOP_AT=half past never is not a time that date -d reads" in done.stderr
    done = _queue(main, env, QUEUE_PAIR_MINUTES="ninety")
    assert done.returncode == 1 and "QUEUE_PAIR_MINUTES=ninety is not a number" in done.stderr
    runs = tmp_path / "study-runs" / "quad-arm"
    runs.mkdir(parents=True, exist_ok=True)
    with (runs / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        done = _queue(main, env)
    assert done.returncode == 1 and "a study is running in" in done.stderr
    assert not _studies(tmp_path) and not list(tmp_path.glob("study-wt-*"))


def test_the_commits_must_be_named_and_exist(
        tmp_path: Path, layout: tuple[Path, dict[str, str]]) -> None:
    main, env = layout
    for variable in VARIABLES.values():
        unset = {k: v for k, v in env.items() if k != variable}
        done = subprocess.run(["bash", "tools/queue.sh"], cwd=main, env=unset,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 1 and f"error: set {variable} to the commit" in done.stderr
        done = _queue(main, env, **{variable: "no-such-commit"})
        assert done.returncode == 1
        assert f"{variable}=no-such-commit is not a commit of this repository" in done.stderr
    assert not _studies(tmp_path) and not list(tmp_path.glob("study-wt-*"))
