"""The quad-arm study's queue: its runs in order, and which of them to start next.

Run:  python tools/queue_plan.py RUNS [--minutes-left M] [--plan]
      [--pair-minutes 95] [--solo-minutes 65]

``tools/queue.sh`` asks it for the next unit of work and starts what it prints: one line per
``deimos study`` process, ``<group> <log name> <arguments>``. Two runs at once, one thread each,
get the most out of two cores; but a session's end cuts off a pair that cannot finish before it,
and the machine is often not kept. So with ``--minutes-left`` below a pair's time but above a
single run's, the next run goes alone on every core (``--workers 1``), which finishes in about
two thirds of a pair's time. Prints nothing when every run is finished. ``--plan`` prints the
whole order of units instead, as if each took its estimated time. A run that resumes from a
checkpoint needs only the share of a run's time still to go, read from the finished runs' own
clocks (``left``), so a resumed pair is not mistaken for a full one.

Every run of one method comes from one commit, named here by its *group*: ``paper`` for the
paper's six methods, ``later`` for the tau sweep and the extra methods. Which commit each group
is, ``queue.sh`` reads from ``STUDY_COMMIT_PAPER`` and ``STUDY_COMMIT_LATER``
(``results/README.md`` names those of results/v1's runs). The two commits' CLIs differ
(``BASE_ARGS``), and only the later one's studies lock the study directory, so two runs at once
are one grid (the same group, and the same seed or the same method) or two one-run studies of
which at most one is the later group's.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import statistics
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

CELLS = "medium:0.5,medium:2,medium:10,easy:2,hard:2"
PAPER, LATER = "paper", "later"
"""The groups: the runs of the paper's six methods, and those of the methods added later."""
BASE_ARGS = {  # the two commits' CLIs name the same settings differently
    PAPER: ["--task", "quad-arm", "--steps", "13e6", "--cells", CELLS],
    LATER: ["--train.task", "quad-arm", "--train.steps", "13e6", "--train.eval.cells", CELLS],
}


@dataclass(frozen=True)
class Run:
    """One run of the study: its group, a method (its directory name), a seed, how to ask."""

    group: str
    """``PAPER`` or ``LATER``: which of the study's two commits it runs from."""
    name: str
    seed: int
    spec: str = ""
    """The ``--samplers`` item (``label=sampler`` for a variant); the name if empty."""
    args: str = ""
    """The ``--sampler-args`` item (``name:k=v,...``), if any."""

    @property
    def sampler(self) -> str:
        """The ``--samplers`` item."""
        return self.spec or self.name

    def directory(self, runs: Path) -> Path:
        """The run's directory in the study directory ``runs``."""
        return runs / self.name / f"seed{self.seed}"


def _grid(group: str, methods: list[tuple[str, str, str]], seeds: range) -> list[Run]:
    """A study's runs in its own order, seed by seed."""
    return [Run(group, name, k, spec, args) for k in seeds for name, spec, args in methods]


QUEUE: list[Run] = [
    *_grid(PAPER, [("deimos-canonical", "", ""), ("cl", "", ""), ("deimos-min-threshold", "", ""),
                 ("rnd", "", "")], range(3)),
    *_grid(PAPER, [("uniform", "", ""), ("deimos", "", "")], range(10)),
    *_grid(LATER, [("deimos-tau0.1", "deimos-tau0.1=deimos", "deimos-tau0.1:threshold=0.1"),
                 ("deimos-tau0.3", "deimos-tau0.3=deimos", "deimos-tau0.3:threshold=0.3")],
           range(3)),
    *_grid(LATER, [("deimos-minmax-threshold", "", ""),
                 ("deimos-warm60", "deimos-warm60=deimos", "deimos-warm60:warmup_updates=60")],
           range(5)),
]
"""Every run, in the order they are started: the paper's six to 3 seeds, uniform and deimos to
10, the tau sweep, then the two extra methods."""


def pending(runs: Path, queue: list[Run] = QUEUE) -> list[Run]:
    """The runs of ``queue`` whose directory in ``runs`` has no ``done.json``."""
    return [r for r in queue if not (r.directory(runs) / "done.json").exists()]


def _checkpoint(run: Path) -> int | None:
    """The iteration of ``run``'s newest checkpoint (``checkpoints/model_<it>.pt``), if any."""
    its = [int(m[1]) for p in (run / "checkpoints").glob("model_*.pt")
           if (m := re.fullmatch(r"model_([0-9]+)\.pt", p.name))]
    return max(its) if its else None


def _length(run: Path) -> int | None:
    """The iterations ``run`` trains for, from its ``config.json``; None if unreadable."""
    try:
        cfg = json.loads((run / "config.json").read_text())
        return max(1, math.ceil(cfg["steps"] / (cfg["num_envs"] * cfg["ppo"]["num_steps_per_env"])))
    except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError):
        return None


def _clock(run: Path) -> tuple[int, dict[int, float]] | None:
    """A finished run's iteration count and the share of its wall time spent by each iteration.

    From ``progress.csv``'s ``time`` (when an iteration was logged) and ``done.json``'s
    ``finished``; None where either is missing or unreadable, so one damaged run is left out.
    Read by hand, not with ``deimos.train.progress``: ``queue.sh`` runs this with the system's
    Python, which need not have the package.
    """
    try:
        done = json.loads((run / "done.json").read_text())
        end, iterations = float(done["finished"]), int(done["iterations"])
        with open(run / "progress.csv", newline="") as f:
            times = {int(r["iteration"]): float(r["time"]) for r in csv.DictReader(f)}
    except (OSError, ValueError, KeyError, TypeError):
        return None
    start = times.get(0)
    if start is None or not end > start:
        return None
    return iterations, {it: (t - start) / (end - start) for it, t in times.items()}


def left(todo: list[Run], runs: Path) -> dict[Run, float]:
    """The share of each run's wall time still to go: 1 unless it resumes from a checkpoint.

    The share spent by a checkpoint's iteration is the median over the finished runs in ``runs``
    of the same length (iterations, from its ``config.json``); evaluation is dense near a run's
    end, so iterations are not equal shares. Where no finished run tells, a resumed run counts
    in full.
    """
    clocks = [c for c in map(_clock, sorted(runs.glob("*/seed*"))) if c is not None]
    shares = {}
    for run in todo:
        it, length = _checkpoint(run.directory(runs)), _length(run.directory(runs))
        spent = [c[it] for n, c in clocks if it is not None and n == length and it in c]
        shares[run] = 1.0 - min(1.0, max(0.0, statistics.median(spent))) if spent else 1.0
    return shares


def _one_grid(a: Run, b: Run) -> bool:
    """Whether one ``deimos study`` grid holds exactly ``a`` and ``b``."""
    return a.group == b.group and (a.seed == b.seed or a.name == b.name)


def _partner(head: Run, rest: list[Run]) -> Run | None:
    """The first run that can run beside ``head``.

    One in one grid with it, or one in a study process of its own unless both would lock the
    study directory (the later group's).
    """
    for run in rest:
        if _one_grid(head, run) or PAPER in (head.group, run.group):
            return run
    return None


def _study(runs: list[Run], workers: int) -> str:
    """One ``deimos study`` process for ``runs`` (one grid): its group, log name, arguments."""
    samplers = list(dict.fromkeys(r.sampler for r in runs))
    seeds = list(dict.fromkeys(str(r.seed) for r in runs))
    items = list(dict.fromkeys(r.args for r in runs if r.args))
    log = "-".join(dict.fromkeys(r.name for r in runs)) + "-seed" + "-".join(seeds)
    args = [*BASE_ARGS[runs[0].group], "--samplers", ",".join(samplers), "--seeds",
            ",".join(seeds)]
    if items:
        args += ["--sampler-args", *items]
    return " ".join([runs[0].group, log, *args, "--workers", str(workers)])


def next_unit(todo: list[Run], minutes_left: float = math.inf, pair_minutes: float = 95,
              solo_minutes: float = 65, left: Mapping[Run, float] | None = None,
              ) -> tuple[list[Run], list[str]]:
    """The runs to start next and the processes to start them with.

    A pair (two runs, one thread each) unless it would not finish in ``minutes_left`` but the
    first run alone on every core would, or nothing can run beside the first run: then it runs
    alone. A pair takes ``pair_minutes`` and a run alone ``solo_minutes``, each times the share
    still to go (``left``, 1 where not given) of its slower run. With too little time for either
    nothing finishes, so a pair starts anyway (a kept machine resumes it).
    """
    if not todo:
        return [], []
    head = todo[0]
    partner = _partner(head, todo[1:])
    if partner is None or _minutes([head], pair_minutes, solo_minutes, left) <= minutes_left < \
            _minutes([head, partner], pair_minutes, solo_minutes, left):
        return [head], [_study([head], workers=1)]
    pair = [head, partner]
    if _one_grid(head, partner):
        return pair, [_study(pair, workers=2)]
    # Two one-run studies, at most one of them the later group's; --workers 2: one thread each.
    return pair, [_study([head], workers=2), _study([partner], workers=2)]


def _minutes(unit: list[Run], pair_minutes: float, solo_minutes: float,
             left: Mapping[Run, float] | None) -> float:
    """The estimated wall time of ``unit``: its slower run's share still to go of a full unit."""
    share = max((left or {}).get(r, 1.0) for r in unit)
    return share * (pair_minutes if len(unit) == 2 else solo_minutes)


def plan(todo: list[Run], minutes_left: float = math.inf, pair_minutes: float = 95,
         solo_minutes: float = 65, left: Mapping[Run, float] | None = None,
         ) -> list[tuple[float, list[Run]]]:
    """Every unit in order with its start (minutes from now), as if each took its estimate."""
    units, now = [], 0.0
    while todo:
        runs, _ = next_unit(todo, minutes_left - now, pair_minutes, solo_minutes, left)
        units.append((now, runs))
        now += _minutes(runs, pair_minutes, solo_minutes, left)
        todo = [r for r in todo if r not in runs]
    return units


def main() -> None:
    """Print the next unit's processes (or, with ``--plan``, every unit)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path,
                        help="the study directory ($LAB_DIR/study-runs/quad-arm)")
    parser.add_argument("--minutes-left", type=float, default=math.inf,
                        help="minutes until the session ends (default: no end)")
    parser.add_argument("--pair-minutes", type=float, default=95,
                        help="wall time of two runs at once")
    parser.add_argument("--solo-minutes", type=float, default=65,
                        help="wall time of one run alone on every core")
    parser.add_argument("--plan", action="store_true", help="print every unit, not the next")
    a = parser.parse_args()
    if not (a.pair_minutes > 0 and a.solo_minutes > 0) or math.isnan(a.minutes_left):
        parser.error(f"--pair-minutes {a.pair_minutes} and --solo-minutes {a.solo_minutes} "
                     f"must be > 0 and --minutes-left {a.minutes_left} a number")
    if not a.runs.is_dir():
        parser.error(f"{a.runs} is not a directory")
    todo = pending(a.runs)
    shares = left(todo, a.runs)
    if not a.plan:
        for line in next_unit(todo, a.minutes_left, a.pair_minutes, a.solo_minutes, shares)[1]:
            print(line)
        return
    for start, runs in plan(todo, a.minutes_left, a.pair_minutes, a.solo_minutes, shares):
        what = " + ".join(f"{r.name} seed {r.seed}"
                          + (f" ({shares[r]:.0%} to go)" if shares[r] < 1 else "") for r in runs)
        print(f"+{start:4.0f} min  {'pair' if len(runs) == 2 else 'solo'}  {what}")
    print(f"{len(todo)} run(s) to go")


if __name__ == "__main__":
    main()
