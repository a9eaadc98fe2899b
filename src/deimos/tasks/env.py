"""The batched MuJoCo goal-tracking task, an ``rsl_rl`` ``VecEnv`` whose goals come from a Director.

The env only orchestrates: physics (:mod:`~deimos.tasks.sim`), terminations, rewards with their
motion history, the terrain curriculum, the observation, and spawn and push events. One
:meth:`GoalTrackingEnv.step` (legged_gym's ``post_physics_step``) clips the actions, sets PD
targets ``a · action_scale + q₀``, pushes if due, steps ``decimation`` substeps and reads the
state; then it flags crashes and time-outs, computes rewards, records the curriculum's walk,
builds the observation (``s_t``, its command block holding ``g_t``) and lets the director
speak: envs that get a new goal see it in the same observation. Done envs reset last; their
first observation carries the director's initial goal as ``g_t`` before ``director.reset``
draws their first goals.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict
from torch import Tensor

from deimos.goals.checks import nonfinite_rows
from deimos.goals.director import Director
from deimos.goals.samplers.registry import hyperparameters, make_sampler
from deimos.tasks.commands import TaskCommands
from deimos.tasks.config import (
    EnvConfig,
    env_config_problems,
    goal_period_problem,
    sampler_settings,
)
from deimos.tasks.curriculum import TerrainCurriculum
from deimos.tasks.events import Pushes, draw_friction, spawn_states
from deimos.tasks.models import build_model
from deimos.tasks.motion_history import MotionHistory
from deimos.tasks.observations import ObservationBuilder
from deimos.tasks.rewards import RewardLedger, RewardParams
from deimos.tasks.sim import BatchSim, torch_threads
from deimos.tasks.terminations import EpisodeEndCounts, Terminations
from deimos.tasks.terrain import make_terrain

__all__ = ["GoalTrackingEnv"]


class GoalTrackingEnv(VecEnv):
    """A quadruped (``quad``) or quadruped-with-arm (``quad-arm``) tracking goals on terrain.

    Attributes:
        director: The :class:`~deimos.goals.director.Director` choosing every goal.
        goal_space: ``[-1, 1]^3`` (``vx, vy, yaw_rate``; group ``base``) or ``[-1, 1]^6`` (plus
            ``ee_x, ee_y, ee_z``; group ``arm``).
        command_space: The same goals in physical units (m/s, rad/s, m): ``commands`` is
            ``command_space.from_unit(goal_space.to_unit(goals))``, the one map between them.
        sim: The :class:`~deimos.tasks.sim.BatchSim`; ``mj_model`` its model.
        observations: The :class:`~deimos.tasks.observations.ObservationBuilder`
            (``obs_layout`` its layout table).
        rewards: The :class:`~deimos.tasks.rewards.RewardLedger`.
        curriculum: The :class:`~deimos.tasks.curriculum.TerrainCurriculum`.
        cfg: The :class:`~deimos.tasks.config.EnvConfig`.

    """

    def __init__(self, cfg: EnvConfig, *, sampler: str = "uniform",
                 sampler_kwargs: dict[str, Any] | None = None,
                 device: torch.device | str = "cpu") -> None:
        problems = env_config_problems(cfg)
        if problems:
            raise ValueError("invalid EnvConfig: " + "; ".join(problems))
        if (problem := goal_period_problem(cfg)) is not None:
            warnings.warn(problem, RuntimeWarning, stacklevel=2)
        self.cfg = cfg
        self.device = dev = torch.device(device)
        self.num_envs = e = cfg.num_envs
        self.terrain = make_terrain(cfg.terrain, cfg.terrain_heights, seed=cfg.seed)
        self.mj_model, self.spec = build_model(cfg.task, self.terrain.heights,
                                               self.terrain.horizontal_scale, cfg.physics)
        spec, m = self.spec, self.mj_model
        self.num_actions = nj = spec.num_joints
        self.max_episode_length = cfg.max_episode_length
        self.episode_length_buf = torch.zeros(e, dtype=torch.long, device=dev)
        # The env's own stream, independent of the sampler's (which is seeded by cfg.seed).
        env_seed = int(np.random.SeedSequence([cfg.seed, 1]).generate_state(1)[0])
        self.gen = torch.Generator().manual_seed(env_seed)

        self.sim = BatchSim(m, spec, self.terrain, e, cfg.decimation, cfg.control_dt,
                            cfg.nthread or min(os.cpu_count() or 1, 8),
                            cfg.randomization.friction, dev)
        f32 = {"dtype": torch.float32, "device": dev}
        self.default_dof_pos = torch.as_tensor(spec.default_pos, **f32)
        self.action_scale: float | Tensor = (
            spec.action_scale if isinstance(spec.action_scale, float)
            else torch.as_tensor(spec.action_scale, **f32))
        ranges = torch.as_tensor(m.jnt_range[1:1 + nj], **f32)
        mid, half = ranges.mean(dim=1), (ranges[:, 1] - ranges[:, 0]) / 2
        k = cfg.soft_dof_pos_limit
        self.dof_pos_soft_limits = torch.stack([mid - k * half, mid + k * half], dim=1)

        self.task_commands = tc = TaskCommands(cfg, spec.has_arm, dev)
        self.goal_space, self.command_space = tc.goal_space, tc.command_space
        self.command_obs_scale = tc.obs_scale

        self.observations = ObservationBuilder(cfg, spec, self.goal_space.dim, self.terrain,
                                               self.default_dof_pos, dev)
        self.obs_layout = self.observations.layout
        self.num_obs = self.observations.num_obs
        self._cmd_cols = self.observations.columns("commands")
        self.rewards = RewardLedger(cfg.reward_scales, self.goal_space.group_names,
                                    cfg.control_dt, e, dev)
        self._reward_params = RewardParams(cfg.control_dt, cfg.tracking_sigma,
                                           cfg.ee_tracking_sigma, cfg.base_height_target,
                                           cfg.feet_air_time_threshold)

        # --- the director; a sampler that judges goal rewards (cl) gets the task's true
        # per-step maximum unless it was given one: its default of 1.0 is never reached.
        kwargs = sampler_settings(cfg, sampler, sampler_kwargs)
        if "max_goal_reward" in hyperparameters(sampler):
            kwargs.setdefault("max_goal_reward", self.max_goal_reward.tolist())
        sampler_obj = make_sampler(sampler, self.goal_space, self.num_obs, device=dev,
                                   seed=cfg.seed, **kwargs)
        self.director = Director(sampler_obj, e, cfg.goal_period_steps, device=dev)

        self.actions = torch.zeros((e, nj), device=dev)
        self.history = MotionHistory(e, nj, self.default_dof_pos, self.dof_pos_soft_limits,
                                     cfg.control_dt)
        self.terminations = Terminations(self.terrain, cfg.max_tilt_deg, dev)
        self.counts = EpisodeEndCounts()
        self._tracking_sum = torch.zeros(self.goal_space.n_groups, device=dev)
        self._tracking_rows = 0
        self.pushes = Pushes(cfg.randomization, cfg.control_dt, e, self.gen)
        self.curriculum = TerrainCurriculum(self.terrain, e, cfg.terrain == "curriculum",
                                            cfg.max_init_terrain_level, self.gen, dev,
                                            cfg.demote_on_timeout, cfg.random_level_share)
        self.state: dict[str, Tensor] = {}
        """The last :meth:`~deimos.tasks.sim.BatchSim.read_state` of every env."""
        self.obs = torch.zeros(e, self.num_obs, device=dev)
        """The policy observation of every env now (also the director's ``s_t``)."""
        self.reset_envs(torch.arange(e), first=True)

    # ================================================================== rsl_rl API
    @staticmethod
    def observation_groups(obs: Tensor) -> TensorDict:
        """The rsl_rl observation groups of an observation batch: ``policy`` and ``critic``."""
        return TensorDict({"policy": obs, "critic": obs}, batch_size=[obs.shape[0]],
                          device=obs.device)

    def get_observations(self) -> TensorDict:
        """The observation groups: ``policy`` (also the director's ``s_t``) and ``critic``."""
        return self.observation_groups(self.obs)

    def step(self, actions: Tensor) -> tuple[TensorDict, Tensor, Tensor, dict]:
        """Advance every env by one control step (the module docstring gives the order).

        The env's own torch work runs on one intra-op thread: its tensors are small, and idle
        OpenMP threads spinning after parallel torch ops slow MuJoCo's thread pool
        (docs/measurements.md). The caller's thread count is restored on return.
        """
        with torch_threads(1):
            return self._step(actions)

    def _step(self, actions: Tensor) -> tuple[TensorDict, Tensor, Tensor, dict]:
        cfg = self.cfg
        if not isinstance(actions, Tensor):  # a numpy array or nested lists are fine too
            try:
                actions = torch.as_tensor(np.asarray(actions, dtype=np.float32))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"actions must be a tensor or an array of numbers, got "
                                 f"{type(actions).__name__}") from exc
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions have shape {tuple(actions.shape)}; expected "
                             f"({self.num_envs}, {self.num_actions})")
        bad = nonfinite_rows(actions)
        if bad:
            raise ValueError(f"actions are NaN/inf for env ids {bad[:20]}")
        self.actions = actions.detach().to(self.device, torch.float32).clamp(
            -cfg.clip_actions, cfg.clip_actions)
        targets = self.actions * self.action_scale + self.default_dof_pos
        self.sim.ctrl[:] = targets.cpu().numpy()
        self.pushes.maybe_push(self.sim.qvel)
        self.sim.simulate()
        self.episode_length_buf += 1
        st = self.sim.read_state()

        crashed, timed_out = self.terminations(st, self.episode_length_buf,
                                                self.max_episode_length)
        commands = self.commands
        inputs = self.history.reward_inputs(st, commands, self.actions, crashed)
        reward, goal_reward = self.rewards.step(inputs, self._reward_params,
                                                cfg.only_positive_rewards)
        self.history.advance(st, self.actions)
        self.last_goal_reward = goal_reward
        self._tracking_sum += goal_reward.sum(dim=0)
        self._tracking_rows += goal_reward.shape[0]
        """(E, n_groups) goal-matching reward of the last step (tracking terms x scale x dt)."""
        self.curriculum.record_walk(commands, st["base_lin_vel"], cfg.control_dt)
        self.state = st
        self.obs = self.observations.build(st, commands * self.command_obs_scale, self.actions,
                                           self.episode_length_buf, self.gen)

        goals, changed = self.director.step(self.obs, crashed, timed_out, goal_reward)
        if bool(changed.any()):  # the policy sees a new goal on the step it is drawn
            self.obs[changed, self._cmd_cols] = self.task_commands.block(goals[changed])
        done = crashed | timed_out
        extras: dict[str, Any] = {"time_outs": timed_out.clone(), "log": {}}
        self.counts.record(crashed, done)
        if bool(done.any()):
            ids = done.nonzero().flatten()
            extras["log"] = self._episode_log(ids, crashed)
            self.reset_envs(ids.cpu(), crashed=crashed[ids])
        return self.get_observations(), reward, done, extras

    # ================================================================== director
    def update_director(self) -> dict[str, float]:
        """Train the sampler (once per PPO iteration) and return its statistics.

        Besides the director's statistics: ``train/crashes_per_1k_steps`` and
        ``train/crash_share`` (crashes among episode ends) since the last call,
        ``train/<group>_tracking`` (the group's goal reward over its maximum, in [0, 1], over
        every env-step since the last call) and ``train/terrain_level`` (the curriculum's mean
        level now).
        """
        stats = {**self.director.update(), **self.counts.statistics()}
        if self._tracking_rows:
            fraction = self._tracking_sum / self._tracking_rows / self.max_goal_reward
            for group, value in zip(self.goal_space.group_names, fraction.tolist(), strict=True):
                stats[f"train/{group}_tracking"] = value
        self._tracking_sum.zero_()
        self._tracking_rows = 0
        stats["train/terrain_level"] = self.curriculum.mean_level
        return stats

    def statistic_names(self) -> tuple[str, ...]:
        """Every key :meth:`update_director` can return: the director's and ``train/*``."""
        return (*self.director.statistic_names(), *EpisodeEndCounts.NAMES,
                *(f"train/{g}_tracking" for g in self.goal_space.group_names),
                "train/terrain_level")

    @property
    def crash_count(self) -> int:
        """Crashes of every env since the env was made."""
        return self.counts.total_crashes

    @property
    def max_goal_reward(self) -> Tensor:
        """(n_groups,) the largest per-step goal reward of each group (perfect tracking)."""
        return torch.tensor(self.rewards.max_goal_reward(), device=self.device)

    def to_commands(self, goals: Tensor) -> Tensor:
        """Physical commands of goals of :attr:`goal_space` (``(..., G)``)."""
        return self.task_commands.to_commands(goals)

    @property
    def commands(self) -> Tensor:
        """Physical commands ``(E, 3 | 6)``: vx, vy (m/s), yaw rate (rad/s)[, ee target (m)]."""
        return self.to_commands(self.director.goals)

    # ================================================================== checkpoints
    def state_dict(self) -> dict[str, Any]:
        """What a checkpoint needs to continue: director, levels, RNG and the task version."""
        return {"director": self.director.state_dict(), **self.curriculum.state_dict(),
                "env_rng": self.gen.get_state(), "task_version": self.cfg.version}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output (checkpoints of any version so far) and respawn.

        The sampler, the levels and the RNG are restored; the envs respawn on their levels
        (no curriculum step) and draw first goals, as a fresh run's do.

        Raises:
            ValueError: For a checkpoint of another task version (one without the key is v1's).

        """
        version = state.get("task_version", "v1")
        if version != self.cfg.version:
            raise ValueError(f"the checkpoint is of task {version}, this env is task "
                             f"{self.cfg.version}: a policy trained on one task does not "
                             f"continue on the other (train with --task-version {version} to "
                             "continue it)")
        self.director.sampler.load_state_dict(state["director"]["sampler"])
        self.curriculum.load_state_dict(state)
        self.gen.set_state(state["env_rng"])
        self.reset_envs(torch.arange(self.num_envs), first=True)

    # ================================================================== resets
    def reset_envs(self, ids: Tensor, first: bool = False,
                   crashed: Tensor | None = None) -> None:
        """Start new episodes in envs ``ids``: curriculum step (unless ``first``), spawn, goals.

        ``crashed`` says which of them ended in a crash (the curriculum's demotion reads it).
        """
        if not first:
            self.curriculum.update(ids, crashed)
        rnd = self.cfg.randomization
        origins = self.curriculum.origins[ids].cpu().numpy().astype(np.float64)
        qpos, qvel = spawn_states(origins, self.mj_model, self.spec, self.terrain, rnd, self.gen)
        friction = draw_friction(ids.numel(), rnd, self.gen)
        self.sim.place(ids.numpy(), qpos, qvel, friction)
        self.episode_length_buf[ids] = 0
        self.actions[ids] = 0.0
        self.history.reset(ids)
        self.curriculum.reset_walk(ids)
        self.rewards.reset(ids)
        self.state = st = self.sim.read_state()
        dev_ids = ids.to(self.device)
        rows = {k: (v[dev_ids] if v is not None else None) for k, v in st.items()}
        # s_t of the first interaction: the spawn state with the window's g_t (the director's
        # initial goal) as its command, not the previous episode's last goal.
        initial = self.task_commands.block(self.director.initial_goal).expand(len(dev_ids), -1)
        obs = self.observations.build(rows, initial, self.actions[dev_ids],
                                      self.episode_length_buf[dev_ids], self.gen)
        goals = self.director.reset(dev_ids, obs)
        obs[:, self._cmd_cols] = self.task_commands.block(goals)
        self.obs[dev_ids] = obs

    def _episode_log(self, ids: Tensor, crashed: Tensor) -> dict[str, float]:
        log = self.rewards.episode_means(ids, self.cfg.episode_length_s)
        log["Episode/crash_fraction"] = float(crashed[ids].float().mean())
        log["Episode/terrain_level"] = self.curriculum.mean_level
        return log
