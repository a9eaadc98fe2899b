"""A study's worker processes end with the study process, however it ends, and a stopped
study says how to resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from deimos.rundir import lock_holder

# The study process, ended as SIGKILL ends it: no pool shutdown, no clean-up.
STUDY = textwrap.dedent("""
    import os, sys, time
    from deimos.study.grid.runner import _pool

    if __name__ == "__main__":
        pool = _pool(1)  # its workers look for their parent every 2 s
        pid = pool.submit(os.getpid).result()
        pool.submit(time.sleep, 60)  # a run that would go on for a minute
        time.sleep(0.5)
        with open(sys.argv[1], "w") as f:
            f.write(str(pid))
        os._exit(0)
""")


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):  # gone since os.kill, or no /proc to tell a zombie by
        return not Path("/proc").exists()


def test_a_worker_ends_once_the_study_process_is_gone(tmp_path: Path) -> None:
    script = tmp_path / "study.py"
    script.write_text(STUDY)
    # No pipes: a worker left running would hold them open, and run() would wait for it.
    subprocess.run([sys.executable, str(script), str(tmp_path / "pid")], timeout=120,
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pid = int((tmp_path / "pid").read_text())
    deadline = time.monotonic() + 20
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(pid), f"worker {pid} still runs after its study process ended"


# Four runs long enough to be stopped while they train (a few minutes each left alone): seed
# 0's two train, seed 1's wait in the queue.
LONG_STUDY = ["--samplers", "uniform,deimos", "--seeds", "0,1", "--workers", "2",
              "--train.task", "quad", "--train.num-envs", "8", "--train.steps", "200000",
              "--train.eval-every", "0", "--train.eval-tail", "0",
              "--train.final-eval-factor", "0"]


def _sigint_default() -> None:
    """In the child before exec: SIGINT's default action, so that Python turns it into
    KeyboardInterrupt. A shell's background job (``cmd &`` without job control, as a CI
    script may be started) ignores SIGINT, and Python keeps an ignored SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _workers(out: Path) -> list[int]:
    """The PIDs training the study's two runs, once both have logged an iteration."""
    runs = [out / m / "seed0" for m in ("uniform", "deimos")]
    if not all((r / "progress.csv").is_file() and
               len((r / "progress.csv").read_text().splitlines()) > 1 for r in runs):
        return []
    held = [lock_holder((r / ".lock").read_text()) for r in runs]
    return [h[0] for h in held if h is not None]


@pytest.mark.parametrize("backend", ["local", "ray"])
@pytest.mark.parametrize(("sig", "status", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                    (signal.SIGTERM, 143, "SIGTERM")])
def test_a_stopped_study_ends_its_workers_and_says_how_to_resume(
        tmp_path: Path, sig: int, status: int, word: str, backend: str) -> None:
    # Ray's own SIGTERM handlers (an exit, and a core-worker abort with a stack dump) must not
    # replace the study's clean stop; its local Ray ends with the study.
    if backend == "ray":
        pytest.importorskip("ray")
    out = tmp_path / "study"
    study = subprocess.Popen([sys.executable, "-m", "deimos.cli", "study", *LONG_STUDY,
                              "--backend", backend, "--out", str(out)],
                             stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, start_new_session=True,
                             preexec_fn=_sigint_default)
    try:
        deadline = time.monotonic() + 120
        while len(workers := _workers(out)) < 2 and time.monotonic() < deadline:
            assert study.poll() is None, study.communicate()[1]
            time.sleep(0.2)
        assert len(workers) == 2, "the two runs did not start training within 2 min"
        if sig == signal.SIGINT:  # as a terminal's Ctrl-C: to the study and its workers
            os.killpg(study.pid, sig)
        else:  # as `kill` sends it: to the study process alone
            study.send_signal(sig)
        _, stderr = study.communicate(timeout=60)
    finally:
        study.kill()
    assert study.returncode == status, stderr
    assert f"{word}: `deimos study` stopped; the same command again resumes" in stderr
    assert "Traceback" not in stderr
    deadline = time.monotonic() + 20
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(map(_alive, workers)), f"workers {workers} still run"
    assert not list(out.glob("*/seed*/done.json"))  # stopped, not finished
    assert not list(out.glob("*/seed1"))  # the queued runs were dropped, not started


def test_a_stopped_train_says_how_to_resume(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run = subprocess.Popen([sys.executable, "-m", "deimos.cli", "train", "--task", "quad",
                            "--num-envs", "8", "--steps", "200000", "--eval-every", "0",
                            "--eval-tail", "0", "--final-eval-factor", "0", "--no-progress",
                            "--out", str(out)], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_default)
    try:
        deadline = time.monotonic() + 120
        progress = out / "progress.csv"
        while not (progress.is_file() and len(progress.read_text().splitlines()) > 1) \
                and time.monotonic() < deadline:
            assert run.poll() is None, run.communicate()[1]
            time.sleep(0.2)
        run.send_signal(signal.SIGINT)
        _, stderr = run.communicate(timeout=60)
    finally:
        run.kill()
    assert run.returncode == 130, stderr
    assert "interrupted: `deimos train` stopped; --resume continues the run from its newest " \
        "checkpoint (a final evaluation from its first missing cell)" in stderr
    assert "Traceback" not in stderr

