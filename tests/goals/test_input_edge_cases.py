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
    with pytest.raises(ValueError, match="goal_period_steps=False"):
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


def _float64_batch(n: int = 64) -> Interactions:
    g = torch.rand(n, 2, dtype=torch.float64) * 2 - 1
    return Interactions(states=torch.rand(n, 3, dtype=torch.float64), goals=torch.zeros_like(g),
                        next_goals=g, crashed=g[:, 0] > 0,
                        censored=torch.zeros(n, dtype=torch.bool),
                        goal_reward=torch.zeros(n, 2, dtype=torch.float64))


@pytest.mark.parametrize("name", ["rnd", "deimos", "deimos-canonical", "deimos-min-threshold",
                                  "deimos-minmax-threshold"])
def test_float64_observations_are_stored_as_float32(name: str) -> None:
    sampler = make_sampler(name, SPACE, 3, min_samples=16)
    sampler.observe(_float64_batch())
    stats = sampler.update()
    assert stats["warm"] == 1.0 and sampler.buffer.states.dtype == torch.float32
    sampler.observe(_float64_batch())
    assert sampler.update()["trained"] == 1.0


def test_scores_are_ordinary_tensors() -> None:
    sampler = make_sampler("deimos", SPACE, 3, min_samples=16)
    sampler.observe(_float64_batch())
    sampler.update()
    scores = sampler.scores(torch.rand(2, 3), torch.zeros(2, 2), torch.rand(2, 5, 2))
    assert not scores.is_inference()
    scores.clamp_(0, 1)  # in-place use outside inference mode must work


def test_director_device_must_match_the_sampler() -> None:
    sampler = make_sampler("uniform", SPACE, 3)
    assert Director(sampler, 2, 3).device == sampler.device
    with pytest.raises(ValueError, match="differs from the sampler's device"):
        Director(sampler, 2, 3, device="meta")


def test_reset_names_env_ids_of_nan_states() -> None:
    director = Director(make_sampler("uniform", SPACE, 3), 10, 3)
    states = torch.zeros(2, 3)
    states[1, 2] = float("nan")
    with pytest.raises(ValueError, match=r"env ids \[9\]"):
        director.reset([5, 9], states)


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"pos_weight": float("inf")}, "pos_weight"),
    ({"learning_rate": float("inf")}, "learning_rate"),
    ({"learning_rate": float("nan")}, "learning_rate"),
    ({"hidden_dims": 64}, "hidden_dims"),
    ({"hidden_dims": (64, 0)}, "hidden_dims"),
    ({"threshold": float("nan")}, "threshold"),
])
def test_learned_hyperparameters_reject_non_finite_and_wrong_types(kwargs: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        make_sampler("deimos", SPACE, 3, **kwargs)


@pytest.mark.parametrize("kwargs", [{"initial_fraction": "0.5"}, {"step": float("inf")},
                                    {"reward_threshold": None}, {"max_goal_reward": float("inf")}])
def test_curriculum_rejects_bad_types_with_value_error(kwargs: dict) -> None:
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        make_sampler("cl", SPACE, 3, **kwargs)


def test_roc_auc_rejects_nan_scores_and_non_binary_labels() -> None:
    with pytest.raises(ValueError, match="NaN"):
        deimos.roc_auc(torch.tensor([float("nan"), 0.1, 0.2, 0.3]), torch.tensor([1, 0, 1, 0]))
    with pytest.raises(ValueError, match="0/1"):
        deimos.roc_auc(torch.tensor([0.1, 0.2, 0.3]), torch.tensor([0, 2, 1]))


@pytest.mark.parametrize("groups", [{"a": [0.9], "b": [1.2]}, {"a": [True], "b": [1]},
                                    {1: [0], "1": [1]}, {"a": "01"}])
def test_group_indices_must_be_integers_and_names_distinct(groups: dict) -> None:
    with pytest.raises(ValueError, match="GoalSpace"):
        GoalSpace([0, 0], [1, 1], groups=groups)


def test_group_indices_accept_numpy_and_tensor_integers() -> None:
    space = GoalSpace([0, 0], [1, 1], groups={"a": np.array([0]), "b": [torch.tensor(1)]})
    assert space.groups == {"a": [0], "b": [1]}
