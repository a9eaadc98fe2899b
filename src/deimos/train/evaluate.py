"""The paper's evaluation protocol (§4, appendix 7.2.3) on a policy.

Deterministic policy (the actor's mean action); domain, friction and push randomisation and
observation noise off; goals uniform over G; goal period T ∈ {0.5, 2, 10} s; terrain easy,
medium, hard; a fixed number of env-steps per (T, terrain) cell. A crashed robot is reset and
the count goes on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import torch
from rich.table import Table
from torch import Tensor

from deimos.tasks import EnvConfig, evaluation_overrides, make_env
from deimos.train.config import EvalConfig

# EvalConfig: deimos.train.config
__all__ = ["EvalConfig", "evaluate", "evaluation_problem", "evaluation_table"]


def evaluation_problem(cfg: EvalConfig, grid: Sequence[tuple[str, float]] | None = None,
                       control_dt: float = EnvConfig().control_dt) -> str | None:
    """Why ``cfg`` cannot evaluate its cells (or ``grid``), or None.

    Each env must run longer than every goal period, or the goal never changes in that cell.
    """
    grid = list(grid) if grid is not None else cfg.grid
    seconds = math.ceil(cfg.env_steps / cfg.num_envs) * control_dt
    too_long = [p for _, p in grid if p >= seconds]
    if not too_long:
        return None
    return (f"evaluation: env_steps={cfg.env_steps} over num_envs={cfg.num_envs} gives "
            f"{seconds:.2f} s per env, not longer than the goal period T={max(too_long)} s: the "
            "goal would never change in that cell; raise env_steps or lower num_envs")


def evaluate(policy: Callable[[Tensor], Tensor], task: str,
             cfg: EvalConfig | None = None,
             cells: Sequence[tuple[str, float]] | None = None,
             nthread: int = 0,
             env_settings: dict[str, Any] | None = None,
             on_cell: Callable[[int, int, dict[str, float | str]], None] | None = None,
             ) -> list[dict[str, float | str]]:
    """Run the protocol; one record per (terrain, T) cell.

    Args:
        policy: Maps the observation ``(E, obs_dim)`` to actions (deterministic).
        task: ``"quad"`` or ``"quad-arm"``.
        cfg: Cells and budget.
        cells: Optional explicit ``(terrain, T)`` list instead of ``cfg.grid``.
        nthread: MuJoCo threads of the evaluation envs (0: every core).
        env_settings: The task the policy trained on, as :class:`EnvConfig` fields
            (:func:`~deimos.tasks.run_settings` of its run; default: the newest task version's);
            the protocol's own settings (no randomisation, noise or pushes) go on top.
        on_cell: Called after each cell with its index, the number of cells and its record
            (e.g. to report progress: a long evaluation's cells take minutes each).

    Returns:
        Records with ``terrain``, ``goal_period``, ``crashes`` (count), ``episode_length_s``
        (mean over finished episodes, or the cell's duration if none finished),
        ``goal_reward/<group>`` (mean per-step goal reward as a fraction of its maximum) and
        ``env_steps``.

    """
    cfg = cfg or EvalConfig()
    grid = list(cells) if cells is not None else cfg.grid
    problem = evaluation_problem(cfg, grid)
    if problem:
        raise ValueError(problem)
    records: list[dict[str, float | str]] = []
    for index, (terrain, period) in enumerate(grid):
        env = make_env(task, cfg.num_envs, sampler="uniform", terrain=terrain,
                       goal_period=period, seed=cfg.seed, nthread=nthread,
                       **{**(env_settings or {}), **evaluation_overrides()})
        steps = math.ceil(cfg.env_steps / cfg.num_envs)
        obs = env.get_observations()["policy"]
        crashes = 0
        lengths: list[float] = []
        reward_sum = torch.zeros(env.goal_space.n_groups)
        with torch.inference_mode():
            for _ in range(steps):
                ep_len = env.episode_length_buf.clone()
                td, _, done, extras = env.step(policy(obs))
                obs = td["policy"]
                crashes += int((done & ~extras["time_outs"]).sum())
                reward_sum += env.last_goal_reward.sum(dim=0).cpu()
                if bool(done.any()):
                    lengths += ((ep_len[done] + 1).float() * env.cfg.control_dt).tolist()
        rec: dict[str, float | str] = {
            "terrain": terrain, "goal_period": float(period), "crashes": float(crashes),
            "env_steps": float(steps * cfg.num_envs),
            "episode_length_s": (sum(lengths) / len(lengths)) if lengths
            else steps * env.cfg.control_dt}
        fraction = reward_sum / (steps * cfg.num_envs) / env.max_goal_reward.cpu()
        for name, value in zip(env.goal_space.group_names, fraction.tolist(), strict=True):
            rec[f"goal_reward/{name}"] = value
        records.append(rec)
        if on_cell is not None:
            on_cell(index, len(grid), rec)
    return records


def evaluation_table(records: Sequence[dict[str, Any]], title: str) -> Table:
    """:func:`evaluate`'s records as a table: one row per cell, every field but ``env_steps``."""
    table = Table(title=title)
    keys = [k for k in records[0] if k not in ("env_steps",)]
    for k in keys:
        table.add_column(k, justify="right")
    for rec in records:
        table.add_row(*[f"{rec[k]:.3f}" if isinstance(rec[k], float) else str(rec[k])
                        for k in keys])
    return table
