"""What a run reports while it trains: ``progress.csv`` rows and the progress bar."""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path
from typing import TextIO

from deimos.train.config import TrainConfig

__all__ = ["CellReport", "ProgressBar", "append_progress", "progress_column", "progress_number",
           "read_progress"]


def append_progress(path: Path, it: int, losses: dict, stats: dict,
                     columns: tuple[str, ...]) -> None:
    """One CSV row per iteration with a fixed header (empty where a value is absent).

    The header is PPO's losses and ``columns``, every statistic the env's director can report.
    """
    values = {"iteration": it, "time": time.time(), **losses, **stats}
    if path.exists():
        with path.open() as f:
            header = f.readline().strip().split(",")
    else:
        header = ["iteration", "time", *sorted(losses), *columns]
        path.write_text(",".join(header) + "\n")
    with path.open("a") as f:
        f.write(",".join("" if values.get(k) is None else f"{values[k]}" for k in header) + "\n")


def read_progress(path: Path, needed: tuple[str, ...] = ("iteration",),
                  ) -> dict[int, dict[str, str]]:
    """A ``progress.csv``'s rows by iteration: the later row where a resume repeated one.

    A row with fields missing (a last line cut mid-write) is left out; an empty file has no
    rows. Raises ValueError, naming the file, where a column of ``needed`` is absent or an
    iteration is not a number.
    """
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None:
            return {}  # nothing written yet
        missing = [c for c in needed if c not in reader.fieldnames]
        if missing:
            raise ValueError(f"{path}: no {' or '.join(repr(c) for c in missing)} column")
        rows: dict[int, dict[str, str]] = {}
        for line, r in enumerate(reader, 2):
            if None in r.values():
                continue
            try:
                rows[int(float(r["iteration"]))] = r
            except ValueError:
                raise ValueError(f"{path}:{line}: iteration {r['iteration']!r} is not a "
                                 "number") from None
    return rows


def progress_number(path: Path, iteration: int, column: str, value: str) -> float:
    """One ``progress.csv`` field as a float; ValueError naming the file and field if not one."""
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"{path}: iteration {iteration}, column {column!r}: {value!r} is not a "
                         "number") from None


def progress_column(path: Path, column: str) -> dict[int, float]:
    """One ``progress.csv`` column as floats by iteration, where it holds a value.

    Read by :func:`read_progress`; ValueError, naming the file, where the column is absent or a
    field is not a number.
    """
    return {it: progress_number(path, it, column, r[column])
            for it, r in read_progress(path, ("iteration", column)).items() if r[column] != ""}


class ProgressBar:
    """A rich progress bar of a run's iterations with its env-steps/s, on standard error."""

    def __init__(self, cfg: TrainConfig, start: int) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        self.per_it = cfg.num_envs * cfg.ppo.num_steps_per_env
        self.t0, self.start = time.time(), start
        from rich.console import Console

        # On standard error: rsl_rl's console output (standard output) is dropped meanwhile.
        self.bar = Progress(TextColumn(f"{cfg.task} {cfg.sampler} seed {cfg.seed}"), BarColumn(),
                            MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                            TimeElapsedColumn(), TimeRemainingColumn(),
                            console=Console(stderr=True))
        self.task = self.bar.add_task("train", total=cfg.iterations, completed=start, rate="")
        self.bar.start()

    def advance(self, done: int) -> None:
        """Show ``done`` iterations and the env-steps/s since the bar started."""
        rate = (done - self.start) * self.per_it / max(time.time() - self.t0, 1e-9)
        self.bar.update(self.task, completed=done, rate=f"{rate:,.0f} steps/s")

    def close(self) -> None:
        """Stop drawing the bar."""
        self.bar.stop()


class CellReport:
    """One line per cell of the final evaluation, on standard error, with its minutes.

    The progress bar ends with the last iteration, and the final evaluation (every cell at
    several times the usual env-steps) then runs for minutes: these lines show it works.
    """

    def __init__(self, cells: int, env_steps: int, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.monotonic()
        print(f"final evaluation: {cells} cell(s) of {env_steps:,} env-steps each",
              file=self.stream, flush=True)

    def __call__(self, index: int, cells: int, record: dict[str, float | str]) -> None:
        """Report cell ``index`` of ``cells``: its terrain, period, crashes and the clock."""
        now = time.monotonic()
        print(f"  [{index + 1}/{cells}] {record['terrain']}, T = {record['goal_period']:g} s: "
              f"{record['crashes']:.0f} crashes ({(now - self.t0) / 60:.1f} min)",
              file=self.stream, flush=True)
        self.t0 = now
