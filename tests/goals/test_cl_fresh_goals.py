"""cl judges a group only on goals drawn from its current range, in the quad-arm task's scale.

The quad-arm task's per-step goal-reward maxima are its tracking weights times dt = 0.02 s:
base (1.5 + 0.75) · 0.02 = 0.045, arm 0.5 · 0.02 = 0.01; cl's threshold is 0.8 of them, i.e.
0.036 and 0.008 per step.
"""

from __future__ import annotations

import pytest
import torch
from torch import Tensor

from deimos.goals import GoalSpace, Interactions
from deimos.goals.samplers.registry import make_sampler

S = 4
SPACE = GoalSpace.symmetric(6, groups={"base": [0, 1, 2], "arm": [3, 4, 5]})
MAXIMA = [(1.5 + 0.75) * 0.02, 0.5 * 0.02]


def draw(smp, n: int, seed: int = 0) -> Tensor:  # type: ignore[no-untyped-def]
    gen = torch.Generator().manual_seed(seed)
    return smp.sample(torch.rand(n, S, generator=gen), SPACE.sample_uniform(n, generator=gen))


def closed(next_goals: Tensor, base: float, arm: float) -> Interactions:
    """Survived windows of ``next_goals`` with per-step goal rewards ``base`` and ``arm``."""
    n = next_goals.shape[0]
    return Interactions(torch.zeros(n, S), torch.zeros(n, 6), next_goals,
                        torch.zeros(n, dtype=torch.bool), torch.zeros(n, dtype=torch.bool),
                        torch.tensor([[base, arm]]).expand(n, 2).clone())


def cl(**kw) -> object:  # type: ignore[no-untyped-def]
    kw = {"reward_threshold": 0.8, **kw}
    return make_sampler("cl", SPACE, S, seed=0, initial_fraction=0.2, step=0.1,
                        max_goal_reward=MAXIMA, min_interactions=16, **kw)


def test_a_group_widens_only_above_80_percent_of_its_real_maximum() -> None:
    smp = cl()
    goals = draw(smp, 64)
    # base 0.0365 > 0.036 passes; arm 0.0079 < 0.008 does not.
    smp.observe(closed(goals, base=0.0365, arm=0.0079))
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.3) and st["range/arm"] == pytest.approx(0.2)
    assert st["goal_reward/base"] == pytest.approx(0.0365)
    # Fresh goals drawn at the new range, base now 0.0355 < 0.036: no further widening.
    smp.observe(closed(draw(smp, 64, seed=1), base=0.0355, arm=0.0081))
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.3) and st["range/arm"] == pytest.approx(0.3)


def test_windows_drawn_before_a_widening_are_not_judged() -> None:
    smp = cl()
    before = draw(smp, 128)
    smp.observe(closed(before[:64], base=0.04, arm=0.0))
    assert smp.update()["range/base"] == pytest.approx(0.3)
    # The other 64 windows opened before the widening close now, tracking well: stale, so the
    # group is not judged (fewer than min_interactions fresh ones) and does not widen again.
    smp.observe(closed(before[64:], base=0.04, arm=0.0))
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.3) and "goal_reward/base" not in st
    # Windows of goals drawn after it are judged.
    after = draw(smp, 32, seed=2)
    smp.observe(closed(torch.cat([before[:10], after]), base=0.04, arm=0.0))
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.4)


def test_v1_rule_judges_every_window_and_widens_on_stale_ones() -> None:
    smp = cl(fresh_only=False)
    before = draw(smp, 128)
    smp.observe(closed(before[:64], base=0.04, arm=0.0))
    smp.update()
    smp.observe(closed(before[64:], base=0.04, arm=0.0))
    assert smp.update()["range/base"] == pytest.approx(0.4)


def test_fresh_goals_survive_a_checkpoint() -> None:
    smp = cl()
    smp.observe(closed(draw(smp, 64), base=0.04, arm=0.0))
    smp.update()
    fresh = draw(smp, 32, seed=3)
    restored = cl()
    restored.load_state_dict(smp.state_dict())
    restored.observe(closed(fresh, base=0.04, arm=0.0))
    assert restored.update()["range/base"] == pytest.approx(0.4)


def test_each_group_is_judged_against_its_own_threshold() -> None:
    # base 0.7 · 0.045 = 0.0315 per step, arm 0.6 · 0.01 = 0.006 per step.
    smp = cl(reward_threshold={"base": 0.7, "arm": 0.6})
    smp.observe(closed(draw(smp, 64), base=0.0320, arm=0.0059))
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.3) and st["range/arm"] == pytest.approx(0.2)
    smp.observe(closed(draw(smp, 64, seed=1), base=0.0310, arm=0.0061))
    st = smp.update()
    assert st["range/base"] == pytest.approx(0.3) and st["range/arm"] == pytest.approx(0.3)
    # The same thresholds as a list in the groups' order.
    assert cl(reward_threshold=[0.7, 0.6]).reward_threshold.tolist() == pytest.approx([0.7, 0.6])


@pytest.mark.parametrize(("threshold", "named"), [
    ({"base": 0.7}, "missing: ['arm']"), ({"base": 0.7, "arm": 0.6, "leg": 0.5}, "unknown"),
    ([0.7], "one per group"), ({"base": 0.7, "arm": 1.5}, "in [0, 1]"),
    ("0.8", "in [0, 1]")])
def test_a_threshold_that_does_not_fit_the_groups_is_refused(threshold: object,
                                                             named: str) -> None:
    with pytest.raises(ValueError, match="reward_threshold") as exc:
        cl(reward_threshold=threshold)
    assert named in str(exc.value)
