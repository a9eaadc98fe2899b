"""MuJoCo goal-tracking tasks: robot models, legged_gym terrain and the batched env.

The configurations and the leaf modules (:mod:`~deimos.tasks.names`,
:mod:`~deimos.tasks.terrain_presets`, :mod:`~deimos.tasks.goal_terms`) import without MuJoCo or
rsl_rl; :class:`GoalTrackingEnv` loads on first use.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

from deimos.tasks.config import (
    TASK_VERSION,
    EnvConfig,
    NoiseConfig,
    PhysicsConfig,
    RandomizationConfig,
    task_settings,
)
from deimos.tasks.names import TASKS

if TYPE_CHECKING:
    import torch

    from deimos.tasks.env import GoalTrackingEnv

__all__ = ["TASKS", "TASK_VERSION", "EnvConfig", "GoalTrackingEnv", "NoiseConfig",
           "PhysicsConfig", "RandomizationConfig", "evaluation_overrides", "make_env",
           "run_settings", "task_settings"]


def __getattr__(name: str) -> Any:
    if name != "GoalTrackingEnv":
        raise AttributeError(f"module 'deimos.tasks' has no attribute {name!r}")
    from deimos.tasks.env import GoalTrackingEnv

    return GoalTrackingEnv


def make_env(task: str, num_envs: int, *, sampler: str = "uniform",
             sampler_kwargs: dict[str, Any] | None = None, terrain: str = "curriculum",
             goal_period: float = EnvConfig.goal_period, seed: int = 0,
             device: torch.device | str = "cpu",
             **overrides: Any) -> GoalTrackingEnv:
    """Build a batched goal-tracking task whose goals are chosen by ``sampler``.

    Args:
        task: ``"quad"`` (goals vx, vy, yaw rate) or ``"quad-arm"`` (plus end-effector x, y, z).
        num_envs: Number of envs stepped as one batch.
        sampler: A registered sampler name (see ``deimos.SAMPLERS``).
        sampler_kwargs: The sampler's hyper-parameters.
        terrain: ``"curriculum"`` (training, 10 levels) or ``"flat" | "easy" | "medium" |
            "hard"`` (evaluation presets).
        goal_period: Seconds between goal changes (the paper's T).
        seed: Seeds the terrain, the env's randomness and the sampler.
        device: Torch device of observations and rewards (physics runs on the CPU).
        **overrides: Any other :class:`~deimos.tasks.config.EnvConfig` field, e.g.
            ``episode_length_s=20.0`` or ``randomization=RandomizationConfig(push_robots=False)``;
            ``version="v1"`` starts from that task version's settings instead of the newest's.

    Returns:
        An ``rsl_rl.env.VecEnv`` with ``director``, ``goal_space``, ``mj_model`` and ``cfg``.

    Raises:
        ValueError: For unknown tasks, terrains, config fields or invalid values.

    """
    known = {f.name for f in fields(EnvConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"make_env: unknown config field(s) {unknown}; EnvConfig has: "
                         f"{', '.join(sorted(known))}")
    version = overrides.pop("version", TASK_VERSION)
    base = replace(EnvConfig(), **task_settings(version))
    cfg = replace(base, task=task, num_envs=num_envs, terrain=terrain,
                  goal_period=goal_period, seed=seed, **overrides)
    from deimos.tasks.env import GoalTrackingEnv

    return GoalTrackingEnv(cfg, sampler=sampler, sampler_kwargs=sampler_kwargs, device=device)


def evaluation_overrides() -> dict[str, Any]:
    """Config overrides of the evaluation protocol: no randomisation, pushes or noise."""
    return {"noise": NoiseConfig(enabled=False),
            "randomization": RandomizationConfig(init_state=False, friction=False,
                                                 push_robots=False)}


def run_settings(config: Mapping[str, Any]) -> dict[str, Any]:
    """The :class:`EnvConfig` fields of a training run, from its ``TrainConfig`` as a dict.

    Its ``task_version`` (absent: ``"v1"``, the runs made before versions existed), its
    ``task_settings`` on top, and its ``reward_scales`` over the version's scales: what the
    run trained on, and so what its evaluation, videos and fear maps must use too.
    """
    out = task_settings(config.get("task_version", "v1"), config.get("task_settings") or {})
    out["reward_scales"] = {**out["reward_scales"], **(config.get("reward_scales") or {})}
    return out
