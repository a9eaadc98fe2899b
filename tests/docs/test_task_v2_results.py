"""The committed task-v2 runs are what the task issue's targets are read from.

``results/task-v2/<task>/uniform/seed<k>`` must hold finished 20 M env-step runs of task v2,
each trained with the study's evaluation schedule (every 48th iteration, then the last 14
every 2nd, on the study's cells plus ``flat:2``), so that ``bench/task_targets.py`` reads three
quad-arm seeds and the quad's check from the files, as docs/measurements.md quotes them.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from deimos.train import TrainConfig

ROOT = Path(__file__).parents[2] / "results" / "task-v2"
CELLS = {("medium", 0.5), ("medium", 2.0), ("medium", 10.0), ("easy", 2.0), ("hard", 2.0),
         ("flat", 2.0)}
RUNS = [("quad-arm", 0), ("quad-arm", 1), ("quad-arm", 2), ("quad", 0)]
STUDY = TrainConfig(steps=20_000_000)
"""The study's run: 20 M env-steps, the default envs and evaluation schedule."""


@pytest.mark.parametrize(("task", "seed"), RUNS, ids=[f"{t}-s{s}" for t, s in RUNS])
def test_a_uniform_run_is_finished_with_the_study_schedule(task: str, seed: int) -> None:
    run = ROOT / task / "uniform" / f"seed{seed}"
    config = json.loads((run / "config.json").read_text())
    assert (config["task"], config["task_version"], config["sampler"], config["seed"]) == (
        task, "v2", "uniform", seed)
    assert not config["code"]["git_dirty"]
    for field in ("steps", "num_envs", "eval_every", "eval_tail", "eval_tail_every"):
        assert config[field] == getattr(STUDY, field), field
    assert config["ppo"]["num_steps_per_env"] == STUDY.ppo.num_steps_per_env
    with (run / "progress.csv").open(newline="") as f:
        iterations = [int(float(r["iteration"])) for r in csv.DictReader(f)]
    assert iterations == list(range(STUDY.iterations))
    evals = [json.loads(line) for line in (run / "eval.jsonl").read_text().splitlines()]
    for cell in CELLS:
        at = {e["iteration"] for e in evals if (e["terrain"], e["goal_period"]) == cell}
        missing = sorted(set(STUDY.eval_iterations) - at)
        assert not missing, f"{run.name} {cell}: evaluations missing at {missing}"
