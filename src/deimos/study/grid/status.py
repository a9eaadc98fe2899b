"""``deimos status``: where each run of a study stands, without disturbing it.

A long study is watched from another shell: per run, whether it finished, runs, stopped or
failed, its iteration against its budget, its newest checkpoint (where a resume would start),
how recently it wrote, its pace over its last iterations and the time left at that pace.
Nothing here takes a lock or writes a file. A run is *running* when a process on this host
holds its ``.lock`` (the kernel's lock table says so; where there is none, when the PID the
lock names is alive: the lock holds a PID and host only while held; runs from commits before
the run lock have no lock, and show *unfinished* with their last write's age), *elsewhere*
when it names another host (a Ray cluster's worker), whose processes cannot be checked from
here, *evaluating* when it runs with every iteration logged (training is over; its last
evaluations run, the final one as long as many iterations, before ``done.json``), and
*failed* when the study's ``failures.jsonl`` lists it and it does not run. The pace is the
median over the last iterations, so that the hours a stopped run stood still do not count.
"""

from __future__ import annotations

import itertools
import json
import os
import re
import socket
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rich import box
from rich.table import Table

from deimos.rundir import checkpoint_iteration, latest_checkpoint, lock_held, lock_holder
from deimos.train.config import saved_iterations
from deimos.train.final_eval import PARTIAL, kept_count
from deimos.train.progress import progress_column

__all__ = ["RunStatus", "run_status", "status_footer", "status_table", "study_status"]


@dataclass(frozen=True)
class RunStatus:
    """One run directory's state, as :func:`run_status` reads it."""

    method: str
    seed: int
    state: str
    """``done``, ``running``, ``evaluating`` (running, past its last iteration: its last
    evaluations), ``stopped``, ``failed``, ``not started``, ``unfinished`` where the
    run has no lock to tell running from stopped, ``elsewhere`` where a process on another host
    holds it (see ``host``), or ``unreadable`` (see ``problem``)."""
    iterations_done: int
    iterations_total: int
    checkpoint: int | None
    """The newest checkpoint's iteration (None without one)."""
    last_write_s: float | None
    """Seconds since ``progress.csv`` was last written (None without it)."""
    iterations_per_min: float | None
    """The median pace over the last ``recent`` logged iterations (None with fewer than two)."""
    problem: str | None = None
    """Why an ``unreadable`` run could not be read."""
    host: str | None = None
    """The host an ``elsewhere`` run's lock names."""
    final_cells: int | None = None
    """Cells of the final evaluation done and kept for a resume (None: none kept)."""

    @property
    def minutes_left(self) -> float | None:
        """Minutes to the budget at the recent pace (0 once done; None without a pace).

        None too once every iteration is logged but the run is not done: its last evaluations
        (the final one minutes long) are ahead, and no iteration's pace tells how long.
        """
        if self.state == "done":
            return 0.0
        if self.iterations_done >= self.iterations_total or not self.iterations_per_min:
            return None
        return max(0, self.iterations_total - self.iterations_done) / self.iterations_per_min


_SEED = re.compile(r"seed(\d+)")
"""A run directory's name."""


def run_status(run: str | Path, recent: int = 10, now: float | None = None,
               failed: bool = False) -> RunStatus:
    """The state of the run in ``run`` (``<study>/<method>/seed<k>``).

    ``failed``: the study recorded the run as failed (it shows so unless it runs again).

    Raises:
        ValueError: If ``run`` is not named ``seed<k>``, has no readable ``config.json`` with
            the budget's fields, or its ``progress.csv`` has no ``iteration`` and ``time``
            columns or a row that is not numbers.

    """
    run = Path(run)
    seed = _seed(run)
    if seed is None:
        raise ValueError(f"{run}: a run directory is named seed<k>, e.g. seed0")
    now = time.time() if now is None else now
    total = _budget(run / "config.json")
    progress = run / "progress.csv"
    rows = _progress(progress)
    last_write = now - progress.stat().st_mtime if progress.exists() else None
    ckpt = latest_checkpoint(run)
    state, host = _state(run, bool(rows))
    logged = max(rows, default=-1) + 1
    if state == "running" and logged >= total:
        state = "evaluating"
    return RunStatus(
        method=run.parent.name, seed=seed,
        state="failed" if failed and state in ("stopped", "unfinished") else state,
        iterations_done=logged, iterations_total=total,
        checkpoint=checkpoint_iteration(ckpt) if ckpt else None, last_write_s=last_write,
        iterations_per_min=_pace(rows, recent), host=host,
        final_cells=None if state == "done" else kept_count(run / PARTIAL))


def study_status(study: str | Path, recent: int = 10) -> list[RunStatus]:
    """:func:`run_status` of every ``<method>/seed<k>`` with a ``config.json`` under ``study``.

    Sorted by method and seed; a run that cannot be read is ``unreadable``, with its problem,
    instead of hiding the others.
    """
    study = Path(study)
    if not study.is_dir():
        raise ValueError(f"study directory {study} does not exist")
    now = time.time()
    failed = _failed(study / "failures.jsonl")
    runs = sorted((run.parent.name, seed, run) for run in
                  (p.parent for p in study.glob("*/seed*/config.json"))
                  if (seed := _seed(run)) is not None)
    out = []
    for method, seed, run in runs:
        key = (method, seed)
        try:
            out.append(run_status(run, recent, now, failed=key in failed))
        except ValueError as exc:
            out.append(RunStatus(key[0], key[1], "unreadable", 0, 0, None, None, None,
                                 problem=str(exc)))
    return out


STATES = ("done", "running", "evaluating", "elsewhere", "stopped", "failed", "unfinished",
          "not started", "unreadable")
"""Every state a run can be in, in the order ``deimos status`` counts them."""


def status_table(runs: Sequence[RunStatus], study_dir: str | Path, recent: int) -> Table:
    """``deimos status``'s table: one row per run of :func:`study_status`, with a caption."""
    table = Table(title=f"Study {study_dir}", box=box.SIMPLE_HEAD, show_edge=False,
                  padding=(0, 1, 0, 0), caption="written: how long ago progress.csv last "
                  f"was; it/min: the median over the last {recent} logged iterations; min "
                  "left: at that pace (evaluations still ahead add to it); evaluating: "
                  "training is over and its last evaluations run; final cells: of the final "
                  "evaluation, done and kept for a resume")
    for name in ("method", "seed", "state", "iteration", "ckpt", "written", "it/min", "min left"):
        table.add_column(name, no_wrap=True)
    for r in runs:
        moving = r.state not in ("done", "unreadable") and r.minutes_left is not None
        shown = "-" if r.state == "unreadable" else f"{r.iterations_done}/{r.iterations_total}"
        state = f"on {r.host}" if r.state == "elsewhere" else r.state
        if r.final_cells:
            state += f", {r.final_cells} final cell{'s' if r.final_cells > 1 else ''}"
        table.add_row(r.method, str(r.seed), state, shown,
                      "-" if r.checkpoint is None else str(r.checkpoint),
                      "-" if r.last_write_s is None else _ago(r.last_write_s),
                      f"{r.iterations_per_min:.2f}" if moving else "-",
                      f"{r.minutes_left:.0f}" if moving else "-")
    return table


def status_footer(runs: Sequence[RunStatus]) -> list[str]:
    """The lines under the table: each unreadable run's problem, then a count per state."""
    lines = [f"{r.method} seed {r.seed}: unreadable: {r.problem}" for r in runs if r.problem]
    states = [r.state for r in runs]
    counts = ", ".join(f"{states.count(s)} {s}" for s in STATES if s in states)
    return [*lines, f"{len(runs)} run(s): {counts}"]


def _ago(seconds: float) -> str:
    """How long ago: ``"40 s"``, ``"12 min"`` or ``"3.5 h"``."""
    if seconds < 90:
        return f"{max(0.0, seconds):.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def _seed(run: Path) -> int | None:
    """The seed a run directory ``seed<k>`` is named for; None for another name."""
    match = _SEED.fullmatch(run.name)
    return None if match is None else int(match.group(1))


def _pace(rows: dict[int, float], recent: int) -> float | None:
    """Iterations per minute: the median over the last ``recent`` steps between logged rows."""
    tail = sorted(rows.items())[-max(2, recent + 1):]
    per_iteration = [(t1 - t0) / (i1 - i0) for (i0, t0), (i1, t1) in itertools.pairwise(tail)]
    if not per_iteration:
        return None
    seconds = statistics.median(per_iteration)
    return 60 / seconds if seconds > 0 else None


def _failed(path: Path) -> set[tuple[str, int]]:
    """The (method, seed) pairs a study's ``failures.jsonl`` lists (older lines: sampler)."""
    out = set()
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
                out.add((str(rec.get("method", rec.get("sampler"))), int(rec["seed"])))
            except (ValueError, KeyError, TypeError, AttributeError):
                continue  # a line cut mid-write
    return out


def _budget(config: Path) -> int:
    """PPO iterations of the run's budget, as ``TrainConfig.iterations`` computes them."""
    try:
        return saved_iterations(json.loads(config.read_text()))
    except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError) as exc:
        raise ValueError(f"{config}: not a run's config.json with steps, num_envs and "
                         f"ppo.num_steps_per_env ({exc!r})") from None


def _progress(path: Path) -> dict[int, float]:
    """Each logged iteration's wall time (rows a resume repeated: the later one)."""
    if not path.exists():
        return {}
    return progress_column(path, "time")


def _state(run: Path, started: bool) -> tuple[str, str | None]:
    """The run's state, and the host its lock names when that is another one."""
    if (run / "done.json").exists():
        return "done", None
    lock = run / ".lock"
    if not lock.exists():
        return ("unfinished" if started else "not started"), None
    try:
        holder = lock_holder(lock.read_text())
    except OSError:
        holder = None
    if holder is not None and holder[1] not in (None, socket.gethostname()):
        return "elsewhere", holder[1]
    held = lock_held(lock)  # None: no kernel lock table here, so the PID decides
    if held is None:
        held = holder is not None and _alive(holder[0])
    if held:
        return "running", None
    return ("stopped" if started else "not started"), None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True
