"""What code produced a result: the git commit of the package's source tree and the versions.

Recorded in every run's ``config.json`` so that a study can show that all runs of one method
came from the same code.
"""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["code_version"]


def _git(args: list[str], cwd: Path) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True,
                              timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def code_version() -> dict[str, str | bool | None]:
    """``git_commit``, ``git_dirty``, ``package`` and the torch, mujoco and rsl-rl versions.

    The commit is that of the git tree holding the imported ``deimos`` package (a worktree's own
    commit when run from one); ``None`` outside a git checkout (an installed wheel). ``git_dirty``
    is True when tracked files differ from that commit; untracked files do not count.
    """
    src = Path(__file__).resolve().parent
    commit = _git(["rev-parse", "HEAD"], src)
    status = _git(["status", "--porcelain", "--untracked-files=no"], src) if commit else None
    return {
        "git_commit": commit,
        "git_dirty": None if status is None else bool(status),
        "package": _version("deimos-rl"),
        "torch": _version("torch"),
        "mujoco": _version("mujoco"),
        "rsl_rl": _version("rsl-rl-lib"),
    }
