"""A run directory's integrity: one process at a time, resumes that match, logs that agree.

- :class:`RunLock`: an exclusive ``fcntl.flock`` on ``<dir>/.lock`` held while a run (or a
  study) works in the directory; a second process is refused with the holder's PID and host
  (:func:`lock_holder`), which the file holds only while the lock is held. The kernel
  drops the lock when its process dies, so a killed run never blocks the next one;
  :func:`lock_held` asks the kernel whether anyone holds it, so a PID reused since is not
  taken for the run.
- :func:`check_resume`: a resumed run must be the run the directory holds; the differing fields
  (:func:`differing_fields`) are named before anything is written.
- :func:`truncate_logs`: after a resume from the checkpoint of iteration ``k``, rows and records
  past ``k`` (and a partial last line) are dropped, so no iteration appears twice.
- :func:`list_checkpoints`, :func:`latest_checkpoint`: the run's ``checkpoints/model_<i>.pt``
  by iteration (without loading torch); :func:`checkpoint_iteration`: a checkpoint's ``i``.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import socket
import sys
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any, TextIO

from deimos.atomic import write_text_atomic

__all__ = ["RESUMABLE_FIELDS", "RunLock", "RunLockedError", "check_resume",
           "checkpoint_iteration", "device_key", "differing_fields", "latest_checkpoint",
           "list_checkpoints", "lock_held", "lock_holder", "truncate_logs"]

RESUMABLE_FIELDS = frozenset({"steps", "resume", "override", "progress", "threads", "out"})
"""TrainConfig fields a resume may change: the budget (to extend a run), whether to show
progress, the thread count and how the directory is spelt. Any other difference is refused
unless ``override``."""


ABSENT_MEANS = {"task_version": "v1", "task_settings": {}}
"""What a config.json written before a TrainConfig field existed meant by its absence: runs
made before task versions trained on task v1, with no task settings."""

DERIVED_FIELDS = frozenset({"sampler_settings"})
"""Fields the trainer derives and records beside the settings (the sampler's effective
hyper-parameters, task defaults included): compared only where both configs hold them, since
older ``config.json`` files and a study's requested settings lack them."""

_CKPT = re.compile(r"model_(\d+)\.pt$")


def list_checkpoints(out: str | Path) -> list[Path]:
    """Every ``out/checkpoints/model_<i>.pt``, by iteration."""
    folder = Path(out) / "checkpoints"
    found = [(int(m.group(1)), p) for p in folder.glob("model_*.pt")
             if (m := _CKPT.search(p.name))]
    return [p for _, p in sorted(found)]


def checkpoint_iteration(path: str | Path) -> int:
    """The iteration of a ``model_<i>.pt`` checkpoint, from its name; ValueError otherwise."""
    m = _CKPT.search(Path(path).name)
    if m is None:
        raise ValueError(f"{path} is not named as a checkpoint, model_<iteration>.pt")
    return int(m.group(1))


def latest_checkpoint(out: str | Path) -> Path | None:
    """The checkpoint with the highest iteration in ``out/checkpoints``, if any."""
    found = list_checkpoints(out)
    return found[-1] if found else None


def lock_holder(text: str) -> tuple[int, str | None] | None:
    """The ``(PID, host)`` a ``.lock`` file's text names; None when it names none.

    The lock writes ``"<pid> <host>"``; locks from before the host was recorded hold the PID
    alone (host None).
    """
    words = text.split()
    try:
        pid = int(words[0])
    except (ValueError, IndexError):
        return None
    return (pid, words[1] if len(words) > 1 else None) if pid > 0 else None


_LOCK_TABLE = Path("/proc/locks")


def lock_held(path: str | Path) -> bool | None:
    """Whether a process on this machine holds a ``flock`` on ``path`` now.

    Read from the kernel's lock table (Linux's ``/proc/locks``) without taking the lock, so
    it cannot race a run that is taking it. None where the table cannot say: none to read
    (another OS), or a holder with the file's inode on another device number (btrfs and
    overlayfs may report another device to ``stat`` than the table's); the caller then has
    only the PID the file names. Locks of processes in another PID namespace are not listed.
    """
    try:
        table = _LOCK_TABLE.read_text()
    except OSError:
        return None
    try:
        st = os.stat(path)
    except OSError:
        return False
    # A holder's line reads "<n>: FLOCK ADVISORY WRITE <pid> <maj>:<min>:<inode> ...";
    # a waiter's has "->" after its number.
    held = [words[5] for words in (line.split() for line in table.splitlines())
            if len(words) > 5 and words[1] == "FLOCK"]
    if device_key(st.st_dev, st.st_ino) in held:
        return True
    if any(k.rsplit(":", 1)[-1] == str(st.st_ino) for k in held):
        return None
    return False


def device_key(st_dev: int, st_ino: int) -> str:
    """A file's ``<major>:<minor>:<inode>`` as ``/proc/locks`` prints it (device in hex)."""
    return f"{os.major(st_dev):02x}:{os.minor(st_dev):02x}:{st_ino}"


class RunLockedError(RuntimeError):
    """Another live process holds the directory's lock."""


class RunLock:
    """An exclusive, non-blocking lock on ``<directory>/.lock`` (a context manager)."""

    def __init__(self, directory: str | Path, what: str = "run") -> None:
        self.path = Path(directory) / ".lock"
        self.what = what
        self._file: TextIO | None = None

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        f = self.path.open("a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = lock_holder(f.read())
            f.close()
            named = "PID unknown" if holder is None else f"PID {holder[0]}" + (
                f" on {holder[1]}" if holder[1] else "")
            raise RunLockedError(
                f"{self.what} directory {self.path.parent} is in use by another process "
                f"({named}); wait for it to finish or stop it first") from None
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()} {socket.gethostname()}\n")
        f.flush()
        self._file = f
        return self

    def __exit__(self, *exc: object) -> None:
        if self._file is not None:
            with contextlib.suppress(OSError):
                # The PID names the holder only while it holds the lock: a process that goes
                # on (a study's worker) must not look like it still works here.
                self._file.seek(0)
                self._file.truncate()
                self._file.flush()
                fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()
            self._file = None


def differing_fields(saved: dict[str, Any], requested: dict[str, Any],
                     may_differ: Collection[str]) -> list[str]:
    """The fields, other than ``may_differ`` and ``code``, where two run configs differ.

    Values compare as JSON, so a tuple equals the list that ``config.json`` holds; a field
    that one of them lacks has its :data:`ABSENT_MEANS` value, and a :data:`DERIVED_FIELDS`
    field counts only where both hold it.
    """
    def norm(config: dict[str, Any], key: str) -> Any:
        return json.loads(json.dumps(config.get(key, ABSENT_MEANS.get(key)), default=str))
    keys = (set(saved) | set(requested)) - (DERIVED_FIELDS - (set(saved) & set(requested)))
    return sorted(k for k in keys
                  if k not in may_differ and k != "code" and norm(saved, k) != norm(requested, k))


def check_resume(saved: dict[str, Any], requested: dict[str, Any], override: bool) -> list[str]:
    """The fields (other than :data:`RESUMABLE_FIELDS`) where ``requested`` differs from ``saved``.

    Raises:
        ValueError: Naming those fields with both values, unless ``override``.

    """
    differing = differing_fields(saved, requested, RESUMABLE_FIELDS)
    if differing and not override:
        detail = "; ".join(f"{k}: {saved.get(k, ABSENT_MEANS.get(k))!r} in config.json, "
                           f"{requested.get(k)!r} now" for k in differing)
        raise ValueError(f"--resume asks for a different run than the directory holds ({detail}). "
                         "Pass the same settings, or --override to resume with these anyway")
    return differing


def truncate_logs(out: Path, last_iteration: int, report: TextIO | None = None) -> None:
    """Drop progress rows and evaluation records past ``last_iteration`` and broken lines.

    What was dropped is said on ``report`` (default: standard error).
    """
    def row_kept(row: str, width: int) -> bool:
        it = _iteration(row.split(",")[0])
        return row.count(",") == width and it is not None and it <= last_iteration

    def record_kept(line: str) -> bool:
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            return False
        it = _iteration(record.get("iteration")) if isinstance(record, dict) else None
        return it is not None and it <= last_iteration

    _cut(out / "progress.csv", row_kept, True, last_iteration, report)
    _cut(out / "eval.jsonl", lambda line, _width: record_kept(line), False, last_iteration,
         report)


def _cut(path: Path, kept: Callable[[str, int], bool], has_header: bool, last: int,
         report: TextIO | None) -> None:
    """Rewrite ``path`` with its complete lines that ``kept(line, header commas)`` accepts.

    A last line without its newline was cut mid-write and always goes.
    """
    if not path.exists():
        return
    lines = path.read_text().split("\n")
    header = lines[:1] if has_header else []
    body = lines[len(header):-1]
    width = header[0].count(",") if header else 0
    keep = [line for line in body if kept(line, width)]
    dropped = len(body) - len(keep) + (1 if lines[-1].strip() else 0)
    if dropped:
        write_text_atomic(path, "".join(line + "\n" for line in [*header, *keep]))
        print(f"resume: dropped {dropped} line(s) of {path.name} past iteration {last} or cut "
              "mid-write", file=report or sys.stderr)


def _iteration(value: Any) -> int | None:
    try:
        return int(value)
    except (TypeError, ValueError):
        return None
