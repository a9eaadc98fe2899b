"""Shared set-up of the mjlab tests: a few Go1 envs on MuJoCo Warp's CPU path."""

from __future__ import annotations

from typing import Any

import torch
from mjlab.envs import ManagerBasedRlEnv
from mjlab.tasks.registry import load_env_cfg

from deimos import Interactions
from deimos.goals.recording import record_observed
from deimos.integrations.mjlab import DeimosVelocityCommand, deimos_terms, use_deimos_command

FLAT = "Mjlab-Velocity-Flat-Unitree-Go1"
ROUGH = "Mjlab-Velocity-Rough-Unitree-Go1"
SMALL_DEIMOS = dict(min_samples=4, buffer_size=64, minibatch_size=32, num_candidates=16,
                    hidden_dims=(16,))


def make_env(task: str = FLAT, num_envs: int = 4, *, episode_length_s: float | None = None,
             pushes: bool = False, seed: int = 0,
             **command: Any) -> tuple[ManagerBasedRlEnv, DeimosVelocityCommand]:
    """A Go1 velocity env whose ``twist`` command is DEIMOS's, reset once (as rsl_rl's wrapper
    does), with its term."""
    cfg = load_env_cfg(task)
    cfg.scene.num_envs = num_envs
    cfg.seed = seed
    if not pushes:  # random pushes would make terminations the test did not force
        cfg.events.pop("push_robot", None)
    if episode_length_s is not None:
        cfg.episode_length_s = episode_length_s
    command.setdefault("sampler", "uniform")
    use_deimos_command(cfg, **command)
    env = ManagerBasedRlEnv(cfg, device="cpu")
    env.reset()
    return env, deimos_terms(env)["twist"]


def record(term: DeimosVelocityCommand) -> list[Interactions]:
    """Capture (copies of) every batch of closed interactions the director hands its sampler."""
    return record_observed(term.director.sampler)


def zero_action(env: ManagerBasedRlEnv) -> torch.Tensor:
    """Hold the default posture (the robot stands)."""
    return torch.zeros(env.num_envs, env.action_manager.total_action_dim)


def flip(env: ManagerBasedRlEnv, ids: list[int]) -> None:
    """Turn robots ``ids`` upside down (half a turn about x), 0.3 m above where they are."""
    robot = env.scene["robot"]
    idx = torch.tensor(ids)
    pose = robot.data.root_link_pose_w[idx].clone()
    pose[:, 2] += 0.3
    pose[:, 3:] = torch.tensor([0.0, 1.0, 0.0, 0.0])
    robot.write_root_link_pose_to_sim(pose, env_ids=idx)


def command_columns(env: ManagerBasedRlEnv, group: str) -> slice:
    """Where the ``command`` term sits in a concatenated observation group."""
    om = env.observation_manager
    start = 0
    for name, dims in zip(om.active_terms[group], om.group_obs_term_dim[group], strict=True):
        width = int(torch.tensor(dims).prod())
        if name == "command":
            return slice(start, start + width)
        start += width
    raise AssertionError(f"group {group} has no command term")
