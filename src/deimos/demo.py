"""The selector demo: every sampler picks goals in the same synthetic crash world.

Because the world's crash probability is known, each sampler's choices can be judged exactly:
how dangerous the goals it picks are, how much of the goal space it still covers, and (for the
DEIMOS variants) how well its fear network ranks goals by their true danger.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch

from deimos.goals.director import Director
from deimos.goals.metrics import roc_auc
from deimos.goals.samplers.registry import SAMPLERS, make_sampler
from deimos.synthetic import CrashWorldConfig, SyntheticCrashWorld, crash_probability

__all__ = ["DemoRow", "run_selector_demo"]

_UNIFORM_STD = 1.0 / math.sqrt(3.0)
"""Standard deviation of U(-1, 1)."""


@dataclass(frozen=True)
class DemoRow:
    """What one sampler did in the crash world (measured over the second half of the run)."""

    sampler: str
    chosen_crash_probability: float
    """Mean true probability that a chosen goal crashes the robot within T."""
    window_crash_rate: float
    """Fraction of closed, labelled interaction windows that crashed."""
    goal_spread: float
    """Mean over goal dims of std(chosen goals) / std(uniform): 1.0 covers like uniform."""
    fear_auc: float | None
    """AUC of the sampler's scores against the true crash outcome on fresh goals (learned)."""
    warm_iteration: int | None
    """First iteration (1-based) after whose update the sampler chose by what it learned;
    ``None`` if it never did; 0 for samplers that need no warm-up."""


def _score_auc(director: Director, world: SyntheticCrashWorld, seed: int) -> float | None:
    sampler = director.sampler
    if not sampler.learned or not sampler.name.startswith("deimos"):
        return None
    gen = torch.Generator().manual_seed(seed + 12345)
    states = world._random_states(512)
    goals = director.space.sample_uniform(512, generator=gen)
    cands = director.space.sample_uniform((512, 8), generator=gen)
    p = crash_probability(states.unsqueeze(1), cands, world.cfg)
    outcome = torch.rand(p.shape, generator=gen) < p
    return roc_auc(sampler.scores(states, goals, cands).flatten(), outcome.flatten())


def run_selector_demo(samplers: Sequence[str] = tuple(SAMPLERS), *, iterations: int = 40,
                      steps_per_iteration: int = 24, cfg: CrashWorldConfig | None = None,
                      seed: int = 0,
                      progress: Callable[[str, int, int], None] | None = None) -> list[DemoRow]:
    """Run each sampler through a director in the crash world and measure its choices.

    Args:
        samplers: Registered sampler names to compare.
        iterations: Director updates (one per simulated PPO iteration).
        steps_per_iteration: Control steps between updates.
        cfg: World parameters.
        seed: Seed of the world and the samplers.
        progress: Called as ``progress(sampler, iteration, iterations)`` after each update.

    Returns:
        One :class:`DemoRow` per sampler, in the given order.

    """
    cfg = cfg or CrashWorldConfig()
    if iterations < 2:
        raise ValueError(f"iterations={iterations} must be >= 2 (half of them are measured)")
    rows = []
    for name in samplers:
        space = SyntheticCrashWorld.make_space(cfg.goal_dim)
        sampler = make_sampler(name, space, cfg.state_dim, seed=seed)
        director = Director(sampler, cfg.num_envs, cfg.goal_period_steps)
        world = SyntheticCrashWorld(director, cfg, seed=seed)
        crash_rates = []
        warm_iteration: int | None = 0 if not sampler.learned else None
        for it in range(iterations):
            if it == iterations // 2:
                world.clear_log()
            for _ in range(steps_per_iteration):
                world.step()
            stats = director.update()
            if warm_iteration is None and stats["sampler/warm"] == 1.0:
                warm_iteration = it + 1
            if it >= iterations // 2:
                crash_rates.append(stats["director/crash_fraction"])
            if progress is not None:
                progress(name, it + 1, iterations)
        chosen = torch.cat(world.chosen_goals)
        rows.append(DemoRow(
            sampler=name,
            chosen_crash_probability=float(torch.cat(world.chosen_p).mean()),
            window_crash_rate=sum(crash_rates) / len(crash_rates),
            goal_spread=float(chosen.std(dim=0).mean() / _UNIFORM_STD),
            fear_auc=_score_auc(director, world, seed),
            warm_iteration=warm_iteration,
        ))
    return rows
