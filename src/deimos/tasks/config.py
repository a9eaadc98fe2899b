"""Configuration of the MuJoCo goal-tracking tasks (legged_gym's names and values)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["BASE_TRACKING_GAIN", "CPU_REWARD_SCALES", "GOAL_TERMS", "PAPER_REWARD_SCALES",
           "EnvConfig", "NoiseConfig", "RandomizationConfig", "env_config_problems"]

PAPER_REWARD_SCALES: dict[str, float] = {
    "action_rate": -0.01,
    "ang_vel_xy": -0.05,
    "base_height": -0.0,
    "collision": -1.0,
    "dof_acc": -2.5e-7,
    "dof_vel": -0.0,
    "feet_air_time": 1.0,
    "feet_stumble": -0.0,
    "lin_vel_z": -2.0,
    "orientation": -0.0,
    "stand_still": -0.0,
    "termination": 0.0,
    "torques": -0.0002,
    "dof_pos_limits": -10.0,
    "tracking_ang_vel": 0.5,
    "tracking_lin_vel": 1.0,
    "tracking_lin_vel_arm": 0.5,
}
"""The paper's appendix 7.2.1 reward scales; each term is multiplied by ``scale * dt``."""

GOAL_TERMS: dict[str, tuple[str, ...]] = {
    "base": ("tracking_lin_vel", "tracking_ang_vel"),
    "arm": ("tracking_lin_vel_arm",),
}
"""Goal-matching reward terms per goal group (what the director and the evaluation report)."""

BASE_TRACKING_GAIN = 1.5
"""Factor on the base's goal-matching terms in :data:`CPU_REWARD_SCALES`: tracking weights 1.5 /
0.75 as in Isaac Lab's Unitree Go1 (and A1, Go2) rough velocity tasks, which pair them with the
penalties used here (torques -2e-4, joint accelerations -2.5e-7); legged_gym has 1.0 / 0.5."""

CPU_REWARD_SCALES: dict[str, float] = {
    t: s * BASE_TRACKING_GAIN if t in GOAL_TERMS["base"] else s
    for t, s in PAPER_REWARD_SCALES.items()}
"""The default scales: the paper's, with the base's tracking terms ``× BASE_TRACKING_GAIN`` (their
ratio, and so the base goal-reward fraction, unchanged): with ``only_positive_rewards``, early
exploration penalties as large as the tracking reward made a struggling robot worth as little
alive as crashed. Measurements: docs/measurements.md."""


@dataclass(frozen=True)
class NoiseConfig:
    """Uniform observation noise, legged_gym's ``noise_scales`` (before observation scaling)."""

    enabled: bool = True
    level: float = 1.0
    lin_vel: float = 0.1
    ang_vel: float = 0.2
    gravity: float = 0.05
    dof_pos: float = 0.01
    dof_vel: float = 1.5
    height: float = 0.1
    ee_pos: float = 0.01


@dataclass(frozen=True)
class RandomizationConfig:
    """Training randomisation; each switch is off in evaluation."""

    init_state: bool = True
    """Joint positions ``q0 · U(0.5, 1.5)``, root velocity ``U(-0.5, 0.5)`` per axis, spawn
    position ``U(-1, 1)`` m around the tile centre."""
    friction: bool = True
    friction_range: tuple[float, float] = (0.5, 1.25)
    """Per-env ground friction (legged_gym's range)."""
    push_robots: bool = True
    push_interval_s: float = 15.0
    max_push_vel_xy: float = 1.0
    """A push sets the base's horizontal velocity to ``U(-max, max)`` m/s per axis."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a task instance. Defaults are the paper's training setup."""

    task: str = "quad"
    """``"quad"`` or ``"quad-arm"``."""
    num_envs: int = 1024
    terrain: str = "curriculum"
    """``"curriculum"`` (training, 10 levels) or ``"flat" | "easy" | "medium" | "hard"``."""
    goal_period: float = 10.0
    """Seconds between goal changes (the paper's T; training uses 10 s)."""
    episode_length_s: float = 20.0
    dt: float = 0.005
    decimation: int = 4
    """Physics substeps per control step: the policy runs at 1 / (dt · decimation) = 50 Hz."""
    seed: int = 0
    clip_actions: float = 100.0
    clip_observations: float = 100.0
    # observation scales (legged_gym)
    lin_vel_scale: float = 2.0
    ang_vel_scale: float = 0.25
    dof_pos_scale: float = 1.0
    dof_vel_scale: float = 0.05
    height_scale: float = 5.0
    # physical ranges of the normalised goals
    lin_vel_range: float = 1.0
    """Goal ±1 maps to ±this many m/s for vx and vy."""
    yaw_rate_range: float = 1.0
    """Goal ±1 maps to ±this many rad/s."""
    ee_low: tuple[float, float, float] = (0.20, -0.20, 0.05)
    ee_high: tuple[float, float, float] = (0.45, 0.20, 0.30)
    """End-effector target box (m) in the trunk frame for quad-arm (within the arm's reach)."""
    gait_clock_hz: float = 2.5
    """Frequency of a gait clock, ``sin`` and ``cos`` of ``2π f t`` (t: time in the episode),
    appended to the observation; 0 leaves it out (legged_gym's and the paper's observation).
    Not in the paper: it makes a periodic gait one linear read-out away (walk-these-ways feeds
    such clocks too), so a gait appears sooner on a CPU budget (docs/measurements.md)."""
    # rewards
    reward_scales: dict[str, float] = field(default_factory=lambda: dict(CPU_REWARD_SCALES))
    tracking_sigma: float = 0.25
    ee_tracking_sigma: float = 0.05
    soft_dof_pos_limit: float = 0.9
    base_height_target: float = 0.30
    only_positive_rewards: bool = True
    """Clip each step's total reward at 0, as legged_gym does by default: with crashes free of
    penalty, a negative total would teach the policy to end episodes early."""
    # crashes
    max_tilt_deg: float = 60.0
    """The trunk tilting more than this from upright is a crash (as is trunk/arm-terrain
    contact)."""
    # terrain curriculum
    max_init_terrain_level: int = 5
    height_scan_x: tuple[float, ...] = tuple(round(-0.8 + 0.1 * i, 1) for i in range(17))
    height_scan_y: tuple[float, ...] = tuple(round(-0.5 + 0.1 * i, 1) for i in range(11))
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    nthread: int = 0
    """Physics threads (0: all CPUs)."""

    @property
    def control_dt(self) -> float:
        """Seconds per control step."""
        return self.dt * self.decimation

    @property
    def goal_period_steps(self) -> int:
        """The goal period in control steps (the env refuses a period that is not whole)."""
        return max(1, round(self.goal_period / self.control_dt))

    @property
    def max_episode_length(self) -> int:
        """Episode length in control steps."""
        return round(self.episode_length_s / self.control_dt)


def env_config_problems(cfg: EnvConfig) -> list[str]:
    """What is wrong with ``cfg``, one phrase per problem (empty: nothing), naming the field."""
    from deimos.tasks.rewards import reward_scale_problems  # rewards imports this module
    from deimos.tasks.terrain import PRESETS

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
    problems += reward_scale_problems(cfg.reward_scales)
    return problems
