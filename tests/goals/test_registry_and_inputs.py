"""Sampler registry, hyper-parameter and input validation, and per-sampler contracts."""

from __future__ import annotations

import io
import math
from typing import Any

import pytest
import torch
from torch import Tensor

import deimos
from deimos import SAMPLERS, Director, GoalSampler, GoalSpace, Interactions, make_sampler
from deimos.goals.samplers import FEAR_SAMPLERS

SPACE = GoalSpace([-1.0, 0.0, -2.0], [1.0, 4.0, 2.0], groups={"base": [0, 1], "arm": [2]})
S = 4
NAMES = ("uniform", "cl", "rnd", "deimos", "deimos-canonical", "deimos-min-threshold",
         "deimos-minmax-threshold")
LEARNED = ("rnd", "deimos", "deimos-canonical", "deimos-min-threshold", "deimos-minmax-threshold")
THRESHOLDED = ("deimos", "deimos-min-threshold", "deimos-minmax-threshold")
LEARNED_HP: dict[str, Any] = dict(min_samples=16, buffer_size=256, epochs=2, minibatch_size=64,
                                  num_candidates=32, hidden_dims=(16, 16))
CL_HP: dict[str, Any] = dict(min_interactions=4, reward_threshold=0.3)


def build(name: str, seed: int = 0, space: GoalSpace = SPACE) -> GoalSampler:
    hp = LEARNED_HP if name in LEARNED else CL_HP if name == "cl" else {}
    return make_sampler(name, space, S, seed=seed, **hp)


def data(n: int, seed: int) -> Interactions:
    """Synthetic closed interactions: crash iff next goal's first dim > 0; some censored."""
    gen = torch.Generator().manual_seed(seed)
    next_goals = SPACE.sample_uniform(n, generator=gen)
    crashed = next_goals[:, 0] > 0
    censored = torch.zeros(n, dtype=torch.bool)
    censored[::6] = True
    censored &= ~crashed
    return Interactions(states=torch.randn(n, S, generator=gen),
                        goals=SPACE.sample_uniform(n, generator=gen), next_goals=next_goals,
                        crashed=crashed, censored=censored,
                        goal_reward=torch.rand(n, SPACE.n_groups, generator=gen))


def inputs(b: int, seed: int = 0) -> tuple[Tensor, Tensor]:
    gen = torch.Generator().manual_seed(1000 + seed)
    return torch.randn(b, S, generator=gen), SPACE.sample_uniform(b, generator=gen)


def warm(sampler: GoalSampler) -> dict[str, float]:
    sampler.observe(data(96, seed=1))
    return sampler.update()


def through_bytes(state: Any) -> Any:
    buf = io.BytesIO()
    torch.save(state, buf)
    buf.seek(0)
    return torch.load(buf, weights_only=False)


def assert_state_equal(a: Any, b: Any, path: str = "state") -> None:
    if isinstance(a, Tensor):
        assert isinstance(b, Tensor), path
        assert a.dtype == b.dtype, path
        assert torch.equal(a, b), path
    elif isinstance(a, dict):
        assert isinstance(b, dict), path
        assert set(a) == set(b), path
        for k in a:
            assert_state_equal(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_state_equal(x, y, f"{path}[{i}]")
    else:
        assert a == b, path


# ---------------------------------------------------------------------- registry
def test_registry_holds_exactly_the_six_samplers() -> None:
    assert tuple(SAMPLERS) == NAMES
    assert set(deimos.SAMPLERS) == set(NAMES)
    for name, cls in SAMPLERS.items():
        assert cls.name == name
        assert issubclass(cls, GoalSampler)
        assert cls.learned == (name in LEARNED)
    with pytest.raises(TypeError):
        SAMPLERS["mine"] = SAMPLERS["uniform"]  # type: ignore[index]


def test_the_fear_samplers_are_the_ones_with_a_fear_network() -> None:
    assert FEAR_SAMPLERS == ("deimos", "deimos-canonical", "deimos-min-threshold",
                             "deimos-minmax-threshold")
    for name in FEAR_SAMPLERS:
        fear = build(name).scores(torch.zeros(2, S), torch.zeros(2, 3), torch.zeros(2, 5, 3))
        assert fear.shape == (2, 5) and bool(((fear >= 0) & (fear <= 1)).all())


@pytest.mark.parametrize("name", NAMES)
def test_make_sampler_builds_the_registered_class(name: str) -> None:
    sampler = build(name, seed=3)
    assert type(sampler) is SAMPLERS[name]
    assert sampler.name == name
    assert sampler.state_dim == S
    assert sampler.space == SPACE
    assert sampler.seed == 3


@pytest.mark.parametrize("bad", ["deimos2", "", "Uniform", None])
def test_unknown_sampler_lists_the_known_names(bad: object) -> None:
    with pytest.raises(ValueError, match="unknown sampler") as info:
        make_sampler(bad, SPACE, S)  # type: ignore[arg-type]
    for name in NAMES:
        assert name in str(info.value)
    assert repr(bad) in str(info.value)
    with pytest.raises(ValueError, match="unknown sampler"):
        deimos.hyperparameters(bad)  # type: ignore[arg-type]


def test_hyperparameters() -> None:
    assert deimos.hyperparameters("uniform") == {}
    deimos_hp = deimos.hyperparameters("deimos")
    assert {"threshold", "fallback", "pos_weight", "num_candidates", "min_samples"} <= set(
        deimos_hp)
    assert not {"self", "space", "state_dim", "device", "seed"} & set(deimos_hp)
    assert deimos_hp["threshold"].default == 0.5
    assert "threshold" not in deimos.hyperparameters("deimos-canonical")
    assert "embedding_dim" in deimos.hyperparameters("rnd")
    assert "pos_weight" not in deimos.hyperparameters("rnd")
    assert {"initial_fraction", "step", "reward_threshold"} <= set(deimos.hyperparameters("cl"))


@pytest.mark.parametrize(
    ("name", "key"),
    [("uniform", "threshold"), ("deimos-canonical", "threshold"), ("rnd", "pos_weight"),
     ("cl", "num_candidates"), ("deimos", "bogus"), ("deimos-min-threshold", "Threshold")],
)
def test_unknown_hyperparameter_is_named(name: str, key: str) -> None:
    with pytest.raises(ValueError, match=f"no hyper-parameter.*'{key}'") as info:
        make_sampler(name, SPACE, S, **{key: 0.5})
    assert "accepts" in str(info.value)


# ---------------------------------------------------------------------- hyper-parameter values
@pytest.mark.parametrize("name", THRESHOLDED)
@pytest.mark.parametrize("threshold", [1.5, -0.1, math.nan, math.inf, "0.5", None])
def test_threshold_outside_unit_interval(name: str, threshold: object) -> None:
    with pytest.raises(ValueError, match="threshold"):
        make_sampler(name, SPACE, S, threshold=threshold)


@pytest.mark.parametrize("name", THRESHOLDED)
@pytest.mark.parametrize("threshold", [0.0, 1.0, 0.25])
def test_threshold_bounds_are_inclusive(name: str, threshold: float) -> None:
    assert make_sampler(name, SPACE, S, threshold=threshold).threshold == threshold


@pytest.mark.parametrize("name", LEARNED)
@pytest.mark.parametrize("value", [0, -3, 2.5, True])
def test_num_candidates_must_be_a_positive_int(name: str, value: object) -> None:
    with pytest.raises(ValueError, match="num_candidates"):
        make_sampler(name, SPACE, S, num_candidates=value)


@pytest.mark.parametrize(
    ("name", "hp", "key"),
    [
        ("deimos", {"epochs": 0}, "epochs"),
        ("rnd", {"minibatch_size": 0}, "minibatch_size"),
        ("deimos-canonical", {"buffer_size": 0}, "buffer_size"),
        ("deimos", {"min_samples": 0}, "min_samples"),
        ("deimos", {"min_samples": 300, "buffer_size": 200}, "min_samples=300"),
        ("rnd", {"learning_rate": 0.0}, "learning_rate"),
        ("deimos", {"hidden_dims": ()}, "hidden_dims"),
        ("deimos", {"hidden_dims": (8, 0)}, "hidden_dims"),
        ("deimos", {"pos_weight": 0.0}, "pos_weight"),
        ("deimos-canonical", {"pos_weight": "auto"}, "pos_weight"),
        ("deimos", {"fallback": "max"}, "fallback"),
        ("rnd", {"embedding_dim": 0}, "embedding_dim"),
        ("cl", {"initial_fraction": 0.0}, "initial_fraction"),
        ("cl", {"initial_fraction": 1.5}, "initial_fraction"),
        ("cl", {"step": 0.0}, "step"),
        ("cl", {"reward_threshold": 1.5}, "reward_threshold"),
        ("cl", {"min_interactions": 0}, "min_interactions"),
        ("cl", {"max_goal_reward": [1.0, 2.0, 3.0]}, "max_goal_reward"),
        ("cl", {"max_goal_reward": -1.0}, "max_goal_reward"),
    ],
)
def test_invalid_hyperparameter_values(name: str, hp: dict[str, Any], key: str) -> None:
    with pytest.raises(ValueError, match=key):
        make_sampler(name, SPACE, S, **hp)


@pytest.mark.parametrize("name", NAMES)
def test_common_constructor_arguments_are_checked(name: str) -> None:
    with pytest.raises(ValueError, match="space must be a GoalSpace"):
        make_sampler(name, [[-1, 1]], S)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="state_dim"):
        make_sampler(name, SPACE, 0)
    with pytest.raises(ValueError, match="seed"):
        make_sampler(name, SPACE, S, seed=-1)


# ---------------------------------------------------------------------- sample() inputs
@pytest.mark.parametrize("name", NAMES)
def test_sample_rejects_bad_shapes(name: str) -> None:
    sampler = build(name)
    states, goals = inputs(5)
    with pytest.raises(ValueError, match=r"states has shape \(5, 5\)"):
        sampler.sample(torch.zeros(5, S + 1), goals)
    with pytest.raises(ValueError, match="states has shape"):
        sampler.sample(torch.zeros(S), goals)
    with pytest.raises(ValueError, match=r"states must be a torch\.Tensor"):
        sampler.sample(states.tolist(), goals)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="goals has shape"):
        sampler.sample(states, torch.zeros(5, SPACE.dim + 1))
    with pytest.raises(ValueError, match=r"goals has shape \(6, 3\); expected \(5, 3\)"):
        sampler.sample(states, torch.zeros(6, SPACE.dim))


@pytest.mark.parametrize("name", NAMES)
def test_sample_names_the_env_ids_with_non_finite_states(name: str) -> None:
    sampler = build(name)
    states, goals = inputs(7)
    states[2, 1] = float("nan")
    states[5, 3] = float("inf")
    with pytest.raises(ValueError, match=r"NaN/inf for env ids \[2, 5\]"):
        sampler.sample(states, goals)


@pytest.mark.parametrize("name", NAMES)
def test_sample_rejects_nan_goals(name: str) -> None:
    sampler = build(name)
    states, goals = inputs(4)
    goals[1, 2] = float("nan")
    with pytest.raises(ValueError, match=r"goals has non-finite values in rows \[1\]"):
        sampler.sample(states, goals)


@pytest.mark.parametrize("name", NAMES)
def test_observe_rejects_mismatched_batches(name: str) -> None:
    sampler = build(name)
    good = data(4, seed=0)
    fields = good.as_dict()
    with pytest.raises(ValueError, match="Interactions"):
        sampler.observe(fields)  # type: ignore[arg-type]
    wrong_s = Interactions(**{**fields, "states": torch.zeros(4, S + 1)})
    with pytest.raises(ValueError, match=f"S={S + 1}"):
        sampler.observe(wrong_s)
    two = torch.zeros(4, 2)
    wrong_g = Interactions(**{**fields, "goals": two, "next_goals": two})
    with pytest.raises(ValueError, match="G=2"):
        sampler.observe(wrong_g)
    wrong_k = Interactions(**{**fields, "goal_reward": torch.zeros(4, 3)})
    with pytest.raises(ValueError, match="3 columns"):
        sampler.observe(wrong_k)
    bad_states = fields["states"].clone()
    bad_states[3, 0] = float("nan")
    with pytest.raises(ValueError, match=r"env ids \[3\]"):
        sampler.observe(Interactions(**{**fields, "states": bad_states}))
    # Nothing bad was counted.
    assert sampler.update()["observed"] == 0.0


# ---------------------------------------------------------------------- per-sampler contract
@pytest.mark.parametrize("name", NAMES)
def test_sample_shape_and_bounds_cold_and_warm(name: str) -> None:
    sampler = build(name)
    states, goals = inputs(64)
    cold = sampler.sample(states, goals)
    assert cold.shape == (64, SPACE.dim)
    assert cold.dtype == torch.float32
    assert bool(SPACE.contains(cold).all())
    stats = warm(sampler)
    assert stats["warm"] == 1.0
    assert stats["observed"] == 96.0
    hot, scores = sampler.sample_with_scores(states, goals)
    assert hot.shape == (64, SPACE.dim)
    assert bool(SPACE.contains(hot).all())
    if name in LEARNED:
        assert scores is not None
        assert scores.shape == (64,)
        assert bool(torch.isfinite(scores).all())
    else:
        assert scores is None
    empty = sampler.sample(torch.zeros(0, S), torch.zeros(0, SPACE.dim))
    assert empty.shape == (0, SPACE.dim)


@pytest.mark.parametrize("name", NAMES)
def test_samples_vary_and_cover_more_than_one_point(name: str) -> None:
    sampler = build(name)
    states, goals = inputs(32)
    a, b = sampler.sample(states, goals), sampler.sample(states, goals)
    assert not torch.equal(a, b)
    assert bool((a.std(dim=0) > 0).all())


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_goals(name: str) -> None:
    a, b, c = build(name, seed=5), build(name, seed=5), build(name, seed=6)
    states, goals = inputs(16)
    ga, gb, gc = a.sample(states, goals), b.sample(states, goals), c.sample(states, goals)
    assert torch.equal(ga, gb)
    assert not torch.equal(ga, gc)
    assert warm(a) == warm(b)
    for k in range(3):
        states, goals = inputs(16, seed=k + 1)
        assert torch.equal(a.sample(states, goals), b.sample(states, goals))
    a.observe(data(40, seed=2))
    b.observe(data(40, seed=2))
    assert a.update() == b.update()
    assert torch.equal(a.sample(states, goals), b.sample(states, goals))


def _prepared(name: str) -> GoalSampler:
    """A sampler that has drawn, learned, and holds observed-but-not-updated data."""
    sampler = build(name, seed=2)
    sampler.sample(*inputs(8))
    warm(sampler)
    sampler.sample(*inputs(8, seed=1))
    sampler.observe(data(30, seed=7))
    return sampler


def _continue_and_compare(a: GoalSampler, b: GoalSampler) -> None:
    for k in range(2):
        states, goals = inputs(16, seed=10 + k)
        assert torch.equal(a.sample(states, goals), b.sample(states, goals)), k
    for k in range(2):
        a.observe(data(48, seed=20 + k))
        b.observe(data(48, seed=20 + k))
        assert a.update() == b.update(), k
        states, goals = inputs(16, seed=30 + k)
        assert torch.equal(a.sample(states, goals), b.sample(states, goals)), k
    assert_state_equal(a.state_dict(), b.state_dict())


@pytest.mark.parametrize("name", NAMES)
def test_state_dict_round_trip_through_bytes(name: str) -> None:
    a = _prepared(name)
    state = through_bytes(a.state_dict())
    assert state["name"] == name
    b = build(name, seed=2)
    # Guard: without the state a fresh sampler draws other goals.
    probe = inputs(16, seed=99)
    assert not torch.equal(build(name, seed=2).sample(*probe),
                           _prepared(name).sample(*probe))
    b.load_state_dict(state)
    assert_state_equal(a.state_dict(), b.state_dict())
    _continue_and_compare(a, b)


@pytest.mark.parametrize("name", NAMES)
def test_state_dict_round_trip_in_memory(name: str) -> None:
    a = _prepared(name)
    b = build(name, seed=2)
    b.load_state_dict(a.state_dict())
    _continue_and_compare(a, b)


@pytest.mark.parametrize("name", NAMES)
def test_load_state_dict_of_another_sampler_is_refused(name: str) -> None:
    other = "uniform" if name != "uniform" else "cl"
    with pytest.raises(ValueError, match=f"not {name!r}"):
        build(name).load_state_dict(build(other).state_dict())


@pytest.mark.parametrize("name", NAMES)
def test_scores_only_for_learned_samplers(name: str) -> None:
    sampler = build(name)
    warm(sampler)
    states, goals = inputs(5)
    cands = SPACE.sample_uniform((5, 7), generator=torch.Generator().manual_seed(0))
    if name not in LEARNED:
        with pytest.raises(NotImplementedError):
            sampler.scores(states, goals, cands)
        return
    scores = sampler.scores(states, goals, cands)
    assert scores.shape == (5, 7)
    assert bool((scores >= 0).all())
    if name != "rnd":
        assert bool((scores <= 1).all())
    with pytest.raises(ValueError, match="candidates"):
        sampler.scores(states, goals, cands[0])
    with pytest.raises(ValueError, match="candidates"):
        sampler.scores(states, goals, cands[:4])


@pytest.mark.parametrize("name", NAMES)
def test_float64_inputs_are_accepted_when_warm(name: str) -> None:
    sampler = build(name)
    warm(sampler)
    states, goals = inputs(6)
    out = sampler.sample(states.double(), goals.double())
    assert out.shape == (6, SPACE.dim)
    assert bool(SPACE.contains(out).all())


# ---------------------------------------------------------------------- Director inputs
@pytest.fixture
def director() -> Director:
    d = Director(make_sampler("uniform", SPACE, S), 3, 4)
    d.reset([0, 1, 2], torch.zeros(3, S))
    return d


def _ok_step_args(e: int = 3) -> dict[str, Tensor]:
    return {"states": torch.zeros(e, S), "crashed": torch.zeros(e, dtype=torch.bool),
            "timed_out": torch.zeros(e, dtype=torch.bool),
            "goal_reward": torch.zeros(e, SPACE.n_groups)}


@pytest.mark.parametrize("num_envs", [0, -1, 2.0, "3", None])
def test_director_bad_num_envs(num_envs: object) -> None:
    with pytest.raises(ValueError, match="num_envs"):
        Director(make_sampler("uniform", SPACE, S), num_envs, 3)  # type: ignore[arg-type]


@pytest.mark.parametrize("steps", [0, -2, 1.5, "3"])
def test_director_bad_goal_period_steps(steps: object) -> None:
    with pytest.raises(ValueError, match="goal_period_steps"):
        Director(make_sampler("uniform", SPACE, S), 3, steps)  # type: ignore[arg-type]


def test_director_needs_a_sampler() -> None:
    with pytest.raises(ValueError, match="GoalSampler"):
        Director("uniform", 3, 3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value", "pattern"),
    [
        ("states", torch.zeros(4, S), "states has 4 rows; expected 3"),
        ("states", torch.zeros(3, S + 1), r"states has shape \(3, 5\)"),
        ("crashed", torch.zeros(2, dtype=torch.bool), r"crashed must be a \(3,\) tensor"),
        ("crashed", [False, False, False], r"crashed must be a \(3,\) tensor"),
        ("timed_out", torch.zeros(3, 1, dtype=torch.bool), r"timed_out must be a \(3,\) tensor"),
        ("goal_reward", torch.zeros(3, 3), r"goal_reward must be a \(3, 2\) tensor"),
        ("goal_reward", torch.zeros(3), r"goal_reward must be a \(3, 2\) tensor"),
        ("crashed", torch.tensor([0.0, 0.5, 1.0]), "crashed must be bool"),
        ("timed_out", torch.tensor([2.0, 0.0, 0.0]), "timed_out must be bool"),
        ("crashed", torch.tensor([math.nan, 0.0, 0.0]), "crashed must be bool"),
    ],
)
def test_director_step_rejects_bad_inputs(director: Director, field: str, value: object,
                                          pattern: str) -> None:
    args = _ok_step_args()
    args[field] = value  # type: ignore[assignment]
    with pytest.raises(ValueError, match=pattern):
        director.step(**args)
    # A refused step leaves the windows untouched.
    assert director.window_steps.tolist() == [0, 0, 0]


def test_director_step_names_env_ids_of_nan_reward_and_states(director: Director) -> None:
    args = _ok_step_args()
    args["goal_reward"] = torch.zeros(3, 2)
    args["goal_reward"][1, 0] = float("nan")
    args["goal_reward"][2, 1] = float("inf")
    with pytest.raises(ValueError, match=r"goal_reward is NaN/inf for env ids \[1, 2\]"):
        director.step(**args)
    args = _ok_step_args()
    args["states"][0, 2] = float("nan")
    with pytest.raises(ValueError, match=r"env ids \[0\]"):
        director.step(**args)
    assert director.window_steps.tolist() == [0, 0, 0]


def test_director_step_accepts_zero_one_floats_like_bools() -> None:
    goals = []
    for as_float in (False, True):
        d = Director(make_sampler("uniform", SPACE, S, seed=1), 3, 4)
        d.reset([0, 1, 2], torch.zeros(3, S))
        args = _ok_step_args()
        flags = torch.tensor([False, True, False])
        args["crashed"] = flags.float() if as_float else flags
        _, changed = d.step(**args)
        assert changed.tolist() == [False, False, False]
        with pytest.raises(ValueError, match=r"envs \[1\]"):
            d.step(**_ok_step_args())
        goals.append(d.goals)
    assert torch.equal(goals[0], goals[1])


@pytest.mark.parametrize(
    ("ids", "pattern"),
    [
        ([3], r"env_ids \[3\] are outside \[0, 2\]"),
        ([-1, 0], r"env_ids \[-1\] are outside"),
        ([0, 0], "repeat"),
        ([0.0, 1.0], "integer"),
        (torch.tensor([[0, 1]]), "1-D"),
        (torch.tensor([True, False]), r"mask must have shape \(3,\)"),
    ],
)
def test_director_reset_rejects_bad_env_ids(ids: object, pattern: str) -> None:
    d = Director(make_sampler("uniform", SPACE, S), 3, 4)
    with pytest.raises(ValueError, match=pattern):
        d.reset(ids, torch.zeros(2, S))  # type: ignore[arg-type]


def test_director_reset_rejects_bad_states() -> None:
    d = Director(make_sampler("uniform", SPACE, S), 3, 4)
    with pytest.raises(ValueError, match="has 3 rows; expected 2"):
        d.reset([0, 1], torch.zeros(3, S))
    bad = torch.zeros(3, S)
    bad[1, 1] = float("nan")
    with pytest.raises(ValueError, match=r"env ids \[1\]"):
        d.reset([0, 1, 2], bad)
    # Nothing was opened by the refused calls.
    with pytest.raises(ValueError, match=r"envs \[0, 1, 2\]"):
        d.step(**_ok_step_args())
