"""The configurations of a training run and of the evaluation protocol (they are the CLI).

Plain frozen dataclasses, validated on construction, importable without the tasks extra:
``deimos train`` is :class:`TrainConfig` on the command line (``--ppo.gamma 0.995``,
``--eval.cells medium:2``), and :class:`~deimos.study.grid.config.StudyConfig` holds one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from deimos.cli_types import Cells, EnvSteps, ScalePairs, SettingPairs
from deimos.goals.checks import count_problems
from deimos.train.ppo import PPOConfig

__all__ = ["EvalConfig", "TrainConfig", "saved_iterations", "tail_iterations"]


@dataclass(frozen=True)
class EvalConfig:
    """Which cells to evaluate and how long."""

    goal_periods: tuple[float, ...] = (0.5, 2.0, 10.0)
    """Goal periods T (s)."""
    terrains: tuple[str, ...] = ("easy", "medium", "hard")
    """Terrain presets."""
    env_steps: int = 64_000
    """Env-steps per cell (num_envs x control steps): by default 1000 control steps (20 s, one
    full episode, two goal periods of 10 s) for each of 64 envs."""
    num_envs: int = 64
    seed: int = 0
    cells: Cells = ()
    """Explicit ``(terrain, T)`` cells, e.g. ``(("medium", 2.0), ("hard", 2.0))``; empty: every
    terrain x every goal period."""

    def __post_init__(self) -> None:
        bad = count_problems(self, {"env_steps": 1, "num_envs": 1, "seed": 0})
        if bad:
            raise ValueError(f"EvalConfig: {', '.join(bad)}")

    @property
    def grid(self) -> list[tuple[str, float]]:
        """The cells evaluated, in order."""
        return [(t, float(p)) for t, p in self.cells] or [(t, p) for t in self.terrains
                                                          for p in self.goal_periods]



@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    task: str = "quad-arm"
    """``quad`` or ``quad-arm``."""
    sampler: str = "deimos"
    """A registered sampler name."""
    seed: int = 0
    steps: EnvSteps = 3_000_000
    """Env-steps to train for (rounded up to whole PPO iterations)."""
    num_envs: int = 2048
    """Parallel envs (legged_gym: 4096): 2048 x 24 steps = 49 k samples per PPO iteration; much
    smaller batches make the adaptive learning rate collapse (docs/measurements.md)."""
    goal_period: float = 10.0
    """Training goal period T (s)."""
    out: str = ""
    """Run directory (config.json, progress.csv, eval.jsonl, checkpoints, tb/); empty:
    ``runs/<task>-<sampler>-s<seed>``."""
    resume: bool = False
    """Continue from the newest checkpoint in ``out``."""
    checkpoint_every: int = 12
    """Iterations between checkpoints (12 x 2048 x 24 = 0.59 M env-steps)."""
    eval_every: int = 48
    """Iterations between the sparse evaluations that draw the training curves (0: none)."""
    eval_tail: int = 14
    """Evaluations at the end of training, the last at the final iteration: the paper's
    aggregation (rolling mean of 5, sum of the last 10) reads a run's last 14 points."""
    eval_tail_every: int = 2
    """Iterations between the tail's evaluations."""
    final_eval_factor: int = 5
    """After training, the final policy is evaluated once more with this many times each cell's
    env-steps, into ``final_eval.jsonl`` (0: not)."""
    eval: EvalConfig = field(default_factory=EvalConfig)
    sampler_kwargs: SettingPairs = field(default_factory=dict)
    """The sampler's hyper-parameters (see ``deimos samplers``), e.g. ``threshold=0.6``."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    task_version: str = "v2"
    """The task's version (``deimos.tasks.config.TASK_VERSIONS``): ``v2`` (the default: the
    robot's gains, rewards, terrain and curriculum of docs/tasks.md) or ``v1``, the committed
    v1 study's task."""
    task_settings: SettingPairs = field(default_factory=dict)
    """Task settings over the version's (``EnvConfig`` fields, dotted into nested ones), e.g.
    ``physics.leg_kp=30 only_positive_rewards=False`` on the command line."""
    reward_scales: ScalePairs = field(default_factory=dict)
    """Reward scales that replace the task version's (term -> scale, ``orientation=-2.5`` on
    the command line); the other terms keep the version's (v2:
    :data:`~deimos.tasks.config.TASK_REWARD_SCALES`)."""
    progress: bool = True
    """Show a progress bar (steps/s, ETA)."""
    override: bool = False
    """With ``resume``: continue even where the settings differ from the run's config.json."""
    threads: int = 0
    """CPU threads of torch and of MuJoCo's batch stepping (0: their defaults, every core)."""

    def __post_init__(self) -> None:
        counts = {"eval_every": 0, "eval_tail": 0, "eval_tail_every": 1, "final_eval_factor": 0,
                  "checkpoint_every": 1, "threads": 0, "num_envs": 1, "steps": 1}
        bad = count_problems(self, counts)
        if bad:
            raise ValueError(f"TrainConfig: {', '.join(bad)}")

    @property
    def iterations(self) -> int:
        """PPO iterations covering ``steps``."""
        return _iterations(self.steps, self.num_envs, self.ppo.num_steps_per_env)

    @property
    def eval_iterations(self) -> tuple[int, ...]:
        """The iterations after which the policy is evaluated (0-based, sorted).

        Every ``eval_every``-th iteration (the sparse series of the curves) plus ``eval_tail``
        iterations ``eval_tail_every`` apart that end at the final one.
        """
        n = self.iterations
        sparse = range(self.eval_every - 1, n, self.eval_every) if self.eval_every else ()
        return tuple(sorted({*sparse, *tail_iterations(n, self.eval_tail, self.eval_tail_every)}))


def _iterations(steps: float, num_envs: int, num_steps_per_env: int) -> int:
    return max(1, math.ceil(steps / (num_envs * num_steps_per_env)))


def tail_iterations(iterations: int, eval_tail: int, eval_tail_every: int) -> tuple[int, ...]:
    """The tail evaluations' iterations (0-based, sorted).

    ``eval_tail`` of them, ``eval_tail_every`` apart, ending at the final one of
    ``iterations``; those that would fall before the first are left out.
    """
    tail = (iterations - 1 - k * eval_tail_every for k in range(eval_tail))
    return tuple(sorted(i for i in tail if i >= 0))


def saved_iterations(config: Mapping[str, Any]) -> int:
    """:attr:`TrainConfig.iterations` of a run's saved ``config.json`` (a dict of it).

    For readers of finished or running runs that need no TrainConfig. KeyError, TypeError or
    ZeroDivisionError where it lacks ``steps``, ``num_envs`` or ``ppo.num_steps_per_env``.
    """
    return _iterations(config["steps"], config["num_envs"], config["ppo"]["num_steps_per_env"])
