"""``deimos status``: each run's state, iteration, checkpoint and pace, on hand-made runs."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from deimos.cli import main
from deimos.rundir import RunLock, RunLockedError, lock_holder
from deimos.study.grid.status import run_status, status_footer, study_status


def _run(study: Path, method: str, seed: int, times: list[float] | None = None,
         lock_pid: int | None = None, done: bool = False, ckpts: tuple[int, ...] = (),
         lock_host: str = "") -> Path:
    run = study / method / f"seed{seed}"
    run.mkdir(parents=True)
    # 10 PPO iterations: 4 envs x 5 steps x 10 = 200 env-steps (one step short still rounds up).
    run.joinpath("config.json").write_text(json.dumps(
        {"steps": 199, "num_envs": 4, "ppo": {"num_steps_per_env": 5}}))
    if times is not None:
        rows = "".join(f"{i},{t},0.5\n" for i, t in enumerate(times))
        run.joinpath("progress.csv").write_text("iteration,time,entropy\n" + rows)
    if lock_pid is not None:
        run.joinpath(".lock").write_text(f"{lock_pid} {lock_host}".strip() + "\n")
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
    live = _run(tmp_path, "deimos", 0, minute, ckpts=(0, 2, 4))
    _run(tmp_path, "deimos", 1, minute, lock_pid=_dead_pid())
    _run(tmp_path, "cl", 0, minute)  # from a commit before the run lock: no .lock
    _run(tmp_path, "rnd", 0)
    with RunLock(live):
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


def test_a_run_past_its_last_iteration_is_evaluating_with_no_time_left_guessed(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # All 10 iterations logged, the lock held, no done.json: the final evaluation runs.
    run = _run(tmp_path, "deimos", 0, [60.0 * i for i in range(10)], ckpts=(9,))
    with RunLock(run):
        status = run_status(run)
        main(["status", str(tmp_path)])
    assert (status.state, status.iterations_done, status.minutes_left) == ("evaluating", 10, None)
    row = next(line for line in capsys.readouterr().out.splitlines() if "deimos" in line)
    assert row.split()[2:] == ["evaluating", "10/10", "9", *row.split()[5:7], "-", "-"]
    stopped = run_status(run)  # killed in its final evaluation: --resume ends it
    assert (stopped.state, stopped.iterations_per_min, stopped.minutes_left) == (
        "stopped", pytest.approx(1.0), None)  # its evaluations are ahead: no 0 min left
    # A resume with a smaller --train.steps: more rows than the budget, only evaluations left.
    longer = _run(tmp_path, "uniform", 0, [60.0 * i for i in range(12)])
    with RunLock(run), RunLock(longer):
        runs = study_status(tmp_path)
    assert [(r.state, r.iterations_done) for r in runs] == [("evaluating", 10),
                                                           ("evaluating", 12)]
    assert status_footer(runs)[-1] == "2 run(s): 2 evaluating"
    (run / "progress.csv").write_text("iteration,time,entropy\n0,0.0,0.5\n8,480.0,0.5\n")
    with RunLock(run):
        assert run_status(run).state == "running"  # one iteration short


def test_the_final_evaluations_cells_kept_for_a_resume_are_shown(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = _run(tmp_path, "deimos", 0, [60.0 * i for i in range(10)], ckpts=(9,))
    assert run_status(run).final_cells is None
    head = '{"evaluation": {"iteration": 9}}\n'
    (run / "final_eval.partial.jsonl").write_text(head + '{"iteration": 9}\n' * 2)
    with RunLock(run):
        assert run_status(run).final_cells == 2
        main(["status", str(tmp_path)])
    row = next(line for line in capsys.readouterr().out.splitlines() if "deimos" in line)
    assert row.split()[2:6] == ["evaluating,", "2", "final", "cells"]
    (run / "final_eval.partial.jsonl").write_text(head + '{"iteration": 9}\n')
    main(["status", str(tmp_path)])  # stopped in it: one cell kept for the resume
    row = next(line for line in capsys.readouterr().out.splitlines() if "deimos" in line)
    assert row.split()[2:6] == ["stopped,", "1", "final", "cell"]
    (run / "done.json").write_text("{}")
    assert run_status(run).final_cells is None  # a done run's partial file is not news


def test_the_pace_skips_a_stop_and_a_resume_counts_once(tmp_path: Path) -> None:
    # Iterations 0-5 at 10 s each; the run stopped, and its resume (from a commit that does not
    # cut logs back) repeated 4 and 5 an hour later, 10 s apart; the last row is cut mid-write.
    run = _run(tmp_path, "deimos", 0, [0.0, 10.0, 20.0, 30.0, 40.0, 50.0])
    with (run / "progress.csv").open("a") as f:
        f.write("4,3640.0,0.5\n5,3650.0,0.5\n6,36")
    status = run_status(run, recent=3, now=4000.0)
    # Last 3 steps: 2->3 10 s, 3->4 3610 s (the stop), 4->5 10 s: median 10 s, 6 a minute.
    assert status.iterations_done == 6
    assert status.iterations_per_min == pytest.approx(6.0)
    assert status.minutes_left == pytest.approx(4 / 6)


def test_a_lock_names_its_holder_only_while_held_and_failures_show(tmp_path: Path) -> None:
    run = _run(tmp_path, "deimos", 0, [0.0, 60.0])
    with RunLock(run):
        assert run_status(run).state == "running"
    assert (run / ".lock").read_text() == ""  # released: a study's live worker is not named
    assert run_status(run).state == "stopped"
    (tmp_path / "failures.jsonl").write_text(
        json.dumps({"method": "deimos", "seed": 0, "error": "boom"}) + "\n"
        + json.dumps({"sampler": "cl", "seed": 3, "error": "older line"}) + "\n{cut")
    _run(tmp_path, "cl", 3, [0.0])  # no lock: from a commit before the run lock
    states = {(r.method, r.seed): r.state for r in study_status(tmp_path)}
    assert states == {("deimos", 0): "failed", ("cl", 3): "failed"}
    with RunLock(run):  # retried by a later study: running again
        assert {r.state for r in study_status(tmp_path)} == {"running", "failed"}


def test_bad_run_directories_are_named(tmp_path: Path) -> None:
    run = _run(tmp_path, "deimos", 0, [0.0, 1.0])
    (run / "config.json").write_text('{"steps": 100}')
    with pytest.raises(ValueError, match=r"seed0/config.json: not a run's config.json"):
        run_status(run)
    other = _run(tmp_path, "uniform", 0)
    (other / "progress.csv").write_text("iteration,entropy\n0,0.5\n")
    with pytest.raises(ValueError, match=r"progress.csv: no 'time' column"):
        run_status(other)
    (other / "progress.csv").write_text("iteration,time\n0,1.0\nx,2.0\n")
    with pytest.raises(ValueError, match=r"progress.csv:3: iteration 'x' is not a number"):
        run_status(other)
    (other / "progress.csv").write_text("iteration,time\n0,1.0\n1,soon\n")
    with pytest.raises(ValueError, match=r"progress.csv: iteration 1, column 'time': 'soon'"):
        run_status(other)
    with pytest.raises(ValueError, match="does not exist"):
        study_status(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="named seed<k>"):
        run_status(tmp_path / "deimos" / "seedling")


def test_one_unreadable_run_does_not_hide_the_others_and_seeds_sort_by_number(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for seed in (10, 2):
        _run(tmp_path, "uniform", seed, [0.0, 60.0])
    bad = _run(tmp_path, "deimos", 0, [0.0])
    (bad / "config.json").write_text("{not json")
    backup = tmp_path / "uniform" / "seed0.bak"
    backup.mkdir()
    (backup / "config.json").write_text("{}")
    runs = study_status(tmp_path)
    assert [(r.method, r.seed, r.state) for r in runs] == [
        ("deimos", 0, "unreadable"), ("uniform", 2, "unfinished"), ("uniform", 10, "unfinished")]
    assert "not a run's config.json" in (runs[0].problem or "")
    main(["status", str(tmp_path)])
    out = capsys.readouterr().out
    assert "deimos seed 0: unreadable:" in out
    assert out.strip().endswith("3 run(s): 2 unfinished, 1 unreadable")


def test_cli_prints_the_table_and_a_count_per_state(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _run(tmp_path, "uniform", 0, [60.0 * i for i in range(10)], done=True)
    _run(tmp_path, "deimos-tau0.3", 0, [0.0, 60.0, 120.0])
    main(["status", str(tmp_path)])
    out = capsys.readouterr().out
    assert "deimos-tau0.3" in out and "3/10" in out and "unfinished" in out
    assert "1.00" in out and "7 " in out  # 1 it/min, 7 iterations left
    assert out.strip().endswith("2 run(s): 1 done, 1 unfinished")
    main(["status", str(tmp_path / "uniform")])  # no <method>/seed<k> below it
    assert "no runs under" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="needs 2 iterations"):
        main(["status", str(tmp_path), "--recent", "1"])


def test_a_lock_held_on_another_host_shows_as_elsewhere(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import os
    import socket

    here = socket.gethostname()
    assert (lock_holder("123 node-7\n"), lock_holder("123\n")) == ((123, "node-7"), (123, None))
    assert lock_holder("") is None and lock_holder("x y") is None and lock_holder("0 h") is None
    # A PID is only checked on its own host: a dead PID elsewhere may be a live run there.
    _run(tmp_path, "deimos", 0, [0.0, 60.0], lock_pid=_dead_pid(), lock_host="node-7")
    live = _run(tmp_path, "deimos", 1, [0.0, 60.0])
    _run(tmp_path, "deimos", 2, [0.0, 60.0], lock_pid=_dead_pid(), lock_host=here)
    with RunLock(live):
        runs = {r.seed: r for r in study_status(tmp_path)}
        main(["status", str(tmp_path)])
    assert [(runs[k].state, runs[k].host) for k in (0, 1, 2)] == [
        ("elsewhere", "node-7"), ("running", None), ("stopped", None)]
    out = capsys.readouterr().out
    assert "on node-7" in out and out.strip().endswith("1 running, 1 elsewhere, 1 stopped")
    # The lock records this host, and a second process is refused naming both.
    run = tmp_path / "deimos" / "seed2"
    with RunLock(run):
        assert lock_holder((run / ".lock").read_text()) == (os.getpid(), here)
        with pytest.raises(RunLockedError, match=f"PID {os.getpid()} on {here}"), RunLock(run):
            pass


def test_a_lock_naming_a_reused_pid_is_stopped_unless_the_kernel_cannot_say(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import os
    import socket

    import deimos.rundir as rundir

    # A killed run's lock still names its PID, and a new process now has it (here: this one).
    run = _run(tmp_path, "deimos", 0, [0.0, 60.0], lock_pid=os.getpid(),
               lock_host=socket.gethostname())
    assert rundir.lock_held(run / ".lock") is False
    assert run_status(run).state == "stopped"
    with RunLock(run):
        assert rundir.lock_held(run / ".lock") is True
        assert run_status(run).state == "running"
    assert rundir.lock_held(tmp_path / "no-such.lock") is False
    # Without the kernel's lock table the live PID is all there is to go on.
    monkeypatch.setattr(rundir, "_LOCK_TABLE", tmp_path / "no-table")
    run.joinpath(".lock").write_text(f"{os.getpid()} {socket.gethostname()}\n")
    assert rundir.lock_held(run / ".lock") is None
    assert run_status(run).state == "running"


def test_the_lock_table_counts_holders_not_waiters(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    import deimos.rundir as rundir

    assert rundir.device_key(os.makedev(0xFE, 0), 5522302) == "fe:00:5522302"
    assert rundir.device_key(os.makedev(259, 300), 7) == "103:12c:7"
    lock = tmp_path / ".lock"
    lock.write_text("")
    st = os.stat(lock)
    key = rundir.device_key(st.st_dev, st.st_ino)
    other = rundir.device_key(st.st_dev, st.st_ino + 1)
    table = tmp_path / "locks"
    monkeypatch.setattr(rundir, "_LOCK_TABLE", table)
    table.write_text(f"1: FLOCK  ADVISORY  WRITE 99 {other} 0 EOF\n"
                     f"1: -> FLOCK  ADVISORY  WRITE 98 {key} 0 EOF\n")
    assert rundir.lock_held(lock) is False  # another file's holder, and a waiter on this one
    table.write_text(f"2: POSIX  ADVISORY  WRITE 97 {key} 0 EOF\n")
    assert rundir.lock_held(lock) is False  # an fcntl record lock is not the run lock
    table.write_text(f"1: FLOCK  ADVISORY  WRITE 99 {other} 0 EOF\n"
                     f"2: FLOCK  ADVISORY  WRITE 96 {key} 0 EOF\n")
    assert rundir.lock_held(lock) is True
    # The file's inode held on another device number (btrfs, overlayfs): the table cannot say.
    elsewhere = rundir.device_key(st.st_dev + 1, st.st_ino)
    table.write_text(f"1: FLOCK  ADVISORY  WRITE 96 {elsewhere} 0 EOF\n")
    assert rundir.lock_held(lock) is None
