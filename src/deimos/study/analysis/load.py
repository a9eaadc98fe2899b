"""A study's files as one long table of run, cell, iteration, metric and value, and the rest.

Every run of a study writes ``<method>/seed<k>/eval.jsonl`` (the evaluations during training),
``final_eval.jsonl`` (the final policy), ``progress.csv`` (one row per PPO iteration) and
``config.json``; a collected DEIMOS run also has ``fear_thresholds.csv``
(:mod:`deimos.study.grid.rescore`). :func:`load_study` reads them once into a
:class:`StudyData`, which every analysis reads; nothing after it opens a file. A run killed
between an evaluation and its next checkpoint repeats that evaluation after ``--resume``:
everywhere, the later record of an iteration replaces the earlier one
(:meth:`Observations.by_iteration`).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np

from deimos.study.analysis.stats import PAPER_POINTS, paper_aggregate
from deimos.study.definition import Cell
from deimos.train.progress import progress_number, read_progress

__all__ = ["Cell", "Observation", "Observations", "Run", "StudyData", "check_runs",
           "goal_groups", "load_evals", "load_study", "number", "run_columns"]

Run = tuple[str, int]
"""(method, seed)."""

V = TypeVar("V")

_KEYS = ("iteration", "terrain", "goal_period")
"""What places an evaluation record: its iteration and its cell."""


class Observation(NamedTuple):
    """One value of one evaluation: a row of the long table."""

    record: int
    """The evaluation (one line of a run's file) it comes from, in reading order."""
    method: str
    seed: int
    terrain: str
    goal_period: float
    iteration: int
    metric: str
    value: float
    """NaN where the record's value is a JSON null (a value its writer could not give)."""


def number(value: float | None) -> float:
    """A record's value as a float; a JSON null (a value the writer could not give) is NaN."""
    return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Observations:
    """The long table of a study's evaluation records, ``eval.jsonl`` or ``final_eval.jsonl``."""

    rows: tuple[Observation, ...]

    @classmethod
    def from_records(cls, records: Iterable[Mapping[str, Any]]) -> Observations:
        """The long table of :func:`load_evals`' records (numeric fields only)."""
        rows = []
        for i, r in enumerate(records):
            head = (i, r["sampler"], r["seed"], r["terrain"], r["goal_period"],
                    int(r["iteration"]))
            rows += [Observation(*head, k, number(v)) for k, v in r.items()
                     if k not in ("sampler", "seed", *_KEYS)
                     and (v is None or isinstance(v, int | float))]
        return cls(tuple(rows))

    def records(self) -> list[dict[str, Any]]:
        """The wide form: per evaluation, ``sampler``, ``seed``, cell, iteration and values."""
        out: dict[int, dict[str, Any]] = {}
        for o in self.rows:
            out.setdefault(o.record, {"sampler": o.method, "seed": o.seed, "terrain": o.terrain,
                                      "goal_period": o.goal_period, "iteration": o.iteration}
                           )[o.metric] = o.value
        return list(out.values())

    def without(self, excluded: set[tuple[Cell, Run]]) -> Observations:
        """The table without the ``(cell, run)`` pairs ``excluded``."""
        return Observations(tuple(o for o in self.rows if ((o.terrain, o.goal_period),
                                                            (o.method, o.seed)) not in excluded))

    def goal_groups(self) -> list[str]:
        """The goal groups named by ``goal_reward/<group>`` metrics, sorted."""
        return goal_groups([{o.metric: None} for o in self.rows])

    def by_iteration(self, keys: Sequence[str], value: Callable[[dict[str, Any]], V],
                     ) -> dict[Cell, dict[Run, list[V]]]:
        """Cell -> run -> ``value(record)`` by iteration, one per iteration (the later wins).

        Only the records that have every one of ``keys`` count.
        """
        points: dict[Cell, dict[Run, dict[int, V]]] = defaultdict(lambda: defaultdict(dict))
        for r in self.records():
            if all(k in r for k in keys):
                points[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])][
                    r["iteration"]] = value(r)
        return {cell: {run: [pts[i] for i in sorted(pts)] for run, pts in runs.items()}
                for cell, runs in points.items()}

    def series(self, metric: str) -> dict[Cell, dict[Run, list[float]]]:
        """Cell -> run -> ``metric`` by iteration, from the records that have it."""
        return self.by_iteration([metric], lambda r: r[metric])

    def aggregates(self, metric: str) -> dict[Cell, dict[Run, float]]:
        """Cell -> run -> the paper aggregate of ``metric`` (:func:`paper_aggregate`)."""
        return {cell: {run: paper_aggregate(values) for run, values in runs.items()}
                for cell, runs in self.series(metric).items()}

    def short_series(self, min_points: int, warnings: list[str]) -> set[tuple[Cell, Run]]:
        """Warn where a cell's series differ in length or are shorter than :data:`PAPER_POINTS`.

        Returns the ``(cell, run)`` pairs with fewer than ``min_points`` points, to leave out.
        """
        excluded = set()
        for cell, runs in sorted(self.series("crashes").items()):
            lengths = {run: len(v) for run, v in runs.items()}
            short = sorted(f"{s} seed {k} ({n})" for (s, k), n in lengths.items()
                           if n < PAPER_POINTS)
            if len(set(lengths.values())) > 1 or short:
                warnings.append(
                    f"{cell[0]}, T = {cell[1]} s: evaluation series of {min(lengths.values())}"
                    f"-{max(lengths.values())} points; shorter than the paper's {PAPER_POINTS}: "
                    f"{', '.join(short) or 'none'}")
            excluded |= {(cell, run) for run, n in lengths.items() if n < min_points}
        return excluded


def load_evals(study: str | Path, name: str = "eval.jsonl",
               warnings: list[str] | None = None) -> list[dict]:
    """Every record of every run's ``name`` under ``study`` (``<method>/seed<k>/<name>``).

    ``name`` is ``eval.jsonl`` (the evaluations during training) or ``final_eval.jsonl``. A line
    that is not a JSON record of an evaluation (e.g. cut mid-write) is skipped; ``file:line``
    and why are appended to ``warnings``.
    """
    rows = []
    for path in sorted(Path(study).glob(f"*/seed*/{name}")):
        sampler, seed = path.parent.parent.name, int(path.parent.name[4:])
        for line_no, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                if not isinstance(record, dict):
                    raise ValueError("not an object")
                missing = [k for k in _KEYS if k not in record]
                if missing:
                    raise ValueError(f"no {', '.join(missing)}")
            except ValueError as exc:
                if warnings is not None:
                    warnings.append(f"{path}:{line_no}: skipped, not a JSON record ({exc})")
                continue
            rows.append({"sampler": sampler, "seed": seed, **record})
    return rows


def goal_groups(records: Iterable[dict]) -> list[str]:
    """The goal groups named by ``goal_reward/<group>`` keys, sorted."""
    return sorted({k[len("goal_reward/"):] for r in records for k in r
                   if k.startswith("goal_reward/")})


def run_columns(path: Path) -> dict[str, np.ndarray]:
    """One run's ``progress.csv`` as ``{column: values by iteration}`` (NaN where empty).

    Rows repeated by a resume (same iteration) keep the last one, a row cut mid-write is left
    out (:func:`deimos.train.progress.read_progress`); ``{}`` without rows. ValueError, naming the
    file, at a field that is not a number.
    """
    by_it = read_progress(path)
    if not by_it:
        return {}
    n = max(by_it) + 1
    cols: dict[str, np.ndarray] = {}
    for it, r in by_it.items():
        for k, v in r.items():
            if k in ("iteration", "time") or v == "":
                continue
            cols.setdefault(k, np.full(n, np.nan))[it] = progress_number(path, it, k, v)
    return cols


def check_runs(study: Path, warnings: list[str]) -> None:
    """Refuse runs of several tasks (a report is per task); warn of unfinished runs."""
    tasks: dict[str, list[str]] = {}
    for path in sorted(study.glob("*/seed*/config.json")):
        run = f"{path.parent.parent.name}/{path.parent.name}"
        try:
            task = str(json.loads(path.read_text()).get("task"))
        except (OSError, ValueError):
            warnings.append(f"{path}: not a readable config.json")
            continue
        tasks.setdefault(task, []).append(run)
        if not (path.parent / "done.json").exists():
            warnings.append(f"{run} is unfinished (no done.json): its numbers may still change")
    if len(tasks) > 1:
        raise ValueError(f"{study} holds runs of {len(tasks)} tasks, and a report is per task: "
                         + "; ".join(f"{t}: {', '.join(runs)}" for t, runs in tasks.items()))


@dataclass(frozen=True)
class StudyData:
    """Everything the analysis reads of a study, read once by :func:`load_study`."""

    root: Path
    evals: Observations
    """The evaluations during training, without the series ``min_points`` leaves out."""
    finals: Observations
    """The final policies' evaluations (``final_eval.jsonl``)."""
    progress: Mapping[Run, dict[str, np.ndarray]]
    """Each run's ``progress.csv`` (:func:`run_columns`), in the order of their paths."""
    configs: Mapping[Run, Any]
    """Each run's parsed ``config.json``, or the exception that reading it raised."""
    samplers: Mapping[str, str]
    """Each method directory's sampler: the first readable config's, else its name."""
    finished: tuple[Run, ...]
    """The runs with ``done.json``."""
    rescored: Mapping[str, list[dict]]
    """Per method, each run's collected ``fear_thresholds.csv`` table, by seed directory."""
    warnings: tuple[str, ...]
    min_points: int = 0
    plan_text: str | None = None
    """The study folder's ``PLAN.md`` (its pre-registered plan), None where it has none."""

    def curves(self) -> dict[str, list[dict[str, np.ndarray]]]:
        """Method -> one :func:`run_columns` per run that logged an iteration."""
        out: dict[str, list[dict[str, np.ndarray]]] = defaultdict(list)
        for run, cols in self.progress.items():
            if cols:
                out[run[0]].append(cols)
        return out

    def config_path(self, run: Run) -> Path:
        """Where ``run``'s ``config.json`` is (or would be)."""
        return self.root / run[0] / f"seed{run[1]}" / "config.json"


def _configs(study: Path) -> dict[Run, Any]:
    out: dict[Run, Any] = {}
    for path in sorted(study.glob("*/seed*/config.json")):
        try:
            out[(path.parent.parent.name, int(path.parent.name[4:]))] = json.loads(
                path.read_text())
        except (OSError, ValueError) as exc:
            out[(path.parent.parent.name, int(path.parent.name[4:]))] = exc
    return out


def _samplers(study: Path, configs: Mapping[Run, Any]) -> dict[str, str]:
    """A method's sampler is the one its runs' ``config.json`` names (a labelled variant's too)."""
    out = {}
    for method in sorted(p.name for p in study.iterdir() if p.is_dir()):
        named = [c.get("sampler") for (m, _), c in sorted(
            configs.items(), key=lambda kv: f"seed{kv[0][1]}") if m == method
            and isinstance(c, dict)]
        out[method] = next((s for s in named if isinstance(s, str)), method)
    return out


def load_study(study: str | Path, min_points: int = 0) -> StudyData:
    """Read a study's runs; ValueError where it has no evaluation or runs of several tasks.

    Runs whose evaluation series in a cell has fewer than ``min_points`` points are left out of
    that cell. Skipped lines and unequal or short series are listed in ``warnings``.
    """
    from deimos.study.grid.rescore import CSV_NAME, read_threshold_csv

    study = Path(study)
    warnings: list[str] = []
    check_runs(study, warnings)
    evals = Observations.from_records(load_evals(study, warnings=warnings))
    if not evals.rows:
        raise ValueError(f"no evaluation records under {study} (<method>/seed<k>/eval.jsonl)")
    evals = evals.without(evals.short_series(min_points, warnings))
    configs = _configs(study)
    progress = {(p.parent.parent.name, int(p.parent.name[4:])): run_columns(p)
                for p in sorted(study.glob("*/seed*/progress.csv"))}
    rescored: dict[str, list[dict]] = {}
    for path in sorted(study.glob(f"*/seed*/{CSV_NAME}")):
        rescored.setdefault(path.parent.parent.name, [])
    for method in rescored:
        rescored[method] = [read_threshold_csv(p)
                            for p in sorted((study / method).glob(f"seed*/{CSV_NAME}"))]
    return StudyData(
        root=study, evals=evals, finals=Observations.from_records(
            load_evals(study, "final_eval.jsonl")),
        progress=progress, configs=configs, samplers=_samplers(study, configs),
        finished=tuple((p.parent.parent.name, int(p.parent.name[4:]))
                       for p in sorted(study.glob("*/seed*/done.json"))),
        rescored=rescored, warnings=tuple(warnings), min_points=min_points,
        plan_text=(study / "PLAN.md").read_text() if (study / "PLAN.md").is_file() else None)
