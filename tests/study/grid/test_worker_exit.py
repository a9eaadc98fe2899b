"""A study's worker processes end with the study process, however it ends."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

# The study process, ended as SIGKILL ends it: no pool shutdown, no clean-up.
STUDY = textwrap.dedent("""
    import os, sys, time
    from deimos.study.grid.runner import _pool

    if __name__ == "__main__":
        pool = _pool(1, every_s=0.1)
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
