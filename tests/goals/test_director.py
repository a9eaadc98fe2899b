"""Director: interaction windows labelled on hand-written timelines, statistics, persistence."""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence

import pytest
import torch
from torch import Tensor

from deimos import Director, GoalSampler, GoalSpace, Interactions, make_sampler
from deimos.goals.recording import record_observed as record

# Centre (0, 2); two groups so goal_reward has two columns.
SPACE = GoalSpace([-1.0, 0.0], [1.0, 4.0], names=["v", "h"], groups={"a": [0], "b": [1]})
CENTRE = torch.tensor([0.0, 2.0])
S = 3
LEARNED_HP = dict(min_samples=16, buffer_size=256, epochs=2, minibatch_size=64,
                  num_candidates=32, hidden_dims=(16, 16))


def flags(e: int, ids: Iterable[int]) -> Tensor:
    out = torch.zeros(e, dtype=torch.bool)
    out[list(ids)] = True
    return out


def states_at(t: int, e: int) -> Tensor:
    """Distinct states per env and per step: entry (i, j) = 100 t + S i + j."""
    return torch.arange(e * S, dtype=torch.float32).reshape(e, S) + 100.0 * t


class Sim:
    """A director over ``e`` envs with a recording sampler and a step counter."""

    def __init__(self, e: int = 3, t: int = 3, sampler: str = "uniform", seed: int = 0,
                 initial_goal: Sequence[float] | None = None,
                 sampler_obj: GoalSampler | None = None, **hp: object) -> None:
        self.sampler = sampler_obj or make_sampler(sampler, SPACE, S, seed=seed, **hp)
        self.batches = record(self.sampler)
        self.d = Director(self.sampler, e, t, initial_goal=initial_goal)
        self.e = e
        self.t = 0

    def reset(self, ids: Sequence[int], states: Tensor | None = None) -> Tensor:
        if states is None:
            states = states_at(self.t, self.e)[list(ids)] + 0.5
        return self.d.reset(list(ids), states)

    def step(self, crashed: Iterable[int] = (), timed_out: Iterable[int] = (),
             reward: Tensor | None = None, states: Tensor | None = None) -> tuple[Tensor, Tensor]:
        self.t += 1
        if states is None:
            states = states_at(self.t, self.e)
        if reward is None:
            reward = torch.zeros(self.e, SPACE.n_groups)
        return self.d.step(states, flags(self.e, crashed), flags(self.e, timed_out), reward)

    def take(self) -> list[Interactions]:
        out = list(self.batches)
        self.batches.clear()
        return out


def only(batches: list[Interactions]) -> Interactions:
    assert len(batches) == 1, f"expected exactly one observed batch, got {len(batches)}"
    return batches[0]


def assert_batches_equal(a: list[Interactions], b: list[Interactions]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for name, tensor in x.as_dict().items():
            assert torch.equal(tensor, y.as_dict()[name]), name


def warm_data(n: int, seed: int) -> Interactions:
    """Labelled synthetic data with both crashes and survivals (crash iff next goal v > 0)."""
    gen = torch.Generator().manual_seed(seed)
    next_goals = SPACE.sample_uniform(n, generator=gen)
    crashed = next_goals[:, 0] > 0
    censored = torch.zeros(n, dtype=torch.bool)
    censored[::5] = True
    censored &= ~crashed
    return Interactions(states=torch.randn(n, S, generator=gen),
                        goals=SPACE.sample_uniform(n, generator=gen), next_goals=next_goals,
                        crashed=crashed, censored=censored,
                        goal_reward=torch.rand(n, SPACE.n_groups, generator=gen))


def warm_deimos(seed: int = 0) -> GoalSampler:
    sampler = make_sampler("deimos", SPACE, S, seed=seed, **LEARNED_HP)
    sampler.observe(warm_data(96, seed=11))
    assert sampler.update()["warm"] == 1.0
    return sampler


# ---------------------------------------------------------------------- first goals
def test_reset_draws_first_goals_and_window_starts_at_centre() -> None:
    sim = Sim(e=3, t=3)
    s0 = torch.tensor([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]])
    g0 = sim.reset([0, 1, 2], s0)
    assert g0.shape == (3, 2)
    assert bool(SPACE.contains(g0).all())
    assert torch.equal(sim.d.goals, g0)
    assert sim.d.window_steps.tolist() == [0, 0, 0]
    assert sim.take() == []
    for _ in range(3):
        sim.step()
    batch = only(sim.take())
    assert torch.equal(batch.goals, CENTRE.expand(3, 2))
    assert torch.equal(batch.states, s0)
    assert torch.equal(batch.next_goals, g0)


def test_initial_goal_is_g_t_of_every_first_window() -> None:
    sim = Sim(e=2, t=2, initial_goal=[0.5, 3.0])
    g0 = sim.reset([0, 1])
    sim.step()
    g2, changed = sim.step()
    assert changed.tolist() == [True, True]
    first = only(sim.take())
    assert torch.equal(first.goals, torch.tensor([[0.5, 3.0], [0.5, 3.0]]))
    assert torch.equal(first.next_goals, g0)
    # Resetting env 1 cuts its second window (g_t = g0, the previous goal) as censored ...
    sim.reset([1])
    cut = only(sim.take())
    assert cut.censored.tolist() == [True]
    assert torch.equal(cut.goals, g0[[1]])
    assert torch.equal(cut.next_goals, g2[[1]])
    # ... and the episode's new first window starts from initial_goal again.
    sim.step(crashed=[1])
    closed = only(sim.take())
    assert closed.crashed.tolist() == [True]
    assert torch.equal(closed.goals, torch.tensor([[0.5, 3.0]]))


def test_initial_goal_is_validated() -> None:
    sampler = make_sampler("uniform", SPACE, S)
    with pytest.raises(ValueError, match="outside the goal space"):
        Director(sampler, 2, 3, initial_goal=[0.0, 5.0])
    with pytest.raises(ValueError, match="initial_goal"):
        Director(sampler, 2, 3, initial_goal=[0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="initial_goal"):
        Director(sampler, 2, 3, initial_goal=[float("nan"), 1.0])


def test_reset_accepts_a_bool_mask_and_empty_ids() -> None:
    sim = Sim(e=4, t=3)
    out = sim.d.reset(torch.tensor([True, False, True, False]), torch.ones(2, S))
    assert out.shape == (2, 2)
    assert torch.equal(sim.d.goals[[0, 2]], out)
    assert torch.equal(sim.d.goals[[1, 3]], CENTRE.expand(2, 2))
    empty = sim.d.reset(torch.zeros(0, dtype=torch.long), torch.zeros(0, S))
    assert empty.shape == (0, 2)
    assert torch.equal(sim.d.goals[[0, 2]], out)
    assert sim.take() == []


def test_reset_accepts_an_empty_list() -> None:
    sim = Sim(e=2, t=3)
    assert sim.d.reset([], torch.zeros(0, S)).shape == (0, 2)


# ---------------------------------------------------------------------- window outcomes
def test_crash_before_t_closes_one_crashed_window_with_mean_reward() -> None:
    sim = Sim(e=3, t=3)
    s0 = states_at(0, 3)
    g0 = sim.reset([0, 1, 2], s0)
    r1 = torch.tensor([[9.0, 9.0], [1.0, 10.0], [9.0, 9.0]])
    r2 = torch.tensor([[7.0, 7.0], [4.0, 30.0], [7.0, 7.0]])
    goals, changed = sim.step(reward=r1)
    assert sim.take() == []
    assert changed.tolist() == [False, False, False]
    goals, changed = sim.step(crashed=[1], reward=r2)
    batch = only(sim.take())
    assert len(batch) == 1
    assert batch.crashed.tolist() == [True]
    assert batch.censored.tolist() == [False]
    assert batch.goal_reward.tolist() == [[2.5, 20.0]]
    assert torch.equal(batch.states, s0[[1]])
    assert torch.equal(batch.goals, CENTRE.unsqueeze(0))
    assert torch.equal(batch.next_goals, g0[[1]])
    assert changed.tolist() == [False, False, False]
    assert torch.equal(goals, g0)
    assert sim.d.window_steps[[0, 2]].tolist() == [2, 2]


def test_crashed_env_keeps_its_goal_and_step_needs_reset() -> None:
    sim = Sim(e=3, t=3)
    g0 = sim.reset([0, 1, 2])
    sim.step()
    sim.step(crashed=[1])
    sim.take()
    before_steps = sim.d.window_steps
    with pytest.raises(ValueError, match=r"envs \[1\] have no open interaction window.*reset"):
        sim.step()
    # The refused step changed nothing.
    assert torch.equal(sim.d.goals, g0)
    assert torch.equal(sim.d.window_steps, before_steps)
    assert sim.take() == []
    g1 = sim.reset([1])
    assert not torch.equal(g1[0], g0[1])
    assert sim.take() == []  # the crashed window was already closed
    goals, changed = sim.step()  # envs 0 and 2 reach T, env 1 is at step 1
    assert changed.tolist() == [True, False, True]
    assert torch.equal(goals[1], g1[0])


def test_crashed_env_goal_unchanged_while_others_renew() -> None:
    sim = Sim(e=3, t=2)
    g0 = sim.reset([0, 1, 2])
    sim.step()
    goals, changed = sim.step(crashed=[2])  # envs 0, 1 survive T = 2 steps; env 2 crashes on T
    assert changed.tolist() == [True, True, False]
    assert torch.equal(goals[2], g0[2])
    assert torch.equal(sim.d.goals[2], g0[2])
    assert not torch.equal(goals[0], g0[0])


@pytest.mark.parametrize("period", [3, 4])
def test_survival_renews_exactly_at_t(period: int) -> None:
    sim = Sim(e=3, t=period)
    s0 = states_at(0, 3)
    g0 = sim.reset([0, 1, 2], s0)
    offset = torch.tensor([[0.0, 1.0]])
    rewards = [torch.full((3, 2), float(k)) + offset for k in range(1, period + 1)]
    for k in range(1, period):
        goals, changed = sim.step(reward=rewards[k - 1])
        assert changed.tolist() == [False, False, False], k
        assert torch.equal(goals, g0)
        assert sim.take() == []
    s_change = states_at(period, 3)
    g_t, changed = sim.step(reward=rewards[-1], states=s_change)
    assert changed.tolist() == [True, True, True]
    assert bool(SPACE.contains(g_t).all())
    assert not bool((g_t == g0).all(dim=1).any())
    batch = only(sim.take())
    assert batch.crashed.tolist() == [False, False, False]
    assert batch.censored.tolist() == [False, False, False]
    mean = (1 + period) / 2  # mean of 1..period
    assert batch.goal_reward.tolist() == [[mean, mean + 1.0]] * 3
    assert torch.equal(batch.states, s0)
    assert torch.equal(batch.next_goals, g0)
    assert sim.d.window_steps.tolist() == [0, 0, 0]
    # The new window: g_t = the previous goal, s_t = the state given on the step of the change.
    for _ in range(period - 1):
        sim.step()
    _, changed = sim.step()
    assert changed.tolist() == [True, True, True]
    second = only(sim.take())
    assert torch.equal(second.goals, g0)
    assert torch.equal(second.states, s_change)
    assert torch.equal(second.next_goals, g_t)
    assert second.crashed.tolist() == [False, False, False]


def test_timeout_before_t_is_censored() -> None:
    sim = Sim(e=3, t=3)
    g0 = sim.reset([0, 1, 2])
    r1 = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.25, 0.75]])
    r2 = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.75, 0.25]])
    sim.step(reward=r1)
    goals, changed = sim.step(timed_out=[2], reward=r2)
    batch = only(sim.take())
    assert batch.crashed.tolist() == [False]
    assert batch.censored.tolist() == [True]
    assert batch.labelled.tolist() == [False]
    assert batch.goal_reward.tolist() == [[0.5, 0.5]]
    assert torch.equal(batch.next_goals, g0[[2]])
    assert changed.tolist() == [False, False, False]
    assert torch.equal(goals, g0)
    with pytest.raises(ValueError, match="reset"):
        sim.step()


def test_timeout_exactly_on_t_is_survived_without_new_goal() -> None:
    sim = Sim(e=3, t=3)
    g0 = sim.reset([0, 1, 2])
    sim.step()
    sim.step()
    goals, changed = sim.step(timed_out=[0])
    batch = only(sim.take())
    assert len(batch) == 3
    assert batch.crashed.tolist() == [False, False, False]
    assert batch.censored.tolist() == [False, False, False]
    assert batch.labels.tolist() == [0.0, 0.0, 0.0]
    assert changed.tolist() == [False, True, True]
    assert torch.equal(goals[0], g0[0])
    with pytest.raises(ValueError, match=r"envs \[0\]"):
        sim.step()


def test_crash_on_the_step_the_window_ends_counts_as_crash() -> None:
    sim = Sim(e=3, t=3)
    g0 = sim.reset([0, 1, 2])
    sim.step()
    sim.step()
    goals, changed = sim.step(crashed=[1])
    batch = only(sim.take())
    assert batch.crashed.tolist() == [False, True, False]
    assert batch.censored.tolist() == [False, False, False]
    assert changed.tolist() == [True, False, True]
    assert torch.equal(goals[1], g0[1])


@pytest.mark.parametrize("k", [1, 2, 3])
def test_crash_and_timeout_on_the_same_step_is_a_crash(k: int) -> None:
    sim = Sim(e=2, t=3)
    sim.reset([0, 1])
    for _ in range(k - 1):
        sim.step()
    _, changed = sim.step(crashed=[0], timed_out=[0])
    batch = only(sim.take())
    rows = batch.select(torch.tensor([0]))
    assert rows.crashed.tolist() == [True]
    assert rows.censored.tolist() == [False]
    assert not bool(changed[0])
    # Env 1 closes only when its window is full.
    assert len(batch) == (2 if k == 3 else 1)


def test_reset_of_an_open_window_closes_it_as_censored() -> None:
    sim = Sim(e=3, t=3)
    g0 = sim.reset([0, 1, 2])
    r1 = torch.tensor([[1.0, 2.0], [5.0, 5.0], [3.0, 0.0]])
    r2 = torch.tensor([[3.0, 4.0], [5.0, 5.0], [0.0, 3.0]])
    sim.step(reward=r1)
    sim.step(reward=r2)
    g_new = sim.reset([2, 0])
    batch = only(sim.take())
    assert batch.censored.tolist() == [True, True]
    assert batch.crashed.tolist() == [False, False]
    # Rows follow the order of env_ids; reward means over the two elapsed steps.
    assert torch.equal(batch.next_goals, g0[[2, 0]])
    assert torch.equal(batch.states, states_at(0, 3)[[2, 0]] + 0.5)
    assert batch.goal_reward.tolist() == [[1.5, 1.5], [2.0, 3.0]]
    assert torch.equal(batch.goals, CENTRE.expand(2, 2))
    assert sim.d.window_steps.tolist() == [0, 2, 0]
    assert torch.equal(sim.d.goals[[2, 0]], g_new)
    # A reset with no step in between closes a zero-step window, reward 0.
    sim.reset([0])
    zero = only(sim.take())
    assert zero.censored.tolist() == [True]
    assert zero.goal_reward.tolist() == [[0.0, 0.0]]
    assert torch.equal(zero.goals, CENTRE.unsqueeze(0))


# ---------------------------------------------------------------------- long runs
def test_goal_changes_every_t_steps_over_a_long_run() -> None:
    period = 3
    sim = Sim(e=2, t=period)
    goals = sim.reset([0, 1])
    history = [goals]
    changed_at = []
    for k in range(1, 3 * period + 2):
        goals, changed = sim.step()
        if bool(changed.any()):
            assert changed.tolist() == [True, True]
            changed_at.append(k)
            assert not torch.equal(goals, history[-1])
            history.append(goals)
        else:
            assert torch.equal(goals, history[-1])
    assert changed_at == [3, 6, 9]
    batches = sim.take()
    assert [len(b) for b in batches] == [2, 2, 2]
    for i, b in enumerate(batches):
        prev = CENTRE.expand(2, 2) if i == 0 else history[i - 1]
        assert torch.equal(b.goals, prev)
        assert torch.equal(b.next_goals, history[i])
        assert torch.equal(b.states, states_at(3 * i, 2) + (0.5 if i == 0 else 0.0))
    assert sim.d.window_steps.tolist() == [1, 1]
    stats = sim.d.update()
    assert stats["director/goal_changes"] == 8.0
    assert stats["director/closed"] == 6.0


def test_per_env_timers_after_a_staggered_reset() -> None:
    sim = Sim(e=2, t=3)
    sim.reset([0, 1])
    pattern = []
    _, changed = sim.step(crashed=[1])
    pattern.append(changed.tolist())
    sim.reset([1])
    for _ in range(6):
        _, changed = sim.step()
        pattern.append(changed.tolist())
    assert pattern == [[False, False], [False, False], [True, False], [False, True],
                       [False, False], [True, False], [False, True]]


def test_resample_every_step_when_t_is_1() -> None:
    sim = Sim(e=2, t=1)
    before, pursued = CENTRE.expand(2, 2), sim.reset([0, 1])
    for _ in range(3):
        goals, changed = sim.step()
        assert changed.tolist() == [True, True]
        batch = only(sim.take())
        assert torch.equal(batch.goals, before)
        assert torch.equal(batch.next_goals, pursued)
        assert batch.crashed.tolist() == [False, False]
        before, pursued = pursued, goals


# ---------------------------------------------------------------------- statistics
def test_update_statistics_hand_computed() -> None:
    sim = Sim(e=4, t=3)
    sim.reset([0, 1, 2, 3])
    r1 = torch.tensor([[3.0, 6.0], [2.0, 4.0], [3.0, 0.0], [6.0, 3.0]])
    r2 = torch.tensor([[9.0, 9.0], [4.0, 0.0], [0.0, 3.0], [0.0, 3.0]])
    r3 = torch.tensor([[9.0, 9.0], [9.0, 9.0], [6.0, 6.0], [3.0, 0.0]])
    sim.step(crashed=[0], reward=r1)      # env 0 crashed: window mean (3, 6)
    sim.reset([0])
    sim.step(timed_out=[1], reward=r2)    # env 1 censored: mean (3, 2)
    sim.reset([1])
    sim.step(reward=r3)                   # envs 2, 3 survive T: means (3, 3), (3, 2)
    observed = sim.take()
    assert [len(b) for b in observed] == [1, 1, 2]
    stats = sim.d.update()
    assert stats["director/closed"] == 4.0
    assert stats["director/crash_fraction"] == pytest.approx(1 / 3)
    assert stats["director/censored"] == 1.0
    assert stats["director/goal_changes"] == 8.0  # 4 + 1 + 1 resets, 2 renewals
    assert stats["director/goal_reward/a"] == pytest.approx(3.0)
    assert stats["director/goal_reward/b"] == pytest.approx(13 / 4)
    assert "director/mean_chosen_score" not in stats
    assert stats["sampler/observed"] == 4.0
    assert stats["sampler/crash_fraction"] == pytest.approx(1 / 3)
    assert stats["sampler/warm"] == 1.0
    # Statistics restart after each update.
    again = sim.d.update()
    assert again["director/closed"] == 0.0
    assert again["director/crash_fraction"] == 0.0
    assert again["director/goal_changes"] == 0.0
    assert not any(k.startswith("director/goal_reward/") for k in again)
    assert again["sampler/observed"] == 0.0


class _Scripted(GoalSampler):
    """Hands out the rows of ``goals`` in turn, one per goal drawn."""

    name = "scripted"

    def __init__(self, goals: list[list[float]]) -> None:
        super().__init__(SPACE, S)
        self.queue = torch.tensor(goals)

    def _sample(self, states: Tensor, goals: Tensor) -> tuple[Tensor, None]:
        out, self.queue = self.queue[:states.shape[0]], self.queue[states.shape[0]:]
        return out, None


def test_goal_size_and_jump_hand_computed() -> None:
    # In the unit box, group a is v itself and group b is (h - 2) / 2.
    # Resets: (0.5, 0.5) and (-1, -1); renewals after T: (0, 1) and (0, 0.5).
    sampler = _Scripted([[0.5, 3.0], [-1.0, 0.0], [0.0, 4.0], [0.0, 3.0]])
    sim = Sim(e=2, t=3, sampler_obj=sampler)
    sim.reset([0, 1])
    for _ in range(3):
        sim.step()
    stats = sim.d.update()
    assert stats["director/goal_changes"] == 4.0
    assert stats["director/goal_size/a"] == pytest.approx((0.5 + 1 + 0 + 0) / 4)
    assert stats["director/goal_size/b"] == pytest.approx((0.5 + 1 + 1 + 0.5) / 4)
    # Jumps count renewals only (a reset's previous goal is the initial goal, not a choice).
    assert stats["director/goal_jump/a"] == pytest.approx((0.5 + 1) / 2)
    assert stats["director/goal_jump/b"] == pytest.approx((0.5 + 1.5) / 2)
    again = sim.d.update()
    assert not any(k.startswith(("director/goal_size/", "director/goal_jump/")) for k in again)


def test_goal_size_and_jump_of_uniform_goals() -> None:
    # Uniform goals in [-1, 1]: E|g| = 1/2 and E|g' - g| = 2/3 per dimension, so per group too.
    space = GoalSpace.symmetric(3, groups={"base": [0, 1], "arm": [2]})
    sampler = make_sampler("uniform", space, S, seed=3)
    d = Director(sampler, 2000, 1)
    d.reset(list(range(2000)), torch.zeros(2000, S))
    none = torch.zeros(2000, dtype=torch.bool)
    for _ in range(5):
        d.step(torch.zeros(2000, S), none, none, torch.zeros(2000, 2))
    stats = d.update()
    for group in ("base", "arm"):
        assert stats[f"director/goal_size/{group}"] == pytest.approx(0.5, abs=0.01)
        assert stats[f"director/goal_jump/{group}"] == pytest.approx(2 / 3, abs=0.01)
    assert {f"director/goal_{s}/{g}" for s in ("size", "jump") for g in ("base", "arm")} <= set(
        d.statistic_names())


def test_crash_fraction_ignores_censored_windows() -> None:
    sim = Sim(e=4, t=5)
    sim.reset([0, 1, 2, 3])
    sim.step(crashed=[0, 1], timed_out=[2, 3])
    stats = sim.d.update()
    assert stats["director/closed"] == 4.0
    assert stats["director/censored"] == 2.0
    assert stats["director/crash_fraction"] == 1.0


def test_mean_chosen_score_for_a_warm_learned_sampler() -> None:
    sampler = warm_deimos()
    sim = Sim(e=4, t=3, sampler_obj=sampler)
    states = torch.randn(4, S, generator=torch.Generator().manual_seed(5))
    goals = sim.d.reset([0, 1, 2, 3], states)
    with torch.no_grad():
        chosen = sampler.scores(states, CENTRE.expand(4, 2), goals.unsqueeze(1))[:, 0]
    stats = sim.d.update()
    assert stats["director/mean_chosen_score"] == pytest.approx(float(chosen.mean()), rel=1e-5)
    assert 0.0 <= stats["director/mean_chosen_score"] <= 1.0
    assert stats["sampler/warm"] == 1.0
    assert stats["director/goal_changes"] == 4.0


def test_no_mean_chosen_score_while_cold() -> None:
    sim = Sim(e=2, t=3, sampler="deimos", **LEARNED_HP)
    sim.reset([0, 1])
    stats = sim.d.update()
    assert "director/mean_chosen_score" not in stats
    assert stats["sampler/warm"] == 0.0


# ---------------------------------------------------------------------- persistence
def _scripted(sim: Sim) -> list[tuple[Tensor, Tensor]]:
    """The same continuation for any director: survive, crash, reset, update, time-out."""
    out = [sim.step(reward=torch.full((3, 2), 0.5))]
    out.append(sim.step(crashed=[2], reward=torch.full((3, 2), 0.25)))
    g = sim.reset([2], torch.full((1, S), 3.0))
    out.append((g, torch.ones(1, dtype=torch.bool)))
    sim.d.update()
    for _ in range(3):
        out.append(sim.step())
    out.append(sim.step(timed_out=[0]))
    return out


def _mid_episode(sampler: str, **hp: object) -> Sim:
    sim = Sim(e=3, t=3, sampler=sampler, seed=4, **hp)
    if sampler != "uniform":
        sim.sampler.observe(warm_data(96, seed=3))
        sim.d.update()
    sim.reset([0, 1, 2])
    sim.step(crashed=[1])
    sim.reset([1])
    sim.step()
    return sim


def _through_bytes(state: dict[str, object]) -> dict[str, object]:
    buf = io.BytesIO()
    torch.save(state, buf)
    buf.seek(0)
    return torch.load(buf, weights_only=False)


@pytest.mark.parametrize(
    ("sampler", "serialise"),
    [("uniform", False), ("uniform", True), ("deimos", True)],
)
def test_director_state_dict_round_trip_mid_episode(sampler: str, serialise: bool) -> None:
    hp = LEARNED_HP if sampler != "uniform" else {}
    a = _mid_episode(sampler, **hp)
    a.take()
    state = a.d.state_dict()
    if serialise:
        state = _through_bytes(state)
    b = Sim(e=3, t=3, sampler=sampler, seed=4, **hp)
    b.d.load_state_dict(state)
    b.t = a.t
    assert torch.equal(b.d.goals, a.d.goals)
    assert b.d.window_steps.tolist() == a.d.window_steps.tolist() == [2, 1, 2]
    outs_a, outs_b = _scripted(a), _scripted(b)
    for (ga, ca), (gb, cb) in zip(outs_a, outs_b, strict=True):
        assert torch.equal(ga, gb)
        assert torch.equal(ca, cb)
    batches_a, batches_b = a.take(), b.take()
    assert len(batches_a) >= 3
    assert_batches_equal(batches_a, batches_b)
    assert a.d.update() == b.d.update()


def test_fresh_director_without_load_differs() -> None:
    # Guards the round-trip test: the loaded state, not the constructor, makes them agree.
    a = _mid_episode("uniform")
    b = Sim(e=3, t=3, seed=4)
    b.reset([0, 1, 2])
    assert not torch.equal(a.d.goals, b.d.goals)


def test_director_state_dict_is_a_snapshot() -> None:
    sim = _mid_episode("uniform")
    state = sim.d.state_dict()
    goals, steps = state["goals"].clone(), state["win_steps"].clone()
    sim.step()
    sim.step()
    assert torch.equal(state["goals"], goals)
    assert torch.equal(state["win_steps"], steps)


def test_director_load_rejects_other_shapes() -> None:
    state = Sim(e=3, t=3).d.state_dict()
    with pytest.raises(ValueError, match="num_envs=3"):
        Sim(e=4, t=3).d.load_state_dict(state)
    with pytest.raises(ValueError, match="goal_period_steps=3"):
        Sim(e=3, t=2).d.load_state_dict(state)


def test_director_loads_state_saved_before_the_goal_size_statistics() -> None:
    # Checkpoints from before the goal size/jump statistics (e.g. the study's 813c5b8) lack them.
    a = _mid_episode("uniform")
    state = a.d.state_dict()
    for key in ("size_sum", "sized", "jump_sum", "renewals"):
        del state["stats"][key]
    b = Sim(e=3, t=3, seed=4)
    b.d.load_state_dict(state)
    drawn = []
    for _ in range(3):
        goals, changed = b.step()
        drawn.append(goals[changed])
    drawn = torch.cat(drawn)
    stats = b.d.update()
    assert 0 < drawn.shape[0] < stats["director/goal_changes"]  # the old counts came back
    # The sizes cover only the goals drawn since the load (group a is v itself in the unit box),
    # not the old goal changes, whose sizes the state lacks.
    assert stats["director/goal_size/a"] == pytest.approx(float(drawn[:, 0].abs().mean()))


def test_director_loads_state_saved_under_the_old_period_name() -> None:
    # Checkpoints written before the goal period got one name store it as "resample_steps".
    a = _mid_episode("uniform")
    state = a.d.state_dict()
    state["resample_steps"] = state.pop("goal_period_steps")
    b = Sim(e=3, t=3, seed=4)
    b.d.load_state_dict(state)
    assert torch.equal(b.d.goals, a.d.goals)
    with pytest.raises(ValueError, match="goal_period_steps=3"):
        Sim(e=3, t=2).d.load_state_dict(state)


def test_step_with_active_leaves_the_other_envs_as_they_are() -> None:
    # Env 1 crashes at step 1 and is reset one step later (a next-step autoreset): the step in
    # between is not its step, so nothing of it may be read or counted.
    sim = Sim(e=3, t=3)
    sim.reset([0, 1, 2])
    sim.step(crashed=[1], reward=torch.ones(3, 2))
    assert only(sim.take()).crashed.tolist() == [True]
    garbage = states_at(2, 3)
    garbage[1] = float("nan")  # rows of inactive envs are not read
    reward = torch.full((3, 2), 0.5)
    reward[1] = float("inf")
    active = torch.tensor([True, False, True])
    _, changed = sim.d.step(garbage, flags(3, [1]), flags(3, [1]), reward, active=active)
    assert changed.tolist() == [False, False, False] and not sim.take()
    assert sim.d.window_steps.tolist() == [2, 1, 2]  # env 1's count is its closed window's
    sim.reset([1])
    assert sim.d.window_steps.tolist() == [2, 0, 2]
    _, changed = sim.d.step(states_at(3, 3), flags(3, []), flags(3, []),
                           torch.full((3, 2), 0.5))
    assert changed.tolist() == [True, False, True]  # envs 0 and 2 end their T = 3 window
    closed = only(sim.take())
    assert closed.crashed.tolist() == [False, False]
    # (1 + 0.5 + 0.5) / 3 steps: env 1's inf on the inactive step never reached a window
    torch.testing.assert_close(closed.goal_reward, torch.full((2, 2), 2.0 / 3))


def test_step_with_every_env_active_is_a_plain_step() -> None:
    a, b = Sim(e=3, t=2, seed=5), Sim(e=3, t=2, seed=5)
    a.reset([0, 1, 2])
    b.reset([0, 1, 2])
    for t in range(1, 6):
        crashed = [t % 3]
        reward = torch.rand(3, 2, generator=torch.Generator().manual_seed(t))
        out_a = a.d.step(states_at(t, 3), flags(3, crashed), flags(3, []), reward)
        out_b = b.d.step(states_at(t, 3), flags(3, crashed), flags(3, []), reward,
                         active=torch.ones(3, dtype=torch.bool))
        assert torch.equal(out_a[0], out_b[0]) and torch.equal(out_a[1], out_b[1])
        a.reset(crashed)
        b.reset(crashed)
    assert_batches_equal(a.take(), b.take())


def test_step_checks_the_active_rows_only_and_names_them() -> None:
    sim = Sim(e=3, t=3)
    sim.reset([0, 1, 2])
    bad = states_at(1, 3)
    bad[2, 0] = float("nan")
    with pytest.raises(ValueError, match=r"NaN/inf for env ids \[2\]"):
        sim.d.step(bad, flags(3, []), flags(3, []), torch.zeros(3, 2),
                   active=torch.tensor([True, False, True]))
    with pytest.raises(ValueError, match="active"):
        sim.d.step(states_at(1, 3), flags(3, []), flags(3, []), torch.zeros(3, 2),
                   active=torch.ones(2, dtype=torch.bool))
