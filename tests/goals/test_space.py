"""GoalSpace: geometry, sampling, (de)serialisation and every validation error."""

from __future__ import annotations

import json
import math

import pytest
import torch

from deimos import GoalSpace

LOW = [0.0, -2.0, 1.0]
HIGH = [4.0, 2.0, 2.0]


@pytest.fixture
def box() -> GoalSpace:
    """A non-symmetric 3-D box with two groups."""
    return GoalSpace(LOW, HIGH, names=["vx", "vy", "h"], groups={"base": [0, 1], "arm": [2]})


# ---------------------------------------------------------------------- properties
def test_dim_bounds_centre(box: GoalSpace) -> None:
    assert box.dim == 3
    assert box.low.tolist() == LOW
    assert box.high.tolist() == HIGH
    assert box.low.dtype == torch.float32
    assert box.centre.tolist() == [2.0, 0.0, 1.5]


def test_bounds_are_copies(box: GoalSpace) -> None:
    low = box.low
    low[0] = 100.0
    high = box.high
    high[:] = -5.0
    assert box.low.tolist() == LOW
    assert box.high.tolist() == HIGH
    groups = box.groups
    groups["base"].append(2)
    groups["new"] = [0]
    assert box.groups == {"base": [0, 1], "arm": [2]}


def test_default_names_and_groups() -> None:
    space = GoalSpace([-1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0])
    assert space.names == ("g0", "g1", "g2", "g3")
    assert space.groups == {"all": [0, 1, 2, 3]}
    assert space.group_names == ("all",)
    assert space.n_groups == 1


def test_custom_names_and_groups_keep_declaration_order(box: GoalSpace) -> None:
    assert box.names == ("vx", "vy", "h")
    assert box.groups == {"base": [0, 1], "arm": [2]}
    assert box.group_names == ("base", "arm")
    assert box.n_groups == 2
    # Non-contiguous group membership is allowed.
    space = GoalSpace([0, 0, 0], [1, 1, 1], groups={"z": [2, 0], "a": [1]})
    assert space.group_names == ("z", "a")
    assert space.groups["z"] == [2, 0]


def test_symmetric() -> None:
    space = GoalSpace.symmetric(2, names=["a", "b"])
    assert space.low.tolist() == [-1.0, -1.0]
    assert space.high.tolist() == [1.0, 1.0]
    assert space.centre.tolist() == [0.0, 0.0]
    assert space.names == ("a", "b")
    with pytest.raises(ValueError, match="dim=0"):
        GoalSpace.symmetric(0)


# ---------------------------------------------------------------------- sampling
def test_sample_uniform_shape_dtype_and_bounds(box: GoalSpace) -> None:
    gen = torch.Generator().manual_seed(0)
    x = box.sample_uniform(4000, generator=gen)
    assert x.shape == (4000, 3)
    assert x.dtype == torch.float32
    assert bool(box.contains(x).all())
    low, high = torch.tensor(LOW), torch.tensor(HIGH)
    width = high - low
    # The draws fill the whole box, not a sub-box: extremes come within 1% of the bounds
    # (for 4000 uniform draws the chance of missing that is ~ 1e-17 per side).
    assert bool((x.min(dim=0).values - low < 0.01 * width).all())
    assert bool((high - x.max(dim=0).values < 0.01 * width).all())
    # And the mean is the centre (std of the mean ~ width / sqrt(12 * 4000) ~ 0.005 width).
    assert torch.allclose(x.mean(dim=0), box.centre, atol=float(0.03 * width.max()))


def test_sample_uniform_leading_shapes(box: GoalSpace) -> None:
    assert box.sample_uniform((2, 5)).shape == (2, 5, 3)
    assert box.sample_uniform([3]).shape == (3, 3)
    assert box.sample_uniform(0).shape == (0, 3)
    assert box.sample_uniform((4, 0)).shape == (4, 0, 3)
    xs = box.sample_uniform((6, 7), generator=torch.Generator().manual_seed(1))
    assert bool(box.contains(xs).all())
    with pytest.raises(ValueError, match="non-negative"):
        box.sample_uniform(-1)
    with pytest.raises(ValueError, match="non-negative"):
        box.sample_uniform((2, -3))


def test_sample_uniform_is_deterministic_per_generator(box: GoalSpace) -> None:
    a = box.sample_uniform((3, 4), generator=torch.Generator().manual_seed(7))
    b = box.sample_uniform((3, 4), generator=torch.Generator().manual_seed(7))
    c = box.sample_uniform((3, 4), generator=torch.Generator().manual_seed(8))
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
    # Successive draws from one generator differ.
    gen = torch.Generator().manual_seed(7)
    first, second = box.sample_uniform(5, generator=gen), box.sample_uniform(5, generator=gen)
    assert not torch.equal(first, second)


def test_sample_uniform_is_an_affine_map_of_torch_rand(box: GoalSpace) -> None:
    x = box.sample_uniform(5, generator=torch.Generator().manual_seed(3))
    u = torch.rand((5, 3), generator=torch.Generator().manual_seed(3))
    expected = torch.tensor(LOW) + u * (torch.tensor(HIGH) - torch.tensor(LOW))
    assert torch.allclose(x, expected)


# ---------------------------------------------------------------------- contains / clip
def test_contains_on_hand_made_points(box: GoalSpace) -> None:
    pts = torch.tensor([
        [2.0, 0.0, 1.5],     # centre
        [0.0, -2.0, 1.0],    # low corner (closed box)
        [4.0, 2.0, 2.0],     # high corner
        [4.01, 0.0, 1.5],    # just above high in dim 0
        [2.0, -2.5, 1.5],    # below low in dim 1
        [2.0, 0.0, 0.999],   # below low in dim 2
        [-1.0, 3.0, 5.0],    # outside everywhere
    ])
    assert box.contains(pts).tolist() == [True, True, True, False, False, False, False]


def test_contains_keeps_leading_shape(box: GoalSpace) -> None:
    pts = torch.tensor([[[2.0, 0.0, 1.5], [5.0, 0.0, 1.5]],
                        [[0.0, 2.0, 2.0], [0.0, 2.0, 2.5]]])
    out = box.contains(pts)
    assert out.shape == (2, 2)
    assert out.tolist() == [[True, False], [True, False]]
    single = box.contains(torch.tensor([1.0, 1.0, 1.0]))
    assert single.shape == ()
    assert bool(single)


def test_clip_on_hand_made_points(box: GoalSpace) -> None:
    pts = torch.tensor([[5.0, -5.0, 1.2], [-3.0, 0.5, 10.0], [1.0, 1.0, 1.5]])
    clipped = box.clip(pts)
    assert clipped.tolist() == [[4.0, -2.0, 1.2000000476837158],
                                [0.0, 0.5, 2.0],
                                [1.0, 1.0, 1.5]]
    assert bool(box.contains(clipped).all())
    assert clipped.shape == pts.shape


def test_contains_and_clip_reject_nan(box: GoalSpace) -> None:
    bad = torch.tensor([[1.0, 0.0, 1.5], [float("nan"), 0.0, 1.5]])
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        box.contains(bad)
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        box.clip(bad)
    with pytest.raises(ValueError, match="shape"):
        box.clip(torch.zeros(2, 2))


# ---------------------------------------------------------------------- unit map
def test_to_unit_hand_computed(box: GoalSpace) -> None:
    # centre (2, 0, 1.5), half-widths (2, 2, 0.5)
    x = torch.tensor([[1.0, 1.0, 1.25], [0.0, -2.0, 1.0], [4.0, 2.0, 2.0], [2.0, 0.0, 1.5],
                      [6.0, -3.0, 2.5]])
    u = box.to_unit(x)
    expected = torch.tensor([[-0.5, 0.5, -0.5], [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0],
                             [0.0, 0.0, 0.0], [2.0, -1.5, 2.0]])
    assert torch.allclose(u, expected)


def test_from_unit_hand_computed_and_round_trip(box: GoalSpace) -> None:
    u = torch.tensor([[-0.5, 0.5, -0.5], [1.0, -1.0, 0.0]])
    x = box.from_unit(u)
    assert torch.allclose(x, torch.tensor([[1.0, 1.0, 1.25], [4.0, -2.0, 1.5]]))
    pts = box.sample_uniform((4, 5), generator=torch.Generator().manual_seed(2))
    assert torch.allclose(box.from_unit(box.to_unit(pts)), pts, atol=1e-6)
    units = torch.rand((6, 3), generator=torch.Generator().manual_seed(4)) * 2 - 1
    assert torch.allclose(box.to_unit(box.from_unit(units)), units, atol=1e-6)


def test_to_unit_follows_input_dtype(box: GoalSpace) -> None:
    x = torch.tensor([[1.0, 1.0, 1.25]], dtype=torch.float64)
    u = box.to_unit(x)
    assert u.dtype == torch.float64
    assert u.tolist() == [[-0.5, 0.5, -0.5]]


def test_to_unit_is_identity_on_the_paper_box() -> None:
    space = GoalSpace.symmetric(3)
    x = torch.tensor([[0.3, -0.7, 1.0]])
    assert torch.equal(space.to_unit(x), x)
    assert torch.equal(space.from_unit(x), x)


# ---------------------------------------------------------------------- (de)serialisation
def test_to_dict_contents(box: GoalSpace) -> None:
    d = box.to_dict()
    assert d == {"low": LOW, "high": HIGH, "names": ["vx", "vy", "h"],
                 "groups": {"base": [0, 1], "arm": [2]}}


def test_from_dict_rebuilds_an_equal_space(box: GoalSpace) -> None:
    again = GoalSpace.from_dict(box.to_dict())
    assert again == box
    assert hash(again) == hash(box)
    via_json = GoalSpace.from_dict(json.loads(json.dumps(box.to_dict())))
    assert via_json == box
    # Non-representable floats survive the float32 round trip too.
    odd = GoalSpace([0.1, -0.3], [0.7, 0.2])
    assert GoalSpace.from_dict(json.loads(json.dumps(odd.to_dict()))) == odd


def test_equality_sees_every_field(box: GoalSpace) -> None:
    assert box == GoalSpace(LOW, HIGH, names=["vx", "vy", "h"],
                            groups={"base": [0, 1], "arm": [2]})
    assert box != GoalSpace(LOW, HIGH, names=["vx", "vy", "h"])
    assert box != GoalSpace(LOW, HIGH, groups={"base": [0, 1], "arm": [2]})
    assert box != GoalSpace(LOW, [4.0, 2.0, 3.0], names=["vx", "vy", "h"],
                            groups={"base": [0, 1], "arm": [2]})
    assert box != "not a space"


# ---------------------------------------------------------------------- validation errors
@pytest.mark.parametrize(
    ("low", "high", "what", "index"),
    [
        ([0.0, math.nan], [1.0, 1.0], "low", "[1]"),
        ([0.0, 0.0], [1.0, math.inf], "high", "[1]"),
        ([-math.inf, 0.0, 0.0], [1.0, 1.0, 1.0], "low", "[0]"),
    ],
)
def test_non_finite_bounds(low: list[float], high: list[float], what: str, index: str) -> None:
    with pytest.raises(ValueError, match="non-finite") as info:
        GoalSpace(low, high)
    assert what in str(info.value)
    assert index in str(info.value)


def test_low_not_below_high_names_the_dimension() -> None:
    with pytest.raises(ValueError, match="low < high") as info:
        GoalSpace([0.0, 1.0, 2.0], [1.0, 1.0, 3.0])
    assert "1: [1.0, 1.0]" in str(info.value)
    assert "0:" not in str(info.value)
    with pytest.raises(ValueError, match="low < high") as info:
        GoalSpace([0.0, 0.0, 5.0], [1.0, 1.0, -5.0])
    assert "2: [5.0, -5.0]" in str(info.value)


def test_unequal_lengths() -> None:
    with pytest.raises(ValueError, match="low has 2 entries but high has 3"):
        GoalSpace([0.0, 0.0], [1.0, 1.0, 1.0])


def test_empty_and_non_numeric_bounds() -> None:
    with pytest.raises(ValueError, match="empty"):
        GoalSpace([], [])
    with pytest.raises(ValueError, match="not a sequence of numbers"):
        GoalSpace("abc", [1.0])


def test_overlapping_groups() -> None:
    with pytest.raises(ValueError, match="disjoint") as info:
        GoalSpace([0, 0, 0], [1, 1, 1], groups={"a": [0, 1], "b": [1, 2]})
    assert "index 1" in str(info.value)
    assert "'a'" in str(info.value)
    assert "'b'" in str(info.value)


def test_non_covering_groups() -> None:
    with pytest.raises(ValueError, match="cover") as info:
        GoalSpace([0, 0, 0, 0], [1, 1, 1, 1], groups={"a": [0], "b": [2]})
    assert "[1, 3]" in str(info.value)


@pytest.mark.parametrize("index", [3, 7, -1])
def test_out_of_range_group_index(index: int) -> None:
    with pytest.raises(ValueError, match=f"holds index {index}, outside") as info:
        GoalSpace([0, 0, 0], [1, 1, 1], groups={"a": [0, 1, 2], "b": [index]})
    assert "'b'" in str(info.value)


def test_empty_group_and_empty_mapping() -> None:
    with pytest.raises(ValueError, match="group 'b' is empty"):
        GoalSpace([0, 0], [1, 1], groups={"a": [0, 1], "b": []})
    with pytest.raises(ValueError, match="non-empty"):
        GoalSpace([0, 0], [1, 1], groups={})


def test_bad_names() -> None:
    with pytest.raises(ValueError, match="unique"):
        GoalSpace([0, 0, 0], [1, 1, 1], names=["x", "x", "y"])
    with pytest.raises(ValueError, match="exactly 3 strings"):
        GoalSpace([0, 0, 0], [1, 1, 1], names=["x", "y"])
    with pytest.raises(ValueError, match="exactly 3 strings"):
        GoalSpace([0, 0, 0], [1, 1, 1], names="xyz")


# ---------------------------------------------------------------------- check()
def test_check_accepts_and_converts(box: GoalSpace) -> None:
    x = torch.tensor([[1, 0, 2]])
    out = box.check(x)
    assert out.is_floating_point()
    assert out.tolist() == [[1.0, 0.0, 2.0]]
    y = torch.zeros(2, 4, 3)
    assert box.check(y, batch_shape=(2, 4)) is y


def test_check_wrong_shape(box: GoalSpace) -> None:
    with pytest.raises(ValueError, match=r"my_goals has shape \(4, 2\); expected \(\.\.\., 3\)"):
        box.check(torch.zeros(4, 2), "my_goals")
    with pytest.raises(ValueError, match="expected"):
        box.check(torch.tensor(1.0))
    with pytest.raises(ValueError, match=r"expected \(5, 3\)"):
        box.check(torch.zeros(4, 3), batch_shape=(5,))
    with pytest.raises(ValueError, match=r"must be a torch\.Tensor"):
        box.check([[0.0, 0.0, 1.5]])  # type: ignore[arg-type]


def test_check_nan_and_inf_name_rows(box: GoalSpace) -> None:
    x = torch.ones(5, 3)
    x[1, 2] = float("nan")
    x[3, 0] = float("inf")
    with pytest.raises(ValueError, match=r"goals has non-finite values in rows \[1, 3\]"):
        box.check(x)
    # Rows are counted over the flattened leading shape.
    y = torch.ones(2, 2, 3)
    y[1, 0, 1] = float("-inf")
    with pytest.raises(ValueError, match=r"rows \[2\]"):
        box.check(y, "cands")


def test_from_unit_is_one_rounded_affine_map_of_the_bounds_as_given() -> None:
    # centre and half-width come from the float64 bounds, rounded once to float32, so the map
    # equals a hand-written ``u * gain + offset`` with gain, offset computed from the same floats
    lo, hi = [0.20, -0.20, 0.05], [0.45, 0.20, 0.30]
    space = GoalSpace(lo, hi)
    gain = torch.tensor([(h - low) / 2 for low, h in zip(lo, hi, strict=True)])
    offset = torch.tensor([(h + low) / 2 for low, h in zip(lo, hi, strict=True)])
    u = torch.rand(10_000, 3, generator=torch.Generator().manual_seed(0)) * 2 - 1
    assert torch.equal(space.from_unit(u), u * gain + offset)
    assert torch.allclose(space.from_unit(torch.tensor([[-1.0, 1.0, 0.0]])),
                          torch.tensor([[0.20, 0.20, 0.175]]), rtol=0, atol=1e-7)
    rebuilt = GoalSpace.from_dict(space.to_dict())
    assert rebuilt == space
    assert torch.equal(rebuilt.from_unit(u), space.from_unit(u))
    assert torch.allclose(space.to_unit(space.from_unit(u)), u, atol=1e-6)
