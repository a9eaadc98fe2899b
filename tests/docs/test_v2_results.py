"""Study v2's committed runs are the ones its pre-registration plans.

``results/v2/quad-arm/PLAN.md`` was committed before the first run of study v2 (issue 31). Every
run committed beside it must be a method and seed of the plan, trained by that sampler: a
finished 20 M env-step run of task v2 trained by the plan's commit from a clean tree, with every
evaluation of the study's schedule on its six cells (the paper aggregate reads the last 14),
and the committed ``report.md`` must be the one ``deimos report`` writes from those runs now.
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
from deimos.study.definition import PRIMARY_CELL, SECONDARY_CELLS
from deimos.study.report import write_report
from deimos.train import TrainConfig

REPO = Path(__file__).parents[2]
STUDY_DIR = REPO / "results" / "v2" / "quad-arm"
PLAN_COMMIT = "c4c7c75"
"""The commit that added PLAN.md: every v2 run is trained by it."""
CELLS = {("medium", 0.5), ("medium", 2.0), ("medium", 10.0), ("easy", 2.0), ("hard", 2.0),
         ("flat", 2.0)}
STUDY = TrainConfig(steps=20_000_000)
"""The study's run: 20 M env-steps, the default envs and evaluation schedule."""
RUNS = sorted(STUDY_DIR.glob("*/seed*"))


def run_problems(run: Path) -> list[str]:
    """What makes ``run`` (``<method>/seed<k>``) not a planned, finished v2 run; [] if nothing."""
    plan = parse_plan((STUDY_DIR / "PLAN.md").read_text())
    method, seed = run.parent.name, int(run.name.removeprefix("seed"))
    problems = []
    if seed >= plan.seeds.get(method, 0):
        problems.append(f"{method} seed {seed} is not among the plan's "
                        f"{plan.seeds.get(method, 0)} seeds of {method}")
    config = json.loads((run / "config.json").read_text())
    if config["sampler"] != method:  # v2 names no variant: its folders are the samplers
        problems.append(f"trained with sampler '{config['sampler']}', not {method}")
    if not config["code"]["git_commit"].startswith(PLAN_COMMIT) or config["code"]["git_dirty"]:
        problems.append(f"trained by {config['code']['git_commit'][:7]}"
                        f"{' (dirty)' if config['code']['git_dirty'] else ''}, "
                        f"not the plan's {PLAN_COMMIT}")
    if (config["task"], config.get("task_version"), config["seed"]) != ("quad-arm", "v2", seed):
        problems.append(f"a run of {config['task']} {config.get('task_version')} seed "
                        f"{config['seed']}, not quad-arm v2 seed {seed}")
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


def test_the_plan_is_the_analysis_the_report_runs() -> None:
    plan = parse_plan((STUDY_DIR / "PLAN.md").read_text())
    assert plan.primary_cell == PRIMARY_CELL
    assert set(plan.secondary_cells) == set(SECONDARY_CELLS)
    assert plan.alpha == 0.05
    assert dict(plan.seeds) == {"uniform": 10, "deimos": 10, "deimos-minmax-threshold": 5,
                                "cl": 3, "rnd": 3, "deimos-canonical": 3,
                                "deimos-min-threshold": 3}


@pytest.mark.skipif(not (REPO / ".git").exists(), reason="not a git checkout")
def test_the_plan_commit_is_the_one_that_added_the_plan() -> None:
    added = subprocess.run(
        ["git", "log", "--diff-filter=A", "--format=%H", "--", "results/v2/quad-arm/PLAN.md"],
        cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    if not added:
        pytest.skip("a shallow clone without PLAN.md's first commit")
    assert [c[:7] for c in added] == [PLAN_COMMIT]


def test_the_check_refuses_runs_that_are_not_the_plans(tmp_path: Path) -> None:
    # Task v2's uniform seed 1 is a 20 M run of the study's schedule, but trained by 20c4a90
    # with no final evaluation; as `rnd` seed 5 it is also outside the plan's 3 seeds.
    run = tmp_path / "v2" / "rnd" / "seed5"
    shutil.copytree(REPO / "results" / "task-v2" / "quad-arm" / "uniform" / "seed1", run)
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


@pytest.mark.parametrize("run", RUNS, ids=[f"{r.parent.name}-{r.name}" for r in RUNS])
def test_a_committed_run_is_a_planned_finished_run(run: Path) -> None:
    assert run_problems(run) == []


@pytest.mark.skipif(not RUNS, reason="no run of study v2 is committed yet")
def test_the_committed_report_is_the_one_deimos_report_writes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        copy_study: Callable[[Path, Path], Path]) -> None:
    # As `deimos report results/v2/quad-arm` runs in the repository's root.
    monkeypatch.chdir(tmp_path)
    study = copy_study(STUDY_DIR, Path("results") / "v2" / "quad-arm")
    assert write_report(study).read_text() == (STUDY_DIR / "report.md").read_text()
