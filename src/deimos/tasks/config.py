"""Configuration of the MuJoCo goal-tracking tasks (legged_gym's names and values)."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any

from deimos.tasks.goal_terms import GOAL_TERMS
from deimos.tasks.names import TASKS
from deimos.tasks.terrain import LEGGED_GYM_HEIGHTS, TerrainConfig
from deimos.tasks.terrain_presets import PRESETS

__all__ = ["BASE_TRACKING_GAIN", "CL_DEFAULTS", "CPU_REWARD_SCALES", "GOAL_TERMS",
           "PAPER_REWARD_SCALES", "TASK_REWARD_SCALES", "TASK_VERSION", "TASK_VERSIONS",
           "EnvConfig", "NoiseConfig", "PhysicsConfig", "RandomizationConfig",
           "env_config_problems", "goal_period_problem", "task_settings"]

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

TASK_REWARD_SCALES: dict[str, float] = {**CPU_REWARD_SCALES, "collision": 0.0,
                                        "feet_air_time": 0.01}
"""Task v2's default scales: :data:`CPU_REWARD_SCALES` with Isaac Lab's Go1 rough choices for
the gait terms. ``feet_air_time`` pays only swings longer than 0.5 s, so at the paper's weight 1
a short first step costs more than it earns; Isaac Lab weighs it 0.01 (mjlab: 0). The per-body
``collision`` penalty, absent from both, made a stumbling leg cost as much as a step's full
tracking reward. The goal-matching terms are the paper's definitions at v1's weights."""


CL_DEFAULTS: dict[str, Any] = {"initial_fraction": 0.5,
                               "reward_threshold": {"base": 0.7, "arm": 0.6}}
"""Task v2's ``cl``: goals start at half the box, where a standing robot earns 0.62 of the
base's goal-reward maximum, so that only walking widens the base's goals; a group widens above
0.7 (base) or 0.6 (arm) of its maximum, which a competent policy earns up to the full box (0.86
and 0.65 there; the arm's sharp kernel never reaches legged_gym's 0.8). A standing robot's arm
earns 0.64 at half the box, so its range widens to about 0.7 before walking. v1: 0.2 and 0.8
for both (docs/measurements.md)."""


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
    max_push_vel_xy: float = 0.5
    """A push sets the base's horizontal velocity to ``U(-max, max)`` m/s per axis: mjlab's
    0.5 for its Go1 (legged_gym's 1.0 is sized for larger robots)."""


@dataclass(frozen=True)
class PhysicsConfig:
    """The legs' PD gains and MuJoCo's contact solver; the arm keeps its own gains.

    legged_gym's A1 values (Kp 20, Kd 0.5) and MuJoCo's defaults (pyramidal cone, no noslip
    pass, one action scale for every joint), task v1's, are ``PhysicsConfig(leg_kp=20,
    leg_kd=0.5, noslip_iterations=0, scale_by_torque=False)``.
    """

    leg_kp: float = 50.0
    """Leg joints' stiffness (N·m/rad): 20 lets the arm's weight sag the trunk to 0.7 of its
    standing height (docs/measurements.md)."""
    leg_kd: float = 2.0
    """Leg joints' damping (N·m·s/rad)."""
    noslip_iterations: int = 10
    """MuJoCo's noslip post-pass: removes the slow creep of loaded feet that soft contacts
    allow (0: off)."""
    cone: str = "pyramidal"
    """Friction cone, ``"pyramidal"`` or ``"elliptic"``."""
    impratio: float = 1.0
    """Frictional-to-normal impedance ratio (> 1 makes friction harder; elliptic cones)."""
    action_scale: float = 0.25
    """Joint-target offset (rad) per unit of action (legged_gym's 0.25)."""
    scale_by_torque: bool = True
    """Scale the legs' actions by ``action_scale · τ_max / Kp`` (mjlab's rule), so that a unit
    of action asks each leg joint for the same share of its torque whatever its stiffness."""


def physics_problems(p: PhysicsConfig) -> list[str]:
    """What is wrong with a :class:`PhysicsConfig`, one phrase per problem, naming the field."""
    problems = []
    for name in ("leg_kp", "leg_kd", "impratio", "action_scale"):
        v = getattr(p, name)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            problems.append(f"physics.{name}={v!r} (a finite number > 0)")
    if not (isinstance(p.noslip_iterations, int) and p.noslip_iterations >= 0):
        problems.append(f"physics.noslip_iterations={p.noslip_iterations!r} (an int >= 0)")
    if p.cone not in ("pyramidal", "elliptic"):
        problems.append(f"physics.cone={p.cone!r} (known: 'pyramidal', 'elliptic')")
    return problems


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a task instance. Defaults are the paper's training setup."""

    task: str = "quad"
    """``"quad"`` or ``"quad-arm"``."""
    version: str = "v2"
    """The task version whose settings these are (:data:`TASK_VERSIONS`); a checkpoint of
    another version is refused. :func:`task_settings` gives a version's settings."""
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
    reward_scales: dict[str, float] = field(default_factory=lambda: dict(TASK_REWARD_SCALES))
    tracking_sigma: float = 0.25
    ee_tracking_sigma: float = 0.05
    feet_air_time_threshold: float = 0.5
    """Swing time (s) above which ``feet_air_time`` pays (legged_gym's 0.5)."""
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
    demote_on_timeout: bool = False
    """Whether a robot that lived out its episode can move down a level (legged_gym: yes). A
    standing robot then sinks to level 0 before it walks; without it only a crash that walked
    under half its commanded distance demotes."""
    random_level_share: float = 0.2
    """Share of the envs (the last ones) that respawn on a uniformly random level at every
    reset, as in legged_gym's random mode, so that hard tiles are seen from the start."""
    terrain_heights: TerrainConfig = field(default_factory=TerrainConfig)
    """The terrain map's geometry and its noise and obstacle heights."""
    sampler_defaults: dict[str, Any] = field(default_factory=lambda: copy.deepcopy(CL_DEFAULTS))
    """Hyper-parameter defaults for the director's sampler, applied to a sampler that takes
    them unless the run sets them; a ``{group: value}`` default names every task's groups and
    each task takes its own (task v1: ``fresh_only=False``, v1's ``cl`` rule)."""
    height_scan_x: tuple[float, ...] = tuple(round(-0.8 + 0.1 * i, 1) for i in range(17))
    height_scan_y: tuple[float, ...] = tuple(round(-0.5 + 0.1 * i, 1) for i in range(11))
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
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
    from deimos.tasks.rewards import reward_scale_problems  # here: rewards loads torch

    problems = []
    if cfg.task not in TASKS:
        problems.append(f"task={cfg.task!r} (known: {', '.join(map(repr, TASKS))})")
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
    if cfg.version not in TASK_VERSIONS:
        problems.append(f"version={cfg.version!r} (known: {', '.join(map(repr, TASK_VERSIONS))})")
    if not (isinstance(cfg.random_level_share, int | float)
            and 0.0 <= cfg.random_level_share <= 1.0):
        problems.append(f"random_level_share={cfg.random_level_share!r} (in [0, 1])")
    if not (cfg.feet_air_time_threshold >= 0 and math.isfinite(cfg.feet_air_time_threshold)):
        problems.append(f"feet_air_time_threshold={cfg.feet_air_time_threshold!r} (>= 0 s)")
    if not (cfg.gait_clock_hz >= 0 and math.isfinite(cfg.gait_clock_hz)):
        problems.append(f"gait_clock_hz={cfg.gait_clock_hz!r} (>= 0; 0 for no clock)")
    if not cfg.episode_length_s >= cfg.control_dt:
        problems.append(f"episode_length_s={cfg.episode_length_s!r} (>= one control step)")
    problems += reward_scale_problems(cfg.reward_scales)
    problems += physics_problems(cfg.physics)
    problems += sampler_default_problems(cfg)
    return problems


def task_groups(task: str) -> tuple[str, ...]:
    """The goal groups of ``task``: the base's, and the arm's on ``quad-arm``."""
    return ("base", "arm") if task == "quad-arm" else ("base",)


def sampler_settings(cfg: EnvConfig, sampler: str,
                     sampler_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The hyper-parameters ``sampler`` gets on this task.

    ``sampler_kwargs`` over the task version's :attr:`~EnvConfig.sampler_defaults` that the
    sampler takes, a per-group default narrowed to ``cfg.task``'s groups. ``config.json``
    records it, so that a resume notices a changed default (the env adds the task's
    ``max_goal_reward`` unless given).
    """
    from deimos.goals.samplers.registry import hyperparameters  # here: the registry loads torch

    takes = hyperparameters(sampler)
    settings = {name: ({g: value[g] for g in task_groups(cfg.task)}
                       if isinstance(value, Mapping) else value)
                for name, value in cfg.sampler_defaults.items() if name in takes}
    return {**settings, **dict(sampler_kwargs or {})}


def sampler_default_problems(cfg: EnvConfig) -> list[str]:
    """What is wrong with ``cfg.sampler_defaults``'s per-group (mapping) values.

    Each names only known goal groups (:data:`GOAL_TERMS`) and every group of ``cfg.task``.
    """
    problems = []
    for name, value in cfg.sampler_defaults.items():
        if not isinstance(value, Mapping):
            continue
        unknown = sorted(set(value) - set(GOAL_TERMS))
        missing = [g for g in task_groups(cfg.task) if g not in value]
        if unknown:
            problems.append(f"sampler_defaults[{name!r}] names unknown goal groups "
                            f"{', '.join(map(repr, unknown))} (known: "
                            f"{', '.join(map(repr, GOAL_TERMS))})")
        if missing:
            problems.append(f"sampler_defaults[{name!r}] has no value for {cfg.task}'s "
                            f"group{'s' if len(missing) > 1 else ''} "
                            f"{', '.join(map(repr, missing))}")
    return problems


def goal_period_problem(cfg: EnvConfig) -> str | None:
    """Why ``cfg``'s goal period cannot give the director a whole interaction (None: it can).

    A period longer than the episode is cut by every time-out. The env warns (a short
    evaluation episode may be meant); the trainer refuses it, since the director would learn
    nothing.
    """
    if not cfg.goal_period > cfg.episode_length_s:  # NaN too: env_config_problems names it
        return None
    return (f"goal_period={cfg.goal_period:g} s is longer than an episode "
            f"({cfg.episode_length_s:g} s): every interaction window is cut by the time-out, "
            "so the director sees no complete interaction")


TASK_VERSION = "v2"
"""The task version a new run trains on."""

TASK_VERSIONS: dict[str, dict[str, Any]] = {
    "v2": {},
    "v1": {"physics": PhysicsConfig(leg_kp=20.0, leg_kd=0.5, noslip_iterations=0,
                                    scale_by_torque=False),
           "reward_scales": dict(CPU_REWARD_SCALES),
           "randomization": RandomizationConfig(max_push_vel_xy=1.0),
           "demote_on_timeout": True, "random_level_share": 0.0,
           "terrain_heights": TerrainConfig(**LEGGED_GYM_HEIGHTS),
           "sampler_defaults": {"fresh_only": False, "initial_fraction": 0.2,
                                "reward_threshold": 0.8}},
}
"""Each task version's :class:`EnvConfig` fields that differ from the defaults (v2's). v1 is
the task of the committed study ``results/v1``: legged_gym's gains, rewards, pushes, terrain
heights, curriculum and ``cl`` rule."""


def task_settings(version: str = TASK_VERSION,
                  settings: dict[str, Any] | None = None) -> dict[str, Any]:
    """:class:`EnvConfig` fields of task ``version``, with ``settings`` applied on top.

    ``settings`` names fields, dotted into nested configs (``{"physics.leg_kp": 30,
    "only_positive_rewards": False}``). Always holds ``version`` and ``reward_scales``.

    Raises:
        ValueError: For an unknown version or field, naming it and the known ones.

    """
    if version not in TASK_VERSIONS:
        raise ValueError(f"unknown task version {version!r} (known: "
                         f"{', '.join(map(repr, TASK_VERSIONS))})")
    base = replace(EnvConfig(), **TASK_VERSIONS[version])
    out: dict[str, Any] = {"version": version, **TASK_VERSIONS[version],
                           "reward_scales": dict(base.reward_scales)}
    for key, value in (settings or {}).items():
        head, _, rest = key.partition(".")
        known = {f.name for f in fields(EnvConfig)} - {"task", "version"}
        if head not in known:
            raise ValueError(f"task setting {key!r}: EnvConfig has no field {head!r} (known: "
                             f"{', '.join(sorted(known))})")
        current = out.get(head, getattr(base, head))
        out[head] = _set_nested(current, rest, value, key) if rest else value
    return out


def _set_nested(obj: Any, path: str, value: Any, key: str) -> Any:
    """``obj`` (a frozen dataclass) with its dotted field ``path`` set to ``value``."""
    head, _, rest = path.partition(".")
    if not is_dataclass(obj) or head not in {f.name for f in fields(obj)}:
        known = ", ".join(f.name for f in fields(obj)) if is_dataclass(obj) else "none"
        raise ValueError(f"task setting {key!r}: {type(obj).__name__} has no field {head!r} "
                         f"(known: {known})")
    return replace(obj, **{head: _set_nested(getattr(obj, head), rest, value, key)
                           if rest else value})
