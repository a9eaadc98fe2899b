"""A velocity command term for mjlab whose goals a DEIMOS director picks.

Where the director hooks into mjlab 1.6 (``mjlab/envs/manager_based_rl_env.py``): the term
overrides ``CommandTerm.compute``, which the env calls once per control step *after* this step's
terminations (l. 452-454), rewards (l. 456), auto-resets (l. 468-472) and the single
``sim.forward()`` (l. 478), and before ``sim.sense()`` and the observations (l. 486-491). There:

- ``termination_manager.terminated`` / ``.time_outs`` are this step's: a crash is a termination
  that is not a time-out; a time-out (``out_of_terrain_bounds`` included, it is a ``time_out``
  term) before ``T`` is censored;
- the reward manager's per-term values of this step are still there, so the goal reward is the
  velocity-tracking terms' raw value (``track_linear_velocity``, ``track_angular_velocity``);
- kinematics are fresh for every env, reset ones included, so ``s_t`` is computed there: the
  term runs ``sim.sense()`` (raycasts such as the height scan are refreshed only by it, l. 490)
  and the policy's observation group, whose command block still holds ``g_t``. The new goal then
  enters this step's observation (l. 491), so the policy sees it on the step it is drawn.

``reset()`` (``_reset_idx``, l. 608) runs before ``sim.forward()``, so observations there are a
step old; it only marks the envs. Their first goal is drawn by the next ``compute``: at l. 486
for auto-resets, at l. 376 (``compute(dt=0, env_ids)``) for an explicit ``env.reset``.
The goal period is fixed (``goal_period`` seconds, the paper's ``T``); mjlab's random
``resampling_time_range`` is not used.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import torch
from mjlab.managers.command_manager import CommandTerm, CommandTermCfg
from mjlab.tasks.velocity.mdp.curriculums import commands_vel
from mjlab.tasks.velocity.mdp.velocity_command import (
    UniformVelocityCommand,
    UniformVelocityCommandCfg,
)

from deimos.goals.director import Director
from deimos.goals.samplers.base import require
from deimos.goals.samplers.registry import make_sampler
from deimos.goals.space import GoalSpace
from deimos.integrations.velocity_goals import (
    DEFAULT_RANGES,
    GOAL_GROUPS,
    VelocityGoals,
    check_ranges,
)

if TYPE_CHECKING:
    from mjlab.envs import ManagerBasedRlEnv, ManagerBasedRlEnvCfg

__all__ = [
    "DeimosVelocityCommand",
    "DeimosVelocityCommandCfg",
    "deimos_terms",
    "use_deimos_command",
]


def _default_reward_terms() -> dict[str, str]:
    return {"lin_vel": "track_linear_velocity", "ang_vel": "track_angular_velocity"}


@dataclass(kw_only=True)
class DeimosVelocityCommandCfg(CommandTermCfg):
    """Configuration of :class:`DeimosVelocityCommand`, in place of ``UniformVelocityCommandCfg``.

    Heading control, standing/forward/world-frame env fractions and ``init_velocity_prob`` of
    ``UniformVelocityCommandCfg`` have no counterpart: the director picks every goal of the box
    (zero velocity included), and robots start at rest.
    """

    resampling_time_range: tuple[float, float] | None = None
    """Leave ``None`` (set to ``(goal_period, goal_period)``): the director owns the timing."""
    entity_name: str = "robot"
    """The robot entity whose velocity the command is about."""
    goal_period: float = 10.0
    """The goal period ``T`` in seconds (the paper trains with 10 s), a whole number of
    control steps."""
    sampler: str = "deimos"
    """A registered sampler: ``uniform``, ``cl``, ``rnd``, ``deimos``, ``deimos-canonical``,
    ``deimos-min-threshold``, ``deimos-minmax-threshold``."""
    sampler_args: dict[str, Any] = field(default_factory=dict)
    """The sampler's hyper-parameters (``deimos samplers`` lists them)."""
    seed: int | None = None
    """Seed of the sampler; ``None`` takes the env's seed (0 if it has none)."""
    state_group: str = "actor"
    """The observation group that is ``s_t`` (concatenated, no delayed terms). ``actor`` is the
    policy's observation, with its noise; ``critic`` is noise-free and privileged."""
    goal_reward_terms: dict[str, str] = field(default_factory=_default_reward_terms)
    """Goal group (``lin_vel``, ``ang_vel``) -> the reward term that measures it; the director
    records the term's raw value (reward / weight, in [0, 1] for mjlab's tracking terms)."""

    @dataclass
    class Ranges:
        """Physical command range of each goal dimension: goal -1 -> low, +1 -> high."""

        lin_vel_x: tuple[float, float] = DEFAULT_RANGES["lin_vel_x"]
        lin_vel_y: tuple[float, float] = DEFAULT_RANGES["lin_vel_y"]
        ang_vel_z: tuple[float, float] = DEFAULT_RANGES["ang_vel_z"]

    ranges: Ranges = field(default_factory=Ranges)
    """Fixed for a run: a curriculum that moves them (mjlab's ``commands_vel``) is refused."""

    @dataclass
    class VizCfg:
        """Arrows of the debug visualisation (as ``UniformVelocityCommandCfg.VizCfg``)."""

        z_offset: float = 0.2
        scale: float = 0.5

    viz: VizCfg = field(default_factory=VizCfg)

    def __post_init__(self) -> None:
        """Check every field now, before an env is built."""
        period = self.goal_period
        require(isinstance(period, int | float) and not isinstance(period, bool)
                and math.isfinite(period) and period > 0,
                f"goal_period={period!r} must be a number of seconds > 0")
        if self.resampling_time_range is None:
            self.resampling_time_range = (float(period), float(period))
        require(tuple(self.resampling_time_range) == (float(period), float(period)),
                f"resampling_time_range={self.resampling_time_range} differs from goal_period="
                f"{period}: the director changes goals every goal_period seconds; set that")
        self.resampling_time_range = (float(period), float(period))
        check_ranges(self.ranges_dict())
        unknown = sorted(set(self.goal_reward_terms) ^ set(GOAL_GROUPS))
        require(not unknown, f"goal_reward_terms must name one reward term for each goal "
                             f"group {list(GOAL_GROUPS)}, got {self.goal_reward_terms}")
        # Builds a throw-away sampler: unknown names and bad hyper-parameters fail here.
        make_sampler(self.sampler, GoalSpace.symmetric(3), 1, **dict(self.sampler_args))

    def ranges_dict(self) -> dict[str, tuple[float, float]]:
        """``ranges`` as name -> ``(low, high)``."""
        return {k: tuple(v) for k, v in asdict(self.ranges).items()}

    def build(self, env: ManagerBasedRlEnv) -> DeimosVelocityCommand:
        """The command term."""
        return DeimosVelocityCommand(self, env)


class DeimosVelocityCommand(CommandTerm):
    """mjlab command term: body-frame ``(vx, vy, wz)`` velocity goals chosen by a Director.

    Public surface as ``UniformVelocityCommand``: :attr:`command` ``(E, 3)``, the metrics
    ``error_vel_xy`` and ``error_vel_yaw``, ``time_left`` and ``command_counter``, the debug
    arrows. Besides: :attr:`goals` (the mjlab-free :class:`VelocityGoals`), :attr:`director`,
    :meth:`update` (once per PPO iteration; :class:`DeimosOnPolicyRunner` calls it),
    :meth:`state_dict` / :meth:`load_state_dict`.

    The director is built at the env's first reset, when the observation and reward managers
    exist (mjlab builds the command manager before them).
    """

    cfg: DeimosVelocityCommandCfg

    def __init__(self, cfg: DeimosVelocityCommandCfg, env: ManagerBasedRlEnv) -> None:
        super().__init__(cfg, env)
        self.robot = env.scene[cfg.entity_name]
        self.vel_command_b = torch.zeros(self.num_envs, 3, device=self.device)
        low, high = check_ranges(cfg.ranges_dict())
        self.vel_command_b[:] = torch.zeros(3).clamp(low, high).to(self.device)
        self.metrics["error_vel_xy"] = torch.zeros(self.num_envs, device=self.device)
        self.metrics["error_vel_yaw"] = torch.zeros(self.num_envs, device=self.device)
        self.time_left[:] = cfg.goal_period
        self._goals: VelocityGoals | None = None
        self._ranges = cfg.ranges_dict()
        self._reward_index: torch.Tensor | None = None
        self._reward_weight: torch.Tensor | None = None
        self._no_states: torch.Tensor | None = None

    # ------------------------------------------------------------------ public surface
    @property
    def command(self) -> torch.Tensor:
        """Body-frame velocity command ``(E, 3)``: vx, vy (m/s), yaw rate (rad/s)."""
        return self.vel_command_b

    @property
    def goals(self) -> VelocityGoals:
        """The director, goal map and bookkeeping (built at the first reset)."""
        return self._build()

    @property
    def director(self) -> Director:
        """The :class:`~deimos.goals.director.Director`."""
        return self.goals.director

    def update(self) -> dict[str, float]:
        """Once per PPO iteration: train the sampler; returns the director's statistics."""
        require(self.cfg.ranges_dict() == self._ranges,
                f"the command ranges changed during training ({self._ranges} -> "
                f"{self.cfg.ranges_dict()}), e.g. by a command curriculum: DEIMOS needs a "
                "fixed goal box (use_deimos_command removes mjlab's commands_vel)")
        return self.goals.update()

    def state_dict(self) -> dict[str, Any]:
        """The goals' state (director, sampler, bookkeeping), for checkpoints."""
        return self.goals.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output."""
        self.goals.load_state_dict(state)
        self._sync_timers()

    # ------------------------------------------------------------------ mjlab's hooks
    def reset(self, env_ids: torch.Tensor | slice | None) -> dict[str, float]:
        """Episode start (before ``sim.forward``): log and zero metrics, mark the envs.

        Their first goal is drawn by the next :meth:`compute`, from the post-reset state.
        """
        if env_ids is None:
            env_ids = slice(None)
        if isinstance(env_ids, slice):
            env_ids = torch.arange(self.num_envs, device=self.device)[env_ids]
        extras = {}
        for name, value in self.metrics.items():
            extras[name] = torch.mean(value[env_ids]).item()
            value[env_ids] = 0.0
        self._build().begin_episode(env_ids)
        self.command_counter[env_ids] = 0
        self.time_left[env_ids] = self.cfg.goal_period
        return extras

    def compute(self, dt: float | torch.Tensor, env_ids: torch.Tensor | None = None) -> None:
        """Advance the director: per step (``env_ids=None``) or after an explicit reset."""
        del dt  # the director counts control steps; freshly reset envs are pending instead
        self._update_metrics()
        goals = self._build()
        env = self._env
        if env_ids is None:
            tm = env.termination_manager
            crashed, timed_out = tm.terminated, tm.time_outs
            states = self._states(goals.needs_states(crashed | timed_out))
            goals.step(states, crashed, timed_out, self._goal_reward())
        else:
            states = self._states(goals.needs_states())
        goals.start_pending(states)
        self._sync_timers()

    def _update_metrics(self) -> None:
        steps = self.cfg.goal_period / self._env.step_dt
        lin = self.robot.data.root_link_lin_vel_b
        ang = self.robot.data.root_link_ang_vel_b
        self.metrics["error_vel_xy"] += torch.norm(
            self.vel_command_b[:, :2] - lin[:, :2], dim=-1) / steps
        self.metrics["error_vel_yaw"] += torch.abs(self.vel_command_b[:, 2] - ang[:, 2]) / steps

    def _resample_command(self, env_ids: torch.Tensor) -> None:
        """Unused: goals come from the director only (see :meth:`compute`, :meth:`reset`)."""

    def _update_command(self, env_ids: torch.Tensor | None) -> None:
        """Nothing to do: a body-frame goal is constant over its window."""
        del env_ids

    # The same arrows as UniformVelocityCommand (command and actual velocity): it reads only
    # ``command``, ``robot`` and ``cfg.viz``.
    _debug_vis_impl = UniformVelocityCommand._debug_vis_impl

    # ------------------------------------------------------------------ internals
    def _build(self) -> VelocityGoals:
        if self._goals is not None:
            return self._goals
        env, cfg = self._env, self.cfg
        om = getattr(env, "observation_manager", None)
        rm = getattr(env, "reward_manager", None)
        require(om is not None and rm is not None,
                "DeimosVelocityCommand is used before the env built its observation and reward "
                "managers (it starts at the env's first reset)")
        groups = list(om.active_terms)
        require(cfg.state_group in groups,
                f"state_group={cfg.state_group!r} is not an observation group; groups: {groups}")
        dim = om.group_obs_dim[cfg.state_group]
        require(om.group_obs_concatenate[cfg.state_group] and isinstance(dim, tuple)
                and len(dim) == 1,
                f"state_group={cfg.state_group!r} must be a concatenated 1-D observation group, "
                f"got dims {dim}")
        delayed = [name for name, t in om.cfg[cfg.state_group].terms.items()
                   if t is not None and getattr(t, "delay_max_lag", 0) > 0]
        require(not delayed, f"state_group={cfg.state_group!r} has delayed terms {delayed}: "
                             "computing it for s_t would push their delay buffers twice a step")
        require(hasattr(rm, "_step_reward"),
                "this mjlab's RewardManager has no _step_reward (per-term rewards of the step); "
                "deimos.integrations.mjlab is written for mjlab 1.6")
        index, weight = [], []
        for group in GOAL_GROUPS:
            term = cfg.goal_reward_terms[group]
            require(term in rm.active_terms,
                    f"goal_reward_terms[{group!r}]={term!r} is not a reward term; terms: "
                    f"{rm.active_terms}")
            w = float(rm.get_term_cfg(term).weight)
            require(w != 0.0, f"reward term {term!r} has weight 0, so mjlab does not compute it: "
                              "give it a weight or name another goal reward term")
            index.append(rm.active_terms.index(term))
            weight.append(w)
        self._reward_index = torch.tensor(index, device=self.device)
        self._reward_weight = torch.tensor(weight, device=self.device)
        seed = cfg.seed if cfg.seed is not None else (env.cfg.seed or 0)
        self._goals = VelocityGoals(
            self.num_envs, int(dim[0]), env.step_dt, goal_period=cfg.goal_period,
            ranges=self._ranges, sampler=cfg.sampler, sampler_args=dict(cfg.sampler_args),
            seed=int(seed), device=self.device, command=self.vel_command_b)
        self._no_states = torch.zeros(self.num_envs, int(dim[0]), device=self.device)
        return self._goals

    def _states(self, needed: bool) -> torch.Tensor:
        """The state group now (``s_t``), or zeros where no goal is drawn this step."""
        if not needed:
            assert self._no_states is not None
            return self._no_states
        env = self._env
        env.sim.sense()  # raycasts (height scans) are refreshed only here; idempotent
        return env.observation_manager.compute_group(self.cfg.state_group, update_history=False)

    def _goal_reward(self) -> torch.Tensor:
        """The step's tracking terms, raw (reward / weight), one column per goal group."""
        assert self._reward_index is not None and self._reward_weight is not None
        step = self._env.reward_manager._step_reward  # (E, terms): raw value x weight
        return step[:, self._reward_index] / self._reward_weight

    def _sync_timers(self) -> None:
        goals = self.goals
        self.time_left[:] = goals.time_left
        self.command_counter[:] = goals.goal_count


def use_deimos_command(env_cfg: ManagerBasedRlEnvCfg, command_name: str = "twist",
                       **overrides: Any) -> DeimosVelocityCommandCfg:
    """Replace ``env_cfg.commands[command_name]`` by a :class:`DeimosVelocityCommandCfg`.

    Keeps the old term's ``entity_name``, ``debug_vis`` and arrow settings, applies
    ``overrides`` (any :class:`DeimosVelocityCommandCfg` field, e.g. ``sampler="uniform"``,
    ``goal_period=10.0``, ``ranges=DeimosVelocityCommandCfg.Ranges(...)``) and removes the
    curriculum terms that move that command's ranges (mjlab's ``commands_vel``): the director
    needs a fixed goal box. The reward, observation and terrain-curriculum terms that read the
    command by name read the new term.

    Raises:
        ValueError: If the config has no command ``command_name``.

    """
    old = env_cfg.commands.get(command_name)
    require(old is not None, f"the env config has no command {command_name!r}; commands: "
                             f"{sorted(env_cfg.commands)}")
    kwargs: dict[str, Any] = {"entity_name": getattr(old, "entity_name", "robot"),
                              "debug_vis": old.debug_vis}
    if isinstance(old, UniformVelocityCommandCfg | DeimosVelocityCommandCfg):
        kwargs["viz"] = DeimosVelocityCommandCfg.VizCfg(z_offset=old.viz.z_offset,
                                                        scale=old.viz.scale)
    kwargs.update(overrides)
    new = DeimosVelocityCommandCfg(**kwargs)
    env_cfg.commands[command_name] = new
    for name in [n for n, c in env_cfg.curriculum.items()
                 if c is not None and c.func is commands_vel
                 and c.params.get("command_name") == command_name]:
        del env_cfg.curriculum[name]
    return new


def deimos_terms(env: Any) -> dict[str, DeimosVelocityCommand]:
    """The :class:`DeimosVelocityCommand` terms of an env (or a wrapper of one), by name."""
    manager = env.unwrapped.command_manager
    out = {}
    for name in getattr(manager, "active_terms", []):
        term = manager.get_term(name)
        if isinstance(term, DeimosVelocityCommand):
            out[name] = term
    return out

