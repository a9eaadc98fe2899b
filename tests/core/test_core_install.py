"""The goal-selection core runs on torch and numpy alone.

CI runs this file twice: in the full environment and in a virtualenv holding only
``pip install deimos-rl`` (no extras), where the task commands must name their extra.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from deimos.extras import TASK_MODULES

HEAVY = (*TASK_MODULES.values(), "ray")

CORE_SCRIPT = """
import sys, torch
from deimos import SAMPLERS, Director, GoalSpace, Interactions, make_sampler, roc_auc
space = GoalSpace.symmetric(3, groups={"base": [0, 1, 2]})
for name in SAMPLERS:
    director = Director(make_sampler(name, space, 4, seed=0, **(
        {"min_samples": 2} if SAMPLERS[name].learned else {})), num_envs=3, goal_period_steps=2)
    director.reset(torch.arange(3), torch.zeros(3, 4))
    for step in range(6):
        crashed = torch.tensor([step == 3, False, False])
        director.step(torch.randn(3, 4), crashed, torch.zeros(3, dtype=torch.bool),
                      torch.ones(3, 1))
        if crashed.any():
            director.reset(torch.tensor([0]), torch.zeros(1, 4))
    director.update()
from deimos.cli import main
main(["samplers"])
import tempfile
with tempfile.TemporaryDirectory() as study:  # watching a study needs no heavy stack either
    main(["status", study])
print("loaded:", sorted(m for m in {heavy} if m in sys.modules))
"""


LEAVES_SCRIPT = """
import sys
from deimos.tasks import TASKS, EnvConfig
from deimos.tasks.goal_terms import GOAL_TERMS
from deimos.tasks.terrain_presets import PRESETS
assert EnvConfig().task in TASKS and "medium" in PRESETS and "base" in GOAL_TERMS
print("loaded:", sorted(m for m in {heavy} if m in sys.modules))
"""


@pytest.mark.parametrize("script", [CORE_SCRIPT, LEAVES_SCRIPT], ids=["core", "task-facts"])
def test_the_core_the_cli_and_the_task_facts_load_none_of_the_heavy_stacks(script: str) -> None:
    done = subprocess.run([sys.executable, "-c", script.replace("{heavy}", repr(HEAVY))],
                          capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "loaded: []"


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is not None,
                    reason="the tasks extra is installed; this checks the core-only install")
@pytest.mark.parametrize("command", [["train"], ["demo"], ["study"], ["report", "x"],
                                     ["eval", "--checkpoint", "x.pt"], ["collect", "x"]])
def test_without_the_tasks_extra_a_command_names_it_in_one_line(command: list[str]) -> None:
    done = subprocess.run([sys.executable, "-m", "deimos.cli", *command], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]  # one line, no traceback
    assert "pip install 'deimos-rl[tasks]'" in done.stderr
