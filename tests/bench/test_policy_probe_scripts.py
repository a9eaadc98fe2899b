"""bench/cl_ranges.py and bench/crash_causes.py: their smoke runs and the tile lookup."""

from __future__ import annotations

import json
from collections.abc import Callable
from types import ModuleType

import pytest

import deimos


def test_tile_type_names_the_column_under_each_tile_centre(
        load_bench: Callable[[str], ModuleType]) -> None:
    env = deimos.make_env("quad-arm", 1, terrain="medium")
    tile_type = load_bench("crash_causes").tile_type
    centres = env.terrain.tile_centres
    assert [tile_type(env, float(y)) for y in centres[0, :, 1]] == list(env.terrain.types)
    # 3 m past a tile's centre (half a tile is 4 m) is the same tile; the border is none.
    assert tile_type(env, float(centres[0, 2, 1]) + 3.0) == "stairs_up"
    assert tile_type(env, float(centres[0, 0, 1]) - 6.0) == "border"


def test_crash_causes_quick_counts_every_crash_once(run_bench: Callable[..., list[str]]) -> None:
    out = json.loads(run_bench("crash_causes", "--quick")[-1])
    assert out["cell"] == "medium:2" and out["crashes"] > 0  # random actions do crash
    assert out["crashes"] == sum(out["causes"].values()) == sum(out["where"].values())


def test_crash_causes_counts_the_crashes_the_evaluation_counts(
        load_bench: Callable[[str], ModuleType]) -> None:
    # The same cell, envs, seed and (seeded, observation-blind) actions: the protocol's count
    # and the script's agree, and random actions crash often enough for that to mean something.
    from deimos.train import EvalConfig
    from deimos.train.evaluate import evaluate

    bench = load_bench("crash_causes")
    n = deimos.make_env("quad-arm", 1, terrain="flat").num_actions
    counted = bench.crash_causes(bench.random_policy(n), "quad-arm", {}, "medium", 2.0,
                                 16 * 150, envs=16, seed=3)
    [record] = evaluate(bench.random_policy(n), "quad-arm",
                        EvalConfig(env_steps=16 * 150, num_envs=16, seed=3),
                        cells=[("medium", 2.0)], nthread=1)
    assert counted["crashes"] == record["crashes"] > 5


def test_cl_ranges_quick_gives_each_group_a_fraction_of_its_maximum(
        run_bench: Callable[..., list[str]]) -> None:
    rows = [json.loads(line) for line in run_bench("cl_ranges", "--quick")]
    assert [r["fraction"] for r in rows] == [0.2, 0.3]
    for r in rows:
        assert 0.0 < r["base"] <= 1.0 and 0.0 < r["arm"] <= 1.0
    # Narrower goals are easier to match for a robot that barely moves.
    assert rows[0]["base"] > rows[1]["base"]


def test_both_refuse_to_run_without_a_checkpoint(run_bench: Callable[..., list[str]]) -> None:
    for name in ("cl_ranges", "crash_causes"):
        with pytest.raises(SystemExit):
            run_bench(name)
