"""Time a control step of an mjlab velocity task with its own command and with the DEIMOS term.

``python -m deimos.integrations.mjlab bench TASK [--num-envs 4] [--steps 100] [--device cpu]``
builds the task twice, holds the default posture (zero actions) and prints seconds per step and
env-steps per second for each. The DEIMOS run forces its sampler warm, so that every goal change
scores ``num_candidates`` candidates with the (untrained) fear network, the cost of a warm
sampler; at the default ``T`` = 10 s goal changes are rare, ``--goal-period 0.1`` shows the cost
when a few envs need ``s_t`` on most steps.
"""

from __future__ import annotations

import time
from typing import Any

import torch

from deimos.integrations.mjlab.command import deimos_terms, use_deimos_command

__all__ = ["time_steps"]


def time_steps(task_id: str, *, num_envs: int = 4, steps: int = 100, warmup: int = 10,
               device: str = "cpu", deimos: bool = True, **command: Any) -> dict[str, float]:
    """Mean wall time of ``steps`` control steps (after ``warmup``) of ``task_id``.

    Returns ``{"s_per_step", "env_steps_per_s", "build_s"}``.
    """
    from mjlab.envs import ManagerBasedRlEnv

    from deimos.integrations.mjlab.train import _registry, check_task

    check_task(task_id)
    cfg = _registry().load_env_cfg(task_id)
    cfg.scene.num_envs = num_envs
    cfg.seed = 0
    if deimos:
        use_deimos_command(cfg, **command)
    start = time.perf_counter()
    env = ManagerBasedRlEnv(cfg=cfg, device=device)
    env.reset()
    build = time.perf_counter() - start
    if deimos:
        for term in deimos_terms(env).values():
            sampler = term.director.sampler
            if hasattr(sampler, "warm"):
                sampler.warm = True  # score candidates as a warm sampler does
                sampler.updates = max(sampler.updates, sampler.warmup_updates)  # past warm-up
    action = torch.zeros(env.num_envs, env.action_manager.total_action_dim, device=device)
    with torch.inference_mode():  # as in rsl_rl's rollout
        for _ in range(warmup):
            env.step(action)
        start = time.perf_counter()
        for _ in range(steps):
            env.step(action)
        elapsed = time.perf_counter() - start
    env.close()
    return {"s_per_step": elapsed / steps, "env_steps_per_s": steps * num_envs / elapsed,
            "build_s": build}
