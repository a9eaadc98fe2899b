"""Let a DEIMOS sampler choose the goals of any goal-conditioned Gymnasium 1.x vector env.

:class:`DeimosGoalWrapper` is a :class:`gymnasium.vector.VectorWrapper`. The user names the goal
space (a :class:`~deimos.GoalSpace`), how a goal enters the env and the per-group goal reward;
the wrapper owns a :class:`~deimos.Director` and calls it once per control step, after the
vector env stepped, in every autoreset mode (its docstring says how). What it checks of its
inputs is in :mod:`~deimos.integrations.gymnasium_checks`; the plumbing of batched observations
and infos in :mod:`~deimos.integrations.vector_batches`.

Goals are handed over in the goal space's own values, exactly as ``Director.goals`` holds them
(a space built in physical units gives physical units). See ``docs/gymnasium.md``.

Gymnasium is an optional dependency: ``pip install "deimos-rl[gymnasium]"``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
from torch import Tensor

try:  # before the modules below, which import Gymnasium too
    import gymnasium  # noqa: F401  (the package itself first: a hidden one fails here)
    from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
    from gymnasium.vector.utils import create_empty_array
except ImportError as _exc:  # pragma: no cover - exercised by a test that hides gymnasium
    raise ImportError('deimos.integrations.gymnasium needs Gymnasium >= 1.1: '
                      'pip install "deimos-rl[gymnasium]"') from _exc

from deimos.goals.director import Director
from deimos.goals.samplers.base import GoalSampler, is_int, require
from deimos.goals.samplers.registry import make_sampler
from deimos.goals.space import GoalSpace
from deimos.integrations.gymnasium_checks import (
    check_goal_attr,
    check_goal_key,
    goal_reward_tensor,
    no_setter_message,
    read_autoreset_mode,
    state_tensor,
)
from deimos.integrations.vector_batches import flatten, replace_rows, same_step_info

__all__ = ["AutoresetMode", "DeimosGoalWrapper"]

SetGoals = Callable[[Any, np.ndarray, np.ndarray], object]
"""``set_goals(vec_env, goals (k, G) float32, env_ids (k,) int64)``."""
GoalReward = Callable[[Any, dict, np.ndarray], Any]
"""``goal_reward(obs, info, goals (E, G)) -> (E, n_groups)`` (or ``(E,)`` for one group)."""
StateFn = Callable[[Any], Any]
"""``state(obs) -> (E, S)``."""

class DeimosGoalWrapper(VectorWrapper):
    """A vector-env wrapper whose goals are chosen by a DEIMOS sampler through a director.

    Per control step, after the wrapped vector env stepped, the wrapper computes the state
    ``state(obs)`` and the goal reward ``goal_reward(obs, info, goals)`` and calls
    ``Director.step`` with ``crashed = terminated`` and ``timed_out = truncated & ~terminated``.
    Envs that start an episode get their first goal from ``Director.reset`` with their first
    observation. Each new goal reaches the env through the goal setter(s) before ``step`` /
    ``reset`` return, for just the env ids that got one.

    Autoreset (``vec_env.metadata["autoreset_mode"]``):

    - ``NEXT_STEP`` (Gymnasium's default): a done env's step returns its final observation; the
      next ``step`` resets it (its action is ignored, its reward and flags are 0). For those envs
      that step is not a control step: the wrapper calls ``Director.reset`` with the reset
      observation and steps the director for the others only.
    - ``SAME_STEP``: a done env's returned observation is already the reset one and its final
      observation and info are in ``info["final_obs"]`` / ``info["final_info"]``. ``state``
      and ``goal_reward`` see the *final* observation (and step info) for the director's step,
      then ``Director.reset`` gets the reset observation.
    - ``DISABLED``: the user resets done envs with ``reset(options={"reset_mask": mask})``
      before the next ``step`` (which raises a ``ValueError`` naming them otherwise).

    A ``reset()`` with a ``reset_mask`` calls ``Director.reset`` for the masked envs only (an
    open window of such an env closes as censored); a plain ``reset()`` for all envs.

    Args:
        env: The goal-conditioned Gymnasium vector env (``SyncVectorEnv``, ``AsyncVectorEnv``,
            or a wrapper of one).
        space: The goal space. Goals are given to the env in its values, exactly as
            :attr:`Director.goals` holds them.
        sampler: A registered sampler name (see :data:`deimos.SAMPLERS`; default ``"deimos"``)
            or a ready :class:`~deimos.GoalSampler` over ``space`` and the state size.
        goal_period_steps: The goal period ``T`` in control steps (``>= 1``).
        goal_reward: ``goal_reward(obs, info, goals) -> (E, n_groups)`` (``(E,)`` for one
            group): how well each env matched its goal this step, one column per group of
            ``space``. ``obs`` and ``info`` are the vector env's (same-step autoreset: a done
            env's final ones), ``goals`` the ``(E, G)`` goals pursued during the step.
        set_goals: ``set_goals(vec_env, goals, env_ids)``: put ``goals`` (``(k, G)`` float32)
            into the sub-envs ``env_ids`` (``(k,)`` int64). ``vec_env`` is the wrapped env.
        goal_attr: Name of a sub-env attribute that holds its goal: the wrapper sets it with
            ``vec_env.unwrapped.set_attr(goal_attr, goals)`` (every env's current goal, as
            ``set_attr`` sets all sub-envs) whenever a goal changes.
        goal_key: Where the wrapper writes each env's current goal into the observations it
            returns, so the policy sees the director's goal from the step it was drawn: a key
            of a ``Dict`` observation (e.g. ``"desired_goal"``) or a ``slice`` of a flat ``Box``
            observation's last axis. Alone it changes only what the policy sees, not the env
            (whose own reward then refers to its own goal): combine it with ``set_goals`` or
            ``goal_attr`` when the env must know the goal.
        state: ``state(obs) -> (E, S)``, the director's ``s_t``; it gets the vector env's
            observations. Default: the flattened observation without the ``goal_key`` part.
        state_dim: ``S``; by default found by calling ``state`` on an all-zero observation.
        sampler_kwargs: The sampler's hyper-parameters (with a sampler name only).
        seed: Seed of the sampler (``reset(seed=...)`` seeds the vector env as usual).
        device: Torch device of the sampler and director.
        initial_goal: ``g_t`` of every episode's first interaction (default: the space's
            centre), see :class:`~deimos.Director`.
        autoreset_mode: Only for a vector env whose metadata lacks ``"autoreset_mode"``;
            otherwise it must equal the metadata's.

    Raises:
        ValueError: A bad argument, naming it: no goal setter, an unknown sampler or
            hyper-parameter, ``goal_period_steps < 1``, a ``goal_key`` or ``goal_attr`` the env
            does not have, a ``state`` of the wrong shape.

    """

    def __init__(self, env: VectorEnv, space: GoalSpace, sampler: str | GoalSampler = "deimos",
                 *, goal_period_steps: int, goal_reward: GoalReward,
                 set_goals: SetGoals | None = None, goal_attr: str | None = None,
                 goal_key: str | slice | None = None, state: StateFn | None = None,
                 state_dim: int | None = None, sampler_kwargs: Mapping[str, Any] | None = None,
                 seed: int = 0, device: torch.device | str = "cpu",
                 initial_goal: Tensor | list[float] | None = None,
                 autoreset_mode: AutoresetMode | str | None = None) -> None:
        super().__init__(env)
        require(isinstance(space, GoalSpace),
                f"DeimosGoalWrapper: space must be a deimos.GoalSpace, got {type(space).__name__}")
        require(is_int(goal_period_steps) and goal_period_steps >= 1,
                f"DeimosGoalWrapper: goal_period_steps={goal_period_steps!r} must be an int >= 1 "
                "(the goal period T in control steps)")
        require(callable(goal_reward),
                f"DeimosGoalWrapper: goal_reward must be a callable (obs, info, goals) -> "
                f"(E, n_groups), got {goal_reward!r}")
        require(set_goals is None or callable(set_goals),
                f"DeimosGoalWrapper: set_goals must be a callable (vec_env, goals, env_ids), "
                f"got {set_goals!r}")
        require(state is None or callable(state),
                f"DeimosGoalWrapper: state must be a callable obs -> (E, S), got {state!r}")
        self._space = space
        self._goal_reward_fn = goal_reward
        self._set_goals_fn = set_goals
        self._autoreset_mode = read_autoreset_mode(self.env, autoreset_mode)
        self._goal_key = check_goal_key(self.env, space, goal_key)
        self._goal_attr = check_goal_attr(self.env, goal_attr)
        if set_goals is None and goal_attr is None and goal_key is None:
            raise ValueError(no_setter_message(self.env))
        self._state_fn = state

        n = self.num_envs
        zeros = create_empty_array(self.env.single_observation_space, n=n, fn=np.zeros)
        probe = self._states(zeros, "state(obs) on an all-zero observation")
        if state_dim is None:
            state_dim = probe.shape[1]
        require(is_int(state_dim) and state_dim == probe.shape[1],
                f"DeimosGoalWrapper: state_dim={state_dim!r} but state(obs) gives "
                f"{probe.shape[1]} columns")
        require(state_dim >= 1, "DeimosGoalWrapper: the state is empty (the observation holds "
                "nothing besides the goal); pass state=obs -> (E, S)")
        if isinstance(sampler, GoalSampler):
            require(sampler_kwargs is None,
                    "DeimosGoalWrapper: sampler_kwargs only apply to a sampler name; this "
                    f"sampler {sampler!r} is already built")
            require(sampler.space == space,
                    f"DeimosGoalWrapper: the sampler's space {sampler.space} differs from "
                    f"space {space}")
            require(sampler.state_dim == state_dim,
                    f"DeimosGoalWrapper: the sampler expects states of size "
                    f"{sampler.state_dim}; state(obs) gives {state_dim}")
        elif isinstance(sampler, str):
            sampler = make_sampler(sampler, space, state_dim, device=device, seed=seed,
                                   **dict(sampler_kwargs or {}))
        else:
            raise ValueError(f"DeimosGoalWrapper: sampler must be a sampler name or a "
                             f"deimos.GoalSampler, got {sampler!r}")
        self._director = Director(sampler, n, goal_period_steps, initial_goal=initial_goal)
        self._unreset = np.ones(n, dtype=bool)        # never reset: no goal, no window yet
        self._needs_reset = np.zeros(n, dtype=bool)   # ended under DISABLED, not yet reset
        self._resets_next = np.zeros(n, dtype=bool)   # next-step autoreset pending
        self._changed = np.zeros(n, dtype=bool)

    # ------------------------------------------------------------------ properties
    @property
    def director(self) -> Director:
        """The :class:`~deimos.Director` that chooses the goals."""
        return self._director

    @property
    def sampler(self) -> GoalSampler:
        """The director's sampler."""
        return self._director.sampler

    @property
    def space(self) -> GoalSpace:
        """The goal space."""
        return self._space

    @property
    def goal_period_steps(self) -> int:
        """The goal period ``T`` in control steps."""
        return self._director.goal_period_steps

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """The wrapped vector env's autoreset mode."""
        return self._autoreset_mode

    @property
    def state_dim(self) -> int:
        """Size ``S`` of the director's state."""
        return self.sampler.state_dim

    @property
    def goals(self) -> np.ndarray:
        """Every env's current goal, ``(E, G)`` float32 (a copy): what the env was given."""
        return self._director.goals.cpu().numpy()

    @property
    def needs_reset(self) -> np.ndarray:
        """``(E,)`` bool: envs that ended an episode and await a reset (``DISABLED`` only).

        Reset them with ``reset(options={"reset_mask": env.needs_reset})`` before the next
        ``step``.
        """
        return self._needs_reset.copy()

    @property
    def goal_changed(self) -> np.ndarray:
        """``(E,)`` bool: the envs that got a new goal in the last ``step`` or ``reset``."""
        return self._changed.copy()

    # ------------------------------------------------------------------ conversions
    def _states(self, obs: Any, what: str = "state(obs)") -> Tensor:
        raw = self._default_state(obs) if self._state_fn is None else self._state_fn(obs)
        return state_tensor(raw, self.num_envs, what)

    def _default_state(self, obs: Any) -> np.ndarray:
        key = self._goal_key
        if isinstance(key, str):
            obs = {k: v for k, v in obs.items() if k != key}
        elif isinstance(key, slice):
            obs = np.asarray(obs)
            keep = np.ones(obs.shape[-1], dtype=bool)
            keep[key] = False
            obs = obs[..., keep]
        return flatten(obs, self.num_envs)

    def _goal_rewards(self, obs: Any, info: dict[str, Any], goals: np.ndarray) -> Tensor:
        raw = self._goal_reward_fn(obs, info, goals)
        return goal_reward_tensor(raw, self.num_envs, self._space)

    def _write_goals(self, obs: Any, goals: np.ndarray) -> Any:
        """A copy of ``obs`` (batched or single) with ``goals`` at ``goal_key``."""
        key = self._goal_key
        if key is None:
            return obs
        if isinstance(key, str):
            out = dict(obs)
            out[key] = goals.astype(np.asarray(obs[key]).dtype, copy=True)
            return out
        out = np.array(obs, copy=True)
        out[..., key] = goals.astype(out.dtype)
        return out

    def _give_goals(self, ids: np.ndarray) -> None:
        """Hand the new goals of ``ids`` to the env (setter, attribute)."""
        self._changed = np.zeros(self.num_envs, dtype=bool)
        self._changed[ids] = True
        if ids.size == 0:
            return
        goals = self.goals
        if self._set_goals_fn is not None:
            self._set_goals_fn(self.env, goals[ids].copy(), ids.astype(np.int64))
        if self._goal_attr is not None:
            self.env.unwrapped.set_attr(self._goal_attr, [g.copy() for g in goals])

    # ------------------------------------------------------------------ the env's calls
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset the vector env and draw first goals for the envs that were reset.

        ``options={"reset_mask": mask}`` (an ``(E,)`` bool array) resets only the masked envs;
        otherwise all of them. The returned observations carry the new goals at ``goal_key``.
        """
        mask = None if options is None else options.get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask)
            require(mask.dtype == np.bool_ and mask.shape == (self.num_envs,),
                    f"DeimosGoalWrapper.reset: options['reset_mask'] must be a ({self.num_envs},)"
                    f" bool array, got {mask.dtype} {mask.shape}")
        obs, info = self.env.reset(seed=seed, options=None if options is None else dict(options))
        ids = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        states = self._states(obs)
        self._director.reset(torch.as_tensor(ids), states[torch.as_tensor(ids)])
        self._needs_reset[ids] = False
        self._resets_next[ids] = False
        self._unreset[ids] = False
        self._give_goals(ids)
        return self._write_goals(obs, self.goals), info

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step the vector env, then the director; new goals reach the env before returning."""
        if self._unreset.any():
            raise ValueError("DeimosGoalWrapper.step: call reset() before step() (envs "
                             f"{np.flatnonzero(self._unreset).tolist()[:20]} were never reset)")
        if self._needs_reset.any():
            ids = np.flatnonzero(self._needs_reset).tolist()
            raise ValueError(f"DeimosGoalWrapper.step: envs {ids[:20]} ended their episode and "
                             "were not reset (autoreset is disabled): call "
                             "reset(options={'reset_mask': mask}) for them before step()")
        goals_before = self.goals
        obs, reward, terminated, truncated, info = self.env.step(actions)
        term = np.asarray(terminated, dtype=bool).reshape(self.num_envs)
        trunc = np.asarray(truncated, dtype=bool).reshape(self.num_envs)
        done = term | trunc
        mode = self._autoreset_mode
        step_obs, step_info = obs, info
        if mode == AutoresetMode.SAME_STEP and done.any():
            finals = info.get("final_obs")
            require(isinstance(finals, np.ndarray) and finals.shape == (self.num_envs,),
                    "DeimosGoalWrapper.step: same-step autoreset, but the vector env's info "
                    "has no final_obs for the envs that ended")
            step_obs = replace_rows(obs, {int(i): finals[i] for i in np.flatnonzero(done)})
            step_info = same_step_info(info, done)
        states = self._states(step_obs)
        rewards = self._goal_rewards(step_obs, step_info, goals_before)
        crashed = torch.as_tensor(term)
        timed_out = torch.as_tensor(trunc & ~term)
        if mode == AutoresetMode.NEXT_STEP:
            resetting = self._resets_next
            # The envs that reset on this step took no control step: their crash or time-out
            # already closed their window, so the director leaves them out.
            active = torch.as_tensor(~resetting, device=self._director.device)
            _, changed = self._director.step(states, crashed, timed_out, rewards, active=active)
            new = changed.cpu().numpy() | resetting
            if resetting.any():
                ids = np.flatnonzero(resetting)
                self._director.reset(torch.as_tensor(ids), states[torch.as_tensor(ids)])
            self._resets_next = done & ~resetting
        else:
            _, changed = self._director.step(states, crashed, timed_out, rewards)
            new = changed.cpu().numpy()
            if done.any():
                ids = np.flatnonzero(done)
                if mode == AutoresetMode.SAME_STEP:
                    reset_states = self._states(obs)[torch.as_tensor(ids)]
                    self._director.reset(torch.as_tensor(ids), reset_states)
                    new = new | done
                else:
                    self._needs_reset[ids] = True
        self._give_goals(np.flatnonzero(new))
        if self._goal_key is not None and mode == AutoresetMode.SAME_STEP and done.any():
            info = dict(info)  # a done env's final observation shows the goal it pursued
            finals = np.array(info["final_obs"], copy=True)
            for i in np.flatnonzero(done):
                finals[i] = self._write_goals(finals[i], goals_before[i])
            info["final_obs"] = finals
        return self._write_goals(obs, self.goals), reward, terminated, truncated, info

    # ------------------------------------------------------------------ learning, persistence
    def update(self) -> dict[str, float]:
        """``director.update()``: train the sampler (once per PPO iteration), return statistics."""
        return self._director.update()

    def state_dict(self) -> dict[str, Any]:
        """The director's state (with its sampler's) and the wrapper's pending resets."""
        return {"director": self._director.state_dict(), "unreset": self._unreset.copy(),
                "needs_reset": self._needs_reset.copy(), "resets_next": self._resets_next.copy()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output and hand the restored goals to the env.

        The vector env's own state (positions, time limits) is not in it: restore that first.
        """
        masks = {k: np.asarray(state[k], dtype=bool) for k in
                 ("unreset", "needs_reset", "resets_next")}
        for key, mask in masks.items():
            require(mask.shape == (self.num_envs,),
                    f"DeimosGoalWrapper.load_state_dict: {key} has shape {mask.shape}; this "
                    f"wrapper has {self.num_envs} envs")
        self._director.load_state_dict(state["director"])
        self._unreset, self._needs_reset, self._resets_next = (
            masks["unreset"].copy(), masks["needs_reset"].copy(), masks["resets_next"].copy())
        self._give_goals(np.flatnonzero(~self._unreset))

    def __repr__(self) -> str:
        return (f"<DeimosGoalWrapper sampler={self.sampler.name!r} "
                f"T={self.goal_period_steps} {self._autoreset_mode}, {self.env}>")
