"""The paper's evaluation protocol (§4, appendix 7.2.3) on a policy.

Deterministic policy (the actor's mean action); domain, friction and push randomisation and
observation noise off; goals uniform over G; goal period T ∈ {0.5, 2, 10} s; terrain easy,
medium, hard; a fixed number of env-steps per (T, terrain) cell. A crashed robot is reset and
the count goes on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from deimos.goals.checks import count_problems
from deimos.tasks import EnvConfig, evaluation_overrides, make_env

__all__ = ["EvalConfig", "evaluate"]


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
    cells: tuple[tuple[str, float], ...] = ()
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


def evaluate(policy: Callable[[Tensor], Tensor], task: str,
             cfg: EvalConfig | None = None,
             cells: Sequence[tuple[str, float]] | None = None,
             nthread: int = 0) -> list[dict[str, float | str]]:
    """Run the protocol; one record per (terrain, T) cell.

    Args:
        policy: Maps the observation ``(E, obs_dim)`` to actions (deterministic).
        task: ``"quad"`` or ``"quad-arm"``.
        cfg: Cells and budget.
        cells: Optional explicit ``(terrain, T)`` list instead of ``cfg.grid``.
        nthread: MuJoCo threads of the evaluation envs (0: every core).

    Returns:
        Records with ``terrain``, ``goal_period``, ``crashes`` (count), ``episode_length_s``
        (mean over finished episodes, or the cell's duration if none finished),
        ``goal_reward/<group>`` (mean per-step goal reward as a fraction of its maximum) and
        ``env_steps``.

    """
    cfg = cfg or EvalConfig()
    grid = list(cells) if cells is not None else cfg.grid
    seconds = math.ceil(cfg.env_steps / cfg.num_envs) * EnvConfig().control_dt
    too_long = [p for _, p in grid if p >= seconds]
    if too_long:
        raise ValueError(
            f"evaluation: env_steps={cfg.env_steps} over num_envs={cfg.num_envs} gives "
            f"{seconds:.2f} s per env, not longer than the goal period T={max(too_long)} s: the "
            "goal would never change in that cell; raise env_steps or lower num_envs")
    records: list[dict[str, float | str]] = []
    for terrain, period in grid:
        env = make_env(task, cfg.num_envs, sampler="uniform", terrain=terrain,
                       goal_period=period, seed=cfg.seed, nthread=nthread,
                       **evaluation_overrides())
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
    return records
