"""Interactions: shape/dtype validation, labels, concatenation and selection."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from deimos import Interactions


def make(b: int = 3, s: int = 2, g: int = 2, k: int = 1, offset: float = 0.0,
         crashed: list[bool] | None = None, censored: list[bool] | None = None) -> Interactions:
    """A batch whose entries encode their row index (row i holds values offset + i...)."""
    rows = torch.arange(b, dtype=torch.float32).unsqueeze(1) + offset
    return Interactions(
        states=rows.expand(b, s) + torch.arange(s) * 0.1,
        goals=rows.expand(b, g) * -1.0,
        next_goals=rows.expand(b, g) * 2.0,
        crashed=torch.tensor(crashed if crashed is not None else [False] * b, dtype=torch.bool),
        censored=torch.tensor(censored if censored is not None else [False] * b,
                              dtype=torch.bool),
        goal_reward=rows.expand(b, k) * 0.5,
    )


def fields_of(batch: Interactions) -> dict[str, torch.Tensor]:
    return {f.name: getattr(batch, f.name) for f in dataclasses.fields(batch)}


def assert_same(a: Interactions, b: Interactions) -> None:
    fa, fb = fields_of(a), fields_of(b)
    for name in fa:
        assert torch.equal(fa[name], fb[name]), name


# ---------------------------------------------------------------------- sizes
def test_sizes() -> None:
    batch = make(b=4, s=5, g=3, k=2)
    assert len(batch) == 4
    assert batch.state_dim == 5
    assert batch.goal_dim == 3
    assert batch.n_groups == 2


def test_labelled_and_labels() -> None:
    batch = make(b=4, crashed=[True, False, False, True], censored=[False, False, True, False])
    assert batch.labelled.tolist() == [True, True, False, True]
    assert batch.labels.dtype == torch.float32
    assert batch.labels.tolist() == [1.0, 0.0, 0.0, 1.0]


# ---------------------------------------------------------------------- validation
def _kwargs(**over: object) -> dict[str, object]:
    base = fields_of(make(b=3, s=2, g=2, k=1))
    base.update(over)
    return base


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("states", torch.zeros(3)),              # 1-D states
        ("states", torch.zeros(3, 2, 1)),        # 3-D states
        ("goals", torch.zeros(4, 2)),            # wrong row count
        ("goals", torch.zeros(3)),               # 1-D goals
        ("next_goals", torch.zeros(2, 2)),       # wrong row count
        ("crashed", torch.zeros(3, 1, dtype=torch.bool)),
        ("censored", torch.zeros(4, dtype=torch.bool)),
        ("goal_reward", torch.zeros(3)),         # must be (B, n_groups)
        ("goal_reward", torch.zeros(2, 1)),
    ],
)
def test_shape_errors(field: str, value: torch.Tensor) -> None:
    with pytest.raises(ValueError, match=rf"Interactions\.{field} has shape"):
        Interactions(**_kwargs(**{field: value}))


def test_goals_and_next_goals_must_match() -> None:
    with pytest.raises(ValueError, match="must have the same shape"):
        Interactions(**_kwargs(next_goals=torch.zeros(3, 3)))


def test_error_names_the_field() -> None:
    with pytest.raises(ValueError, match=r"Interactions\.goal_reward has shape \(3,\)"):
        Interactions(**_kwargs(goal_reward=torch.zeros(3)))


@pytest.mark.parametrize("field", ["crashed", "censored"])
@pytest.mark.parametrize("dtype", [torch.float32, torch.int64, torch.uint8])
def test_flags_must_be_bool(field: str, dtype: torch.dtype) -> None:
    with pytest.raises(ValueError, match=f"{field} must be a bool tensor"):
        Interactions(**_kwargs(**{field: torch.zeros(3, dtype=dtype)}))


def test_fields_must_be_tensors() -> None:
    with pytest.raises(ValueError, match=r"Interactions\.states must be a torch\.Tensor"):
        Interactions(**_kwargs(states=[[0.0, 0.0]] * 3))


def test_crashed_and_censored_together_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"rows \[1, 2\] are both crashed and censored"):
        make(b=4, crashed=[True, True, True, False], censored=[False, True, True, True])
    # Each flag alone is fine.
    make(b=2, crashed=[True, False], censored=[False, True])


def test_frozen() -> None:
    batch = make()
    with pytest.raises(dataclasses.FrozenInstanceError):
        batch.crashed = torch.ones(3, dtype=torch.bool)  # type: ignore[misc]


# ---------------------------------------------------------------------- construction
def test_empty() -> None:
    e = Interactions.empty(state_dim=5, goal_dim=3, n_groups=2)
    assert len(e) == 0
    assert e.states.shape == (0, 5)
    assert e.goals.shape == (0, 3)
    assert e.next_goals.shape == (0, 3)
    assert e.crashed.shape == (0,)
    assert e.crashed.dtype == torch.bool
    assert e.censored.dtype == torch.bool
    assert e.goal_reward.shape == (0, 2)
    assert (e.state_dim, e.goal_dim, e.n_groups) == (5, 3, 2)
    assert e.labelled.shape == (0,)


def test_cat_keeps_row_order() -> None:
    a = make(b=2, crashed=[True, False])
    b = make(b=3, offset=10.0, censored=[False, True, False])
    c = Interactions.cat([a, b])
    assert len(c) == 5
    assert c.states[:, 0].tolist() == [0.0, 1.0, 10.0, 11.0, 12.0]
    assert c.goals[:, 1].tolist() == [-0.0, -1.0, -10.0, -11.0, -12.0]
    assert c.next_goals[:, 0].tolist() == [0.0, 2.0, 20.0, 22.0, 24.0]
    assert c.crashed.tolist() == [True, False, False, False, False]
    assert c.censored.tolist() == [False, False, False, True, False]
    assert c.goal_reward[:, 0].tolist() == [0.0, 0.5, 5.0, 5.5, 6.0]


def test_cat_with_empty_and_single() -> None:
    a = make(b=2)
    e = Interactions.empty(2, 2, 1)
    assert_same(Interactions.cat([e, a, e]), a)
    assert_same(Interactions.cat([a]), a)
    with pytest.raises(ValueError, match="at least one batch"):
        Interactions.cat([])


def test_cat_rejects_mismatched_widths() -> None:
    with pytest.raises((ValueError, RuntimeError)):
        Interactions.cat([make(s=2), make(s=3)])


def test_select_mask_index_and_slice() -> None:
    batch = make(b=5, crashed=[False, True, False, True, False],
                 censored=[True, False, False, False, False])
    by_mask = batch.select(batch.crashed)
    assert by_mask.states[:, 0].tolist() == [1.0, 3.0]
    assert by_mask.crashed.tolist() == [True, True]
    by_index = batch.select(torch.tensor([4, 0]))
    assert by_index.states[:, 0].tolist() == [4.0, 0.0]
    assert by_index.censored.tolist() == [False, True]
    by_slice = batch.select(slice(1, 3))
    assert by_slice.next_goals[:, 0].tolist() == [2.0, 4.0]
    labelled = batch.select(batch.labelled)
    assert len(labelled) == 4
    assert labelled.labels.tolist() == [1.0, 0.0, 1.0, 0.0]
    none = batch.select(torch.zeros(5, dtype=torch.bool))
    assert len(none) == 0
    assert none.goal_reward.shape == (0, 1)


def test_detach_clone_owns_memory_and_as_dict_round_trips() -> None:
    batch = make(b=3)
    copy = batch.detach_clone()
    batch.states[0, 0] = 99.0
    batch.crashed[1] = True
    assert copy.states[0, 0].item() == 0.0
    assert copy.crashed.tolist() == [False, False, False]
    rebuilt = Interactions(**copy.as_dict())
    assert_same(rebuilt, copy)
    assert set(copy.as_dict()) == {"states", "goals", "next_goals", "crashed", "censored",
                                   "goal_reward"}


def test_to_device_copy() -> None:
    batch = make(b=2)
    moved = batch.to("cpu")
    assert_same(moved, batch)
