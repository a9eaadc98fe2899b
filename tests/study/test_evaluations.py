"""The evaluation records' one ordering rule, shared by the paper table and equal tracking."""

import math

import pytest

from deimos.study.evaluations import aggregates, by_iteration, goal_groups, series


def _rec(it: int, crashes: float | None, seed: int = 0, **extra: float) -> dict:
    return {"sampler": "uniform", "seed": seed, "terrain": "medium", "goal_period": 2.0,
            "iteration": it, "crashes": crashes, **extra}


def test_series_sort_by_iteration_and_keep_the_later_record_of_a_repeat() -> None:
    rows = [_rec(24, 3.0), _rec(12, 1.0), _rec(24, 5.0), _rec(36, 7.0), _rec(12, 2.0, seed=1)]
    assert series(rows, "crashes") == {("medium", 2.0): {("uniform", 0): [1.0, 5.0, 7.0],
                                                          ("uniform", 1): [2.0]}}
    # Rolling 5 of [1, 5, 7] is 1, 3, 13/3; all three are within the last 10.
    assert aggregates(rows, "crashes")[("medium", 2.0)][("uniform", 0)] == pytest.approx(
        1 + 3 + 13 / 3)


def test_records_without_the_value_are_left_out() -> None:
    rows = [_rec(0, 1.0, **{"goal_reward/base": 0.5}), _rec(12, 2.0)]
    assert series(rows, "goal_reward/base") == {("medium", 2.0): {("uniform", 0): [0.5]}}
    assert series(rows, "goal_reward/arm") == {}
    pairs = by_iteration(rows, ["crashes", "goal_reward/base"],
                         lambda r: (r["iteration"], r["crashes"]))
    assert pairs == {("medium", 2.0): {("uniform", 0): [(0, 1.0)]}}
    assert goal_groups(rows) == ["base"]


def test_a_null_value_is_nan_and_still_replaces_the_earlier_record() -> None:
    # A null (no value) is not dropped: it is the later record of its iteration, so the run's
    # aggregate becomes NaN instead of silently using the stale value.
    rows = [_rec(12, 4.0), _rec(12, None)]
    (values,) = series(rows, "crashes")[("medium", 2.0)].values()
    assert len(values) == 1 and math.isnan(values[0])
    assert math.isnan(aggregates(rows, "crashes")[("medium", 2.0)][("uniform", 0)])
