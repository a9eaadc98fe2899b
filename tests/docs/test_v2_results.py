"""Study v2's committed runs are the ones its pre-registrations plan.

``results/v2/quad-arm/PLAN.md`` was committed before the first run of study v2 (issue 31), and
``results/v2/quad/PLAN.md`` before its first quad run. Every run committed beside a plan must
be a method and seed of that plan, trained by that sampler: a finished 20 M env-step run of
the plan's task (task v2) trained by the plan's commit from a clean tree, with every evaluation
of the study's schedule on its six cells (the paper aggregate reads the last 14), and a study's
committed ``report.md`` must be the one ``deimos report`` writes from its runs now.
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from deimos.study.analysis.plan import parse_plan
from deimos.study.analysis.stats import PAPER_POINTS
from deimos.study.definition import PAPER_STUDIES, PRIMARY_CELL
from deimos.study.report import write_report
from deimos.train import TrainConfig

REPO = Path(__file__).parents[2]
STUDY_DIR = REPO / "results" / "v2" / "quad-arm"
PLAN_COMMITS = {"quad-arm": "c4c7c75", "quad": "7ea090d"}
"""Each v2 study (its folder and task) -> the commit that added its PLAN.md, which trains it."""
PLANNED = {"quad-arm": {"uniform": 10, "deimos": 10, "deimos-minmax-threshold": 5, "cl": 3,
                        "rnd": 3, "deimos-canonical": 3, "deimos-min-threshold": 3},
           "quad": {"uniform": 3, "deimos": 3, "rnd": 3}}
"""The seed counts issue 31 asks for, per study."""
CELLS = {("medium", 0.5), ("medium", 2.0), ("medium", 10.0), ("easy", 2.0), ("hard", 2.0),
         ("flat", 2.0)}
STUDY = TrainConfig(steps=20_000_000)
"""The study's run: 20 M env-steps, the default envs and evaluation schedule."""
RUNS = sorted(path for task in PLAN_COMMITS
              for path in (REPO / "results" / "v2" / task).glob("*/seed*"))


def run_problems(run: Path) -> list[str]:
    """What makes ``run`` (``<task>/<method>/seed<k>``, beside its study's ``PLAN.md``) not a
    planned, finished v2 run; [] if nothing."""
    task = run.parents[1].name
    plan = parse_plan((run.parents[1] / "PLAN.md").read_text())
    commit = PLAN_COMMITS[task]
    method, seed = run.parent.name, int(run.name.removeprefix("seed"))
    problems = []
    if seed >= plan.seeds.get(method, 0):
        problems.append(f"{method} seed {seed} is not among the plan's "
                        f"{plan.seeds.get(method, 0)} seeds of {method}")
    config = json.loads((run / "config.json").read_text())
    if config["sampler"] != method:  # v2 names no variant: its folders are the samplers
        problems.append(f"trained with sampler '{config['sampler']}', not {method}")
    if not config["code"]["git_commit"].startswith(commit) or config["code"]["git_dirty"]:
        problems.append(f"trained by {config['code']['git_commit'][:7]}"
                        f"{' (dirty)' if config['code']['git_dirty'] else ''}, "
                        f"not the plan's {commit}")
    if (config["task"], config.get("task_version"), config["seed"]) != (task, "v2", seed):
        problems.append(f"a run of {config['task']} {config.get('task_version')} seed "
                        f"{config['seed']}, not {task} v2 seed {seed}")
    for field in ("steps", "num_envs", "eval_every", "eval_tail", "eval_tail_every",
                  "final_eval_factor"):
        if config[field] != getattr(STUDY, field):
            problems.append(f"{field} {config[field]}, not the study's {getattr(STUDY, field)}")
    for name in ("done.json", "final_eval.jsonl"):
        if not (run / name).is_file():
            problems.append(f"no {name}: not finished")
    with (run / "progress.csv").open(newline="") as f:
        iterations = [int(float(r["iteration"])) for r in csv.DictReader(f)]
    if iterations != list(range(STUDY.iterations)):
        problems.append(f"progress.csv does not hold iterations 0-{STUDY.iterations - 1} once")
    evals = [json.loads(line) for line in (run / "eval.jsonl").read_text().splitlines()]
    tail = STUDY.eval_iterations[-PAPER_POINTS:]
    for cell in sorted(CELLS):
        at = {e["iteration"] for e in evals if (e["terrain"], e["goal_period"]) == cell}
        if missing := sorted(set(STUDY.eval_iterations) - at):
            problems.append(f"{cell[0]}:{cell[1]:g} has no evaluation at {missing}")
        if len(at & set(tail)) < PAPER_POINTS:
            problems.append(f"{cell[0]}:{cell[1]:g} has {len(at & set(tail))} of the "
                            f"{PAPER_POINTS} tail points")
    return problems


@pytest.mark.parametrize("task", list(PLAN_COMMITS))
def test_the_plan_is_the_analysis_the_report_runs(task: str) -> None:
    plan = parse_plan((REPO / "results" / "v2" / task / "PLAN.md").read_text())
    assert plan.primary_cell == PRIMARY_CELL
    assert set(plan.secondary_cells) == set(PAPER_STUDIES[task].secondary_cells)
    assert plan.alpha == 0.05
    assert dict(plan.seeds) == PLANNED[task]


@pytest.mark.skipif(not (REPO / ".git").exists(), reason="not a git checkout")
@pytest.mark.parametrize("task", list(PLAN_COMMITS))
def test_the_plan_commit_is_the_one_that_added_the_plan(task: str) -> None:
    added = subprocess.run(
        ["git", "log", "--diff-filter=A", "--format=%H", "--", f"results/v2/{task}/PLAN.md"],
        cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    if not added:
        pytest.skip("a shallow clone without PLAN.md's first commit")
    assert [c[:7] for c in added] == [PLAN_COMMITS[task]]


def test_the_check_refuses_runs_that_are_not_the_plans(tmp_path: Path) -> None:
    # Task v2's uniform seed 1 is a 20 M run of the study's schedule, but trained by 20c4a90
    # with no final evaluation; as `rnd` seed 5 it is also outside the plan's 3 seeds.
    run = tmp_path / "v2" / "quad-arm" / "rnd" / "seed5"
    shutil.copytree(REPO / "results" / "task-v2" / "quad-arm" / "uniform" / "seed1", run)
    shutil.copy(STUDY_DIR / "PLAN.md", run.parents[1] / "PLAN.md")
    config = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**config, "seed": 5}))
    problems = run_problems(run)
    assert problems == ["rnd seed 5 is not among the plan's 3 seeds of rnd",
                        "trained with sampler 'uniform', not rnd",
                        "trained by 20c4a90, not the plan's c4c7c75",
                        "final_eval_factor 0, not the study's 5",
                        "no done.json: not finished", "no final_eval.jsonl: not finished"]
    evals = (run / "eval.jsonl").read_text().splitlines()
    (run / "eval.jsonl").write_text("\n".join(
        e for e in evals if not ('"flat"' in e and '"iteration": 406' in e)) + "\n")
    assert run_problems(run)[-2:] == ["flat:2 has no evaluation at [406]",
                                      "flat:2 has 13 of the 14 tail points"]
    # The same run beside the quad's plan: another task, and the quad plan's commit.
    quad = tmp_path / "v2" / "quad" / "rnd" / "seed2"
    shutil.copytree(run, quad)
    shutil.copy(REPO / "results" / "v2" / "quad" / "PLAN.md", quad.parents[1] / "PLAN.md")
    (quad / "config.json").write_text(json.dumps({**config, "seed": 2}))
    assert run_problems(quad)[:3] == ["trained with sampler 'uniform', not rnd",
                                      "trained by 20c4a90, not the plan's 7ea090d",
                                      "a run of quad-arm v2 seed 2, not quad v2 seed 2"]


@pytest.mark.parametrize("run", RUNS, ids=[f"{r.parents[1].name}-{r.parent.name}-{r.name}"
                                         for r in RUNS])
def test_a_committed_run_is_a_planned_finished_run(run: Path) -> None:
    assert run_problems(run) == []


@pytest.mark.parametrize("task", list(PLAN_COMMITS))
def test_the_committed_report_is_the_one_deimos_report_writes(
        task: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        copy_study: Callable[[Path, Path], Path]) -> None:
    folder = REPO / "results" / "v2" / task
    if not list(folder.glob("*/seed*")):
        pytest.skip(f"no run of study v2's {task} is committed yet")
    # As `deimos report results/v2/<task>` runs in the repository's root.
    monkeypatch.chdir(tmp_path)
    study = copy_study(folder, Path("results") / "v2" / task)
    assert write_report(study).read_text() == (folder / "report.md").read_text()
