"""What produced a result: the commit of the package's source, versions, CPU and kernels.

Recorded in every run's ``config.json`` so that a study can show that all runs of one method
came from the same code, and which runs can repeat each other bit for bit: torch's AVX2 and
AVX-512 kernels round float32 sums differently.
"""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["code_version", "cpu_kernels", "cpu_model"]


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


def cpu_model() -> str | None:
    """The CPU's model name (Linux's ``/proc/cpuinfo``, else the platform's); None if unknown."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or None


def cpu_kernels() -> str:
    """The CPU kernels torch runs (``AVX2``, ``AVX512``, ...; ``ATEN_CPU_CAPABILITY`` sets it)."""
    import torch  # here: reading a run's provenance needs no torch

    return torch.backends.cpu.get_cpu_capability()


def code_version() -> dict[str, str | bool | None]:
    """``git_commit``, ``git_dirty``, ``package``, versions, ``cpu`` and ``cpu_kernels``.

    The versions are torch's, mujoco's and rsl-rl's; the CPU fields are :func:`cpu_model` and
    :func:`cpu_kernels`.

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
        "cpu": cpu_model(),
        "cpu_kernels": cpu_kernels(),
    }
