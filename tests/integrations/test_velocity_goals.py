"""VelocityGoals (the mjlab-free part of the DEIMOS velocity command): timing, labels, goal map.

A scripted env drives it the way a command term does: per step ``needs_states``, ``step`` with
this step's crash/time-out flags, then ``start_pending`` with the post-reset states of the envs
whose episode began (``begin_episode``).
"""

from __future__ import annotations

import importlib.util

import pytest
import torch
from torch import Tensor

from deimos import Interactions
from deimos.goals.recording import record_observed
from deimos.integrations.velocity_goals import (
    DEFAULT_RANGES,
    GOAL_NAMES,
    VelocityGoals,
    check_ranges,
    goal_period_steps,
)

E, S, DT = 4, 5, 0.02


def closed(seen: list[Interactions]) -> Interactions:
    return Interactions.cat(seen)


class ScriptedEnv:
    """States are ``step number + env id / 10`` in every column, so a row names its moment."""

    def __init__(self, goals: VelocityGoals) -> None:
        self.goals = goals
        self.t = 0
        self.reward = torch.full((E, 2), 0.5)

    def states(self) -> Tensor:
        return (self.t + torch.arange(E).float() / 10).unsqueeze(1).expand(E, S).clone()

    def reset(self, ids: list[int]) -> None:
        """The framework's explicit reset: reset() marks, compute(env_ids) starts."""
        self.goals.begin_episode(torch.tensor(ids))
        assert self.goals.needs_states()
        self.goals.start_pending(self.states())

    def step(self, crashed: list[int] = (), timed_out: list[int] = ()) -> Tensor:
        """One control step; crashed/timed-out envs auto-reset within it (mjlab's order)."""
        self.t += 1
        c = torch.zeros(E, dtype=torch.bool)
        c[list(crashed)] = True
        to = torch.zeros(E, dtype=torch.bool)
        to[list(timed_out)] = True
        if c.any() or to.any():
            self.goals.begin_episode((c | to).nonzero().flatten())
        need = self.goals.needs_states(c | to)
        states = self.states() if need else torch.zeros(E, S)
        changed = self.goals.step(states, c, to, self.reward)
        self.goals.start_pending(states)
        return changed


def make(period_steps: int = 5, **kw) -> tuple[VelocityGoals, ScriptedEnv, list[Interactions]]:
    goals = VelocityGoals(E, S, DT, goal_period=period_steps * DT, sampler="uniform", **kw)
    seen = record_observed(goals.sampler)
    env = ScriptedEnv(goals)
    env.reset(list(range(E)))
    return goals, env, seen


def test_goal_period_in_steps():
    assert goal_period_steps(10.0, 0.02) == 500
    assert goal_period_steps(0.2, 0.02) == 10
    for bad in (0.03, 0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="goal_period"):
            goal_period_steps(bad, 0.02)


def test_every_env_changes_goal_every_period_and_the_command_follows():
    goals, env, _ = make(period_steps=5)
    assert goals.goal_count.tolist() == [1] * E
    history = [goals.command.clone()]
    change_steps: list[list[int]] = [[] for _ in range(E)]
    for t in range(1, 23):
        changed = env.step()
        history.append(goals.command.clone())
        for i in changed.nonzero().flatten().tolist():
            change_steps[i].append(t)
        torch.testing.assert_close(goals.command, goals.to_command(goals.goals))
    assert change_steps == [[5, 10, 15, 20]] * E
    # the command moves exactly on those steps and nowhere else
    for t in range(1, 23):
        moved = (history[t] != history[t - 1]).any(dim=1)
        assert moved.tolist() == [t in (5, 10, 15, 20)] * E
    assert goals.goal_count.tolist() == [5] * E
    torch.testing.assert_close(goals.time_left, torch.full((E,), 3 * DT))


def test_states_are_read_only_when_a_goal_is_drawn():
    goals, env, _ = make(period_steps=4)
    needs = []
    for _ in range(8):
        needs.append(goals.needs_states(torch.zeros(E, dtype=torch.bool)))
        env.step()
    assert needs == [False, False, False, True] * 2
    done = torch.zeros(E, dtype=torch.bool)
    done[2] = True
    goals.begin_episode([2])
    assert goals.needs_states(done)  # a reset env waits for its first goal


def test_crash_censored_and_survived_labels():
    goals, env, seen = make(period_steps=5)
    env.step()
    env.step()                                 # t = 2
    env.step(crashed=[1], timed_out=[2])       # t = 3: env 1 crashed, env 2 timed out before T
    for _ in range(2):
        env.step()                             # t = 5: envs 0 and 3 complete T = 5 steps
    batch = closed(seen)
    by_env = {}
    for k in range(len(batch)):
        env_id = round((batch.states[k, 0].item() % 1) * 10)
        by_env.setdefault(env_id, []).append(k)
    # env 1: a crash within T -> label 1; env 2: time-out before T -> censored
    (k1,) = by_env[1]
    assert bool(batch.crashed[k1]) and not bool(batch.censored[k1])
    (k2,) = by_env[2]
    assert bool(batch.censored[k2]) and not bool(batch.crashed[k2])
    # envs 0 and 3 survived T steps -> label 0, and their s_t was the reset state (t = 0)
    for i in (0, 3):
        (k,) = by_env[i]
        assert not bool(batch.crashed[k]) and not bool(batch.censored[k])
        assert batch.states[k, 0].item() == pytest.approx(i / 10)
    # every window starts from the standing goal at an episode's start
    torch.testing.assert_close(batch.goals, goals.standing_goal.expand(len(batch), 3))
    torch.testing.assert_close(batch.goal_reward, torch.full((len(batch), 2), 0.5))


def test_reset_envs_get_their_first_goal_from_the_post_reset_state():
    goals, env, seen = make(period_steps=5)
    env.step(crashed=[0])                      # t = 1: env 0 crashes and is reset
    assert goals.goal_count[0].item() == 1 and goals.goal_count[1].item() == 1
    for _ in range(5):
        env.step()                             # t = 6: env 0's new window completes
    batch = closed(seen)
    mine = [k for k in range(len(batch))
            if round((batch.states[k, 0].item() % 1) * 10) == 0]
    assert [bool(batch.crashed[k]) for k in mine] == [True, False]
    # the second window opened at t = 1 with s_t = the state after that step's reset
    assert batch.states[mine[1], 0].item() == pytest.approx(1.0)
    torch.testing.assert_close(batch.goals[mine[1]], goals.standing_goal)


def test_time_out_on_the_step_the_window_ends_is_label_zero():
    _, env, seen = make(period_steps=3)
    env.step()
    env.step()
    env.step(timed_out=[0])                    # t = 3 = T: window complete, then time-out
    batch = closed(seen)
    k = next(k for k in range(len(batch)) if round((batch.states[k, 0].item() % 1) * 10) == 0)
    assert not bool(batch.crashed[k]) and not bool(batch.censored[k])


def test_explicit_reset_mid_window_censors_it():
    goals, env, seen = make(period_steps=5)
    env.step()
    env.reset([3])
    batch = closed(seen)
    assert len(batch) == 1 and bool(batch.censored[0])
    assert goals.goal_count.tolist() == [1, 1, 1, 1]


def test_env_stepped_before_any_reset_starts_from_that_state():
    goals = VelocityGoals(E, S, DT, goal_period=0.1, sampler="uniform")
    goals.step(torch.ones(E, S), torch.zeros(E, dtype=torch.bool),
               torch.zeros(E, dtype=torch.bool), torch.zeros(E, 2))
    assert goals.goal_count.tolist() == [1] * E
    assert not goals.pending.any()


def test_goal_map_and_standing_goal():
    goals = VelocityGoals(E, S, DT, sampler="uniform",
                          ranges={"lin_vel_x": (-0.5, 1.5), "ang_vel_z": (0.2, 1.0)})
    corners = torch.tensor([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
    torch.testing.assert_close(goals.to_command(corners),
                               torch.tensor([[-0.5, -1.0, 0.2], [1.5, 1.0, 1.0]]))
    torch.testing.assert_close(goals.to_goal(goals.to_command(corners)), corners)
    # zero velocity where the range has it; the nearest bound where it has not
    torch.testing.assert_close(goals.to_command(goals.standing_goal.unsqueeze(0))[0],
                               torch.tensor([0.0, 0.0, 0.2]))
    default = VelocityGoals(E, S, DT, sampler="uniform")
    assert check_ranges(None)[0].tolist() == [DEFAULT_RANGES[n][0] for n in GOAL_NAMES]
    torch.testing.assert_close(default.standing_goal, torch.zeros(3))
    torch.testing.assert_close(default.command, torch.zeros(E, 3))


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="unknown sampler"):
        VelocityGoals(E, S, DT, sampler="nope")
    with pytest.raises(ValueError, match="no hyper-parameter"):
        VelocityGoals(E, S, DT, sampler="deimos", sampler_args={"threshhold": 0.5})
    with pytest.raises(ValueError, match="unknown name"):
        VelocityGoals(E, S, DT, ranges={"vx": (-1, 1)})
    with pytest.raises(ValueError, match="low < high"):
        VelocityGoals(E, S, DT, ranges={"lin_vel_x": (1, -1)})
    with pytest.raises(ValueError, match="whole number"):
        VelocityGoals(E, S, DT, goal_period=0.03)


def test_learned_sampler_warms_up_and_its_goals_become_commands():
    hp = dict(min_samples=8, buffer_size=64, minibatch_size=32, num_candidates=16,
              hidden_dims=(8,))
    goals = VelocityGoals(E, S, DT, goal_period=3 * DT, sampler="deimos", sampler_args=hp)
    env = ScriptedEnv(goals)
    env.reset(list(range(E)))
    for t in range(30):
        env.step(crashed=[t % E] if t % 2 else [])
    stats = goals.update()
    assert stats["sampler/warm"] == 1.0
    for _ in range(6):
        env.step()
    stats = goals.update()
    assert "director/mean_chosen_score" in stats  # goals now chosen by the fear network
    torch.testing.assert_close(goals.command, goals.to_command(goals.goals))


def test_state_dict_round_trip():
    goals, env, _ = make(period_steps=5)
    for _ in range(3):
        env.step()
    state = goals.state_dict()
    other = VelocityGoals(E, S, DT, goal_period=5 * DT, sampler="uniform")
    other.load_state_dict(state)
    torch.testing.assert_close(other.command, goals.command)
    torch.testing.assert_close(other.time_left, goals.time_left)
    wrong = VelocityGoals(E, S, DT, goal_period=5 * DT, sampler="uniform",
                          ranges={"lin_vel_x": (-2.0, 2.0)})
    with pytest.raises(ValueError, match="ranges"):
        wrong.load_state_dict(state)


@pytest.mark.skipif(importlib.util.find_spec("mjlab") is not None, reason="mjlab is installed")
def test_mjlab_integration_without_mjlab_names_the_extra():
    with pytest.raises(ImportError) as info:
        import deimos.integrations.mjlab  # noqa: F401
    message = str(info.value)
    assert 'pip install "deimos-rl[mjlab]"' in message and "\n" not in message
