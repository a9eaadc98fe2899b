"""The statistics that explain what a learned sampler did: pass and fallback fractions, the
fear of all candidates, the held-out AUC, and the promise that every key is declared."""

from __future__ import annotations

import pytest
import torch

from deimos import SAMPLERS, Director, GoalSpace, Interactions, make_sampler, roc_auc

S = 3
SPACE = GoalSpace.symmetric(3)


def batch(n: int, crashed: torch.Tensor | None = None, seed: int = 0) -> Interactions:
    gen = torch.Generator().manual_seed(seed)
    states = torch.rand(n, S, generator=gen)
    next_goals = SPACE.sample_uniform(n, generator=gen)
    if crashed is None:  # fast first components crash: a rule the network can learn
        crashed = next_goals[:, 0].abs() > 0.6
    return Interactions(states, SPACE.sample_uniform(n, generator=gen), next_goals, crashed,
                        torch.zeros(n, dtype=torch.bool), torch.zeros(n, 1))


def warm(name: str, **hp: object):  # type: ignore[no-untyped-def]
    sampler = make_sampler(name, SPACE, S, seed=0, num_candidates=16, min_samples=8, **hp)
    sampler.observe(batch(256))
    sampler.update()
    assert sampler.warm
    return sampler


def test_threshold_zero_passes_every_candidate_and_never_falls_back() -> None:
    sampler = warm("deimos", threshold=0.0)
    sampler.sample(torch.rand(10, S), SPACE.sample_uniform(10))
    stats = sampler.update()
    assert stats["pass_fraction"] == 1.0 and stats["fallback_fraction"] == 0.0


def test_threshold_one_passes_nothing_and_falls_back_everywhere() -> None:
    sampler = warm("deimos", threshold=1.0)
    states, goals = torch.rand(10, S), SPACE.sample_uniform(10)
    sampler.sample(states, goals)
    stats = sampler.update()
    assert stats["pass_fraction"] == 0.0 and stats["fallback_fraction"] == 1.0


def test_pass_fraction_counts_candidates_at_or_above_the_threshold() -> None:
    # Same seed and calls: the candidates the sampler drew are reproduced from a clone's
    # generator state, and their fear is scored directly.
    sampler = warm("deimos", threshold=0.5)
    states, goals = torch.rand(7, S), SPACE.sample_uniform(7)
    gen = torch.Generator().set_state(sampler.generator.get_state())
    candidates = SPACE.sample_uniform((7, 16), generator=gen)
    fear = sampler.scores(states, goals, candidates)
    sampler.sample(states, goals)
    stats = sampler.update()
    assert stats["pass_fraction"] == pytest.approx(float((fear >= 0.5).float().mean()))
    assert stats["fallback_fraction"] == pytest.approx(
        float((~(fear >= 0.5).any(dim=1)).float().mean()))
    assert stats["mean_candidate_score"] == pytest.approx(float(fear.mean()), rel=1e-5)


def test_choice_statistics_cover_only_the_goal_changes_since_the_last_update() -> None:
    sampler = warm("deimos", threshold=0.0)
    sampler.sample(torch.rand(4, S), SPACE.sample_uniform(4))
    assert "pass_fraction" in sampler.update()
    assert "pass_fraction" not in sampler.update()  # no goal change since


def test_heldout_auc_scores_new_interactions_before_training_on_them() -> None:
    sampler = warm("deimos", epochs=200, minibatch_size=64)
    new = batch(200, seed=1)
    x = sampler._inputs(new.states, new.goals, new.next_goals)
    expected = roc_auc(torch.sigmoid(sampler.fear_net(x)[:, 0]).detach(), new.crashed)
    sampler.observe(new)
    stats = sampler.update()
    assert stats["heldout_auc"] == pytest.approx(expected)
    assert stats["heldout_auc"] > 0.7  # a learnable rule, fitted on 256 examples


def test_no_heldout_auc_with_one_class_or_while_cold() -> None:
    sampler = warm("deimos")
    sampler.observe(batch(50, crashed=torch.zeros(50, dtype=torch.bool), seed=2))
    assert "heldout_auc" not in sampler.update()
    cold = make_sampler("deimos", SPACE, S, min_samples=1000)
    cold.observe(batch(100))
    assert "heldout_auc" not in cold.update()


@pytest.mark.parametrize("name", list(SAMPLERS))
def test_every_statistic_a_sampler_and_its_director_report_is_declared(name: str) -> None:
    sampler = make_sampler(name, SPACE, S, seed=0, **({"min_samples": 8} if SAMPLERS[name].learned
                                                      else {}))
    director = Director(sampler, num_envs=6, goal_period_steps=2)
    seen: set[str] = set()
    director.reset(torch.arange(6), torch.rand(6, S))
    gen = torch.Generator().manual_seed(0)
    for _ in range(30):
        for _ in range(6):
            crashed = torch.rand(6, generator=gen) < 0.2
            director.step(torch.rand(6, S), crashed, torch.zeros(6, dtype=torch.bool),
                          torch.rand(6, 1))
            if bool(crashed.any()):
                ids = crashed.nonzero().flatten()
                director.reset(ids, torch.rand(ids.numel(), S))
        seen |= set(director.update())
    assert seen <= set(director.statistic_names())
    if SAMPLERS[name].learned:
        assert "sampler/mean_candidate_score" in seen
