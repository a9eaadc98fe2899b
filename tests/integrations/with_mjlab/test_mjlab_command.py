"""DeimosVelocityCommand in real mjlab Go1 envs on the CPU: timing, labels, s_t, warm-up.

Four envs, a few dozen to a hundred control steps each; crashes are forced by turning robots
upside down (Go1 flat terminates on ``fell_over``), time-outs by a short episode.
"""

from __future__ import annotations

import pytest

# mjlab.envs, not mjlab: with tests/integrations on sys.path this directory itself imports as an
# (empty) namespace package "mjlab"
pytest.importorskip("mjlab")

import torch
from mjlab_helpers import (
    ROUGH,
    SMALL_DEIMOS,
    command_columns,
    flip,
    make_env,
    record,
    zero_action,
)

from deimos import Interactions
from deimos.integrations.mjlab import DeimosVelocityCommandCfg


def test_every_env_changes_goal_every_period_and_the_policy_sees_it():
    env, term = make_env(goal_period=0.2)  # T = 10 control steps of 0.02 s
    assert term.goals.goal_period_steps == 10
    cols = command_columns(env, "actor")
    action = zero_action(env)
    previous = term.command.clone()
    changes: list[list[int]] = [[] for _ in range(env.num_envs)]
    for t in range(1, 61):
        obs, _, terminated, truncated, _ = env.step(action)
        assert not (terminated | truncated).any(), "a standing robot fell: the test is void"
        moved = (term.command != previous).any(dim=1)
        for i in moved.nonzero().flatten().tolist():
            changes[i].append(t)
        previous = term.command.clone()
        # mjlab's command is the director's goal, and this step's observation holds it
        torch.testing.assert_close(env.command_manager.get_command("twist"),
                                   term.goals.to_command(term.director.goals))
        torch.testing.assert_close(obs["actor"][:, cols], term.command)
    assert changes == [[10, 20, 30, 40, 50, 60]] * env.num_envs
    assert term.command_counter.tolist() == [7] * env.num_envs  # the first goal + 6 changes
    stats = term.update()
    assert stats["director/goal_changes"] == 4 + 6 * 4
    assert stats["director/closed"] == 6 * 4 and stats["director/crash_fraction"] == 0.0
    # the debug arrows: command and actual velocity, linear and angular, per drawn env
    arrows = []

    class Visualizer:
        def get_env_indices(self, num_envs):
            return list(range(num_envs))

        def add_arrow(self, start, end, **kw):
            arrows.append(end - start)

    term.cfg.debug_vis = True
    term.debug_vis(Visualizer())
    assert len(arrows) == 4 * env.num_envs


def test_crash_and_censored_labels_match_mjlab_terminations():
    period, episode = 15, 40  # steps; 40 % 15 != 0, so every time-out comes before T
    env, term = make_env(goal_period=period * 0.02, episode_length_s=episode * 0.02)
    seen = record(term)
    action = zero_action(env)
    expected = {"crashed": 0, "censored": 0, "survived": 0}
    window = [0] * env.num_envs
    events = {"terminated": 0, "time_out": 0}
    for t in range(1, 101):
        if t in (6, 52):
            flip(env, [1, 3] if t == 6 else [0])
        env.step(action)
        terminated = env.termination_manager.terminated.tolist()
        time_outs = env.termination_manager.time_outs.tolist()
        for i in range(env.num_envs):
            window[i] += 1
            if terminated[i]:
                expected["crashed"] += 1
                events["terminated"] += 1
                window[i] = 0
            elif window[i] >= period:
                expected["survived"] += 1
                window[i] = 0
            elif time_outs[i]:
                expected["censored"] += 1
                window[i] = 0
            if time_outs[i] and not terminated[i]:
                events["time_out"] += 1
    # the flips were real crashes and the short episodes real time-outs
    assert events["terminated"] == 3 and events["time_out"] >= 6
    batch = Interactions.cat(seen)
    got = {"crashed": int(batch.crashed.sum()), "censored": int(batch.censored.sum()),
           "survived": int((~batch.crashed & ~batch.censored).sum())}
    assert got == expected
    assert expected["censored"] == events["time_out"]
    # every flip came within the first window of an episode, whose g_t is the standing goal
    standing = term.goals.standing_goal
    assert bool((batch.goals[batch.crashed] == standing).all())


def test_s_t_is_the_state_group_at_the_goal_change_with_g_t_in_its_command_block():
    env, term = make_env(goal_period=0.1, state_group="critic")  # noise-free group
    seen = record(term)
    cols = command_columns(env, "critic")
    rest = torch.ones(env.observation_manager.group_obs_dim["critic"][0], dtype=torch.bool)
    rest[cols] = False
    first = env.obs_buf["critic"].clone()  # after the reset that drew the first goals
    action = zero_action(env)
    at_change = None
    for t in range(1, 11):
        obs, *_ = env.step(action)
        if t == 5:
            at_change = obs["critic"].clone()  # the observation of the step the goal changed
    assert at_change is not None
    batch = Interactions.cat(seen)  # windows closed at t = 5 (opened at reset) and t = 10
    n = env.num_envs
    opened_at_reset, opened_at_5 = batch.states[:n], batch.states[n:2 * n]
    # s_t is that step's observation (fresh kinematics and sensors, reset envs included) ...
    torch.testing.assert_close(opened_at_reset[:, rest], first[:, rest])
    torch.testing.assert_close(opened_at_5[:, rest], at_change[:, rest])
    # ... whose command block still holds g_t, while the policy's observation has g_{t+1}
    to_cmd = term.goals.to_command
    torch.testing.assert_close(opened_at_reset[:, cols], to_cmd(batch.goals[:n]))
    torch.testing.assert_close(batch.goals[:n], term.goals.standing_goal.expand(n, 3))
    torch.testing.assert_close(opened_at_5[:, cols], to_cmd(batch.goals[n:2 * n]))
    torch.testing.assert_close(at_change[:, cols], to_cmd(batch.next_goals[n:2 * n]))


def test_rough_terrain_s_t_has_this_steps_height_scan():
    # the height scan is a raycast, refreshed only by sim.sense(): s_t must not be a step old
    env, term = make_env(ROUGH, num_envs=2, goal_period=0.06, state_group="critic")
    seen = record(term)
    rest = torch.ones(env.observation_manager.group_obs_dim["critic"][0], dtype=torch.bool)
    rest[command_columns(env, "critic")] = False
    first = env.obs_buf["critic"].clone()
    action = zero_action(env)
    for t in range(1, 7):
        obs, *_ = env.step(action)
        if t == 3:
            at_change = obs["critic"].clone()
    batch = Interactions.cat(seen)
    assert len(batch) == 4
    torch.testing.assert_close(batch.states[:2, rest], first[:, rest])
    torch.testing.assert_close(batch.states[2:, rest], at_change[:, rest])


def test_deimos_sampler_warms_up_and_its_goals_reach_the_command():
    env, term = make_env(goal_period=0.1, sampler="deimos", sampler_args=SMALL_DEIMOS)
    cols = command_columns(env, "actor")
    action = zero_action(env)
    with torch.inference_mode():  # rsl_rl's rollouts run so; the update runs outside
        for t in range(1, 41):
            if t % 10 == 3:
                flip(env, [t // 10])
            env.step(action)
    stats = term.update()
    assert stats["sampler/warm"] == 1.0 and stats["sampler/trained"] == 1.0
    assert stats["director/crash_fraction"] > 0
    with torch.inference_mode():
        for _ in range(10):
            obs, *_ = env.step(action)
    stats = term.update()
    assert stats["director/mean_chosen_score"] > 0  # goals were picked by the fear network
    torch.testing.assert_close(term.command, term.goals.to_command(term.director.goals))
    torch.testing.assert_close(obs["actor"][:, cols], term.command)


def test_config_checks_and_the_swap():
    with pytest.raises(ValueError, match="unknown sampler"):
        DeimosVelocityCommandCfg(sampler="nope")
    with pytest.raises(ValueError, match="threshhold"):
        DeimosVelocityCommandCfg(sampler_args={"threshhold": 0.5})
    with pytest.raises(ValueError, match="low < high"):
        DeimosVelocityCommandCfg(ranges=DeimosVelocityCommandCfg.Ranges(lin_vel_x=(1.0, -1.0)))
    with pytest.raises(ValueError, match="goal_period"):
        DeimosVelocityCommandCfg(goal_period=5.0, resampling_time_range=(3.0, 8.0))
    from mjlab.tasks.registry import load_env_cfg

    from deimos.integrations.mjlab import use_deimos_command

    cfg = load_env_cfg(ROUGH)
    assert "command_vel" in cfg.curriculum
    new = use_deimos_command(cfg, goal_period=2.0)
    assert cfg.commands["twist"] is new and new.resampling_time_range == (2.0, 2.0)
    assert "command_vel" not in cfg.curriculum and "terrain_levels" in cfg.curriculum
    with pytest.raises(ValueError, match="no command 'motion'"):
        use_deimos_command(cfg, "motion")


def test_a_moved_goal_box_is_refused_at_the_update():
    env, term = make_env(goal_period=0.1)
    env.step(zero_action(env))
    term.cfg.ranges.lin_vel_x = (-2.0, 3.0)  # what mjlab's commands_vel curriculum would do
    with pytest.raises(ValueError, match="ranges changed"):
        term.update()
