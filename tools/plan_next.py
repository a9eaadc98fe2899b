"""The next runs of a pre-registered study, and the ``deimos study`` command that runs them.

Run:  python tools/plan_next.py RESULTS RUNS [--worktree WT] [--all | --units N]

RESULTS is the study's results folder in this checkout (``results/v2/quad-arm``), holding its
``PLAN.md``; RUNS is where the study trains (its ``--out``). The plan's ``seeds`` line gives
the runs and their order: two methods that follow each other with the same count go seed by
seed in pairs (``uniform`` and ``deimos``), any other method two seeds at a time, and an odd
run out alone on both cores (the rest of a started pair, alone, keeps its pair's one thread).
A run is done where ``done.json`` is in RESULTS or in RUNS.

It prints the next unit (at most two runs) and its command: the plan's own ``deimos study``
command (its fenced ``bash`` block) restricted to those runs, so that the study stops by
itself when they are done and no run starts that a session's end would cut off (``--units``
gives that up for the units it joins). The command
must run from the commit that added PLAN.md (printed), so that every run has the plan's code:
with ``--worktree WT``, a clean worktree at that commit (checked), the command runs WT's code
(``PYTHONPATH=WT/src python -m deimos.cli study ...``) whatever ``deimos`` is installed.
``--all`` lists every unit still to go instead; ``--units N`` prints one command for the
next N units where one study runs them in the plan's order (pairs whose runs make every
method at every seed, such as ``cl`` and ``rnd`` seeds 0-2), so that no unit waits for a
person to start it, and their hours. It also prints how long the finished runs
took, and the hours the units to go would take: the median pair's time (its slower run's) for
a unit not started,
and for a started one what the finished runs took after the iteration it has reached (its
last row while it runs, else its newest checkpoint, where it resumes). Where the unit's
runs were carried from an earlier machine (``tools/carry.py save RUNS`` into
:func:`carry_folder`) and RUNS lacks them, it first prints the command that restores them.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shlex
import statistics
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from deimos.rundir import checkpoint_iteration, latest_checkpoint
from deimos.study.analysis.plan import PLAN_FILE, parse_plan
from deimos.study.grid.machine_time import (
    MAX_GAP_MIN,
    Span,
    clock_spans,
    machine_time,
    union_seconds,
)
from deimos.study.grid.status import run_status
from deimos.train.progress import progress_column


@dataclass(frozen=True)
class Run:
    """One planned run: its method (directory name) and seed."""

    method: str
    seed: int

    def __str__(self) -> str:
        return f"{self.method}/seed{self.seed}"


def units(seeds: dict[str, int]) -> list[list[Run]]:
    """The plan's runs in order, grouped into the units that run at once (two, or one)."""
    methods = list(seeds.items())
    out: list[list[Run]] = []
    i = 0
    while i < len(methods):
        name, count = methods[i]
        if i + 1 < len(methods) and methods[i + 1][1] == count:
            other = methods[i + 1][0]
            out += [[Run(name, s), Run(other, s)] for s in range(count)]
            i += 2
        else:
            out += [[Run(name, s) for s in range(a, min(a + 2, count))]
                    for a in range(0, count, 2)]
            i += 1
    return out


def done(run: Run, *folders: Path) -> bool:
    """Whether the run has finished in one of the folders (its ``done.json``)."""
    return any((f / run.method / f"seed{run.seed}" / "done.json").is_file() for f in folders)


def pending(seeds: dict[str, int], results: Path, runs: Path) -> list[list[Run]]:
    """The units still to go, each holding only its runs that have not finished."""
    todo = [[r for r in unit if not done(r, results, runs)] for unit in units(seeds)]
    return [unit for unit in todo if unit]


def carry_folder(results: Path) -> Path:
    """Where ``tools/carry.py save`` is told to keep the study's unfinished runs.

    ``results/v2/quad-arm`` keeps them in ``results/v2/in-flight/quad-arm``.
    """
    return results.parent / "in-flight" / results.name


def carried(unit: Sequence[Run], results: Path, runs: Path) -> list[Run]:
    """The runs of ``unit`` that the carry folder holds and ``runs`` lacks (to restore first)."""
    folder = carry_folder(results)
    return [r for r in unit
            if (folder / str(r) / "config.json").is_file() and not (runs / str(r)).exists()]


def plan_command(text: str) -> list[str]:
    """The words of the ``deimos study`` command in the plan's fenced ``bash`` block."""
    lines, inside = [], False
    for line in text.splitlines():
        if line.strip().startswith("```"):
            inside = line.strip() == "```bash"
        elif inside:
            lines.append(line)
    words = shlex.split(" ".join(x.rstrip().removesuffix("\\") for x in lines))
    if words[:2] != ["deimos", "study"]:
        raise ValueError(f"{PLAN_FILE} has no ```bash block with a `deimos study` command")
    return words


def _set(words: list[str], flag: str, value: str) -> list[str]:
    """``words`` with ``flag``'s value replaced, or the flag added."""
    if flag in words:
        i = words.index(flag)
        return [*words[:i + 1], value, *words[i + 2:]]
    return [*words, flag, value]


def whole_grid(runs: list[Run]) -> bool:
    """Whether ``runs`` are each of their methods at each of their seeds, in study order.

    That is the order ``deimos study`` runs them in: seed by seed, the methods in their order.
    """
    methods = list(dict.fromkeys(r.method for r in runs))
    seeds = list(dict.fromkeys(r.seed for r in runs))
    return runs == [Run(m, k) for k in seeds for m in methods]


def flat(group: list[list[Run]]) -> list[Run]:
    """The runs of a group of units, in order."""
    return [r for unit in group for r in unit]


def batch(todo: list[list[Run]], count: int) -> list[list[Run]]:
    """The first units of ``todo``, at most ``count``, that one ``deimos study`` runs in order.

    Pairs join while their runs stay a :func:`whole_grid`; a run alone (on both cores, or the
    rest of a pair) is a batch by itself.
    """
    out = todo[:1]
    for unit in todo[1:count]:
        if len(out[0]) < 2 or len(unit) < 2 or not whole_grid([*flat(out), *unit]):
            break
        out.append(unit)
    return out


def command(words: list[str], unit: list[Run], runs: Path) -> list[str]:
    """The plan's command restricted to the unit's (or a :func:`batch`'s) runs, into ``runs``."""
    methods = list(dict.fromkeys(r.method for r in unit))
    seeds = list(dict.fromkeys(r.seed for r in unit))
    if not whole_grid(unit):
        raise ValueError(f"{', '.join(map(str, unit))} are not each of their methods at each "
                         "of their seeds, seed by seed: no one study runs just them")
    words = _set(words, "--samplers", ",".join(methods))
    words = _set(words, "--seeds", ",".join(map(str, seeds)))
    words = _set(words, "--out", str(runs))
    if len(unit) == 1:  # alone: every core on it, unless it started on fewer
        threads = started_threads(runs / str(unit[0]))
        threads = 2 if threads is None else threads
        words = _set(_set(words, "--workers", "1"), "--train.threads", str(threads))
    return words


def started_threads(run: Path) -> int | None:
    """The thread count a started run (its ``config.json``) trains with; None if not started.

    A run's numbers depend on its thread count, so the rest of a pair, resumed alone, keeps
    the pair's one thread rather than taking both cores. ValueError where the file is damaged.
    """
    path = run / "config.json"
    if not path.is_file():
        return None
    try:
        threads = json.loads(path.read_text(encoding="utf-8"))["threads"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: no thread count to resume the run with ({exc!r})") from None
    if not isinstance(threads, int) or isinstance(threads, bool) or threads < 0:
        raise ValueError(f"{path}: threads {threads!r} is not a thread count")
    return threads


def plan_commit(plan: Path) -> str:
    """The commit that added the plan file (its runs' code), or an error naming the file."""
    found = subprocess.run(["git", "log", "--diff-filter=A", "--format=%H", "--", plan.name],
                           cwd=plan.parent, capture_output=True, text=True).stdout.split()
    if not found:
        raise ValueError(f"{plan} is not committed: the study runs from the commit that adds it")
    return found[-1]


def check_worktree(worktree: Path, commit: str) -> None:
    """ValueError unless ``worktree`` is a git checkout at ``commit`` with no edits."""
    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(worktree), *args], capture_output=True,
                              text=True)
        if done.returncode:
            raise ValueError(f"--worktree {worktree} is not a git checkout")
        return done.stdout
    head = git("rev-parse", "HEAD").strip()
    if head != commit:
        raise ValueError(f"--worktree {worktree} is at {head[:7]}, not at {commit[:7]}, the "
                         "commit that added the plan")
    if git("status", "--porcelain", "--untracked-files=no"):
        raise ValueError(f"--worktree {worktree} has uncommitted edits")


def _beside(own: list[tuple[float, float]], theirs: list[tuple[float, float]]) -> bool:
    """Whether two runs' spans meet: they ran at once."""
    return any(a < d and c < b for a, b in own for c, d in theirs)


def finished_spans(results: Path) -> dict[str, list[Span]]:
    """Each finished run's running spans in RESULTS (``machine_time``'s); no finished run: {}.

    Read once, for both :func:`run_minutes` and :func:`unit_minutes`.
    """
    if not any(results.glob("*/seed*/done.json")):
        return {}
    return machine_time(results).spans


def running_spans(results: Path, runs: Path) -> list[list[Span]]:
    """The running spans so far of each run in RUNS not yet collected into RESULTS.

    Only to tell whether a finished run ran beside one still running (the other half of its
    pair), or finished but not yet collected; a run whose ``progress.csv`` holds no row or
    cannot be read yet is left out.
    """
    found = []
    for progress in sorted(runs.glob("*/seed*/progress.csv")):
        run = progress.parent
        if (results / run.parent.name / run.name / "done.json").exists():
            continue
        with contextlib.suppress(ValueError):  # no row yet, or cut mid-write
            found.append(clock_spans(progress, MAX_GAP_MIN * 60))
    return found


def run_minutes(spans: dict[str, list[Span]],
                running: Sequence[list[Span]] = ()) -> dict[bool, list[float]]:
    """Minutes each finished run took on its own clock, by how it ran.

    Keyed True where the run ran beside another, finished or still ``running`` (their spans
    meet), False where it ran alone; no finished run: {}.
    """
    found: dict[bool, list[float]] = {}
    for name, own in spans.items():
        beside = any(_beside(own, theirs) for other, theirs in spans.items() if other != name) \
            or any(_beside(own, theirs) for theirs in running)
        found.setdefault(beside, []).append(union_seconds(own) / 60)
    return found


def unit_minutes(spans: dict[str, list[Span]], plan_units: list[list[Run]]) -> list[float]:
    """Minutes of machine time each finished pair of the plan took, its two runs at once.

    A pair's time is its slower run's, on that run's clock (stops left out): a pair started
    together holds both cores until then. Not the union of the two runs' spans, which in a
    study running several units (``--units``) also counts the time in which a run of the
    unit before held the other core. Runs are grouped by the plan's units; runs alone and
    unfinished pairs are left out.
    """
    found = []
    for unit in plan_units:
        own = [spans.get(str(r)) for r in unit]
        if len(own) == 2 and own[0] and own[1] and _beside(own[0], own[1]):
            found.append(max(union_seconds(own[0]), union_seconds(own[1])) / 60)
    return found


def minutes_line(results: Path, minutes: dict[bool, list[float]]) -> str:
    """How long the finished runs took, two at a time and alone, as one sentence."""
    def span(xs: list[float]) -> str:
        lo, hi = f"{min(xs):.0f}", f"{max(xs):.0f}"
        return f"{lo} min" if lo == hi else f"{lo}-{hi} min"
    parts = [f"{span(minutes[k])}{' each,' if len(minutes[k]) > 1 else ','} {label},"
             for k, label in ((True, "two at a time"), (False, "alone")) if k in minutes]
    total = sum(map(len, minutes.values()))
    runs, clocks = ("finished run", "its clock") if total == 1 else \
        (f"{total} finished runs", "their clocks")
    return f"The {runs} in {results} took {' and '.join(parts)} on {clocks}."


def reached(run: Path) -> int | None:
    """The iteration a run has reached; None where it has not started or cannot be read.

    A running run (``deimos status``'s state *running* or *evaluating*: a process here holds
    its lock) has reached its last ``progress.csv`` row; any other (stopped, without a lock,
    or held on another host) is counted from its newest checkpoint, where a resume starts
    (None without one: it starts over). So is a run whose files ``deimos status`` cannot
    read.
    """
    if not (run / "config.json").is_file():
        return None
    try:
        status = run_status(run)
    except (OSError, ValueError):
        found = latest_checkpoint(run)
        return checkpoint_iteration(found) if found else None
    if status.state in ("running", "evaluating"):
        return status.iterations_done - 1 if status.iterations_done else None
    return status.checkpoint


def finished_clocks(results: Path, spans: dict[str, list[Span]]) -> dict[str, dict[int, float]]:
    """Each finished run's (``spans``'s keys) clock: its iterations' ``progress.csv`` times."""
    return {name: progress_column(results / name / "progress.csv", "time") for name in spans}


def minutes_after(clocks: dict[str, dict[int, float]], spans: dict[str, list[Span]],
                  iteration: int) -> float:
    """The median minutes the finished runs ran after ending ``iteration``, stops left out.

    ``spans`` are the finished runs' (:func:`finished_spans`) and ``clocks`` their
    :func:`finished_clocks`; runs without that iteration's row are left out, and where none
    has it, ValueError.
    """
    found = []
    for name, own in spans.items():
        times = clocks[name]
        if iteration in times:
            t0 = times[iteration]
            found.append(sum(max(0.0, b - max(a, t0)) for a, b in own) / 60)
    if not found:
        raise ValueError(f"no finished run has iteration {iteration}")
    return statistics.median(found)


def unit_left(unit: list[Run], runs: Path, clocks: dict[str, dict[int, float]],
              spans: dict[str, list[Span]], pair: float) -> float:
    """The minutes a unit still to go (its runs not finished) would take.

    A pair neither of whose runs has started takes ``pair`` (the median pair's minutes). Any
    other unit ends with its slowest run: a started run takes what the finished runs took
    after the iteration it has reached (:func:`reached`), one not started the median finished
    run's whole time.
    """
    at = [reached(runs / str(r)) for r in unit]
    if len(unit) == 2 and at == [None, None]:
        return pair
    whole = statistics.median(union_seconds(own) / 60 for own in spans.values())
    return max(whole if i is None else minutes_after(clocks, spans, i) for i in at)


def left_line(left: list[float], paired: list[float]) -> str:
    """The machine time of the units to go (``left``, minutes each), and the median pair's."""
    units = len(left)
    return (f"At {statistics.median(paired):.0f} min a unit (the median pair's slower run), "
            f"less what the started runs have done, the {units} "
            f"{'units' if units != 1 else 'unit'} to go "
            f"{'take' if units != 1 else 'takes'} about {sum(left) / 60:.1f} h.")


def main() -> None:
    """Print the next unit of the study and its command, with the hours to go.

    ``--units``: the next units that one command runs; ``--all``: every unit, each with its own.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path, help="the study's results folder (its PLAN.md)")
    parser.add_argument("runs", type=Path, help="where the study trains (its --out)")
    parser.add_argument("--worktree", type=Path, help="a clean worktree at the plan's commit")
    parser.add_argument("--all", action="store_true", help="list every unit still to go")
    parser.add_argument("--units", type=int, metavar="N",
                        help="one command for the next N units where one study can run them "
                             "in order (default 1)")
    args = parser.parse_args()
    if args.units is not None and args.units < 1:
        parser.error(f"--units {args.units}: give 1 or more")
    if args.all and args.units is not None:
        parser.error("--all lists every unit on its own; leave --units out with it")
    asked = 1 if args.units is None else args.units
    plan = args.results / PLAN_FILE
    try:
        if not plan.is_file():
            raise ValueError(f"{plan} does not exist")
        text = plan.read_text(encoding="utf-8")
        seeds = dict(parse_plan(text).seeds)
        words, commit = plan_command(text), plan_commit(plan)
        if args.worktree is not None:
            check_worktree(args.worktree, commit)
        spans = finished_spans(args.results)
        minutes = run_minutes(spans, running_spans(args.results, args.runs))
    except ValueError as exc:
        sys.exit(f"error: {exc}")
    todo = pending(seeds, args.results, args.runs)
    total = sum(seeds.values())
    left = sum(len(u) for u in todo)
    print(f"{total - left} of the {total} planned runs are done, {left} to go")
    if not todo:
        return
    prefix = []
    if args.worktree is not None:
        prefix = [f"PYTHONPATH={args.worktree.resolve() / 'src'}", "python", "-m", "deimos.cli"]
    first = batch(todo, asked)
    shown = [[u] for u in todo] if args.all else [first]
    for group in shown:
        unit = flat(group)
        restore = carried(unit, args.results, args.runs)
        if restore:
            print(f"{', '.join(map(str, restore))}: carried from an earlier machine; first "
                  f"`python tools/carry.py restore {carry_folder(args.results)} {args.runs}`, "
                  "so that the command resumes them from their checkpoints rather than "
                  "starting them again")
        try:
            line = command(words, unit, args.runs)
        except ValueError as exc:
            sys.exit(f"error: {exc}")
        if prefix:
            line = [*prefix, *line[1:]]
        print(f"{', '.join(map(str, unit))}: {shlex.join(line)}")
    if not args.all and len(first) < min(asked, len(todo)):
        after = todo[len(first)]
        print(f"It holds {len(first)} of the {min(asked, len(todo))} units asked for: "
              f"{', '.join(map(str, after))} "
              f"{'needs a command of its own' if len(after) < 2 else 'need one of their own'}.")
    if args.worktree is None:
        print(f"Run it from a worktree at {commit[:7]}, the commit that added {plan}.")
    if minutes:
        print(minutes_line(args.results, minutes))
        pairs = unit_minutes(spans, units(seeds))
        if pairs:
            each = statistics.median(pairs)
            try:
                clocks = finished_clocks(args.results, spans)
                left = [unit_left(u, args.runs, clocks, spans, each) for u in todo]
            except ValueError as exc:
                sys.exit(f"error: {exc}")
            print(left_line(left, pairs))
            if len(first) > 1:
                print(f"The command above runs {len(first)} units: about "
                      f"{sum(left[:len(first)]) / 60:.1f} h, one after the other.")


if __name__ == "__main__":
    main()
