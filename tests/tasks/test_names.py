from dataclasses import replace

import pytest

from deimos.tasks import TASKS, EnvConfig
from deimos.tasks.config import env_config_problems
from deimos.tasks.models import robot_spec


def test_every_listed_task_has_a_robot_and_a_valid_config() -> None:
    assert TASKS == ("quad", "quad-arm")
    for task in TASKS:
        assert robot_spec(task).num_joints == (15 if task == "quad-arm" else 12)
        assert env_config_problems(replace(EnvConfig(), task=task)) == []


def test_an_unknown_task_is_refused_with_the_list() -> None:
    assert env_config_problems(replace(EnvConfig(), task="dog")) == [
        "task='dog' (known: 'quad', 'quad-arm')"]
    with pytest.raises(ValueError, match=r"unknown task 'dog'; known tasks: 'quad', 'quad-arm'$"):
        robot_spec("dog")
