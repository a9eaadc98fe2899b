"""The selector demo: every sampler picks goals in the same synthetic crash world.

Because the world's crash probability is known, each sampler's choices can be judged exactly:
how dangerous the goals it picks are, how much of the goal space it still covers, and (for the
DEIMOS variants) how well its fear network ranks goals by their true danger.
:func:`print_selector_demo` is ``deimos selector-demo``: it runs the demo and prints its table
and how to read it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from deimos.goals.director import Director
from deimos.goals.metrics import roc_auc
from deimos.goals.samplers.registry import SAMPLERS, make_sampler
from deimos.synthetic import CrashWorldConfig, SyntheticCrashWorld, crash_probability

__all__ = ["LEGEND", "DemoRow", "SelectorDemoArgs", "demo_table", "print_selector_demo",
           "run_selector_demo", "sampler_names"]

_UNIFORM_STD = 1.0 / math.sqrt(3.0)
"""Standard deviation of U(-1, 1)."""

LEGEND = (
    "p(crash) of chosen: mean true probability that a chosen goal crashes within T. "
    "goal spread: std of chosen goals / std of uniform goals, averaged over dims. "
    "warm after: the update after which a learned sampler stopped sampling uniformly.\n"
    "Read it as: uniform is the reference; canonical (argmax fear) is purely adversarial and "
    "narrow; deimos picks feared goals at random above its threshold, so it stays diverse; "
    "min-threshold and minmax-threshold apply that threshold to each state's fears shifted "
    "by their minimum (and rescaled by their range); cl starts narrow and widens; rnd seeks "
    "novel interactions. fear AUC ranks the "
    "network's fear against true crashes on fresh goals (0.5 = chance).")
"""What the columns of :func:`demo_table` mean, and what each sampler's row shows."""


@dataclass(frozen=True)
class SelectorDemoArgs:
    """Compare the goal samplers in a synthetic crash world whose crash probability is known."""

    samplers: str = ",".join(SAMPLERS)
    """Comma-separated sampler names."""
    iterations: int = 30
    """Director updates per sampler (one per simulated PPO iteration); the last half is measured."""
    steps_per_iteration: int = 24
    """Control steps between updates (rsl_rl's default rollout length)."""
    num_envs: int = 128
    """Batched envs."""
    goal_period_steps: int = 10
    """Goal period T in control steps."""
    seed: int = 0
    """Seed of the world and the samplers."""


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


def sampler_names(text: str) -> list[str]:
    """The registered sampler names in comma-separated ``text``.

    Raises:
        ValueError: For none or an unknown one, naming the known ones.

    """
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in SAMPLERS]
    if not names or unknown:
        raise ValueError(f"unknown sampler(s) {unknown or [text]}; known: {', '.join(SAMPLERS)}")
    return names


def demo_table(rows: Sequence[DemoRow], iterations: int) -> Table:
    """The demo's rows as a table, one line per sampler (its columns: :data:`LEGEND`)."""
    table = Table(title=f"Goals chosen over the last {iterations - iterations // 2} "
                        "iterations", title_justify="left")
    table.add_column("sampler", no_wrap=True)
    for col in ("p(crash) of chosen", "windows crashed", "goal spread", "fear AUC",
                "warm after"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(r.sampler, f"{r.chosen_crash_probability:.3f}",
                      f"{r.window_crash_rate:.3f}", f"{r.goal_spread:.2f}",
                      "-" if r.fear_auc is None else f"{r.fear_auc:.3f}",
                      {None: "never", 0: "-"}.get(r.warm_iteration, f"it {r.warm_iteration}"))
    return table


def print_selector_demo(args: SelectorDemoArgs, names: Sequence[str],
                        console: Console) -> list[DemoRow]:
    """Run the demo with a progress bar, then print its table and :data:`LEGEND`.

    ``names`` are the samplers to compare: :func:`sampler_names` of ``args.samplers``.
    """
    cfg = CrashWorldConfig(num_envs=args.num_envs, goal_period_steps=args.goal_period_steps,
                           episode_steps=6 * args.goal_period_steps)
    console.print(
        f"[bold]DEIMOS selector demo[/]: {len(names)} samplers choose goals for {cfg.num_envs} "
        f"envs (T = {cfg.goal_period_steps} steps) in a world where a goal g' crashes the robot "
        "within T with known probability\n"
        "  p = sigmoid(8 (|g'_0| + 0.6 roughness - 1)): fast goals on rough ground are dangerous.")
    with Progress(TextColumn("{task.description:<22}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console, transient=True) as bar:
        tasks = {n: bar.add_task(n, total=args.iterations) for n in names}
        rows = run_selector_demo(
            names, iterations=args.iterations, steps_per_iteration=args.steps_per_iteration,
            cfg=cfg, seed=args.seed,
            progress=lambda n, i, _total: bar.update(tasks[n], completed=i))
    console.print(demo_table(rows, args.iterations))
    console.print(LEGEND)
    return rows
