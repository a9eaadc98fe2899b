"""Read task v2's targets (the task issue's) from training runs' own files.

Run:  python bench/task_targets.py RUN [RUN ...]

Each RUN is a run directory (``config.json``, ``progress.csv``, ``eval.jsonl``), as
``deimos train`` or ``deimos collect`` writes it. Per run it prints each target's figure and
whether it is met; a ``cl`` run gets the ``cl`` target instead of the uniform ones. The last
line says which targets every run given meets. Definitions:

- **walks early**: the study's walk start (:func:`deimos.study.analysis.training.walk_start`:
  the first iteration whose ``train/base_tracking`` passes 0.36) before iteration 60;
- **trains on the band**: the mean ``train/terrain_level`` over the last 10 % of iterations,
  at least 4.0;
- **competent on medium**: over the tail evaluations (the ``eval_tail`` scheduled at the
  end; an unfinished run's latest evaluation stands in), medium
  T = 2 s crashes per evaluation at most 27, base reward at least 0.59 and arm at least 0.66
  (flat and easy T = 2 s crashes are printed beside them);
- **converged**: the study's tail-trend check
  (:func:`deimos.study.analysis.learning.tail_trend`) on the medium T = 2 s evaluations: over
  the last 40 % of iterations the rolled crashes stay within ±20 % of their mean and their
  Theil-Sen slope's 95 % interval is not above 0;
- **quad** (a run of ``--task quad``, in place of "competent on medium"): base reward at
  least 0.8 on flat and on easy terrain at T = 2 s over the tail evaluations;
- **cl**: base tracking at least 0.5 at the end and both ranges at the full box (1.0); cl's
  tracking is on its own goals, so the base reward of its medium T = 2 s evaluations, on
  uniform goals from the whole box, is printed beside.

A run that has not reached its planned iterations is read as far as it goes and says so.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path
from typing import NamedTuple

from deimos.study.analysis.learning import tail_trend
from deimos.study.analysis.load import run_columns
from deimos.study.analysis.training import BASE_TRACKING, walk_start
from deimos.study.definition import WALK_TRACKING
from deimos.train.config import saved_iterations, tail_iterations

WALK_BEFORE = 60
LEVEL_MIN = 4.0
MEDIUM_CRASHES_MAX, BASE_MIN, ARM_MIN = 27.0, 0.59, 0.66
CL_TRACKING_MIN = 0.5
QUAD_BASE_MIN = 0.8
CELL = ("medium", 2.0)


class Target(NamedTuple):
    """One target's reading: its name, the figure as text, and whether it is met."""

    name: str
    figure: str
    met: bool


def _rows(run: Path) -> list[dict[str, float]]:
    with (run / "progress.csv").open(newline="") as f:
        rows = [{k: float(v) for k, v in r.items() if v not in ("", None)}
                for r in csv.DictReader(f)]
    if not rows:
        raise ValueError(f"{run}/progress.csv has no rows")
    return rows


def _evals(run: Path) -> list[dict]:
    path = run / "eval.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _cell(evals: list[dict], terrain: str, period: float, iterations: set[int]) -> list[dict]:
    return [e for e in evals if e["terrain"] == terrain and e["goal_period"] == period
            and e["iteration"] in iterations]


def _mean(xs: list[float]) -> float:
    return sum(xs) / len(xs) if xs else math.nan


def converged(points: list[tuple[int, float]]) -> tuple[bool, str]:
    """The study's tail-trend check of ``(iteration, crashes)`` evaluations, as one line."""
    check = tail_trend(points)
    if check is None:
        return False, "fewer than 3 evaluations in the last 40 % of iterations"
    return bool(check["converged"]), (
        f"{check['tail_points']} evaluations from iteration {check['tail_from']}: rolled mean "
        f"{check['tail_rolled_mean']:.1f}, largest deviation {100 * check['max_deviation']:.0f} %"
        f", Theil-Sen slope {check['slope_per_100']:+.1f} per 100 iterations "
        f"[{check['slope_low_per_100']:+.1f}, {check['slope_high_per_100']:+.1f}]"
        + (", rising" if check["rising"] else ""))


def read_targets(run: Path) -> tuple[str, list[Target]]:
    """A run's header line and its targets."""
    config = json.loads((run / "config.json").read_text())
    rows, evals = _rows(run), _evals(run)
    planned = saved_iterations(config)
    done = len(rows)
    head = (f"{run} ({config.get('task', 'quad-arm')}, {config['sampler']}, seed "
            f"{config['seed']}, task {config.get('task_version', 'v1')}): {done} of {planned} "
            "iterations"
            + ("" if done >= planned else " (unfinished: read as far as it goes)"))
    evaluated = sorted({e["iteration"] for e in evals})
    tail = set(tail_iterations(planned, config["eval_tail"], config["eval_tail_every"])) & \
        set(evaluated)
    tail_name = "tail evaluations"
    if not tail and evaluated:  # the tail is not reached yet: the latest evaluation stands in
        tail, tail_name = {evaluated[-1]}, f"evaluation at iteration {evaluated[-1]} (no tail yet)"
    medium = _cell(evals, *CELL, tail)
    if config["sampler"] == "cl":
        last = rows[-1]
        ranges = (last.get("sampler/range/base", math.nan), last.get("sampler/range/arm", math.nan))
        bt = last.get("train/base_tracking", math.nan)
        judged = (f"; the whole box at medium T = 2 s, {len(medium)} {tail_name}: base "
                  f"{_mean([e['goal_reward/base'] for e in medium]):.3f}" if medium else "")
        return head, [Target("cl walks and widens",
                             f"base tracking {bt:.3f}, ranges base {ranges[0]:.2f} / arm "
                             f"{ranges[1]:.2f}{judged}",
                             bt >= CL_TRACKING_MIN and min(ranges) >= 1.0)]
    columns = run_columns(run / "progress.csv")
    walk = walk_start(columns) if BASE_TRACKING in columns else None
    tail_rows = rows[-max(1, math.ceil(0.1 * done)):]
    level = _mean([r["train/terrain_level"] for r in tail_rows])
    crashes = _mean([e["crashes"] for e in medium])
    base = _mean([e["goal_reward/base"] for e in medium])
    arm = _mean([e.get("goal_reward/arm", math.nan) for e in medium])
    beside = ", ".join(f"{t} {_mean(c):.1f}" if c else f"{t} not evaluated"
                       for t in ("flat", "easy")
                       for c in [[e["crashes"] for e in _cell(evals, t, 2.0, tail)]])
    window = [(e["iteration"], e["crashes"]) for e in _cell(evals, *CELL, set(evaluated))]
    ok, trend = converged(sorted(window))
    has_arm = not math.isnan(arm)
    if config.get("task") == "quad":
        bases = {t: _mean([e["goal_reward/base"] for e in _cell(evals, t, 2.0, tail)])
                 for t in ("flat", "easy")}
        competent = Target(
            "quad on flat and easy",
            f"{len(medium)} {tail_name}: T = 2 s base flat {bases['flat']:.3f}, easy "
            f"{bases['easy']:.3f} (medium: {crashes:.1f} crashes, base {base:.3f})",
            all(b >= QUAD_BASE_MIN for b in bases.values()))
    else:
        competent = Target(
            "competent on medium",
            f"{len(medium)} {tail_name}: {crashes:.1f} crashes, base {base:.3f}"
            + (f", arm {arm:.3f}" if has_arm else "") + f" (T = 2 s crashes: {beside})",
            bool(medium) and crashes <= MEDIUM_CRASHES_MAX and base >= BASE_MIN
            and (not has_arm or arm >= ARM_MIN))
    return head, [
        Target("walks early", f"iteration {walk}" if walk is not None else (
            (f"never passes {WALK_TRACKING}" if done >= planned else
             f"has not passed {WALK_TRACKING} by iteration {done - 1}")
            if BASE_TRACKING in columns
            else "progress.csv has no train/base_tracking (runs before task v2 lack it)"),
               walk is not None and walk < WALK_BEFORE),
        Target("trains on the band", f"mean level {level:.2f} over the last {len(tail_rows)} "
               "iterations", level >= LEVEL_MIN),
        competent,
        Target("converged", trend, ok),
    ]


def main() -> None:
    """Parse the run directories and print every target per run, then the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    args = parser.parse_args()
    met: dict[str, list[bool]] = {}
    for run in args.runs:
        try:
            head, targets = read_targets(run)
        except (OSError, ValueError, KeyError) as err:
            raise SystemExit(f"error: {run}: {err!r}") from None
        print(head)
        for t in targets:
            print(f"  {t.name}: {t.figure}: {'met' if t.met else 'not met'}")
            met.setdefault(t.name, []).append(t.met)
    print("every run: " + "; ".join(f"{name} {'met' if all(v) else 'not met'} "
                                    f"({sum(v)} of {len(v)})" for name, v in met.items()))


if __name__ == "__main__":
    main()
