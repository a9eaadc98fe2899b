"""tools/plan_next.py gives a pre-registered study's next runs and the plan's command for them."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from deimos.rundir import RunLock

ROOT = Path(__file__).parents[2]
SCRIPT = ROOT / "tools" / "plan_next.py"
PLAN = (ROOT / "results" / "v2" / "quad-arm" / "PLAN.md").read_text()
GIT = {"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
       "GIT_COMMITTER_EMAIL": "t@t"}


@pytest.fixture(scope="module")
def pn(load_tool: Callable[[str], ModuleType]) -> ModuleType:
    return load_tool("plan_next")


def test_the_units_pair_equal_counts_seed_by_seed_and_leave_an_odd_run_alone(
        pn: ModuleType) -> None:
    units = [[str(r) for r in u] for u in pn.units({"uniform": 2, "deimos": 2, "m": 3, "cl": 1,
                                                   "rnd": 1, "x": 1})]
    assert units == [["uniform/seed0", "deimos/seed0"], ["uniform/seed1", "deimos/seed1"],
                     ["m/seed0", "m/seed1"], ["m/seed2"], ["cl/seed0", "rnd/seed0"],
                     ["x/seed0"]]
    # The committed v2 plan: 37 runs, each once, the pairs first.
    v2 = pn.units(dict(pn.parse_plan(PLAN).seeds))
    runs = [str(r) for u in v2 for r in u]
    assert len(runs) == len(set(runs)) == 37
    assert runs[:4] == ["uniform/seed0", "deimos/seed0", "uniform/seed1", "deimos/seed1"]
    assert [str(r) for r in v2[12]] == ["deimos-minmax-threshold/seed4"]


def test_the_command_is_the_plans_restricted_to_the_unit(pn: ModuleType, tmp_path: Path) -> None:
    words = pn.plan_command(PLAN)
    assert words[:2] == ["deimos", "study"] and "--train.steps" in words
    run = pn.Run
    pair = pn.command(words, [run("uniform", 3), run("deimos", 3)], tmp_path)
    assert pair[pair.index("--samplers") + 1] == "uniform,deimos"
    assert pair[pair.index("--seeds") + 1] == "3" and pair[pair.index("--out") + 1] == str(tmp_path)
    assert pair[pair.index("--train.steps") + 1] == "20e6"
    assert pair[pair.index("--workers") + 1] == "2" and len(pair) == len(words)
    seeds = pn.command(words, [run("cl", 0), run("cl", 1)], tmp_path)
    assert seeds[seeds.index("--samplers") + 1] == "cl"
    assert seeds[seeds.index("--seeds") + 1] == "0,1"
    alone = pn.command(words, [run("m", 4)], tmp_path)
    assert alone[alone.index("--workers") + 1] == "1"
    assert alone[alone.index("--train.threads") + 1] == "2"
    # The rest of a pair, started on one thread: resumed alone, it keeps its one thread.
    (tmp_path / "uniform" / "seed6").mkdir(parents=True)
    (tmp_path / "uniform" / "seed6" / "config.json").write_text('{"threads": 1}')
    rest = pn.command(words, [run("uniform", 6)], tmp_path)
    assert rest[rest.index("--workers") + 1] == "1"
    assert rest[rest.index("--train.threads") + 1] == "1"
    (tmp_path / "uniform" / "seed6" / "config.json").write_text('{"threads": 0}')  # every core
    rest = pn.command(words, [run("uniform", 6)], tmp_path)
    assert rest[rest.index("--train.threads") + 1] == "0"
    (tmp_path / "uniform" / "seed6" / "config.json").write_text('{"threads": "one"}')
    with pytest.raises(ValueError, match="threads 'one' is not a thread count"):
        pn.command(words, [run("uniform", 6)], tmp_path)
    with pytest.raises(ValueError, match="are not each of their methods at each of their seeds"):
        pn.command(words, [run("cl", 0), run("rnd", 1)], tmp_path)
    grid = pn.command(words, [run("cl", k) if i == 0 else run("rnd", k)
                              for k in (0, 1) for i in (0, 1)], tmp_path)
    assert grid[grid.index("--samplers") + 1] == "cl,rnd"
    assert grid[grid.index("--seeds") + 1] == "0,1"
    with pytest.raises(ValueError, match="seed by seed"):  # every run, but method by method
        pn.command(words, [run("cl", 0), run("cl", 1), run("rnd", 0), run("rnd", 1)], tmp_path)


def test_a_batch_joins_pairs_while_one_study_runs_them_in_the_plans_order(
        pn: ModuleType) -> None:
    todo = pn.units(dict(pn.parse_plan(PLAN).seeds))[10:]  # from deimos-minmax-threshold on
    names = [[str(r) for r in unit] for unit in pn.batch(todo, 9)]
    assert names == [["deimos-minmax-threshold/seed0", "deimos-minmax-threshold/seed1"],
                     ["deimos-minmax-threshold/seed2", "deimos-minmax-threshold/seed3"]]
    assert pn.batch(todo, 1) == todo[:1]
    assert pn.batch(todo[2:], 5) == todo[2:3]  # seed 4 alone, on both cores: by itself
    # cl and rnd seed by seed: all three pairs, not the canonical pair after them.
    assert [str(r) for r in pn.flat(pn.batch(todo[3:], 9))] == [
        "cl/seed0", "rnd/seed0", "cl/seed1", "rnd/seed1", "cl/seed2", "rnd/seed2"]
    assert pn.batch(todo[4:], 2) == todo[4:6]
    # The rest of a started pair, alone on its one thread, is by itself too.
    rest = [[pn.Run("cl", 0)], *todo[4:]]
    assert pn.batch(rest, 3) == rest[:1]
    with pytest.raises(ValueError, match="no ```bash block"):
        pn.plan_command("# a plan\n```bash\necho hi\n```\n")


def _plan_repo(tmp_path: Path, seeds: str = "uniform 2; deimos 2; cl 1") -> Path:
    results = tmp_path / "repo" / "results" / "v2"
    results.mkdir(parents=True)
    (results / "PLAN.md").write_text(PLAN.replace(
        "seeds: uniform 10; deimos 10; deimos-minmax-threshold 5; cl 3; rnd 3; "
        "deimos-canonical 3; deimos-min-threshold 3", f"seeds: {seeds}"))
    return results


def _commit(repo: Path) -> None:
    for args in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "plan"]):
        subprocess.run(["git", "-C", str(repo), *args], check=True, env={**os.environ, **GIT})


def _next(results: Path, runs: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), str(results), str(runs), *args],
                          capture_output=True, text=True, env={**os.environ, **GIT})


def test_the_next_unit_skips_what_is_done_and_runs_from_the_plans_commit(
        tmp_path: Path, finish: Callable[..., None]) -> None:
    results = _plan_repo(tmp_path)
    runs = tmp_path / "runs"
    done = _next(results, runs)
    assert done.returncode == 1 and "is not committed" in done.stderr
    repo = results.parents[1]
    for args in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "plan"]):
        subprocess.run(["git", "-C", str(repo), *args], check=True, env={**os.environ, **GIT})
    commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                            text=True, check=True).stdout.strip()
    # Seed 0's pair is committed, uniform seed 1 finished in the study's folder: deimos seed 1
    # goes alone, on both cores.
    finish(results, "uniform/seed0", "deimos/seed0")
    finish(runs, "uniform/seed1")
    for name, end in (("uniform/seed0", 1200), ("deimos/seed0", 1800)):  # 20 and 30 min
        rows = "".join(f"{i},{t}\n" for i, t in enumerate(range(0, end + 1, 120)))
        (results / name / "progress.csv").write_text("iteration,time\n" + rows)
        (results / name / "done.json").write_text(f'{{"finished": {end}}}')
    done = _next(results, runs)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "3 of the 5 planned runs are done, 2 to go"
    name, _, cmd = lines[1].partition(": ")
    words = shlex.split(cmd)
    assert name == "deimos/seed1" and words[:2] == ["deimos", "study"]
    assert words[words.index("--seeds") + 1] == "1" and words[words.index("--workers") + 1] == "1"
    assert lines[2] == f"Run it from a worktree at {commit[:7]}, the commit that added " \
        f"{results / 'PLAN.md'}."
    assert lines[3] == f"The 2 finished runs in {results} took 20-30 min each, two at a time, on " \
        "their clocks."
    # The pair ran 0-30 min; deimos seed 1 and cl seed 0, each alone and not started, take the
    # median run's 25 min each.
    assert lines[4] == "At 30 min a unit (the median pair's slower run), less what the " \
        "started runs have done, the 2 units to go take about 0.8 h."
    assert [x.split(":")[0] for x in _next(results, runs, "--all").stdout.splitlines()[1:3]] == \
        ["deimos/seed1", "cl/seed0"]
    # Two units asked for, but deimos seed 1 runs alone: its command, and why it is one.
    lines = _next(results, runs, "--units", "2").stdout.splitlines()
    assert lines[1].startswith("deimos/seed1: ")
    assert lines[2] == "It holds 1 of the 2 units asked for: cl/seed0 needs a command of its own."
    lines = _next(results, runs, "--units", "9").stdout.splitlines()  # 2 units left
    assert lines[2] == "It holds 1 of the 2 units asked for: cl/seed0 needs a command of its own."
    assert "The command above runs" not in "".join(lines)
    for bad, why in ((["--units", "0"], "--units 0: give 1 or more"),
                     (["--units", "1", "--all"], "leave --units out with it")):
        refused = _next(results, runs, *bad)
        assert refused.returncode == 2 and why in refused.stderr
    # From a worktree at the plan's commit, the command runs that worktree's code.
    worktree = tmp_path / "wt"
    subprocess.run(["git", "-C", str(repo), "worktree", "add", "-q", "--detach", str(worktree),
                    commit], check=True)
    words = shlex.split(_next(results, runs, "--worktree", str(worktree)).stdout.splitlines()[1]
                        .partition(": ")[2])
    assert words[:4] == [f"PYTHONPATH={worktree.resolve() / 'src'}", "python", "-m", "deimos.cli"]
    (worktree / "results" / "v2" / "PLAN.md").write_text("edited")
    done = _next(results, runs, "--worktree", str(worktree))
    assert done.returncode == 1 and "has uncommitted edits" in done.stderr
    done = _next(results, runs, "--worktree", str(tmp_path))
    assert done.returncode == 1 and "is not a git checkout" in done.stderr
    # Every planned run done: nothing to run.
    finish(runs, "deimos/seed1", "cl/seed0")
    assert _next(results, runs).stdout == "5 of the 5 planned runs are done, 0 to go\n"


def test_a_study_without_a_plan_is_refused(tmp_path: Path) -> None:
    done = _next(tmp_path, tmp_path / "runs")
    assert done.returncode == 1 and f"error: {tmp_path / 'PLAN.md'} does not exist" in done.stderr


def test_the_minutes_tell_runs_beside_another_from_runs_alone(
        pn: ModuleType, tmp_path: Path, finish: Callable[..., None]) -> None:
    # Two runs at once (0-20 and 10-40 min), then one alone (60-130 min).
    finish(tmp_path, "uniform/seed0", "deimos/seed0", "m/seed4")
    for name, start, end in (("uniform/seed0", 0, 1200), ("deimos/seed0", 600, 2400),
                             ("m/seed4", 3600, 7800)):
        rows = "".join(f"{i},{t}\n" for i, t in enumerate(range(start, end + 1, 120)))
        (tmp_path / name / "progress.csv").write_text("iteration,time\n" + rows)
        (tmp_path / name / "done.json").write_text(f'{{"finished": {end}}}')
    minutes = pn.run_minutes(pn.finished_spans(tmp_path))
    assert minutes == {True: [30.0, 20.0], False: [70.0]}
    assert pn.minutes_line(tmp_path, minutes) == f"The 3 finished runs in {tmp_path} took " \
        "20-30 min each, two at a time, and 70 min, alone, on their clocks."
    assert pn.minutes_line(tmp_path, {False: [70.0]}) == \
        f"The finished run in {tmp_path} took 70 min, alone, on its clock."
    assert pn.finished_spans(tmp_path / "none") == {} and pn.run_minutes({}) == {}
    # m's pair-mate still training in RUNS (50-70 min so far): m ran beside it, not alone.
    runs = tmp_path / "runs"
    (runs / "m" / "seed5").mkdir(parents=True)
    rows = "".join(f"{i},{t}\n" for i, t in enumerate(range(3000, 4201, 120)))
    (runs / "m" / "seed5" / "progress.csv").write_text("iteration,time\n" + rows)
    (runs / "m" / "seed4").mkdir()  # finished: in RESULTS, so not a running run
    (runs / "m" / "seed4" / "progress.csv").write_text("iteration,time\n0,3600\n")
    (runs / "m" / "seed6").mkdir()  # just started: its header alone, no span yet
    (runs / "m" / "seed6" / "progress.csv").write_text("iteration,time\n")
    (runs / "m" / "seed7").mkdir()  # finished in RUNS, not yet collected: it ran all the same
    (runs / "m" / "seed7" / "progress.csv").write_text("iteration,time\n0,100\n1,200\n")
    (runs / "m" / "seed7" / "done.json").write_text('{"finished": 250}')
    running = pn.running_spans(tmp_path, runs)
    assert running == [[(3000.0, 4200.0)], [(100.0, 200.0)]]
    assert pn.run_minutes(pn.finished_spans(tmp_path), running) == {True: [30.0, 70.0, 20.0]}
    assert pn.left_line([45.0], [30.0, 20.0, 40.0]) == "At 30 min a unit (the median pair's " \
        "slower run), less what the started runs have done, the 1 unit to go takes about 0.8 h."


def test_a_pairs_machine_time_is_its_slower_runs_even_where_the_next_pair_overlaps_it(
        pn: ModuleType, tmp_path: Path, finish: Callable[..., None]) -> None:
    # Seed 0's pair (0-20 and 10-40 min), seed 1's starting at 39 min (39-80 and 45-70 min),
    # and m's seed 4, alone (100-130 min).
    plan = pn.units({"uniform": 2, "deimos": 2, "m": 5})
    spans = {"uniform/seed0": (0, 1200), "deimos/seed0": (600, 2400),
             "uniform/seed1": (2340, 4800), "deimos/seed1": (2700, 4200),
             "m/seed4": (6000, 7800)}
    finish(tmp_path, *spans)
    for name, (start, end) in spans.items():
        rows = "".join(f"{i},{t}\n" for i, t in enumerate(range(start, end + 1, 60)))
        (tmp_path / name / "progress.csv").write_text("iteration,time\n" + rows)
        (tmp_path / name / "done.json").write_text(f'{{"finished": {end}}}')
    found = pn.finished_spans(tmp_path)
    # One per pair, its slower run's clock (deimos's 30 min, uniform's 41); m alone left out.
    assert pn.unit_minutes(found, plan) == [30.0, 41.0]
    (tmp_path / "deimos" / "seed1" / "done.json").unlink()  # an unfinished pair: left out
    assert pn.unit_minutes(pn.finished_spans(tmp_path), plan) == [30.0]
    assert pn.unit_minutes({}, plan) == []


def test_a_started_unit_counts_what_the_finished_runs_took_after_its_iteration(
        pn: ModuleType, tmp_path: Path, finish: Callable[..., None]) -> None:
    # Two finished runs of iterations 0-10, a minute each, with the last three 3 min each:
    # a 10-min stop after iteration 2 in uniform seed 0, and a 4-min final evaluation each.
    results, runs = tmp_path / "results", tmp_path / "runs"
    finish(results, "uniform/seed0", "deimos/seed0")
    for name, stop in (("uniform/seed0", 600), ("deimos/seed0", 0)):
        times = [60 * i + (stop if i > 2 else 0) for i in range(8)]
        times += [times[-1] + 180 * k for k in (1, 2, 3)]
        rows = "".join(f"{i},{t}\n" for i, t in enumerate(times))
        (results / name / "progress.csv").write_text("iteration,time\n" + rows)
        (results / name / "done.json").write_text(f'{{"finished": {times[-1] + 240}}}')
    spans = pn.finished_spans(results)
    clocks = pn.finished_clocks(results, spans)
    # After iteration 7: three 3-min iterations and the final evaluation, stop or not.
    assert pn.minutes_after(clocks, spans, 7) == 13.0
    # After iteration 1: 19 min in deimos; 18 in uniform, whose stop takes iteration 3's
    # minute with it.
    assert pn.minutes_after(clocks, spans, 1) == 18.5
    with pytest.raises(ValueError, match="has iteration 11"):
        pn.minutes_after(clocks, spans, 11)
    run = runs / "uniform" / "seed1"
    assert pn.reached(run) is None  # no folder
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps(
        {"steps": 220, "num_envs": 2, "ppo": {"num_steps_per_env": 10}}))  # 11 iterations
    (run / "progress.csv").write_text("iteration,time\n")
    assert pn.reached(run) is None  # its header alone
    (run / "progress.csv").write_text(
        "iteration,time\n" + "".join(f"{i},{5 + i}\n" for i in range(4)))
    assert pn.reached(run) is None  # stopped before its first checkpoint: starts over
    (run / "checkpoints").mkdir()
    for i in (1, 2):
        (run / "checkpoints" / f"model_{i}.pt").write_bytes(b"")
    assert pn.reached(run) == 2  # stopped: resumes from its newest checkpoint
    with RunLock(run):
        assert pn.reached(run) == 3  # running: its last row
    with (run / "progress.csv").open("a") as f:  # every iteration: the final evaluation runs
        f.write("".join(f"{i},{5 + i}\n" for i in range(4, 11)))
    with RunLock(run):
        assert pn.reached(run) == 10  # evaluating: its last row, not the checkpoint
    (run / "progress.csv").write_text(
        "iteration,time\n" + "".join(f"{i},{5 + i}\n" for i in range(4)))
    (run / "checkpoints" / "model_2.pt").unlink()
    config = (run / "config.json").read_text()
    (run / "config.json").write_text("{not json")  # deimos status cannot read it
    assert pn.reached(run) == 1  # still counted from its newest checkpoint
    (run / "config.json").write_text(config)
    unit = [pn.Run("uniform", 1), pn.Run("deimos", 1)]
    # Uniform resumes from iteration 1 (18.5 min left), deimos not started: the median whole
    # run (19 and 20 min).
    assert pn.unit_left(unit, runs, clocks, spans, 50.0) == 19.5
    other = runs / "deimos" / "seed1"
    other.mkdir(parents=True)
    (other / "config.json").write_text((run / "config.json").read_text())
    (other / "progress.csv").write_text(
        "iteration,time\n" + "".join(f"{i},{i}\n" for i in range(8)))
    with RunLock(other):  # running at iteration 7 (13 min left)
        assert pn.unit_left(unit, runs, clocks, spans, 50.0) == 18.5  # the slower: uniform
    pair = [pn.Run("cl", 0), pn.Run("cl", 1)]
    assert pn.unit_left(pair, runs, clocks, spans, 50.0) == 50.0  # a pair not started
    assert pn.unit_left(pair[:1], runs, clocks, spans, 50.0) == 19.5  # a run alone


def test_units_joins_the_next_pairs_into_one_study_and_gives_their_hours(
        tmp_path: Path, finish: Callable[..., None]) -> None:
    results = _plan_repo(tmp_path, "uniform 3; deimos 3; cl 1")
    _commit(results.parents[1])
    runs = tmp_path / "runs"
    # Seed 0's pair finished: 20 and 30 min, so a pair takes its slower run's 30 min.
    finish(results, "uniform/seed0", "deimos/seed0")
    for name, end in (("uniform/seed0", 1200), ("deimos/seed0", 1800)):
        rows = "".join(f"{i},{t}\n" for i, t in enumerate(range(0, end + 1, 120)))
        (results / name / "progress.csv").write_text("iteration,time\n" + rows)
        (results / name / "done.json").write_text(f'{{"finished": {end}}}')
    done = _next(results, runs, "--units", "2")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    name, _, cmd = lines[1].partition(": ")
    assert name == "uniform/seed1, deimos/seed1, uniform/seed2, deimos/seed2"
    words = shlex.split(cmd)
    assert words[words.index("--samplers") + 1] == "uniform,deimos"
    assert words[words.index("--seeds") + 1] == "1,2" and words[words.index("--workers") + 1] == "2"
    assert lines[-1] == "The command above runs 2 units: about 1.0 h, one after the other."
    # Three asked for: cl seed 0, alone on both cores, is not joined.
    lines = _next(results, runs, "--units", "3").stdout.splitlines()
    assert lines[1].partition(": ")[0] == name
    assert lines[2] == "It holds 2 of the 3 units asked for: cl/seed0 needs a command of its own."


def test_a_run_carried_from_an_earlier_machine_is_restored_before_the_command(
        tmp_path: Path) -> None:
    results = _plan_repo(tmp_path)
    _commit(results.parents[1])
    runs = tmp_path / "runs"
    carry = results.parent / "in-flight" / results.name  # where tools/carry.py save put it
    (carry / "deimos" / "seed0").mkdir(parents=True)
    (carry / "deimos" / "seed0" / "config.json").write_text("{}")
    lines = _next(results, runs).stdout.splitlines()
    assert lines[1] == f"deimos/seed0: carried from an earlier machine; first `python " \
        f"tools/carry.py restore {carry} {runs}`, so that the command resumes them from their " \
        "checkpoints rather than starting them again"
    assert lines[2].startswith("uniform/seed0, deimos/seed0: ")
    (runs / "deimos" / "seed0").mkdir(parents=True)  # restored (or kept on this machine)
    assert _next(results, runs).stdout.splitlines()[1].startswith("uniform/seed0, deimos/seed0")
