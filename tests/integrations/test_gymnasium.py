"""deimos.integrations.gymnasium on a real SyncVectorEnv of point masses, in every autoreset mode.

Timelines are hand-computed from the point mass of gym_pointmass: action 1 crashes on the 5th
step of an episode, action 0 never crashes, ``TimeLimit`` truncates.
"""

from __future__ import annotations

import importlib
import math
import sys

import pytest

try:
    import gymnasium  # noqa: F401
except ImportError:
    pytest.skip('needs gymnasium: pip install "deimos-rl[gymnasium]"', allow_module_level=True)

import numpy as np
import torch
from gym_pointmass import (
    SetGoalsLog,
    constant,
    env_goals,
    info_x_reward,
    make_vec,
    record,
    tracking_reward,
    x_reward,
)
from gymnasium.vector import AutoresetMode, VectorWrapper

from deimos import GoalSpace, make_sampler
from deimos.integrations.gymnasium import DeimosGoalWrapper

SPACE = GoalSpace([-1.0], [1.0], names=["v"])
NEXT, SAME, DISABLED = AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED
SMALL_DEIMOS = dict(min_samples=16, buffer_size=256, epochs=2, minibatch_size=64,
                    num_candidates=16, hidden_dims=(16, 16))


def wrap(mode=NEXT, n=2, limit=1000, t=4, sampler="uniform", reward=x_reward, log=None,
         **kw) -> tuple[DeimosGoalWrapper, SetGoalsLog]:
    log = SetGoalsLog() if log is None else log
    kw.setdefault("set_goals", log)
    env = DeimosGoalWrapper(make_vec(n, mode, limit, kw.pop("dict_obs", False)), SPACE,
                            sampler=sampler, goal_period_steps=t, goal_reward=reward, **kw)
    return env, log


def run(env: DeimosGoalWrapper, log: SetGoalsLog, actions, steps: int, check_goals=True):
    """Step ``steps`` times; after every call the sub-envs hold ``env.director.goals``."""
    out = []
    for k in range(1, steps + 1):
        log.t = k
        out.append(env.step(actions))
        if check_goals:
            np.testing.assert_array_equal(env_goals(env.env), env.director.goals.numpy())
    return out


def closed(batches) -> list[tuple[list[int], list[bool], list[bool], list[float]]]:
    """(batch size, crashed, censored, mean goal reward) per observed batch."""
    return [(len(b), b.crashed.tolist(), b.censored.tolist(),
             [round(r, 4) for r in b.goal_reward[:, 0].tolist()]) for b in batches]


# ---------------------------------------------------------------------- the wrapper itself
@pytest.mark.parametrize("mode", [NEXT, SAME, DISABLED])
def test_a_vector_wrapper_that_reads_the_autoreset_mode(mode):
    env, _ = wrap(mode)
    assert isinstance(env, VectorWrapper)
    assert env.autoreset_mode == mode
    assert env.num_envs == 2 and env.observation_space == env.env.observation_space
    assert env.state_dim == 3 and env.director.num_envs == 2 and env.goal_period_steps == 4
    assert "uniform" in repr(env)


@pytest.mark.parametrize("mode", [NEXT, SAME, DISABLED])
def test_each_env_gets_a_new_goal_every_period(mode):
    env, log = wrap(mode, t=3)
    env.reset(seed=0)
    np.testing.assert_array_equal(env_goals(env.env), env.director.goals.numpy())
    run(env, log, constant([0, 0]), 10)
    assert [(t, ids) for t, ids, _ in log.calls] == [(0, [0, 1]), (3, [0, 1]), (6, [0, 1]),
                                                      (9, [0, 1])]
    assert env.director.window_steps.tolist() == [1, 1]
    assert env.goal_changed.tolist() == [False, False]
    # every goal the env was given is the director's, in the goal space's values
    assert all(SPACE.contains(torch.as_tensor(g)).all() for _, _, g in log.calls)


def test_next_step_resets_the_director_on_the_reset_step_and_steps_the_others():
    """env 0 crashes on steps 5 and 11 (reset steps 6 and 12), env 1 never; T = 4."""
    env, log = wrap(NEXT, t=4)
    batches = record(env.sampler)
    env.reset(seed=0)
    out = run(env, log, constant([1, 0]), 12)
    obs5, _, term5, _, _ = out[4]
    assert term5.tolist() == [True, False] and obs5[0, 0] == 1.25  # the final observation
    obs6, rew6, term6, _, _ = out[5]
    assert obs6[0, 0] == 0.0 and rew6[0] == 0.0 and not term6[0]  # the reset step
    assert log.steps_of(0) == [0, 4, 6, 10, 12]
    assert log.steps_of(1) == [0, 4, 8, 12]
    # (size, crashed, censored, mean x over the window) at steps 4, 5, 8, 10, 11, 12
    assert closed(batches) == [
        (2, [False, False], [False, False], [0.625, 0.0]),
        (1, [True], [False], [1.25]),      # opened at step 4, crash on step 5
        (1, [False], [False], [0.0]),      # env 1
        (1, [False], [False], [0.625]),    # env 0's reset step is no step of its window
        (1, [True], [False], [1.25]),
        (1, [False], [False], [0.0]),
    ]
    crash = batches[1]
    assert crash.states[0].tolist()[:2] == [1.0, 1.0]  # s_t: the state at the change, step 4
    assert crash.goals.tolist() == log.calls[0][2][:1].tolist()        # g_t: the reset goal
    assert crash.next_goals.tolist() == log.calls[1][2][:1].tolist()   # g_{t+1}: step 4's
    stats = env.update()
    assert stats["director/closed"] == 7.0 and stats["director/crash_fraction"] == 2 / 7
    assert stats["director/goal_changes"] == 9.0 and stats["director/censored"] == 0.0


def test_next_step_window_counts_on_the_reset_step():
    env, log = wrap(NEXT, t=4)
    env.reset(seed=0)
    run(env, log, constant([1, 0]), 6)
    assert env.director.window_steps.tolist() == [0, 2]  # env 0 reset on step 6; env 1 at 4
    assert env.goal_changed.tolist() == [True, False]


def test_same_step_steps_the_director_on_the_final_observation_and_info():
    """env 0 crashes on steps 5 and 10 and is reset in the same steps; T = 4."""
    env, log = wrap(SAME, t=4, reward=info_x_reward)
    batches = record(env.sampler)
    env.reset(seed=0)
    out = run(env, log, constant([1, 0]), 12)
    obs5, _, term5, _, info5 = out[4]
    assert term5.tolist() == [True, False] and obs5[0, 0] == 0.0  # already the reset obs
    assert info5["final_obs"][0][0] == 1.25 and info5["x"][0] == 0.0
    assert log.steps_of(0) == [0, 4, 5, 9, 10]
    assert log.steps_of(1) == [0, 4, 8, 12]
    assert closed(batches) == [
        (2, [False, False], [False, False], [0.625, 0.0]),
        (1, [True], [False], [1.25]),      # info["final_info"]["x"], not the reset info's 0
        (1, [False], [False], [0.0]),
        (1, [False], [False], [0.625]),
        (1, [True], [False], [1.25]),
        (1, [False], [False], [0.0]),
    ]
    assert batches[3].states[0].tolist() == [0.0, 0.0, 0.0]  # s_t of the reset window


def test_same_step_states_come_from_the_final_observation():
    seen = []

    def state(obs):
        seen.append(np.asarray(obs)[:, 0].copy())
        return np.asarray(obs)[:, :2]

    env, log = wrap(SAME, t=10, state=state)
    env.reset(seed=0)
    seen.clear()
    run(env, log, constant([1, 0]), 5)
    assert seen[4].tolist() == [1.25, 0.0]   # the director's step: the final observation
    assert seen[5].tolist() == [0.0, 0.0]    # its reset: the reset observation


def test_disabled_autoreset_waits_for_the_users_reset_mask():
    env, log = wrap(DISABLED, t=4)
    batches = record(env.sampler)
    env.reset(seed=0)
    run(env, log, constant([1, 0]), 5)
    with pytest.raises(ValueError, match=r"envs \[0\] ended .*reset_mask"):
        env.step(constant([1, 0]))
    log.t = 5
    options = {"reset_mask": np.array([True, False])}
    obs, _ = env.reset(options=options)
    assert "reset_mask" in options  # the caller's dict is left alone
    assert obs[0, 0] == 0.0 and log.calls[-1][:2] == (5, [0])
    assert env.director.window_steps.tolist() == [0, 1]
    for k in range(6, 13):
        log.t = k
        env.step(constant([0, 0]))
        np.testing.assert_array_equal(env_goals(env.env), env.director.goals.numpy())
    assert log.steps_of(0) == [0, 4, 5, 9]
    assert log.steps_of(1) == [0, 4, 8, 12]
    assert [b.crashed.tolist() for b in batches][:2] == [[False, False], [True]]


@pytest.mark.parametrize("mode", [NEXT, SAME])
def test_a_masked_reset_mid_window_censors_it(mode):
    env, log = wrap(mode, t=4)
    batches = record(env.sampler)
    env.reset(seed=0)
    run(env, log, constant([0, 0]), 2)
    env.reset(options={"reset_mask": np.array([False, True])})
    assert closed(batches) == [(1, [False], [True], [0.0])]
    assert env.director.window_steps.tolist() == [2, 0]


def test_crash_and_censor_mapping():
    """env 0 truncated at 3 < T (censored), env 1 at T = 4 (survived), env 2 crashes on the
    truncation step 5 (crashed)."""
    env, log = wrap(NEXT, n=3, limit=[3, 4, 5], t=4)
    batches = record(env.sampler)
    env.reset(seed=0)
    out = run(env, log, constant([0, 0, 1]), 6)
    assert out[4][2].tolist() == [False, False, True] and out[4][3].tolist() == [False, False,
                                                                                  True]
    assert closed(batches) == [
        (1, [False], [True], [0.0]),                     # step 3, env 0: truncated before T
        (2, [False, False], [False, False], [0.0, 0.625]),  # step 4, envs 1 and 2: full T
        (1, [True], [False], [1.25]),                    # step 5, env 2: terminated & truncated
    ]
    assert log.steps_of(0) == [0, 4]  # reset on step 4 (the step after its truncation)
    assert log.steps_of(1) == [0, 5]  # truncated on the window's step T: reset, not renewed
    assert log.steps_of(2) == [0, 4, 6]


# ---------------------------------------------------------------------- how goals enter the env
@pytest.mark.parametrize("mode", [NEXT, SAME])
def test_goal_key_writes_the_directors_goal_into_desired_goal(mode):
    env = DeimosGoalWrapper(make_vec(2, mode, dict_obs=True), SPACE, "uniform",
                            goal_period_steps=3, goal_key="desired_goal",
                            goal_reward=lambda obs, info, g: obs["achieved_goal"] - g)
    assert env.state_dim == 3  # observation (2) + achieved_goal (1), not the goal
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs["desired_goal"], env.goals)
    for k in range(1, 9):
        before = env.goals
        obs, _, term, _, info = env.step(constant([1, 0]))
        np.testing.assert_array_equal(obs["desired_goal"], env.goals)
        assert obs["desired_goal"].dtype == np.float32
        if k == 5 and mode == SAME:  # env 0 crashed and was reset in this step
            assert term[0] and not np.array_equal(before[0], env.goals[0])
            np.testing.assert_array_equal(info["final_obs"][0]["desired_goal"], before[0])
    np.testing.assert_array_equal(env_goals(env.env), np.zeros((2, 1)))  # env not told


def test_goal_slice_writes_the_goal_into_a_box_observation():
    env, log = wrap(NEXT, t=3, goal_key=slice(2, 3))
    assert env.state_dim == 2  # [x, v]
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[:, 2:], env.goals)
    for k in range(1, 8):
        log.t = k
        obs, *_ = env.step(constant([1, 0]))
        np.testing.assert_array_equal(obs[:, 2:], env.goals)  # the env's own column lags
    stale = np.stack([e.unwrapped._obs() for e in env.env.envs])
    assert stale[:, 2].tolist() == env.goals[:, 0].tolist()  # ... but it has the goal


def test_goal_attr_sets_each_sub_env_attribute():
    env = DeimosGoalWrapper(make_vec(3), SPACE, "uniform", goal_period_steps=2,
                            goal_attr="goal", goal_reward=tracking_reward)
    env.reset(seed=0)
    np.testing.assert_array_equal(env_goals(env.env), env.goals)
    for _ in range(5):
        env.step(constant([0.5, 0, -0.5]))
        np.testing.assert_array_equal(env_goals(env.env), env.goals)


# ---------------------------------------------------------------------- bad input
def test_bad_inputs_name_what_is_wrong():
    vec = make_vec(2)
    ok = dict(goal_period_steps=4, goal_reward=x_reward, set_goals=SetGoalsLog())
    with pytest.raises(ValueError, match=r"unknown sampler 'fearless'; known samplers: uniform"):
        DeimosGoalWrapper(vec, SPACE, "fearless", **ok)
    with pytest.raises(ValueError, match=r"goal_period_steps=0 must be an int >= 1"):
        DeimosGoalWrapper(vec, SPACE, "uniform", **{**ok, "goal_period_steps": 0})
    with pytest.raises(ValueError, match=r"goal_period_steps=2.5"):
        DeimosGoalWrapper(vec, SPACE, "uniform", **{**ok, "goal_period_steps": 2.5})
    with pytest.raises(ValueError, match=r"no way to give the env its goals: pass set_goals="
                                         r".*goal_attr=.*goal_key="):
        DeimosGoalWrapper(vec, SPACE, "uniform", goal_period_steps=4, goal_reward=x_reward)
    with pytest.raises(ValueError, match=r"goal_key='desired_goal'"):  # the hint
        DeimosGoalWrapper(make_vec(2, dict_obs=True), SPACE, "uniform", goal_period_steps=4,
                          goal_reward=x_reward)
    with pytest.raises(ValueError, match=r"no attribute goal_attr='target'"):
        DeimosGoalWrapper(vec, SPACE, "uniform", goal_period_steps=4, goal_reward=x_reward,
                          goal_attr="target")
    with pytest.raises(ValueError, match=r"goal_attr='set_goal' is a method"):
        DeimosGoalWrapper(vec, SPACE, "uniform", goal_period_steps=4, goal_reward=x_reward,
                          goal_attr="set_goal")
    with pytest.raises(ValueError, match=r"goal_key='goal' is not a key"):
        DeimosGoalWrapper(vec, SPACE, "uniform", **ok, goal_key="goal")
    with pytest.raises(ValueError, match=r"selects 2 of the 3 observation columns"):
        DeimosGoalWrapper(vec, SPACE, "uniform", **ok, goal_key=slice(1, 3))
    with pytest.raises(ValueError, match=r"space must be a deimos.GoalSpace"):
        DeimosGoalWrapper(vec, [-1, 1], "uniform", **ok)
    with pytest.raises(ValueError, match=r"has no hyper-parameter\(s\) \['treshold'\]"):
        DeimosGoalWrapper(vec, SPACE, "deimos", **ok, sampler_kwargs={"treshold": 0.5})
    built = make_sampler("uniform", SPACE, 3)
    with pytest.raises(ValueError, match=r"sampler_kwargs only apply to a sampler name"):
        DeimosGoalWrapper(vec, SPACE, built, **ok, sampler_kwargs={})
    with pytest.raises(ValueError, match=r"the sampler expects states of size 5"):
        DeimosGoalWrapper(vec, SPACE, make_sampler("uniform", SPACE, 5), **ok)
    with pytest.raises(ValueError, match=r"state\(obs\) on an all-zero observation has shape"):
        DeimosGoalWrapper(vec, SPACE, "uniform", **ok, state=lambda obs: obs[0])
    with pytest.raises(ValueError, match=r"autoreset_mode=AutoresetMode.SAME_STEP but the "
                                         r"vector env's metadata says AutoresetMode.NEXT_STEP"):
        DeimosGoalWrapper(vec, SPACE, "uniform", **ok, autoreset_mode="SameStep")
    with pytest.raises(TypeError, match=r"gymnasium.vector.VectorEnv"):
        DeimosGoalWrapper(vec.envs[0], SPACE, "uniform", **ok)


def test_bad_step_inputs_name_what_is_wrong():
    env, _ = wrap(NEXT, reward=lambda obs, info, goals: np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"call reset\(\) before step\(\)"):
        env.step(constant([0, 0]))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"goal_reward returned shape \(2, 2\); expected "
                                         r"\(2, 1\): one row per env, one column per goal "
                                         r"group \['all'\]"):
        env.step(constant([0, 0]))

    def blow_up(obs):
        x = np.asarray(obs, np.float32)[:, :2].copy()
        x[x[:, 0] > 0.3] = np.nan
        return x

    env, _ = wrap(NEXT, state=blow_up)
    env.reset(seed=0)
    env.step(constant([0.25, 1]))
    with pytest.raises(ValueError, match=r"state\(obs\) is NaN/inf for env ids \[1\]"):
        env.step(constant([0.25, 1]))
    env, _ = wrap(NEXT, reward=lambda obs, info, goals: np.full((2, 1), np.inf))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"goal_reward is NaN/inf for env ids \[0, 1\]"):
        env.step(constant([0, 0]))
    env, _ = wrap(NEXT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"reset_mask'\] must be a \(2,\) bool array"):
        env.reset(options={"reset_mask": np.array([1, 0])})


def test_a_one_group_reward_may_be_one_dimensional():
    env, log = wrap(NEXT, reward=lambda obs, info, goals: np.asarray(obs)[:, 0])
    batches = record(env.sampler)
    env.reset(seed=0)
    run(env, log, constant([1, 0]), 4)
    assert closed(batches) == [(2, [False, False], [False, False], [0.625, 0.0])]


def test_importing_without_gymnasium_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "deimos.integrations.gymnasium")
    with pytest.raises(ImportError) as info:
        importlib.import_module("deimos.integrations.gymnasium")
    assert 'pip install "deimos-rl[gymnasium]"' in str(info.value)
    assert "\n" not in str(info.value)


# ---------------------------------------------------------------------- seeds and learning
def goal_seeking(env: DeimosGoalWrapper, obs: np.ndarray, rng: np.random.Generator):
    """Track the goal velocity with noise: crashes at the walls now and then."""
    return np.clip(obs[:, 2:3] + rng.normal(0, 0.3, (env.num_envs, 1)), -1, 1).astype(np.float32)


def rollout(seed: int, steps: int = 90, mode=NEXT, sampler="deimos"):
    env = DeimosGoalWrapper(make_vec(6, mode, limit=25), SPACE, sampler, goal_period_steps=3,
                            goal_key=slice(2, 3), set_goals=SetGoalsLog(),
                            goal_reward=tracking_reward,
                            sampler_kwargs=SMALL_DEIMOS if sampler == "deimos" else None,
                            seed=seed)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    goals, stats = [env.goals], []
    for k in range(1, steps + 1):
        obs, *_ = env.step(goal_seeking(env, obs, rng))
        goals.append(env.goals)
        if k % 30 == 0:
            stats.append(env.update())
    return np.stack(goals), stats


def same_stats(a: list[dict], b: list[dict]) -> bool:
    return all(x.keys() == y.keys() and all(
        x[k] == y[k] or (math.isnan(x[k]) and math.isnan(y[k])) for k in x)
        for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("mode", [NEXT, SAME])
def test_a_seed_fixes_the_run_bit_for_bit(mode):
    goals_a, stats_a = rollout(0, mode=mode)
    goals_b, stats_b = rollout(0, mode=mode)
    np.testing.assert_array_equal(goals_a, goals_b)
    assert same_stats(stats_a, stats_b)
    goals_c, _ = rollout(1, mode=mode)
    assert not np.array_equal(goals_a, goals_c)


def test_update_returns_the_directors_statistics_and_deimos_warms_up():
    env = DeimosGoalWrapper(make_vec(8, limit=30), SPACE, "deimos", goal_period_steps=3,
                            goal_key=slice(2, 3), set_goals=SetGoalsLog(),
                            goal_reward=tracking_reward, sampler_kwargs=SMALL_DEIMOS)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    first = env.update()
    assert set(first) <= set(env.director.statistic_names())
    assert first["sampler/warm"] == 0.0 and first["director/goal_changes"] == 8.0
    history = []
    for _ in range(6):
        for _ in range(20):
            obs, *_ = env.step(goal_seeking(env, obs, rng))
        history.append(env.update())
    assert history[0]["director/closed"] > 16 and history[0]["director/crash_fraction"] > 0
    assert history[-1]["sampler/warm"] == 1.0 and history[-1]["sampler/trained"] == 1.0
    assert history[-1]["sampler/buffer"] > history[0]["sampler/buffer"] >= 16
    assert "director/mean_chosen_score" in history[-1]  # chosen by the fear network now
    assert 0.0 <= history[-1]["director/mean_chosen_score"] <= 1.0


def test_state_dict_round_trip_continues_identically():
    def make():
        env = DeimosGoalWrapper(make_vec(4, limit=25), SPACE, "deimos", goal_period_steps=3,
                                goal_key=slice(2, 3), set_goals=SetGoalsLog(),
                                goal_reward=tracking_reward, sampler_kwargs=SMALL_DEIMOS)
        return env, env.reset(seed=0)[0]

    env, obs = make()
    rng = np.random.default_rng(0)
    for _ in range(40):
        obs, *_ = env.step(goal_seeking(env, obs, rng))
    env.update()
    saved = env.state_dict()
    other, _ = make()
    other.load_state_dict(saved)
    np.testing.assert_array_equal(other.goals, env.goals)
    np.testing.assert_array_equal(env_goals(other.env), env.goals)  # handed to the env
    assert other.director.window_steps.tolist() == env.director.window_steps.tolist()
    assert other.sampler.state_dict()["generator"].equal(env.sampler.state_dict()["generator"])
    with pytest.raises(ValueError, match=r"unreset has shape \(4,\); this wrapper has 2"):
        wrap(NEXT)[0].load_state_dict(saved)
