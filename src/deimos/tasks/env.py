"""The batched MuJoCo goal-tracking task, an ``rsl_rl`` ``VecEnv`` whose goals come from a Director.

All envs step as one :class:`mujoco.batch.Batch` on a C thread pool; observations, rewards and
terminations are vectorised torch over envs (no Python loop over envs in the hot path).

Order of one :meth:`GoalTrackingEnv.step` (legged_gym's ``post_physics_step``):

1. clip actions, set PD targets ``a · action_scale + q₀``, step ``decimation`` substeps;
2. read the state, compute base velocities, gravity, contacts, end-effector position;
3. crashes (trunk or arm link touches the terrain, or the trunk tilts past ``max_tilt_deg``)
   and time-outs (``episode_length_s``), reward terms (scaled by ``dt``), per-group goal reward;
4. observations, then ``director.step(obs, crashed, timed_out, goal_reward)`` (which draws new
   goals where a goal period ended);
5. reset crashed and timed-out envs (terrain curriculum, spawn, randomisation), draw their
   first goals with ``director.reset`` and recompute their observations.

Terrain curriculum (legged_gym's rule, with the walk measured along the commands): at a reset,
a robot that made more than half a tile of *progress* (its planar velocity projected on the
commanded direction, integrated) moves up a level; one that made less than half of its
*commanded distance* over the time it lived moves down, so a robot that walks as commanded
keeps its level even if it falls. Robots that pass the top level go to a random level. Why
this differs from legged_gym: docs/measurements.md.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict
from torch import Tensor

from deimos.goals.checks import nonfinite_rows
from deimos.goals.director import Director
from deimos.goals.samplers.registry import hyperparameters, make_sampler
from deimos.goals.space import GoalSpace
from deimos.tasks.config import GOAL_TERMS, EnvConfig
from deimos.tasks.models import build_model
from deimos.tasks.rewards import RewardInputs, compute_terms, quat_rotate_inverse
from deimos.tasks.terrain import PRESETS, make_terrain

__all__ = ["GoalTrackingEnv"]


def _check_config(cfg: EnvConfig) -> None:
    problems = []
    if cfg.task not in ("quad", "quad-arm"):
        problems.append(f"task={cfg.task!r} (known: 'quad', 'quad-arm')")
    if cfg.terrain != "curriculum" and cfg.terrain not in PRESETS:
        problems.append(f"terrain={cfg.terrain!r} (known: 'curriculum', {', '.join(PRESETS)})")
    if not (isinstance(cfg.num_envs, int) and cfg.num_envs >= 1):
        problems.append(f"num_envs={cfg.num_envs!r} (an int >= 1)")
    if not (cfg.goal_period > 0 and math.isfinite(cfg.goal_period)):
        problems.append(f"goal_period={cfg.goal_period!r} (> 0)")
    else:
        steps = cfg.goal_period / cfg.control_dt
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps) or round(steps) < 1:
            below, above = math.floor(steps), math.floor(steps) + 1
            valid = [f"{n * cfg.control_dt:g}" for n in (below, above) if n >= 1]
            problems.append(f"goal_period={cfg.goal_period!r} is not a whole number of "
                            f"{cfg.control_dt:g} s control steps (nearest: {' or '.join(valid)})")
    if not (cfg.gait_clock_hz >= 0 and math.isfinite(cfg.gait_clock_hz)):
        problems.append(f"gait_clock_hz={cfg.gait_clock_hz!r} (>= 0; 0 for no clock)")
    if not cfg.episode_length_s >= cfg.control_dt:
        problems.append(f"episode_length_s={cfg.episode_length_s!r} (>= one control step)")
    unknown = sorted(set(cfg.reward_scales) - set(_ALL_TERMS))
    if unknown:
        problems.append(f"reward_scales has unknown terms {unknown} (known: "
                        f"{', '.join(sorted(_ALL_TERMS))})")
    bad = sorted(t for t, v in cfg.reward_scales.items()
                 if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v))
    if bad:
        problems.append("reward_scales must be finite numbers, got "
                        + ", ".join(f"{t}={cfg.reward_scales[t]!r}" for t in bad))
    if problems:
        raise ValueError("invalid EnvConfig: " + "; ".join(problems))


@contextmanager
def _torch_threads(n: int) -> Iterator[None]:
    """Run a block with ``n`` torch intra-op threads, restoring the previous count after."""
    previous = torch.get_num_threads()
    if previous != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if previous != n:
            torch.set_num_threads(previous)


_FOOTPRINT = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 3), np.linspace(-0.25, 0.25, 3),
                                  indexing="ij")).reshape(2, -1)
"""x, y offsets (m) around the base where the ground is probed for the spawn height."""

_ALL_TERMS = ("action_rate", "ang_vel_xy", "base_height", "collision", "dof_acc", "dof_vel",
              "feet_air_time", "feet_stumble", "lin_vel_z", "orientation", "stand_still",
              "termination", "torques", "dof_pos_limits", "tracking_ang_vel",
              "tracking_lin_vel", "tracking_lin_vel_arm")


class GoalTrackingEnv(VecEnv):
    """A quadruped (``quad``) or quadruped-with-arm (``quad-arm``) tracking goals on terrain.

    Attributes:
        director: The :class:`~deimos.goals.director.Director` choosing every goal.
        goal_space: ``[-1, 1]^3`` (``vx, vy, yaw_rate``; group ``base``) or ``[-1, 1]^6`` (plus
            ``ee_x, ee_y, ee_z``; group ``arm``).
        mj_model: The compiled ``mujoco.MjModel``.
        cfg: The :class:`~deimos.tasks.config.EnvConfig`.

    """

    def __init__(self, cfg: EnvConfig, *, sampler: str = "uniform",
                 sampler_kwargs: dict[str, Any] | None = None,
                 device: torch.device | str = "cpu") -> None:
        _check_config(cfg)
        self.cfg = cfg
        self.device = torch.device(device)
        self.num_envs = e = cfg.num_envs
        self.terrain = make_terrain(cfg.terrain, seed=cfg.seed)
        self.mj_model, self.spec = build_model(cfg.task, self.terrain.heights,
                                               self.terrain.horizontal_scale)
        spec, m = self.spec, self.mj_model
        self.num_actions = nj = spec.num_joints
        self.max_episode_length = cfg.max_episode_length
        self.episode_length_buf = torch.zeros(e, dtype=torch.long, device=self.device)
        # The env's own stream, independent of the sampler's (which is seeded by cfg.seed).
        env_seed = int(np.random.SeedSequence([cfg.seed, 1]).generate_state(1)[0])
        self.gen = torch.Generator().manual_seed(env_seed)

        # --- physics
        nthread = cfg.nthread or min(os.cpu_count() or 1, 8)
        self.batch = mujoco.batch.Batch(m, nsim=e, nthread=nthread)
        self._qpos, self._qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self._ctrl = self.batch.bind("ctrl")
        self._time = self.batch.bind("time")
        self._sensordata = self.batch.bind("sensordata")  # current after forward() at resets
        # Per-substep records of one control step: contacts count if they occur in any
        # substep (each state is seen once, one substep behind, as MuJoCo sensors are).
        self._record: dict[str, np.ndarray] = {
            "sensordata": np.zeros((e, cfg.decimation, m.nsensordata)),
            "actuator_force": np.zeros((e, cfg.decimation, m.nu))}
        self._ground_friction = (self.batch.expand("geom_friction")
                                 if cfg.randomization.friction else None)
        self._terrain_geom = m.geom("terrain").id

        def adr(name: str) -> int:
            return int(m.sensor(name).adr[0])
        self._crash_sensors = [adr(f"{b}_contact") for b in spec.crash_bodies]
        self._penalised_sensors = [adr(f"{b}_contact") for b in spec.penalised_bodies]
        self._foot_sensors = [adr(f"{b}_contact") for b in spec.foot_bodies]
        self._ee_sensor = adr("ee_pos") if spec.has_arm else None
        f32 = {"dtype": torch.float32, "device": self.device}
        self.default_dof_pos = torch.as_tensor(spec.default_pos, **f32)
        ranges = torch.as_tensor(m.jnt_range[1:1 + nj], **f32)
        mid, half = ranges.mean(dim=1), (ranges[:, 1] - ranges[:, 0]) / 2
        k = cfg.soft_dof_pos_limit
        self.dof_pos_soft_limits = torch.stack([mid - k * half, mid + k * half], dim=1)

        # --- goals
        if spec.has_arm:
            self.goal_space = GoalSpace.symmetric(
                6, names=["vx", "vy", "yaw_rate", "ee_x", "ee_y", "ee_z"],
                groups={"base": [0, 1, 2], "arm": [3, 4, 5]})
        else:
            self.goal_space = GoalSpace.symmetric(3, names=["vx", "vy", "yaw_rate"],
                                                  groups={"base": [0, 1, 2]})
        # Goals in [-1, 1] map affinely to commands: velocities scale, the ee box is centred.
        gain = [cfg.lin_vel_range, cfg.lin_vel_range, cfg.yaw_rate_range]
        offset = [0.0, 0.0, 0.0]
        obs_scale = [cfg.lin_vel_scale, cfg.lin_vel_scale, cfg.ang_vel_scale]
        if spec.has_arm:
            gain += [(h - lo) / 2 for lo, h in zip(cfg.ee_low, cfg.ee_high, strict=True)]
            offset += [(h + lo) / 2 for lo, h in zip(cfg.ee_low, cfg.ee_high, strict=True)]
            obs_scale += [1.0, 1.0, 1.0]
        self._cmd_gain = torch.tensor(gain, **f32)
        self._cmd_offset = torch.tensor(offset, **f32)
        self._cmd_obs_scale = torch.tensor(obs_scale, **f32)
        gx, gy = torch.meshgrid(torch.tensor(cfg.height_scan_x), torch.tensor(cfg.height_scan_y),
                                indexing="ij")
        self._scan_points = torch.stack([gx.flatten(), gy.flatten()], dim=1).float()
        self._scan_np = self._scan_points.T.numpy().copy()  # (2, 187) float32
        self.obs_layout = self._observation_layout()
        """``(block, width, noise)`` of the observation, in column order: one table that sizes
        the observation, orders its blocks and gives their noise (``_observation_layout``)."""
        self.num_obs = sum(width for _, width, _ in self.obs_layout)
        start = 0
        for block, width, _ in self.obs_layout:
            if block == "commands":
                self._cmd_cols = slice(start, start + width)
            start += width
        self._noise_vec = self._noise_vector()

        # --- reward bookkeeping
        self._terms = tuple(t for t, s in cfg.reward_scales.items() if s != 0.0)
        for group, terms in GOAL_TERMS.items():  # goal terms are computed even at scale 0
            if group in self.goal_space.groups:
                self._terms += tuple(t for t in terms if t not in self._terms)
        self._scales = {t: cfg.reward_scales.get(t, 0.0) * cfg.control_dt for t in self._terms}
        self.episode_sums = {t: torch.zeros(e, device=self.device) for t in self._terms}

        # --- the director; a sampler that judges goal rewards (cl) gets the task's true
        # per-step maximum unless it was given one: its default of 1.0 is never reached.
        kwargs = dict(sampler_kwargs or {})
        if "max_goal_reward" in hyperparameters(sampler):
            kwargs.setdefault("max_goal_reward", self.max_goal_reward.tolist())
        sampler_obj = make_sampler(sampler, self.goal_space, self.num_obs, device=self.device,
                                   seed=cfg.seed, **kwargs)
        self.director = Director(sampler_obj, e, cfg.goal_period_steps, device=self.device)

        # --- per-env buffers
        z = torch.zeros
        self.actions = z((e, nj), device=self.device)
        self.last_actions = z((e, nj), device=self.device)
        self.last_dof_vel = z((e, nj), device=self.device)
        self.feet_air_time = z((e, 4), device=self.device)
        self.last_contacts = z((e, 4), dtype=torch.bool, device=self.device)
        self.commanded_distance = z(e, device=self.device)
        self.progress = z(e, device=self.device)
        """Metres walked along the commanded direction this episode (the curriculum's walk)."""
        self.crash_count = 0
        self._iteration_counts = {"steps": 0, "crashes": 0, "episode_ends": 0}
        """Control steps, crashes and episode ends since the last :meth:`update_director`."""
        self._steps_since_push = 0
        rows, cols = self.terrain.tile_centres.shape[:2]
        self._tile_centres = torch.as_tensor(self.terrain.tile_centres, **f32)
        nx, ny = self.terrain.heights.shape
        hs = self.terrain.horizontal_scale
        ox, oy = self.terrain.origin
        self._map_low = torch.tensor([ox + 1.0, oy + 1.0], **f32)
        self._map_high = torch.tensor([ox + (nx - 1) * hs - 1.0, oy + (ny - 1) * hs - 1.0],
                                      **f32)
        if cfg.terrain == "curriculum":
            top = min(cfg.max_init_terrain_level, rows - 1)
            self.terrain_levels = torch.randint(0, top + 1, (e,), generator=self.gen)
        else:
            self.terrain_levels = torch.arange(e) % rows
        self.terrain_types = (torch.arange(e) // rows) % cols if cfg.terrain != "curriculum" \
            else torch.arange(e) % cols
        self.env_origins = self._tile_centres[self.terrain_levels, self.terrain_types].clone()
        self._last_director_stats: dict[str, float] = {}
        self._reset_envs(torch.arange(e), first=True)

    # ================================================================== rsl_rl API
    @staticmethod
    def observation_groups(obs: Tensor) -> TensorDict:
        """The rsl_rl observation groups of an observation batch: ``policy`` and ``critic``."""
        return TensorDict({"policy": obs, "critic": obs}, batch_size=[obs.shape[0]],
                          device=obs.device)

    def get_observations(self) -> TensorDict:
        """The observation groups: ``policy`` (also the director's ``s_t``) and ``critic``."""
        return self.observation_groups(self._obs)

    def step(self, actions: Tensor) -> tuple[TensorDict, Tensor, Tensor, dict]:
        """Advance every env by one control step (see the module docstring for the order).

        The env's own torch work runs on one intra-op thread: its tensors are small, and idle
        OpenMP threads spinning after parallel torch ops were measured to slow MuJoCo's thread
        pool by ~20 % (env.step at E=256: 0.68 -> 0.85 of the raw physics rate). The caller's
        thread count is restored on return.
        """
        with _torch_threads(1):
            return self._step(actions)

    def _step(self, actions: Tensor) -> tuple[TensorDict, Tensor, Tensor, dict]:
        cfg, spec = self.cfg, self.spec
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions have shape {tuple(actions.shape)}; expected "
                             f"({self.num_envs}, {self.num_actions})")
        bad = nonfinite_rows(actions)
        if bad:
            raise ValueError(f"actions are NaN/inf for env ids {bad[:20]}")
        self.actions = actions.detach().to(self.device, torch.float32).clamp(
            -cfg.clip_actions, cfg.clip_actions)
        targets = self.actions * spec.action_scale + self.default_dof_pos
        self._ctrl[:] = targets.cpu().numpy()
        self._push_if_due()
        self._simulate()
        self.episode_length_buf += 1
        st = self._read_state()

        crashed = st["crash_contact"] | (st["projected_gravity"][:, 2]
                                         > -math.cos(math.radians(cfg.max_tilt_deg)))
        # Leaving the map (within 1 m of the heightfield's edge) ends the episode like a
        # time-out: not the policy's failure, bootstrapped by PPO, censored for the director.
        xy = st["base_pos"][:, :2]
        off_map = ((xy < self._map_low) | (xy > self._map_high)).any(dim=1)
        timed_out = ((self.episode_length_buf >= self.max_episode_length) | off_map) & ~crashed
        commands = self.commands
        contact_filt = st["foot_contact"] | self.last_contacts
        first_contact = (self.feet_air_time > 0) & contact_filt
        self.feet_air_time += cfg.control_dt
        inputs = RewardInputs(
            base_lin_vel=st["base_lin_vel"], base_ang_vel=st["base_ang_vel"],
            projected_gravity=st["projected_gravity"], base_height=st["base_height"],
            commands=commands, ee_pos=st["ee_pos"], dof_pos=st["dof_pos"],
            dof_vel=st["dof_vel"], last_dof_vel=self.last_dof_vel,
            default_dof_pos=self.default_dof_pos, dof_pos_soft_limits=self.dof_pos_soft_limits,
            torques=st["torques"], actions=self.actions, last_actions=self.last_actions,
            penalised_contacts=st["penalised_contacts"], foot_contact=st["foot_contact"],
            first_contact=first_contact, feet_air_time=self.feet_air_time, terminated=crashed)
        terms = compute_terms(inputs, cfg.control_dt, cfg.tracking_sigma, cfg.ee_tracking_sigma,
                              cfg.base_height_target, self._terms)
        self.feet_air_time *= (~contact_filt).float()
        self.last_contacts = st["foot_contact"]
        reward = torch.zeros(self.num_envs, device=self.device)
        for name, value in terms.items():
            scaled = value * self._scales[name]
            reward += scaled
            self.episode_sums[name] += scaled
        if cfg.only_positive_rewards:
            reward = reward.clamp(min=0.0)
        goal_reward = torch.stack(
            [sum(terms[t] * self._scales[t] for t in GOAL_TERMS[g])
             for g in self.goal_space.group_names], dim=1)
        self.last_goal_reward = goal_reward
        """(E, n_groups) goal-matching reward of the last step (tracking terms x scale x dt)."""
        speed = torch.linalg.norm(commands[:, :2], dim=1)
        self.commanded_distance += speed * cfg.control_dt
        along = (st["base_lin_vel"][:, :2] * commands[:, :2]).sum(dim=1) / speed.clamp(min=1e-6)
        self.progress += along * cfg.control_dt
        self.last_actions = self.actions.clone()
        self.last_dof_vel = st["dof_vel"].clone()
        self._state = st
        self._obs = self._compute_obs(st)

        _, changed = self.director.step(self._obs, crashed, timed_out, goal_reward)
        if bool(changed.any()):  # the policy sees a new goal on the step it is drawn
            self._obs[changed, self._cmd_cols] = self._scaled_commands()[changed]
        done = crashed | timed_out
        extras: dict[str, Any] = {"time_outs": timed_out.clone(), "log": {}}
        self.crash_count += int(crashed.sum())
        counts = self._iteration_counts
        counts["steps"] += self.num_envs
        counts["crashes"] += int(crashed.sum())
        counts["episode_ends"] += int(done.sum())
        if bool(done.any()):
            ids = done.nonzero().flatten()
            extras["log"] = self._episode_log(ids, crashed)
            self._reset_envs(ids.cpu())
        extras["log"].update(self._last_director_stats)
        return self.get_observations(), reward, done, extras

    def _simulate(self) -> None:
        """``decimation`` physics substeps for every env, recording sensors per substep."""
        start = self._time.copy()
        try:
            self.batch.rollout(self.cfg.decimation, record=tuple(self._record),
                               out=self._record)
        except mujoco.batch.SimulationError as exc:
            raise RuntimeError(f"MuJoCo failed in envs {list(exc.ids)[:20]}: "
                               f"{self.batch.error(int(exc.ids[0]))}") from exc
        # A simulation whose warnings rise (e.g. unstable accelerations) stops stepping.
        stalled = np.abs(self._time - start - self.cfg.control_dt) > 1e-9
        bad = stalled | ~np.isfinite(self._qpos).all(axis=1) | ~np.isfinite(self._qvel).all(axis=1)
        if bad.any():
            raise RuntimeError(f"simulation blew up (MuJoCo warning or NaN state) in envs "
                               f"{np.flatnonzero(bad).tolist()[:20]}")

    # ================================================================== director
    def update_director(self) -> dict[str, float]:
        """Train the sampler (once per PPO iteration); its statistics join ``extras['log']``.

        Besides the director's statistics: ``train/crashes_per_1k_steps`` and
        ``train/crash_share`` (crashes among episode ends) since the last call, and
        ``train/terrain_level`` (the curriculum's mean level now).
        """
        stats = self.director.update()
        counts = self._iteration_counts
        if counts["steps"]:
            stats["train/crashes_per_1k_steps"] = 1000.0 * counts["crashes"] / counts["steps"]
        if counts["episode_ends"]:
            stats["train/crash_share"] = counts["crashes"] / counts["episode_ends"]
        stats["train/terrain_level"] = float(self.terrain_levels.float().mean())
        self._iteration_counts = dict.fromkeys(counts, 0)
        self._last_director_stats = dict(stats)
        return stats

    def statistic_names(self) -> tuple[str, ...]:
        """Every key :meth:`update_director` can return: the director's and ``train/*``."""
        return (*self.director.statistic_names(), "train/crashes_per_1k_steps",
                "train/crash_share", "train/terrain_level")

    @property
    def max_goal_reward(self) -> Tensor:
        """(n_groups,) the largest per-step goal reward of each group (perfect tracking)."""
        return torch.tensor([sum(self._scales[t] for t in GOAL_TERMS[g])
                             for g in self.goal_space.group_names], device=self.device)

    @property
    def commands(self) -> Tensor:
        """Physical commands ``(E, 3 | 6)``: vx, vy (m/s), yaw rate (rad/s)[, ee target (m)]."""
        return self.director.goals * self._cmd_gain + self._cmd_offset

    # ================================================================== state and observations
    def _read_state(self) -> dict[str, Tensor]:
        f = {"dtype": torch.float32, "device": self.device}

        def grab(arr: np.ndarray) -> Tensor:  # a float32 copy of a live MuJoCo array
            return torch.from_numpy(arr.astype(np.float32)).to(self.device)
        qpos, qvel = grab(self._qpos), grab(self._qvel)
        sens_steps = grab(self._record["sensordata"])
        sens, touched = sens_steps[:, -1], (sens_steps > 0).any(dim=1)
        quat = qpos[:, 3:7]
        gravity = torch.tensor([[0.0, 0.0, -1.0]], **f).expand(self.num_envs, 3)
        ground = self._ground_height(qpos[:, 0], qpos[:, 1])
        return {
            "qpos": qpos, "qvel": qvel, "quat": quat,
            "base_pos": qpos[:, :3],
            "base_lin_vel": quat_rotate_inverse(quat, qvel[:, :3]),
            "base_ang_vel": qvel[:, 3:6],  # MuJoCo's free-joint angular velocity: body frame
            "projected_gravity": quat_rotate_inverse(quat, gravity),
            "base_height": qpos[:, 2] - ground,
            "dof_pos": qpos[:, 7:], "dof_vel": qvel[:, 6:],
            "torques": grab(self._record["actuator_force"][:, -1]),
            "crash_contact": touched[:, self._crash_sensors].any(dim=1),
            "penalised_contacts": touched[:, self._penalised_sensors],
            "foot_contact": touched[:, self._foot_sensors],
            "ee_pos": (sens[:, self._ee_sensor:self._ee_sensor + 3]
                       if self._ee_sensor is not None else None),
        }

    def _ground_height(self, x: Tensor, y: Tensor) -> Tensor:
        h = self.terrain.height_at(x.cpu().numpy(), y.cpu().numpy())
        return torch.as_tensor(h, dtype=torch.float32, device=self.device)

    def _height_scan(self, st: dict[str, Tensor]) -> Tensor:
        """legged_gym's height measurements, ``clip(z_base - 0.5 - h, -1, 1) · scale``.

        Sampled on the 17 x 11 grid turned by the base's yaw, in numpy float32 (small
        elementwise torch ops cost more here than the lookups themselves).
        """
        q = st["quat"].cpu().numpy()
        pos = st["base_pos"].cpu().numpy()
        yaw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]),
                         1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        px, py = self._scan_np[0], self._scan_np[1]
        wx = pos[:, :1] + c * px - s * py
        wy = pos[:, 1:2] + s * px + c * py
        h = self.terrain.height_at(wx, wy)
        scan = np.clip(pos[:, 2:3] - 0.5 - h, -1.0, 1.0) * np.float32(self.cfg.height_scale)
        return torch.from_numpy(scan).to(self.device)

    def _scaled_commands(self, ids: Tensor | None = None) -> Tensor:
        """Commands as the policy sees them (legged_gym's ``commands_scale``)."""
        cmd = self.commands if ids is None else self.commands[ids]
        return cmd * self._cmd_obs_scale

    def _compute_obs(self, st: dict[str, Tensor], ids: Tensor | None = None) -> Tensor:
        """Observations of all envs, or of the envs ``ids`` (rows in that order)."""
        cfg = self.cfg
        if ids is not None:
            st = {k: (v[ids] if v is not None else None) for k, v in st.items()}
        actions = self.actions if ids is None else self.actions[ids]
        blocks = {"base_lin_vel": st["base_lin_vel"] * cfg.lin_vel_scale,
                  "base_ang_vel": st["base_ang_vel"] * cfg.ang_vel_scale,
                  "projected_gravity": st["projected_gravity"],
                  "commands": self._scaled_commands(ids),
                  "dof_pos": (st["dof_pos"] - self.default_dof_pos) * cfg.dof_pos_scale,
                  "dof_vel": st["dof_vel"] * cfg.dof_vel_scale, "actions": actions,
                  "ee_pos": st["ee_pos"], "height_scan": self._height_scan(st)}
        if cfg.gait_clock_hz > 0:
            clock = self.episode_length_buf if ids is None else self.episode_length_buf[ids]
            phase = (2 * math.pi * cfg.gait_clock_hz * cfg.control_dt) * clock.float()
            blocks["gait_clock"] = torch.stack([phase.sin(), phase.cos()], dim=1)
        parts = [blocks[block] for block, _, _ in self.obs_layout]
        obs = torch.cat(parts, dim=1)
        if cfg.noise.enabled:
            u = torch.rand(obs.shape, generator=self.gen).to(self.device) * 2 - 1
            obs = obs + u * self._noise_vec
        return obs.clamp(-cfg.clip_observations, cfg.clip_observations)

    def _observation_layout(self) -> list[tuple[str, int, float]]:
        """``(block, width, noise)`` of each observation block, in column order.

        ``noise`` is the half-width of the uniform noise per element, in observation units
        (legged_gym's ``noise_scales`` times the block's scale), before ``noise.level``.
        """
        n, cfg, nj = self.cfg.noise, self.cfg, self.num_actions
        layout = [("base_lin_vel", 3, n.lin_vel * cfg.lin_vel_scale),
                  ("base_ang_vel", 3, n.ang_vel * cfg.ang_vel_scale),
                  ("projected_gravity", 3, n.gravity),
                  ("commands", self.goal_space.dim, 0.0),
                  ("dof_pos", nj, n.dof_pos * cfg.dof_pos_scale),
                  ("dof_vel", nj, n.dof_vel * cfg.dof_vel_scale),
                  ("actions", nj, 0.0)]
        if self.spec.has_arm:
            layout.append(("ee_pos", 3, n.ee_pos))
        layout.append(("height_scan", self._scan_points.shape[0], n.height * cfg.height_scale))
        if cfg.gait_clock_hz > 0:
            layout.append(("gait_clock", 2, 0.0))
        return layout

    def _noise_vector(self) -> Tensor:
        per_column = [noise for _, width, noise in self.obs_layout for _ in range(width)]
        return torch.tensor(per_column, device=self.device) * self.cfg.noise.level

    # ================================================================== resets
    def _update_terrain_curriculum(self, ids: Tensor) -> None:
        if self.cfg.terrain != "curriculum":
            return
        walked = self.progress[ids].cpu()
        # Judged over the time the robot lived: a crash is not by itself a demotion.
        commanded = self.commanded_distance[ids].cpu()
        up = walked > self.terrain.tile_size / 2
        down = (walked < commanded * 0.5) & ~up
        levels = self.terrain_levels[ids] + up.long() - down.long()
        top = self._tile_centres.shape[0]
        levels = torch.where(levels >= top, torch.randint(0, top, levels.shape,
                                                          generator=self.gen), levels)
        self.terrain_levels[ids] = levels.clamp(min=0)
        self.env_origins[ids] = self._tile_centres[self.terrain_levels[ids],
                                                   self.terrain_types[ids]]

    def _reset_envs(self, ids: Tensor, first: bool = False) -> None:
        rnd, spec = self.cfg.randomization, self.spec
        if not first:
            self._update_terrain_curriculum(ids)
        n = ids.numel()
        idx = ids.numpy()
        origin = self.env_origins[ids].cpu().numpy().astype(np.float64)
        qpos = np.zeros((n, self.mj_model.nq))
        qvel = np.zeros((n, self.mj_model.nv))
        qpos[:, :2] = origin[:, :2]
        qpos[:, 3] = 1.0
        qpos[:, 7:] = spec.default_pos
        if rnd.init_state:
            u = torch.rand((n, 2 + spec.num_joints + 6), generator=self.gen).numpy()
            qpos[:, :2] += u[:, :2] * 2 - 1
            qpos[:, 7:] = spec.default_pos * (0.5 + u[:, 2:2 + spec.num_joints])
            qvel[:, :6] = u[:, 2 + spec.num_joints:] - 0.5
            lo, hi = self.mj_model.jnt_range[1:, 0], self.mj_model.jnt_range[1:, 1]
            qpos[:, 7:] = np.clip(qpos[:, 7:], lo, hi)
        # Stand on the highest ground under the footprint (rough tiles are not flat).
        fx = qpos[:, :1] + _FOOTPRINT[0]
        fy = qpos[:, 1:2] + _FOOTPRINT[1]
        qpos[:, 2] = self.terrain.height_at(fx, fy).max(axis=1) + spec.trunk_height + 0.03
        self._qpos[idx] = qpos
        self._qvel[idx] = qvel
        self._ctrl[idx] = spec.default_pos
        if self._ground_friction is not None:
            lo, hi = rnd.friction_range
            mu = lo + (hi - lo) * torch.rand(n, generator=self.gen).numpy()
            self._ground_friction[idx, self._terrain_geom, 0] = mu
        self.batch.forward(ids=idx, stage=int(mujoco.mjtStage.mjSTAGE_VEL))
        # Sensors of the fresh spawn state stand in for the substep records of these envs.
        self._record["sensordata"][idx] = self._sensordata[idx][:, None, :]
        self._record["actuator_force"][idx] = 0.0
        self.episode_length_buf[ids] = 0
        self.actions[ids] = 0.0
        self.last_actions[ids] = 0.0
        self.last_dof_vel[ids] = 0.0
        self.feet_air_time[ids] = 0.0
        self.last_contacts[ids] = False
        self.commanded_distance[ids] = 0.0
        self.progress[ids] = 0.0
        for s in self.episode_sums.values():
            s[ids] = 0.0
        st = self._read_state()
        self._state = st
        dev_ids = ids.to(self.device)
        obs = self._compute_obs(st, dev_ids)
        # s_t of the first interaction: the spawn state with the window's g_t (the director's
        # initial goal) as its command, not the previous episode's last goal.
        initial = self.director.initial_goal * self._cmd_gain + self._cmd_offset
        obs[:, self._cmd_cols] = initial * self._cmd_obs_scale
        self.director.reset(dev_ids, obs)
        # The observation carries the new first goals (commands are noise-free).
        obs[:, self._cmd_cols] = self._scaled_commands(dev_ids)
        if first:
            self._obs = obs
        else:
            self._obs[dev_ids] = obs

    def _episode_log(self, ids: Tensor, crashed: Tensor) -> dict[str, float]:
        log = {f"Episode_Reward/{t}": float(s[ids].mean()) / self.cfg.episode_length_s
               for t, s in self.episode_sums.items()}
        log["Episode/crash_fraction"] = float(crashed[ids].float().mean())
        log["Episode/terrain_level"] = float(self.terrain_levels.float().mean())
        return log

    def _push_if_due(self) -> None:
        rnd = self.cfg.randomization
        if not rnd.push_robots:
            return
        self._steps_since_push += 1
        if self._steps_since_push * self.cfg.control_dt < rnd.push_interval_s:
            return
        self._steps_since_push = 0
        v = (torch.rand((self.num_envs, 2), generator=self.gen) * 2 - 1) * rnd.max_push_vel_xy
        self._qvel[:, :2] = v.numpy()
