"""``deimos status``: each run's state, iteration, checkpoint and pace, on hand-made runs."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from deimos.cli import main
from deimos.study.status import run_status, study_status


def _run(study: Path, method: str, seed: int, times: list[float] | None = None,
         lock_pid: int | None = None, done: bool = False, ckpts: tuple[int, ...] = ()) -> Path:
    run = study / method / f"seed{seed}"
    run.mkdir(parents=True)
    # 10 PPO iterations: 4 envs x 5 steps x 10 = 200 env-steps (one step short still rounds up).
    run.joinpath("config.json").write_text(json.dumps(
        {"steps": 199, "num_envs": 4, "ppo": {"num_steps_per_env": 5}}))
    if times is not None:
        rows = "".join(f"{i},{t},0.5\n" for i, t in enumerate(times))
        run.joinpath("progress.csv").write_text("iteration,time,entropy\n" + rows)
    if lock_pid is not None:
        run.joinpath(".lock").write_text(f"{lock_pid}\n")
    if done:
        run.joinpath("done.json").write_text("{}")
    (run / "checkpoints").mkdir()
    for k in ckpts:
        (run / "checkpoints" / f"model_{k}.pt").write_bytes(b"")
    return run


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_states_iterations_checkpoints_and_pace(tmp_path: Path) -> None:
    minute = [60.0 * i for i in range(5)]  # iterations 0-4, one a minute
    _run(tmp_path, "uniform", 0, [60.0 * i for i in range(10)], done=True, ckpts=(0, 9))
    _run(tmp_path, "deimos", 0, minute, lock_pid=_recorded_pid(), ckpts=(0, 2, 4))
    _run(tmp_path, "deimos", 1, minute, lock_pid=_dead_pid())
    _run(tmp_path, "cl", 0, minute)  # from a commit before the run lock: no .lock
    _run(tmp_path, "rnd", 0)
    runs = {(r.method, r.seed): r for r in study_status(tmp_path)}
    assert {k: r.state for k, r in runs.items()} == {
        ("uniform", 0): "done", ("deimos", 0): "running", ("deimos", 1): "stopped",
        ("cl", 0): "unfinished", ("rnd", 0): "not started"}
    running = runs[("deimos", 0)]
    assert (running.iterations_done, running.iterations_total, running.checkpoint) == (5, 10, 4)
    assert running.iterations_per_min == pytest.approx(1.0)
    assert running.minutes_left == pytest.approx(5.0)  # 5 iterations left at 1 a minute
    assert runs[("uniform", 0)].minutes_left == 0.0 and runs[("uniform", 0)].checkpoint == 9
    fresh = runs[("rnd", 0)]
    assert (fresh.iterations_done, fresh.checkpoint, fresh.iterations_per_min,
            fresh.last_write_s, fresh.minutes_left) == (0, None, None, None, None)


def _recorded_pid() -> int:
    import os

    return os.getpid()  # this live process holds the "lock"


def test_the_pace_is_over_the_last_rows_and_a_resume_counts_once(tmp_path: Path) -> None:
    # Iterations 0-5 at 10 s each, then a resume repeats 4 and 5 later; the last row is cut.
    run = _run(tmp_path, "deimos", 0, [0.0, 10.0, 20.0, 30.0, 40.0, 50.0])
    with (run / "progress.csv").open("a") as f:
        f.write("4,100.0,0.5\n5,160.0,0.5\n6,22")
    status = run_status(run, recent=3, now=400.0)
    # Rows 3, 4, 5 at 30, 100, 160 s: 2 iterations in 130 s; the partial "6,22" is dropped.
    assert status.iterations_done == 6
    assert status.iterations_per_min == pytest.approx(60 * 2 / 130)
    assert status.minutes_left == pytest.approx(4 / (60 * 2 / 130))


def test_bad_run_directories_are_named(tmp_path: Path) -> None:
    run = _run(tmp_path, "deimos", 0, [0.0, 1.0])
    (run / "config.json").write_text('{"steps": 100}')
    with pytest.raises(ValueError, match=r"seed0/config.json: not a run's config.json"):
        run_status(run)
    other = _run(tmp_path, "uniform", 0)
    (other / "progress.csv").write_text("iteration,entropy\n0,0.5\n")
    with pytest.raises(ValueError, match="no 'iteration' and 'time' columns"):
        run_status(other)
    (other / "progress.csv").write_text("iteration,time\n0,1.0\nx,2.0\n")
    with pytest.raises(ValueError, match=r"progress.csv:3: iteration 'x' or time '2.0'"):
        run_status(other)
    with pytest.raises(ValueError, match="does not exist"):
        study_status(tmp_path / "nowhere")


def test_cli_prints_the_table_and_a_count_per_state(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _run(tmp_path, "uniform", 0, [60.0 * i for i in range(10)], done=True)
    _run(tmp_path, "deimos-tau0.3", 0, [0.0, 60.0, 120.0])
    main(["status", str(tmp_path)])
    out = capsys.readouterr().out
    assert "deimos-tau0.3" in out and "3/10" in out and "unfinished" in out
    assert out.strip().endswith("2 run(s): 1 done, 1 unfinished")
    main(["status", str(tmp_path / "uniform")])  # no <method>/seed<k> below it
    assert "no runs under" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="needs 2 iterations"):
        main(["status", str(tmp_path), "--recent", "1"])
