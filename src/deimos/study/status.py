"""``deimos status``: where each run of a study stands, without disturbing it.

A long study is watched from another shell: per run, whether it finished, runs or stopped, its
iteration against its budget, its newest checkpoint (where a resume would start), how recently
it wrote, its pace over its last iterations and the time left at that pace. Nothing here takes
a lock or loads torch: a run is *running* when the PID in its ``.lock`` is a live process (runs
from commits before the run lock have none, and show *unfinished* with their last write's age).
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

from deimos.rundir import latest_checkpoint

__all__ = ["RunStatus", "run_status", "study_status"]


@dataclass(frozen=True)
class RunStatus:
    """One run directory's state, as :func:`run_status` reads it."""

    method: str
    seed: int
    state: str
    """``done``, ``running``, ``stopped``, ``not started``, or ``unfinished`` where the run has
    no lock to tell running from stopped."""
    iterations_done: int
    iterations_total: int
    checkpoint: int | None
    """The newest checkpoint's iteration (None without one)."""
    last_write_s: float | None
    """Seconds since ``progress.csv`` was last written (None without it)."""
    iterations_per_min: float | None
    """The pace over the last ``recent`` logged iterations (None with fewer than two)."""

    @property
    def minutes_left(self) -> float | None:
        """Minutes to the budget at the recent pace (0 once done; None without a pace)."""
        if self.state == "done":
            return 0.0
        if not self.iterations_per_min:
            return None
        return max(0, self.iterations_total - self.iterations_done) / self.iterations_per_min


def run_status(run: str | Path, recent: int = 10, now: float | None = None) -> RunStatus:
    """The state of the run in ``run`` (``<study>/<method>/seed<k>``).

    Raises:
        ValueError: If ``run`` has no readable ``config.json`` with the budget's fields, or
            its ``progress.csv`` has no ``iteration`` and ``time`` columns.

    """
    run = Path(run)
    now = time.time() if now is None else now
    total = _budget(run / "config.json")
    iterations, times = _progress(run / "progress.csv")
    progress = run / "progress.csv"
    last_write = now - progress.stat().st_mtime if progress.exists() else None
    pace = None
    tail = sorted(zip(iterations, times, strict=True))[-max(2, recent):]
    if len(tail) >= 2 and tail[-1][1] > tail[0][1]:
        pace = 60 * (tail[-1][0] - tail[0][0]) / (tail[-1][1] - tail[0][1])
    ckpt = latest_checkpoint(run)
    return RunStatus(
        method=run.parent.name, seed=int(run.name[4:]) if run.name[4:].isdigit() else -1,
        state=_state(run, bool(iterations)), iterations_done=max(iterations, default=-1) + 1,
        iterations_total=total, checkpoint=int(ckpt.stem[6:]) if ckpt else None,
        last_write_s=last_write, iterations_per_min=pace)


def study_status(study: str | Path, recent: int = 10) -> list[RunStatus]:
    """:func:`run_status` of every ``<method>/seed<k>`` with a ``config.json`` under ``study``."""
    study = Path(study)
    if not study.is_dir():
        raise ValueError(f"study directory {study} does not exist")
    now = time.time()
    runs = sorted(p.parent for p in study.glob("*/seed*/config.json"))
    return [run_status(run, recent, now) for run in runs]


def _budget(config: Path) -> int:
    """PPO iterations of the run's budget, as ``TrainConfig.iterations`` computes them."""
    try:
        cfg = json.loads(config.read_text())
        steps = cfg["steps"] / (cfg["num_envs"] * cfg["ppo"]["num_steps_per_env"])
    except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError) as exc:
        raise ValueError(f"{config}: not a run's config.json with steps, num_envs and "
                         f"ppo.num_steps_per_env ({exc!r})") from None
    return max(1, math.ceil(steps))


def _progress(path: Path) -> tuple[list[int], list[float]]:
    """Each logged row's iteration and wall time (a resume's repeated rows: the later one)."""
    if not path.exists():
        return [], []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if not {"iteration", "time"} <= set(reader.fieldnames or ()):
            raise ValueError(f"{path}: no 'iteration' and 'time' columns")
        rows = {}
        for line, r in enumerate(reader, 2):
            if None in r.values():
                continue  # a row with fields missing: a last line cut mid-write
            try:
                rows[int(float(r["iteration"]))] = float(r["time"])
            except ValueError:
                raise ValueError(f"{path}:{line}: iteration {r['iteration']!r} or time "
                                 f"{r['time']!r} is not a number") from None
    return list(rows), list(rows.values())


def _state(run: Path, started: bool) -> str:
    if (run / "done.json").exists():
        return "done"
    lock = run / ".lock"
    if lock.exists():
        try:
            pid = int(lock.read_text().split()[0])
        except (OSError, ValueError, IndexError):
            pid = 0
        return "running" if pid > 0 and _alive(pid) else ("stopped" if started else
                                                         "not started")
    return "unfinished" if started else "not started"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True
