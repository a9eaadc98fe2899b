import numpy as np
import pytest
import torch

import deimos
from deimos import Director, GoalSpace, Interactions, make_sampler

SPACE = GoalSpace.symmetric(2, groups={"a": [0], "b": [1]})


def batch(n: int = 8, nan_in: str | None = None) -> Interactions:
    fields = {
        "states": torch.rand(n, 3),
        "goals": torch.zeros(n, 2),
        "next_goals": torch.rand(n, 2),
        "crashed": torch.arange(n) % 2 == 0,
        "censored": torch.zeros(n, dtype=torch.bool),
        "goal_reward": torch.zeros(n, 2),
    }
    if nan_in is not None:
        fields[nan_in][3, 0] = float("nan")
    return Interactions(**fields)


@pytest.mark.parametrize("field", ["goals", "next_goals", "goal_reward"])
@pytest.mark.parametrize("name", list(deimos.SAMPLERS))
def test_observe_rejects_non_finite_goals_and_rewards(name: str, field: str) -> None:
    sampler = make_sampler(name, SPACE, 3)
    with pytest.raises(ValueError, match=rf"{field}.*\b3\b"):
        sampler.observe(batch(nan_in=field))


def test_bool_is_not_a_count() -> None:
    sampler = make_sampler("uniform", SPACE, 3)
    with pytest.raises(ValueError, match="num_envs=True"):
        Director(sampler, True, 3)
    with pytest.raises(ValueError, match="resample_steps=False"):
        Director(sampler, 4, False)
    with pytest.raises(ValueError, match="threshold=True"):
        make_sampler("deimos", SPACE, 3, threshold=True)
    with pytest.raises(ValueError, match="num_candidates=True"):
        make_sampler("rnd", SPACE, 3, num_candidates=True)


def test_integer_flags_other_than_zero_and_one_are_rejected() -> None:
    director = Director(make_sampler("uniform", SPACE, 3), 2, 3)
    director.reset(torch.arange(2), torch.zeros(2, 3))
    with pytest.raises(ValueError, match="crashed must be bool"):
        director.step(torch.zeros(2, 3), torch.tensor([2, 0]), torch.tensor([0, 0]),
                      torch.zeros(2, 2))
    # 0/1 integers are accepted as flags.
    _, changed = director.step(torch.zeros(2, 3), torch.tensor([1, 0]), torch.tensor([0, 0]),
                               torch.zeros(2, 2))
    assert changed.tolist() == [False, False]


def test_curriculum_accepts_scalar_like_maxima() -> None:
    cl = make_sampler("cl", SPACE, 3, max_goal_reward=np.float32(2.0))
    assert cl.max_goal_reward.tolist() == [2.0, 2.0]
    cl = make_sampler("cl", SPACE, 3, max_goal_reward=torch.tensor(0.5))
    assert cl.max_goal_reward.tolist() == [0.5, 0.5]
    with pytest.raises(ValueError, match="max_goal_reward"):
        make_sampler("cl", SPACE, 3, max_goal_reward=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="max_goal_reward"):
        make_sampler("cl", SPACE, 3, max_goal_reward=[1.0, -2.0])


def test_group_repeating_an_index_is_named() -> None:
    with pytest.raises(ValueError, match="group 'a' repeats an index"):
        GoalSpace([0, 0], [1, 1], groups={"a": [0, 0, 1]})
