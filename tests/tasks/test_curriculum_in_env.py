"""The ``cl`` baseline inside the task: it judges goal rewards against the task's true maximum."""

from __future__ import annotations

import pytest
import torch

from deimos.tasks import evaluation_overrides, make_env


def test_cl_gets_the_tasks_per_step_maximum_and_widens_for_a_policy_that_tracks() -> None:
    # A robot that stands still tracks narrow base commands (20 % of the box, so at most
    # 0.2 m/s) well: above 0.8 of the maximum. The range widens until standing no longer
    # tracks. Its arm, left at the default pose, does not track the arm targets: no widening.
    # Judged against the old default maximum of 1.0 (the env hands over reward x dt, whose
    # maximum is 0.045 for the base), nothing would ever widen.
    env = make_env("quad-arm", 16, sampler="cl", terrain="flat", goal_period=0.5,
                   sampler_kwargs={"initial_fraction": 0.2, "reward_threshold": 0.8},
                   **evaluation_overrides())
    cl = env.director.sampler
    assert torch.allclose(cl.max_goal_reward, env.max_goal_reward)
    # tracking_lin_vel 1.5 + tracking_ang_vel 0.75, and tracking_lin_vel_arm 0.5, x dt 0.02
    assert torch.allclose(env.max_goal_reward, torch.tensor([0.045, 0.01]))
    ranges = judged_ranges(env, 0.2, 0.8)
    assert ranges[0][0] > 0.2  # widened after the first judgement
    assert ranges[-1][0] < 1.0  # a standing robot cannot track the whole box
    assert [arm for _, arm in ranges] == pytest.approx([0.2] * 4)


def test_v2s_cl_does_not_widen_the_base_for_a_robot_that_stands() -> None:
    # Task v2's cl starts at half the box, where standing earns under 0.7 of the base maximum.
    env = make_env("quad-arm", 16, sampler="cl", terrain="flat", goal_period=0.5,
                   **evaluation_overrides())
    ranges = judged_ranges(env, 0.5, 0.7)
    assert [base for base, _ in ranges] == pytest.approx([0.5] * 4)


def judged_ranges(env, start: float, base_threshold: float) -> list[tuple[float, float]]:  # type: ignore[no-untyped-def]
    """Four judgements of a zero-action robot; each widens the base exactly when it passed."""
    ranges: list[tuple[float, float]] = []
    for _ in range(4):
        for _ in range(50):
            env.step(torch.zeros(16, env.num_actions))
        stats = env.update_director()
        ranges.append((stats["sampler/range/base"], stats["sampler/range/arm"]))
        passed = stats["sampler/goal_reward/base"] > base_threshold * float(env.max_goal_reward[0])
        before = ranges[-2][0] if len(ranges) > 1 else start
        assert passed == (ranges[-1][0] > before + 1e-6)
    return ranges


def test_an_explicit_maximum_is_kept() -> None:
    env = make_env("quad", 4, sampler="cl", sampler_kwargs={"max_goal_reward": 2.0})
    assert env.director.sampler.max_goal_reward.tolist() == [2.0]
