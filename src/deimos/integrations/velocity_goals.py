"""Velocity commands chosen by a :class:`~deimos.goals.director.Director`, for any simulator.

:class:`VelocityGoals` is the part of a DEIMOS velocity command term that does not depend on the
simulator: the goal space (the paper's box ``[-1, 1]^3`` over ``lin_vel_x``, ``lin_vel_y``,
``ang_vel_z``), the map from goals to physical commands (m/s, rad/s), the director with its
fixed goal period ``T``, and the bookkeeping of which envs started an episode and still wait for
their first goal. A command term (mjlab's, see :mod:`deimos.integrations.mjlab`, or an Isaac
Lab one, see ``docs/mjlab.md``) calls, once per control step, after this step's terminations,
rewards and resets and with fresh kinematics:

1. :meth:`VelocityGoals.needs_states` — whether this step reads ``s_t`` (a goal change or a
   first goal is due), so that the term computes the observation only then;
2. :meth:`VelocityGoals.step` with the crash and time-out flags of this step (a crash is a
   termination that is not a time-out; a time-out before ``T`` is censored);
3. :meth:`VelocityGoals.start_pending` with the states after the reset, which draws the first
   goal of every env whose episode began (:meth:`VelocityGoals.begin_episode`, called from the
   term's ``reset``).

Only torch and the deimos core are imported here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch import Tensor

from deimos.goals.director import Director
from deimos.goals.samplers.base import require
from deimos.goals.samplers.registry import make_sampler
from deimos.goals.space import GoalSpace

__all__ = [
    "DEFAULT_RANGES",
    "GOAL_GROUPS",
    "GOAL_NAMES",
    "VelocityGoals",
    "check_ranges",
    "goal_period_steps",
]

GOAL_NAMES: tuple[str, str, str] = ("lin_vel_x", "lin_vel_y", "ang_vel_z")
"""The goal dimensions, in the order of the command: body-frame vx, vy (m/s) and yaw rate
(rad/s), mjlab's and Isaac Lab's ``UniformVelocityCommand`` layout."""

GOAL_GROUPS: dict[str, tuple[int, ...]] = {"lin_vel": (0, 1), "ang_vel": (2,)}
"""Goal groups, each judged by one tracking reward: linear and angular velocity."""

DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "lin_vel_x": (-1.0, 1.0), "lin_vel_y": (-1.0, 1.0), "ang_vel_z": (-1.0, 1.0)}
"""Physical range of each goal dimension: the paper's box ``[-1, 1]^3`` read as ±1 m/s and
±1 rad/s."""


def check_ranges(ranges: Mapping[str, Sequence[float]] | None) -> tuple[Tensor, Tensor]:
    """``(low (3,), high (3,))`` of ``ranges`` (name -> ``(low, high)``; missing names default).

    Raises:
        ValueError: For unknown names, non-finite bounds or ``low >= high``.

    """
    given = dict(ranges or {})
    unknown = sorted(set(given) - set(GOAL_NAMES))
    require(not unknown, f"ranges has unknown name(s) {unknown}; the goal dimensions are "
                         f"{list(GOAL_NAMES)}")
    low, high = [], []
    for name in GOAL_NAMES:
        pair = given.get(name, DEFAULT_RANGES[name])
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ValueError(f"ranges[{name!r}]={pair!r} must be a (low, high) pair of "
                             "numbers") from None
        require(math.isfinite(lo) and math.isfinite(hi) and lo < hi,
                f"ranges[{name!r}]=({lo}, {hi}) must be finite with low < high")
        low.append(lo)
        high.append(hi)
    return torch.tensor(low), torch.tensor(high)


def goal_period_steps(goal_period: float, step_dt: float) -> int:
    """The goal period ``T`` in control steps: ``goal_period`` seconds at ``step_dt`` a step.

    Raises:
        ValueError: If ``goal_period`` is not a positive whole number of control steps.

    """
    require(isinstance(goal_period, int | float) and not isinstance(goal_period, bool)
            and math.isfinite(goal_period) and goal_period > 0,
            f"goal_period={goal_period!r} must be a number of seconds > 0")
    require(isinstance(step_dt, int | float) and math.isfinite(step_dt) and step_dt > 0,
            f"step_dt={step_dt!r} must be a number of seconds > 0")
    steps = goal_period / step_dt
    n = round(steps)
    require(n >= 1 and abs(steps - n) <= 1e-6 * max(1.0, steps),
            f"goal_period={goal_period} s is not a whole number of control steps of "
            f"{step_dt} s (it is {steps:.4g} steps)")
    return int(n)


class VelocityGoals:
    """A director choosing ``E`` envs' velocity commands, with a fixed goal period ``T``.

    Args:
        num_envs: Number of envs ``E``.
        state_dim: Size ``S`` of the state ``s_t`` (e.g. the policy observation).
        step_dt: Control step in seconds.
        goal_period: ``T`` in seconds; must be a whole number of control steps.
        ranges: Physical range per goal dimension (see :data:`DEFAULT_RANGES`); goal ``-1``
            maps to ``low``, ``+1`` to ``high``.
        sampler: A registered sampler name (see :data:`deimos.SAMPLERS`).
        sampler_args: The sampler's hyper-parameters.
        seed: Seed of the sampler.
        device: Torch device of every tensor.
        command: Optional ``(E, 3)`` float tensor to keep the physical commands in (written in
            place), e.g. the command term's own buffer; allocated if omitted.

    The first goal of an episode changes from the *standing* goal, the goal whose command is
    zero velocity (clipped into the ranges if they exclude zero): robots spawn at rest.

    """

    def __init__(self, num_envs: int, state_dim: int, step_dt: float, *,
                 goal_period: float = 10.0,
                 ranges: Mapping[str, Sequence[float]] | None = None,
                 sampler: str = "deimos", sampler_args: Mapping[str, Any] | None = None,
                 seed: int = 0, device: torch.device | str = "cpu",
                 command: Tensor | None = None) -> None:
        self.device = torch.device(device)
        self.step_dt = float(step_dt)
        self.goal_period = float(goal_period)
        self.goal_period_steps = goal_period_steps(goal_period, step_dt)
        low, high = check_ranges(ranges)
        self.low, self.high = low.to(self.device), high.to(self.device)
        groups = {k: list(v) for k, v in GOAL_GROUPS.items()}
        self.space = GoalSpace.symmetric(3, names=GOAL_NAMES, groups=groups)
        self.command_space = GoalSpace(low.tolist(), high.tolist(), names=GOAL_NAMES,
                                       groups=groups)
        """The same goals in physical units: ``to_command`` / ``to_goal`` map between them."""
        made = make_sampler(sampler, self.space, state_dim, device=self.device, seed=seed,
                            **dict(sampler_args or {}))
        zero = torch.zeros(1, 3, device=self.device)
        self.standing_goal = self.space.clip(self.to_goal(zero))[0]
        self.director = Director(made, num_envs, self.goal_period_steps, device=self.device,
                                 initial_goal=self.standing_goal)
        e = num_envs
        if command is None:
            command = torch.zeros((e, 3), device=self.device)
        require(isinstance(command, Tensor) and command.shape == (e, 3)
                and command.is_floating_point() and command.device == self.device,
                f"command must be a float ({e}, 3) tensor on {self.device}, got "
                f"{tuple(command.shape) if isinstance(command, Tensor) else type(command)}")
        self.command = command
        self.command[:] = self.to_command(self.standing_goal.expand(e, 3))
        self.goal_count = torch.zeros(e, dtype=torch.long, device=self.device)
        """Goals drawn in each env's current episode (mjlab's ``command_counter``)."""
        self._pending = torch.ones(e, dtype=torch.bool, device=self.device)
        self._open = torch.zeros(e, dtype=torch.bool, device=self.device)

    # ------------------------------------------------------------------ goals <-> commands
    @property
    def num_envs(self) -> int:
        """Number of envs ``E``."""
        return self.director.num_envs

    @property
    def sampler(self) -> Any:
        """The director's sampler."""
        return self.director.sampler

    def to_command(self, goals: Tensor) -> Tensor:
        """Physical commands ``(B, 3)`` of goals ``(B, 3)`` in ``[-1, 1]^3`` (a new tensor)."""
        return self.command_space.from_unit(self.space.to_unit(goals.to(self.device))).clone()

    def to_goal(self, commands: Tensor) -> Tensor:
        """Goals ``(B, 3)`` in ``[-1, 1]^3`` of physical commands ``(B, 3)`` (a new tensor)."""
        return self.space.from_unit(self.command_space.to_unit(commands.to(self.device))).clone()

    @property
    def goals(self) -> Tensor:
        """Current normalised goal of every env, ``(E, 3)`` (a copy)."""
        return self.director.goals

    @property
    def pending(self) -> Tensor:
        """``(E,)`` bool: envs whose episode began and whose first goal is not drawn yet."""
        return self._pending.clone()

    @property
    def time_left(self) -> Tensor:
        """Seconds until each env's next goal change, ``(E,)`` (mjlab's ``time_left``)."""
        steps = (self.goal_period_steps - self.director.window_steps).clamp(min=0)
        steps = torch.where(self._open, steps, self.goal_period_steps)
        return steps.float() * self.step_dt

    # ------------------------------------------------------------------ the term's calls
    def begin_episode(self, env_ids: Tensor | Sequence[int]) -> None:
        """Envs ``env_ids`` start an episode (the term's ``reset``).

        Their command becomes the standing command, the ``g_t`` of their first interaction,
        until :meth:`start_pending` draws their first goal from the post-reset state.
        """
        ids = torch.as_tensor(env_ids, device=self.device).long().reshape(-1)
        if ids.numel() == 0:
            return
        self._pending[ids] = True
        self.goal_count[ids] = 0
        self.command[ids] = self.to_command(self.standing_goal.expand(ids.numel(), 3))

    def needs_states(self, done: Tensor | None = None) -> bool:
        """Whether the next :meth:`step` (``done`` given) or :meth:`start_pending` reads states.

        Args:
            done: ``(E,)`` bool, the envs that crash or time out this step; ``None`` on a reset
                path that calls only :meth:`start_pending`.

        """
        if bool(self._pending.any()):
            return True
        if done is None:
            return False
        if not bool(self._open.all()):
            return True
        due = self.director.window_steps + 1 >= self.goal_period_steps
        return bool((due & ~done.to(self.device).bool()).any())

    def step(self, states: Tensor, crashed: Tensor, timed_out: Tensor,
             goal_reward: Tensor) -> Tensor:
        """One control step of every env; returns ``(E,)`` bool, where the goal changed.

        An env that has no open window (no reset was seen for it) gets its first goal from
        ``states`` before the step.

        Args:
            states: ``(E, S)`` states after this step (``s_t`` of the windows that open now;
                only rows where a goal is drawn are read, see :meth:`needs_states`).
            crashed: ``(E,)`` bool, a termination that is not a time-out ended the episode.
            timed_out: ``(E,)`` bool, a time-out ended it (an env that crashed on its time-out
                step counts as crashed).
            goal_reward: ``(E, 2)`` tracking reward of this step for the groups
                ``lin_vel`` and ``ang_vel`` (as a fraction of its maximum).

        """
        crashed = torch.as_tensor(crashed, device=self.device).bool()
        timed_out = torch.as_tensor(timed_out, device=self.device).bool()
        unopened = ~self._open
        if bool(unopened.any()):
            self._start(unopened.nonzero().flatten(), states[unopened])
        goals, changed = self.director.step(states, crashed, timed_out, goal_reward)
        self._open &= ~(crashed | timed_out)
        if bool(changed.any()):
            self.command[changed] = self.to_command(goals[changed])
            self.goal_count[changed] += 1
        return changed

    def start_pending(self, states: Tensor) -> Tensor:
        """Draw the first goals of the envs that began an episode; returns their ids.

        Args:
            states: ``(E, S)`` states after the reset (only the pending rows are read).

        """
        ids = self._pending.nonzero().flatten()
        if ids.numel():
            self._start(ids, states[ids])
        return ids

    def _start(self, ids: Tensor, states: Tensor) -> None:
        goals = self.director.reset(ids, states)
        self.command[ids] = self.to_command(goals)
        self.goal_count[ids] += 1
        self._open[ids] = True
        self._pending[ids] = False

    # ------------------------------------------------------------------ learning, persistence
    def update(self) -> dict[str, float]:
        """Once per PPO iteration: the director's :meth:`~deimos.Director.update`."""
        return self.director.update()

    def statistic_names(self) -> tuple[str, ...]:
        """Every key :meth:`update` can return."""
        return self.director.statistic_names()

    def state_dict(self) -> dict[str, Any]:
        """The director's state (sampler included) and the episode bookkeeping."""
        return {"director": self.director.state_dict(), "command": self.command.clone(),
                "goal_count": self.goal_count.clone(), "pending": self._pending.clone(),
                "open": self._open.clone(), "goal_period": self.goal_period,
                "low": self.low.clone(), "high": self.high.clone()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output of a :class:`VelocityGoals` of the same shape."""
        require(torch.equal(state["low"].to(self.device), self.low)
                and torch.equal(state["high"].to(self.device), self.high),
                f"state_dict has ranges low={state['low'].tolist()}, high={state['high'].tolist()}"
                f"; these goals have low={self.low.tolist()}, high={self.high.tolist()}")
        self.director.load_state_dict(state["director"])
        self.command[:] = state["command"].to(self.device)
        self.goal_count[:] = state["goal_count"].to(self.device)
        self._pending[:] = state["pending"].to(self.device)
        self._open[:] = state["open"].to(self.device)
