"""Behaviour of the goal samplers in synthetic worlds where the crash probability is known.

The crash world: states ``s ~ U(0, 1)^3`` (``s[0]`` is a "roughness"), goals in ``[-1, 1]^3`` and

    p_crash(s, g') = sigmoid(8 * (|g'_0| + 0.5 * s_0 - 1))

so a goal is dangerous when its first component is large in magnitude, more so on rough ground.
Labels are Bernoulli(p) from a seeded generator; samplers see them only through ``observe``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
import torch
from scipy import stats
from torch import Tensor

import deimos.goals.samplers.learned as learned_module
from deimos import GoalSpace, Interactions, make_sampler, roc_auc
from deimos.goals.samplers.base import GoalSampler

S = 3
SPACE = GoalSpace.symmetric(3)
N_CAND = 64
# Small networks and budgets keep the module fast; measured on this config (seed 0, data seed 100).
FEAR_HP = dict(hidden_dims=(32, 32), num_candidates=N_CAND, epochs=10, learning_rate=3e-3,
               minibatch_size=256, buffer_size=4096, min_samples=128)
UPDATES, PER_UPDATE = 5, 1024


@pytest.fixture(scope="module", autouse=True)
def _one_thread() -> Iterator[None]:
    # Tiny matmuls are much faster single-threaded, especially when other jobs share the CPU.
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


# ---------------------------------------------------------------------------- the crash world
def p_crash(states: Tensor, next_goals: Tensor) -> Tensor:
    """True crash probability; ``states (..., S)``, ``next_goals (..., G)`` -> ``(...)``."""
    return torch.sigmoid(8.0 * (next_goals[..., 0].abs() + 0.5 * states[..., 0] - 1.0))


def make_batch(gen: torch.Generator, n: int, *,
               p_fn: Callable[[Tensor, Tensor], Tensor] = p_crash,
               next_goal_fn: Callable[[Tensor], Tensor] | None = None,
               space: GoalSpace = SPACE, state_dim: int = S,
               goal_reward: Tensor | None = None) -> Interactions:
    states = torch.rand(n, state_dim, generator=gen)
    goals = space.sample_uniform(n, generator=gen)
    next_goals = space.sample_uniform(n, generator=gen)
    if next_goal_fn is not None:
        next_goals = next_goal_fn(next_goals)
    crashed = torch.rand(n, generator=gen) < p_fn(states, next_goals)
    reward = torch.zeros(n, space.n_groups) if goal_reward is None else goal_reward
    return Interactions(states, goals, next_goals, crashed, torch.zeros(n, dtype=torch.bool),
                        reward)


def labelled_batch(states: Tensor, crashed: Tensor, gen: torch.Generator,
                   censored: Tensor | None = None) -> Interactions:
    n = states.shape[0]
    return Interactions(states, SPACE.sample_uniform(n, generator=gen),
                        SPACE.sample_uniform(n, generator=gen), crashed,
                        torch.zeros(n, dtype=torch.bool) if censored is None else censored,
                        torch.zeros(n, 1))


def train(name: str, *, seed: int = 0, data_seed: int = 100, **hp: object) -> GoalSampler:
    smp = make_sampler(name, SPACE, S, seed=seed, **{**FEAR_HP, **hp})
    gen = torch.Generator().manual_seed(data_seed)
    for _ in range(UPDATES):
        smp.observe(make_batch(gen, PER_UPDATE))  # fresh data every iteration
        smp.update()
    return smp


def as_variant(trained: GoalSampler, name: str, **hp: object) -> GoalSampler:
    """A ``name`` sampler holding exactly ``trained``'s fear network, normaliser and RNG state.

    The variants share the fear network and its training; only the choice rule differs
    (``test_variants_trained_alike_score_alike`` checks that).
    """
    other = make_sampler(name, SPACE, S, seed=trained.seed, **{**FEAR_HP, **hp})
    state = dict(trained.state_dict())
    state["name"] = name
    other.load_state_dict(state)
    return other


def spy_choose(monkeypatch: pytest.MonkeyPatch, smp: GoalSampler) -> list[tuple[Tensor, Tensor]]:
    """Record ``(scores (B, N), chosen index (B,))`` of every ``_choose`` call of ``smp``."""
    calls: list[tuple[Tensor, Tensor]] = []
    original = smp._choose

    def wrapper(scores: Tensor) -> Tensor:
        idx = original(scores)
        calls.append((scores.clone(), idx.clone()))
        return idx

    monkeypatch.setattr(smp, "_choose", wrapper)
    return calls


def probe(gen: torch.Generator, b: int, s0: float | None = None) -> tuple[Tensor, Tensor]:
    states = torch.rand(b, S, generator=gen)
    if s0 is not None:
        states[:, 0] = s0
    return states, SPACE.sample_uniform(b, generator=gen)


@pytest.fixture(scope="module")
def canonical() -> GoalSampler:
    return train("deimos-canonical")


# ---------------------------------------------------------------------------- fear learning
def test_fear_network_ranks_true_crash_region(canonical: GoalSampler) -> None:
    gen = torch.Generator().manual_seed(1)
    b, n = 256, N_CAND
    states, goals = probe(gen, b)
    cand = SPACE.sample_uniform((b, n), generator=gen)
    fear = canonical.scores(states, goals, cand)
    assert fear.shape == (b, n)
    assert bool(((fear >= 0) & (fear <= 1)).all())
    p = p_crash(states[:, None, :].expand(b, n, S), cand)
    # Measured 0.994 on these held-out candidates (other seeds: 0.995-0.998).
    assert roc_auc(fear.flatten(), (p > 0.5).flatten()) >= 0.95
    # Against Bernoulli outcomes the learned fear is nearly as good as the true p itself
    # (measured 0.909 vs oracle 0.913).
    outcome = torch.rand(p.numel(), generator=gen) < p.flatten()
    assert roc_auc(fear.flatten(), outcome) >= roc_auc(p.flatten(), outcome) - 0.03


def test_fear_grows_with_roughness(canonical: GoalSampler) -> None:
    # p_crash is strictly increasing in s_0 for every goal; so should the learned fear be.
    gen = torch.Generator().manual_seed(2)
    b = 512
    states, goals = probe(gen, b)
    cand = SPACE.sample_uniform((b, 1), generator=gen)
    rough, smooth = states.clone(), states.clone()
    rough[:, 0], smooth[:, 0] = 1.0, 0.0
    f_rough = canonical.scores(rough, goals, cand)
    f_smooth = canonical.scores(smooth, goals, cand)
    assert float((f_rough > f_smooth).float().mean()) >= 0.9  # measured 1.0


def test_update_reports_training_statistics(canonical: GoalSampler) -> None:
    gen = torch.Generator().manual_seed(3)
    canonical_copy = as_variant(canonical, "deimos-canonical")
    batch = make_batch(gen, 300)
    canonical_copy.observe(batch)
    st = canonical_copy.update()
    assert st["observed"] == 300.0
    assert st["new_labelled"] == 300.0
    assert st["crash_fraction"] == pytest.approx(float(batch.crashed.float().mean()))
    assert st["buffer"] == 4096.0  # the FIFO is full and stays at its capacity
    assert st["trained"] == 1.0 and st["warm"] == 1.0
    assert 0.85 <= st["buffer_auc"] <= 1.0  # measured 0.921


def test_variants_trained_alike_score_alike() -> None:
    # Same seed and same data: the three DEIMOS variants learn the same fear network.
    hp = dict(FEAR_HP, hidden_dims=(16,), epochs=2)
    samplers = []
    for name in ("deimos-canonical", "deimos", "deimos-min-threshold"):
        smp = make_sampler(name, SPACE, S, seed=5, **hp)
        gen = torch.Generator().manual_seed(9)
        smp.observe(make_batch(gen, 512))
        assert smp.update()["warm"] == 1.0
        samplers.append(smp)
    gen = torch.Generator().manual_seed(10)
    states, goals = probe(gen, 32)
    cand = SPACE.sample_uniform((32, 8), generator=gen)
    ref = samplers[0].scores(states, goals, cand)
    for smp in samplers[1:]:
        torch.testing.assert_close(smp.scores(states, goals, cand), ref, rtol=0, atol=0)


# ---------------------------------------------------------------------------- deimos-canonical
def test_canonical_picks_most_dangerous_goals(canonical: GoalSampler,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    smp = as_variant(canonical, "deimos-canonical")
    calls = spy_choose(monkeypatch, smp)
    gen = torch.Generator().manual_seed(4)
    b = 512
    states, goals = probe(gen, b)
    chosen, score = smp.sample_with_scores(states, goals)
    assert score is not None and chosen.shape == (b, 3)
    # It is the argmax of the fear it computed, and the score it reports is that fear.
    (fear, idx), = calls
    assert fear.shape == (b, N_CAND)
    torch.testing.assert_close(idx, fear.argmax(dim=1))
    torch.testing.assert_close(score, fear.max(dim=1).values)
    torch.testing.assert_close(smp.scores(states, goals, chosen[:, None])[:, 0], score,
                               rtol=0, atol=1e-5)
    # Its goals are among the most dangerous: above the 90th percentile of true p over uniform
    # candidates of the same env (measured 0.977 of the envs).
    ref = SPACE.sample_uniform((b, 1000), generator=gen)
    q90 = torch.quantile(p_crash(states[:, None].expand(b, 1000, S), ref), 0.9, dim=1)
    assert float((p_crash(states, chosen) >= q90).float().mean()) >= 0.9
    assert float(chosen[:, 0].abs().mean()) >= 0.9  # measured 0.97


# ---------------------------------------------------------------------------- deimos (threshold)
def test_threshold_picks_feared_but_diverse_goals(canonical: GoalSampler,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    thr = as_variant(canonical, "deimos", threshold=0.5)
    can = as_variant(canonical, "deimos-canonical")
    calls = spy_choose(monkeypatch, thr)
    gen = torch.Generator().manual_seed(5)
    b = 2000
    states, goals = probe(gen, b, s0=1.0)  # rough ground: about half the candidates are feared
    chosen, score = thr.sample_with_scores(states, goals)
    chosen_can, _ = can.sample_with_scores(states, goals)
    (fear, idx), = calls
    passed = fear >= 0.5
    assert bool(passed.any(dim=1).all())
    assert score is not None and bool((score >= 0.5).all())  # measured min 0.500
    assert bool(passed[torch.arange(b), idx].all())
    torch.testing.assert_close(score, fear[torch.arange(b), idx])
    # Truly dangerous (true p > 0.5 for measured 98.1 %) but not only the extreme ones.
    p = p_crash(states, chosen)
    assert float((p > 0.5).float().mean()) >= 0.9
    assert float(p.mean()) < float(p_crash(states, chosen_can).mean())
    # Spread of |g'_0|: measured 0.143 (threshold) vs 0.025 (canonical).
    assert float(chosen[:, 0].abs().std()) >= 3 * float(chosen_can[:, 0].abs().std())
    # Danger does not depend on g'_1, g'_2: they stay spread like U(-1, 1) (std 0.577).
    for d in (1, 2):
        assert float(chosen[:, d].std()) >= 0.5


def test_threshold_choice_is_uniform_among_passing(canonical: GoalSampler) -> None:
    thr = as_variant(canonical, "deimos", threshold=0.5)
    gen = torch.Generator().manual_seed(6)
    states, goals = probe(gen, 1, s0=1.0)
    cand = SPACE.sample_uniform((1, N_CAND), generator=gen)
    fear = thr.scores(states, goals, cand)
    passing = (fear[0] >= 0.5).nonzero().flatten()
    assert 5 <= passing.numel() < N_CAND
    draws = 20000
    idx = thr._choose(fear.expand(draws, N_CAND))
    assert bool(torch.isin(idx, passing).all())
    counts = torch.bincount(idx, minlength=N_CAND)[passing]
    assert int(counts.min()) > 0
    assert stats.chisquare(counts.numpy()).pvalue > 1e-3


def test_threshold_argmax_fallback_equals_canonical(canonical: GoalSampler) -> None:
    # Nothing reaches fear 1.0, so every env falls back to the argmax; with the same network and
    # RNG state the candidates are the same, hence exactly canonical's goals and scores.
    gen = torch.Generator().manual_seed(7)
    states, goals = probe(gen, 300)
    can = as_variant(canonical, "deimos-canonical")
    fb = as_variant(canonical, "deimos", threshold=1.0, fallback="argmax")
    g_can, s_can = can.sample_with_scores(states, goals)
    g_fb, s_fb = fb.sample_with_scores(states, goals)
    assert s_can is not None and s_fb is not None
    assert float(s_can.max()) < 1.0
    torch.testing.assert_close(g_fb, g_can, rtol=0, atol=0)
    torch.testing.assert_close(s_fb, s_can, rtol=0, atol=0)


@pytest.mark.parametrize(("threshold", "fallback"), [(1.0, "uniform"), (0.0, "argmax")])
def test_threshold_without_selectivity_is_uniform(canonical: GoalSampler, threshold: float,
                                                  fallback: str) -> None:
    # threshold 1.0: nothing passes -> uniform fallback; threshold 0.0: everything passes.
    smp = as_variant(canonical, "deimos", threshold=threshold, fallback=fallback)
    gen = torch.Generator().manual_seed(8)
    b = 4000
    states, goals = probe(gen, b, s0=1.0)
    chosen, score = smp.sample_with_scores(states, goals)
    assert score is not None
    for d in range(3):
        assert stats.kstest(((chosen[:, d] + 1) / 2).numpy(), "uniform").pvalue > 1e-3
    # Mean true p of uniform goals at s_0 = 1 is E[sigmoid(8(|u| - 0.5))] = 0.5 by symmetry.
    assert float(p_crash(states, chosen).mean()) == pytest.approx(0.5, abs=0.03)


# ---------------------------------------------------------------------------- min-threshold
def test_min_threshold_on_learned_fear(canonical: GoalSampler,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    # Smooth ground (s_0 = 0): raw fear rarely reaches 0.5, so ``deimos`` mostly falls back to
    # uniform goals, while the min-shifted rule still picks the relatively feared ones.
    mt = as_variant(canonical, "deimos-min-threshold", threshold=0.3)
    thr = as_variant(canonical, "deimos", threshold=0.5)
    mt_calls = spy_choose(monkeypatch, mt)
    gen = torch.Generator().manual_seed(9)
    b = 2000
    states, goals = probe(gen, b, s0=0.0)
    g_mt, s_mt = mt.sample_with_scores(states, goals)
    g_thr, _ = thr.sample_with_scores(states, goals)
    (fear, idx), = mt_calls
    rows = torch.arange(b)
    shifted = fear - fear.min(dim=1, keepdim=True).values
    ok = (shifted >= 0.3).any(dim=1)
    assert float(ok.float().mean()) >= 0.9
    assert bool((shifted[rows, idx][ok] >= 0.3).all())
    assert s_mt is not None
    torch.testing.assert_close(s_mt, fear[rows, idx])
    # Some picks are below the raw 0.5 threshold: the rule is relative, not absolute.
    assert bool((fear[rows, idx] < 0.5).any())
    # Measured mean |g'_0| 0.933 (min-threshold) vs 0.831 (threshold, uniform fallback where
    # nothing passes; 0.5 for purely uniform goals).
    assert float(g_mt[:, 0].abs().mean()) >= 0.9
    assert float(g_mt[:, 0].abs().mean()) >= float(g_thr[:, 0].abs().mean()) + 0.05


# ---------------------------------------------------------------------------- _choose by hand
def _fear_sampler(name: str, **hp: object) -> GoalSampler:
    return make_sampler(name, SPACE, S, seed=3, hidden_dims=(4,), **hp)


def test_choose_threshold_hand_made_scores() -> None:
    smp = _fear_sampler("deimos", threshold=0.5)
    scores = torch.tensor([[0.1, 0.6, 0.2, 0.9]]).expand(4000, 4)
    idx = smp._choose(scores)
    counts = torch.bincount(idx, minlength=4).tolist()
    assert counts[0] == 0 and counts[2] == 0
    assert counts[1] + counts[3] == 4000
    assert stats.binomtest(counts[1], 4000, 0.5).pvalue > 1e-3


def test_choose_threshold_is_inclusive() -> None:
    smp = _fear_sampler("deimos", threshold=0.5)
    idx = smp._choose(torch.tensor([[0.5, 0.25, 0.125]]).expand(500, 3))
    assert idx.tolist() == [0] * 500


def test_choose_fallback_uniform_and_argmax_per_row() -> None:
    rows = torch.tensor([[0.1, 0.6, 0.2, 0.9],    # no candidate reaches 0.95
                         [0.1, 0.96, 0.2, 0.97]])  # candidates 1 and 3 pass
    scores = rows.repeat(4000, 1)
    uni = _fear_sampler("deimos", threshold=0.95, fallback="uniform")._choose(scores)
    arg = _fear_sampler("deimos", threshold=0.95, fallback="argmax")._choose(scores)
    none_pass, some_pass = uni[0::2], uni[1::2]
    counts = torch.bincount(none_pass, minlength=4)
    assert stats.chisquare(counts.numpy()).pvalue > 1e-3  # all four, uniformly
    assert set(some_pass.tolist()) == {1, 3}
    assert arg[0::2].tolist() == [3] * 4000
    assert set(arg[1::2].tolist()) == {1, 3}


def test_choose_min_threshold_hand_made_scores() -> None:
    scores = torch.tensor([[0.60, 0.62, 0.95]]).expand(3000, 3)
    # Shifted by the minimum: [0, 0.02, 0.35]; only 0.35 >= 0.3.
    mt = _fear_sampler("deimos-min-threshold", threshold=0.3)
    assert mt._choose(scores).tolist() == [2] * 3000
    # The plain threshold rule sees all three above 0.3 and picks each about a third of the time.
    counts = torch.bincount(_fear_sampler("deimos", threshold=0.3)._choose(scores), minlength=3)
    assert int(counts.min()) > 0
    assert stats.chisquare(counts.numpy()).pvalue > 1e-3


def test_choose_min_threshold_exact_boundary_and_flat_rows() -> None:
    mt = _fear_sampler("deimos-min-threshold", threshold=0.25, fallback="argmax")
    # Dyadic numbers, so the shift is exact: [0, 0.25, 0.5] -> candidates 1 and 2 pass.
    idx = mt._choose(torch.tensor([[0.25, 0.5, 0.75]]).expand(2000, 3))
    assert set(idx.tolist()) == {1, 2}
    # A flat row shifts to all zeros: nothing passes a positive threshold, so the fallback
    # applies (argmax of equal scores is the first index).
    flat = torch.full((200, 4), 0.7)
    assert mt._choose(flat).tolist() == [0] * 200
    uni = _fear_sampler("deimos-min-threshold", threshold=0.25)._choose(flat.repeat(10, 1))
    assert set(uni.tolist()) == {0, 1, 2, 3}


def test_choose_minmax_threshold_hand_made_scores() -> None:
    # Rescaled by each row's minimum and maximum: [0.60, 0.62, 0.70] -> [0, 0.2, 1] and
    # [0.1, 0.3, 0.5] -> [0, 0.5, 1]; at τ = 0.4 only candidate 2 of the first row passes,
    # candidates 1 and 2 of the second. Plain deimos at 0.4 passes all of row 1, none of row 2's
    # first.
    rows = torch.tensor([[0.60, 0.62, 0.70], [0.1, 0.3, 0.5]])
    mm = _fear_sampler("deimos-minmax-threshold", threshold=0.4)
    torch.testing.assert_close(mm._thresholded(rows),
                               torch.tensor([[0.0, 0.2, 1.0], [0.0, 0.5, 1.0]]))
    idx = mm._choose(rows.repeat(2000, 1))
    assert set(idx[0::2].tolist()) == {2}
    assert set(idx[1::2].tolist()) == {1, 2}
    # A flat row has nothing to rank: nothing passes a positive threshold, so the fallback
    # draws uniformly; no NaN from the zero range.
    flat = torch.full((4000, 4), 0.7)
    assert not torch.isnan(mm._thresholded(flat)).any()
    counts = torch.bincount(mm._choose(flat), minlength=4)
    assert stats.chisquare(counts.numpy()).pvalue > 1e-3


def test_choose_canonical_is_argmax() -> None:
    smp = _fear_sampler("deimos-canonical")
    scores = torch.tensor([[0.1, 0.6, 0.2, 0.9], [0.8, 0.1, 0.3, 0.2], [0.0, 0.0, 0.5, 0.4]])
    assert smp._choose(scores).tolist() == [3, 0, 2]


# ---------------------------------------------------------------------------- warm-up
@pytest.mark.parametrize("name", ["deimos", "deimos-canonical", "deimos-min-threshold",
                                  "deimos-minmax-threshold", "rnd"])
def test_learned_samplers_are_uniform_before_warm(name: str) -> None:
    smp = make_sampler(name, SPACE, S, seed=1, hidden_dims=(8,), num_candidates=16)
    gen = torch.Generator().manual_seed(11)
    states, goals = probe(gen, 5000)
    chosen, score = smp.sample_with_scores(states, goals)
    assert score is None
    assert bool(SPACE.contains(chosen).all())
    for d in range(3):
        assert stats.kstest(((chosen[:, d] + 1) / 2).numpy(), "uniform").pvalue > 1e-3


@pytest.mark.parametrize("name", ["deimos", "rnd"])
def test_warm_after_enough_labelled_data(name: str) -> None:
    smp = make_sampler(name, SPACE, S, seed=1, hidden_dims=(8,), num_candidates=16,
                       min_samples=128, epochs=1)
    gen = torch.Generator().manual_seed(12)
    smp.observe(make_batch(gen, 100))
    st = smp.update()
    assert (st["warm"], st["trained"], st["buffer"]) == (0.0, 0.0, 100.0)
    assert "loss" not in st
    states, goals = probe(gen, 10)
    assert smp.sample_with_scores(states, goals)[1] is None
    smp.observe(make_batch(gen, 100))
    st = smp.update()
    assert (st["warm"], st["trained"], st["buffer"]) == (1.0, 1.0, 200.0)
    assert st["loss"] >= 0.0
    chosen, score = smp.sample_with_scores(states, goals)
    assert score is not None and score.shape == (10,)
    assert bool(SPACE.contains(chosen).all())
    # Warm is sticky: an update without new data still reports it.
    assert smp.update()["warm"] == 1.0


@pytest.mark.parametrize("name", ["deimos", "rnd"])
def test_warmup_updates_keep_goals_uniform_while_the_network_trains(name: str) -> None:
    # warmup_updates=3: the network trains from the first update, but goals stay uniform (no
    # score, the generator's plain uniform draw) until the third update is done.
    smp = make_sampler(name, SPACE, S, seed=1, hidden_dims=(8,), num_candidates=16,
                       min_samples=128, epochs=1, warmup_updates=3)
    gen = torch.Generator().manual_seed(12)
    states, goals = probe(gen, 6)
    for k in (1, 2):
        smp.observe(make_batch(gen, 200))
        st = smp.update()
        assert (st["trained"], st["warm"], smp.warm, smp.updates) == (1.0, 0.0, True, k)
        expected = torch.Generator().manual_seed(0)
        expected.set_state(smp.generator.get_state())
        chosen, score = smp.sample_with_scores(states, goals)
        assert score is None
        torch.testing.assert_close(chosen, SPACE.sample_uniform(6, generator=expected))
    copy = make_sampler(name, SPACE, S, seed=1, hidden_dims=(8,), num_candidates=16,
                        min_samples=128, epochs=1, warmup_updates=3)
    copy.load_state_dict(smp.state_dict())
    assert copy.updates == 2 and not copy.choosing
    for sampler in (smp, copy):
        assert sampler.update()["warm"] == 1.0 and sampler.choosing
    chosen, score = smp.sample_with_scores(states, goals)
    assert score is not None and score.shape == (6,)
    torch.testing.assert_close(copy.sample_with_scores(states, goals)[0], chosen)
    with pytest.raises(ValueError, match="warmup_updates=-1 must be an int >= 0"):
        make_sampler(name, SPACE, S, warmup_updates=-1)


def test_fear_needs_both_classes_but_rnd_does_not() -> None:
    gen = torch.Generator().manual_seed(13)
    states = torch.rand(500, S, generator=gen)
    survived = labelled_batch(states, torch.zeros(500, dtype=torch.bool), gen)
    fear = make_sampler("deimos", SPACE, S, hidden_dims=(8,), epochs=1)
    rnd = make_sampler("rnd", SPACE, S, hidden_dims=(8,), epochs=1)
    for smp in (fear, rnd):
        smp.observe(survived)
    st_fear, st_rnd = fear.update(), rnd.update()
    assert (st_fear["warm"], st_fear["trained"], st_fear["buffer"]) == (0.0, 0.0, 500.0)
    assert st_fear["buffer_crash_fraction"] == 0.0
    assert st_rnd["warm"] == 1.0
    probe_states, probe_goals = probe(gen, 4)
    assert fear.sample_with_scores(probe_states, probe_goals)[1] is None
    # Only crashes is one class too.
    crashed_only = make_sampler("deimos", SPACE, S, hidden_dims=(8,), epochs=1)
    crashed_only.observe(labelled_batch(states, torch.ones(500, dtype=torch.bool), gen))
    assert crashed_only.update()["warm"] == 0.0
    # A single crash makes the FIFO trainable.
    crash = torch.zeros(10, dtype=torch.bool)
    crash[3] = True
    fear.observe(labelled_batch(states[:10], crash, gen))
    st = fear.update()
    assert (st["warm"], st["trained"], st["buffer"]) == (1.0, 1.0, 510.0)
    assert st["buffer_crash_fraction"] == pytest.approx(1 / 510)


def test_censored_interactions_are_not_training_data() -> None:
    gen = torch.Generator().manual_seed(14)
    smp = make_sampler("deimos", SPACE, S, hidden_dims=(8,), epochs=1, min_samples=8)
    states = torch.rand(15, S, generator=gen)
    crashed = torch.tensor([True] * 3 + [False] * 12)
    censored = torch.tensor([False] * 10 + [True] * 5)
    smp.observe(labelled_batch(states, crashed, gen, censored))
    st = smp.update()
    assert st["observed"] == 15.0
    assert st["new_labelled"] == 10.0
    assert st["crash_fraction"] == pytest.approx(0.3)  # 3 crashes among 10 labelled
    assert st["buffer"] == 10.0
    assert st["warm"] == 1.0
    # Normaliser statistics come from the labelled states only.
    torch.testing.assert_close(smp.normalizer.mean, states[:10].mean(dim=0))


# ---------------------------------------------------------------------------- rnd
def test_rnd_prefers_unseen_regions() -> None:
    smp = make_sampler("rnd", SPACE, S, seed=0, embedding_dim=16, **FEAR_HP)
    gen = torch.Generator().manual_seed(200)

    def negative_first(g: Tensor) -> Tensor:
        g = g.clone()
        g[:, 0] = -g[:, 0].abs()
        return g

    for _ in range(UPDATES):
        smp.observe(make_batch(gen, PER_UPDATE, next_goal_fn=negative_first,
                               p_fn=lambda s, g: torch.full(g.shape[:-1], 0.3)))
        st = smp.update()
    assert st["warm"] == 1.0 and st["buffer_novelty"] >= 0.0
    b = 256
    states, goals = probe(gen, b)
    cand = SPACE.sample_uniform((b, N_CAND), generator=gen)
    novelty = smp.scores(states, goals, cand)
    assert bool((novelty >= 0).all())
    unseen = cand[..., 0] > 0
    # Measured means 2.2e-4 (unseen) vs 1.0e-4 (seen), AUC 0.782 (3 seeds: 0.78-0.82).
    assert float(novelty[unseen].mean()) >= 1.5 * float(novelty[~unseen].mean())
    assert roc_auc(novelty.flatten(), unseen.flatten()) >= 0.7
    chosen, score = smp.sample_with_scores(states, goals)
    assert score is not None
    assert float((chosen[:, 0] > 0).float().mean()) >= 0.9  # measured 0.97


# ---------------------------------------------------------------------------- cl
CL_SPACE = GoalSpace.symmetric(6, groups={"base": [0, 1, 2], "arm": [3, 4, 5]})


def cl_batch(n: int, base: float, arm: float, space: GoalSpace = CL_SPACE) -> Interactions:
    gen = torch.Generator().manual_seed(n)
    reward = torch.tensor([[base, arm]]).expand(n, 2).clone()
    return make_batch(gen, n, space=space, goal_reward=reward)


def cl_goals(smp: GoalSampler, n: int = 4000) -> Tensor:
    gen = torch.Generator().manual_seed(21)
    return smp.sample(torch.rand(n, S, generator=gen), smp.space.sample_uniform(n, generator=gen))


def assert_fills(goals: Tensor, dims: list[int], low: float, high: float) -> None:
    sub = goals[:, dims]
    assert float(sub.min()) >= low - 1e-6 and float(sub.max()) <= high + 1e-6
    width = high - low
    assert float(sub.min()) <= low + 0.01 * width and float(sub.max()) >= high - 0.01 * width


def test_cl_widens_only_the_group_that_tracks_well() -> None:
    smp = make_sampler("cl", CL_SPACE, S, seed=0, initial_fraction=0.2, step=0.1,
                       reward_threshold=0.8, max_goal_reward=1.0, min_interactions=16)
    g = cl_goals(smp)
    assert_fills(g, [0, 1, 2, 3, 4, 5], -0.2, 0.2)
    smp.observe(cl_batch(64, base=0.9, arm=0.3))  # 0.9 > 0.8 * 1; 0.3 is not
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.3)
    assert st["range/arm"] == pytest.approx(0.2)
    assert st["goal_reward/base"] == pytest.approx(0.9)
    assert st["goal_reward/arm"] == pytest.approx(0.3)
    lo, hi = smp.ranges["base"]
    assert lo == pytest.approx([-0.3] * 3) and hi == pytest.approx([0.3] * 3)
    lo, hi = smp.ranges["arm"]
    assert lo == pytest.approx([-0.2] * 3) and hi == pytest.approx([0.2] * 3)
    g = cl_goals(smp)
    assert_fills(g, [0, 1, 2], -0.3, 0.3)
    assert_fills(g, [3, 4, 5], -0.2, 0.2)


def test_cl_fraction_caps_at_one() -> None:
    # fresh_only=False: the batches' goals are not the sampler's draws (v1's rule judges them).
    smp = make_sampler("cl", CL_SPACE, S, initial_fraction=0.2, step=0.3, fresh_only=False)
    for _ in range(5):  # 0.2 -> 0.5 -> 0.8 -> 1.0 -> 1.0 -> 1.0
        smp.observe(cl_batch(32, base=1.0, arm=0.0))
        st = smp.update()
    assert st["range/base"] == 1.0
    assert st["range/arm"] == pytest.approx(0.2)
    g = cl_goals(smp)
    assert_fills(g, [0, 1, 2], -1.0, 1.0)
    assert_fills(g, [3, 4, 5], -0.2, 0.2)


def test_cl_threshold_is_strict_and_needs_min_interactions() -> None:
    smp = make_sampler("cl", CL_SPACE, S, initial_fraction=0.5, step=0.25,
                       reward_threshold=0.5, max_goal_reward=1.0, min_interactions=16)
    # Too few interactions: not judged, however good.
    smp.observe(cl_batch(15, base=1.0, arm=1.0))
    st = smp.update()
    assert (st["range/base"], st["range/arm"]) == (0.5, 0.5)
    assert "goal_reward/base" not in st
    # The window resets at each update: the 15 above do not count towards the next one.
    smp.observe(cl_batch(15, base=1.0, arm=1.0))
    assert smp.update()["range/base"] == 0.5
    # Exactly at the threshold (0.5 = 0.5 * 1.0, exact in binary) does not pass; above does.
    smp.observe(cl_batch(16, base=0.5, arm=0.75))
    st = smp.update()
    assert (st["range/base"], st["range/arm"]) == (0.5, 0.75)
    # An update with no interactions at all changes nothing.
    assert smp.update()["range/arm"] == 0.75


def test_cl_per_group_maxima_and_offset_box() -> None:
    space = GoalSpace([0.0, 0.0, -3.0], [2.0, 4.0, -1.0], groups={"base": [0, 1], "arm": [2]})
    smp = make_sampler("cl", space, S, initial_fraction=0.2, step=0.2,
                       reward_threshold=0.8, max_goal_reward=[1.0, 0.25])
    # Centre (1, 2, -2), half widths (1, 2, 1): initially centre +- 0.2 * half width.
    ranges = smp.ranges
    assert ranges["base"][0] == pytest.approx([0.8, 1.6])
    assert ranges["base"][1] == pytest.approx([1.2, 2.4])
    assert ranges["arm"][0] == pytest.approx([-2.2]) and ranges["arm"][1] == pytest.approx([-1.8])
    smp.observe(cl_batch(32, base=0.7, arm=0.21, space=space))  # 0.21 > 0.8 * 0.25 = 0.2
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.2) and st["range/arm"] == pytest.approx(0.4)
    g = cl_goals(smp)
    assert_fills(g, [0], 0.8, 1.2)
    assert_fills(g, [1], 1.6, 2.4)
    assert_fills(g, [2], -2.4, -1.6)


def test_cl_state_dict_round_trip() -> None:
    smp = make_sampler("cl", CL_SPACE, S, seed=4, fresh_only=False)
    smp.observe(cl_batch(32, base=0.9, arm=0.1))
    smp.update()
    smp.observe(cl_batch(20, base=0.95, arm=0.95))  # pending, not yet judged
    restored = make_sampler("cl", CL_SPACE, S, seed=99, fresh_only=False)
    restored.load_state_dict(smp.state_dict())
    assert restored.ranges == smp.ranges
    torch.testing.assert_close(cl_goals(restored), cl_goals(smp), rtol=0, atol=0)
    st_a, st_b = smp.update(), restored.update()
    assert st_a == st_b
    assert st_a["range/base"] == pytest.approx(0.4) and st_a["range/arm"] == pytest.approx(0.3)


# ---------------------------------------------------------------------------- uniform
def test_uniform_goodness_of_fit_on_offset_box() -> None:
    low, high = [-2.0, 0.0, 10.0, -0.5], [1.0, 0.5, 13.0, 4.0]
    space = GoalSpace(low, high)
    smp = make_sampler("uniform", space, S, seed=123)
    gen = torch.Generator().manual_seed(0)
    n = 20000
    goals, score = smp.sample_with_scores(torch.rand(n, S, generator=gen),
                                          space.sample_uniform(n, generator=gen))
    assert score is None
    assert bool(space.contains(goals).all())
    u = ((goals - torch.tensor(low)) / (torch.tensor(high) - torch.tensor(low))).double().numpy()
    for d in range(4):
        assert stats.kstest(u[:, d], "uniform").pvalue > 0.01
    # Dimensions are independent: correlations are within noise (|r| ~ 1/sqrt(n) = 0.007).
    corr = torch.corrcoef(torch.as_tensor(u).T)
    assert float((corr - torch.eye(4, dtype=corr.dtype)).abs().max()) < 0.03


def test_uniform_ignores_states_and_is_seeded() -> None:
    gen = torch.Generator().manual_seed(0)
    s1, g1 = probe(gen, 100)
    s2, g2 = probe(gen, 100)
    a = make_sampler("uniform", SPACE, S, seed=7).sample(s1, g1)
    b = make_sampler("uniform", SPACE, S, seed=7).sample(s2, g2)
    c = make_sampler("uniform", SPACE, S, seed=8).sample(s1, g1)
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert not torch.equal(a, c)


# ---------------------------------------------------------------------------- batched scoring
@pytest.fixture(scope="module")
def big_batch() -> tuple[Tensor, Tensor, Tensor]:
    gen = torch.Generator().manual_seed(31)
    b, n = 3000, 64
    states, goals = probe(gen, b)
    return states, goals, SPACE.sample_uniform((b, n), generator=gen)


@pytest.mark.parametrize("name", ["deimos-canonical", "rnd"])
def test_scores_are_chunked_transparently(canonical: GoalSampler, name: str,
                                          big_batch: tuple[Tensor, Tensor, Tensor],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    if name == "rnd":
        smp = make_sampler("rnd", SPACE, S, seed=2, hidden_dims=(16, 16), epochs=1)
        smp.observe(make_batch(torch.Generator().manual_seed(3), 256))
        smp.update()
    else:
        smp = canonical
    states, goals, cand = big_batch
    # 65536 rows per chunk / 64 candidates = 1024 envs per chunk: chunks [0, 1024),
    # [1024, 2048), [2048, 3000).
    assert learned_module._SCORE_ROWS_PER_CHUNK // cand.shape[1] == 1024
    chunked = smp.scores(states, goals, cand)
    assert chunked.shape == (3000, 64)
    for i in (0, 1022, 1023, 1024, 1025, 2047, 2048, 2999):
        single = smp.scores(states[i:i + 1], goals[i:i + 1], cand[i:i + 1])
        torch.testing.assert_close(chunked[i:i + 1], single, rtol=1e-5, atol=1e-6)
    monkeypatch.setattr(learned_module, "_SCORE_ROWS_PER_CHUNK", 10**9)
    unchunked = smp.scores(states, goals, cand)
    torch.testing.assert_close(chunked, unchunked, rtol=1e-5, atol=1e-6)
    monkeypatch.setattr(learned_module, "_SCORE_ROWS_PER_CHUNK", 7 * 64)  # 7 envs, ragged tail
    torch.testing.assert_close(smp.scores(states, goals, cand), unchunked, rtol=1e-5, atol=1e-6)
