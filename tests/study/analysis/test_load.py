"""The long table of evaluations and its one ordering rule, shared by every analysis."""

import json
import math
from pathlib import Path

import pytest

from deimos.study.analysis.load import Observation, Observations, goal_groups, load_study


def series(rows: list[dict], metric: str) -> dict:
    return Observations.from_records(rows).series(metric)


def aggregates(rows: list[dict], metric: str) -> dict:
    return Observations.from_records(rows).aggregates(metric)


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
    pairs = Observations.from_records(rows).by_iteration(
        ["crashes", "goal_reward/base"], lambda r: (r["iteration"], r["crashes"]))
    assert pairs == {("medium", 2.0): {("uniform", 0): [(0, 1.0)]}}
    assert goal_groups(rows) == ["base"]


def test_a_null_value_is_nan_and_still_replaces_the_earlier_record() -> None:
    # A null (no value) is not dropped: it is the later record of its iteration, so the run's
    # aggregate becomes NaN instead of silently using the stale value.
    rows = [_rec(12, 4.0), _rec(12, None)]
    (values,) = series(rows, "crashes")[("medium", 2.0)].values()
    assert len(values) == 1 and math.isnan(values[0])
    assert math.isnan(aggregates(rows, "crashes")[("medium", 2.0)][("uniform", 0)])


def test_the_long_table_has_one_row_per_value_and_gives_the_records_back() -> None:
    rows = [_rec(12, 4.0, **{"goal_reward/base": 0.5}), _rec(24, None, seed=1)]
    table = Observations.from_records(rows)
    assert table.rows[:2] == (Observation(0, "uniform", 0, "medium", 2.0, 12, "crashes", 4.0),
                              Observation(0, "uniform", 0, "medium", 2.0, 12,
                                          "goal_reward/base", 0.5))
    assert len(table.rows) == 3 and math.isnan(table.rows[2].value)
    back = table.records()
    assert back[0] == rows[0] and back[1]["seed"] == 1 and math.isnan(back[1]["crashes"])
    assert table.goal_groups() == ["base"]
    cut = table.without({(("medium", 2.0), ("uniform", 1))})
    assert {o.seed for o in cut.rows} == {0}


def test_load_study_reads_each_file_once_and_names_what_it_skips(tmp_path: Path) -> None:
    run = tmp_path / "deimos" / "seed3"
    run.mkdir(parents=True)
    (run / "eval.jsonl").write_text(json.dumps({k: v for k, v in _rec(5, 2.0).items()
                                                if k not in ("sampler", "seed")})
                                    + "\n{cut\n" + json.dumps({"crashes": 1}) + "\n")
    (run / "config.json").write_text(json.dumps({"task": "quad-arm", "sampler": "deimos"}))
    (run / "progress.csv").write_text("iteration,time,train/terrain_level\n0,1.0,2.5\n")
    data = load_study(tmp_path)
    assert [o.metric for o in data.evals.rows] == ["crashes"]
    assert data.configs == {("deimos", 3): {"task": "quad-arm", "sampler": "deimos"}}
    assert data.samplers == {"deimos": "deimos"}
    assert data.progress[("deimos", 3)]["train/terrain_level"].tolist() == [2.5]
    assert data.finished == () and data.finals.rows == ()
    assert "deimos/seed3 is unfinished (no done.json): its numbers may still change" \
        in data.warnings
    assert any(":2: skipped, not a JSON record" in w for w in data.warnings)
    assert any(":3: skipped, not a JSON record (no iteration, terrain, goal_period)" in w
               for w in data.warnings)
