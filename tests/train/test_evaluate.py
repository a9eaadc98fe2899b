"""evaluate(): the protocol's records on tiny budgets, its refusals and its determinism."""

from __future__ import annotations

import math

import pytest
import torch

from deimos.tasks import evaluation_overrides, make_env
from deimos.tasks.terrain import PRESETS
from deimos.train.evaluate import EvalConfig, evaluate

DT = 0.02  # 50 Hz control
QUAD_ACTIONS = 12


def constant(value: float):  # type: ignore[no-untyped-def]
    """A policy that sends ``value`` to every joint of every env."""
    return lambda obs: torch.full((obs.shape[0], QUAD_ACTIONS), value)


def run(policy, cfg: EvalConfig, **kw):  # type: ignore[no-untyped-def]
    return evaluate(policy, "quad", cfg, nthread=1, **kw)


TINY = EvalConfig(cells=(("flat", 0.5),), env_steps=4 * 50 - 2, num_envs=4)
"""50 control steps per env (198 / 4 rounded up): a 1 s cell with two goal changes."""


def test_flat_is_a_preset() -> None:
    assert "flat" in PRESETS and PRESETS["flat"] == ()


def test_a_standing_robot_gives_a_complete_record_without_crashes() -> None:
    (rec,) = run(constant(0.0), TINY)
    assert set(rec) == {"terrain", "goal_period", "crashes", "episode_length_s", "env_steps",
                        "goal_reward/base"}
    assert rec["terrain"] == "flat" and rec["goal_period"] == 0.5
    assert rec["env_steps"] == math.ceil(198 / 4) * 4 == 200
    assert rec["crashes"] == 0
    assert rec["episode_length_s"] == pytest.approx(50 * DT)  # none ended: the cell's duration
    # Standing still earns exp(-|cmd|^2 / 0.25) per tracking term; over goals uniform in the box
    # that averages (1.5 * 0.19 + 0.75 * 0.44) / 2.25 = 0.28 of the maximum (8 goals here).
    assert 0.15 < rec["goal_reward/base"] < 0.45


def test_goal_reward_is_the_mean_per_step_goal_reward_over_its_maximum() -> None:
    (rec,) = run(constant(0.0), TINY)
    # the same cell stepped by hand: seed 0, evaluation settings, 50 steps of 4 envs
    env = make_env("quad", 4, terrain="flat", goal_period=0.5, seed=0, nthread=1,
                   **evaluation_overrides())
    total = torch.zeros(1)
    for _ in range(50):
        env.step(torch.zeros(4, QUAD_ACTIONS))
        total += env.last_goal_reward.sum(dim=0)
    fraction = total / (50 * 4) / env.max_goal_reward
    assert rec["goal_reward/base"] == pytest.approx(float(fraction[0]), rel=1e-5)


def test_an_arm_task_reports_both_goal_groups() -> None:
    cfg = EvalConfig(cells=(("flat", 0.5),), env_steps=2 * 30, num_envs=2)
    (rec,) = evaluate(lambda obs: torch.zeros(obs.shape[0], 15), "quad-arm", cfg, nthread=1)
    assert {"goal_reward/base", "goal_reward/arm"} <= set(rec)
    assert 0.0 <= rec["goal_reward/base"] <= 1.0 and 0.0 <= rec["goal_reward/arm"] <= 1.0


def test_a_policy_that_throws_the_robot_down_counts_crashes_and_short_episodes() -> None:
    cfg = EvalConfig(cells=(("flat", 0.5),), env_steps=4 * 100, num_envs=4)
    (rec,) = run(constant(10.0), cfg)  # every joint driven to its limit: the robots collapse
    duration = 100 * DT
    assert rec["crashes"] >= 4  # a crashed robot is reset and the count goes on
    assert 0.0 < rec["episode_length_s"] < duration
    # the finished episodes fit in the budget of 4 envs x 2 s
    assert rec["crashes"] * rec["episode_length_s"] <= 4 * duration + 1e-6
    assert 0.0 <= rec["goal_reward/base"] <= 1.0


def test_a_time_out_is_not_a_crash_and_ends_a_full_episode() -> None:
    # 1001 control steps: every env times out after its 20 s (1000-step) episode
    cfg = EvalConfig(cells=(("flat", 10.0),), env_steps=4 * 1001, num_envs=4)
    (rec,) = run(constant(0.0), cfg)
    assert rec["crashes"] == 0
    assert rec["episode_length_s"] == pytest.approx(20.0)


def test_cells_are_evaluated_in_order_and_the_argument_overrides_the_config() -> None:
    cfg = EvalConfig(terrains=("flat",), goal_periods=(0.5, 1.0), env_steps=2 * 60, num_envs=2)
    assert cfg.grid == [("flat", 0.5), ("flat", 1.0)]
    records = run(constant(0.0), cfg)
    assert [(r["terrain"], r["goal_period"]) for r in records] == cfg.grid
    (only,) = run(constant(0.0), cfg, cells=[("easy", 0.5)])
    assert (only["terrain"], only["goal_period"]) == ("easy", 0.5)


def test_nan_actions_are_refused_naming_nan() -> None:
    with pytest.raises(ValueError, match="NaN"):
        run(constant(float("nan")), TINY)


def test_a_goal_period_longer_than_the_cell_is_refused_naming_env_steps() -> None:
    cfg = EvalConfig(cells=(("flat", 2.0),), env_steps=200, num_envs=4)  # 1 s per env
    with pytest.raises(ValueError, match=r"env_steps=200.*num_envs=4.*T=2\.0"):
        run(constant(0.0), cfg)
    # T equal to the cell's 1 s: its one goal change would come after the last step counted
    with pytest.raises(ValueError, match=r"not longer than the goal period T=1\.0"):
        run(constant(0.0), EvalConfig(cells=(("flat", 1.0),), env_steps=200, num_envs=4))
    run(constant(0.0), EvalConfig(cells=(("flat", 0.98),), env_steps=200, num_envs=4))  # fits


def test_eval_config_refuses_an_empty_budget() -> None:
    with pytest.raises(ValueError, match="env_steps"):
        EvalConfig(env_steps=0)
    with pytest.raises(ValueError, match="num_envs"):
        EvalConfig(num_envs=0)


def test_the_same_seed_gives_identical_records() -> None:
    policy = constant(0.0)
    first = run(policy, TINY)
    assert run(policy, TINY) == first
    other = run(policy, EvalConfig(cells=TINY.cells, env_steps=TINY.env_steps,
                                   num_envs=TINY.num_envs, seed=1))
    assert other[0]["goal_reward/base"] != first[0]["goal_reward/base"]  # other goals
