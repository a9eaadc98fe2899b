"""What :class:`~deimos.integrations.gymnasium.DeimosGoalWrapper` checks of its inputs.

Of the vector env: its autoreset mode, and the goal's ways in (a ``goal_key`` of the
observations, a ``goal_attr`` of the sub-envs, or a message saying that none was given). Of the
user's callables: that ``state`` and ``goal_reward`` return one finite row per env. Each problem
raises a ``ValueError`` that names the argument and what it got instead.
"""

from __future__ import annotations

import warnings
from enum import Enum
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from torch import Tensor

from deimos.goals.checks import nonfinite_rows
from deimos.goals.samplers.base import require
from deimos.goals.space import GoalSpace

__all__ = ["check_goal_attr", "check_goal_key", "goal_reward_tensor", "no_setter_message",
           "read_autoreset_mode", "state_tensor"]


def read_autoreset_mode(env: VectorEnv, given: AutoresetMode | str | None) -> AutoresetMode:
    """The vector env's autoreset mode: its metadata's (``given`` must agree), else ``given``.

    Neither: ``NEXT_STEP``, Gymnasium's default, with a warning.
    """
    meta = env.metadata.get("autoreset_mode") if env.metadata else None
    try:
        given_mode = None if given is None else AutoresetMode(
            given.value if isinstance(given, Enum) else given)
        meta_mode = None if meta is None else AutoresetMode(
            meta.value if isinstance(meta, Enum) else meta)
    except ValueError:
        raise ValueError(
            f"DeimosGoalWrapper: autoreset_mode {given if meta is None else meta!r} is "
            f"none of {[m.value for m in AutoresetMode]}") from None
    if meta_mode is not None:
        require(given_mode in (None, meta_mode),
                f"DeimosGoalWrapper: autoreset_mode={given_mode} but the vector env's "
                f"metadata says {meta_mode}")
        return meta_mode
    if given_mode is not None:
        return given_mode
    warnings.warn(f"{env} has no metadata['autoreset_mode']; DeimosGoalWrapper "
                  "assumes AutoresetMode.NEXT_STEP (pass autoreset_mode= to say)",
                  stacklevel=3)
    return AutoresetMode.NEXT_STEP

def check_goal_key(env: VectorEnv, space: GoalSpace,
                   key: str | slice | None) -> str | slice | None:
    """``key`` if it names a goal-sized ``Dict`` entry or ``Box`` slice of the observations."""
    if key is None:
        return None
    single, g = env.single_observation_space, space.dim
    if isinstance(key, str):
        require(isinstance(single, spaces.Dict) and key in single.spaces,
                f"DeimosGoalWrapper: goal_key={key!r} is not a key of the observations "
                f"(observation space {single})")
        sub = single.spaces[key]
        require(isinstance(sub, spaces.Box) and sub.shape == (g,),
                f"DeimosGoalWrapper: observation {key!r} is {sub}; goal_key needs a Box "
                f"of shape ({g},) (the goal space's dimension)")
        return key
    if isinstance(key, slice):
        require(isinstance(single, spaces.Box) and len(single.shape) == 1,
                f"DeimosGoalWrapper: goal_key={key} (a slice) needs a flat Box observation, "
                f"not {single}")
        width = len(range(*key.indices(single.shape[0])))
        require(width == g, f"DeimosGoalWrapper: goal_key={key} selects {width} of the "
                f"{single.shape[0]} observation columns; the goal space has {g} dimensions")
        return key
    raise ValueError(f"DeimosGoalWrapper: goal_key must be a Dict observation key or a "
                     f"slice, got {key!r}")

def check_goal_attr(env: VectorEnv, name: str | None) -> str | None:
    """``name`` if the sub-envs have such an attribute and the vector env can set it."""
    if name is None:
        return None
    require(isinstance(name, str) and name.isidentifier(),
            f"DeimosGoalWrapper: goal_attr={name!r} must be an attribute name")
    base = env.unwrapped
    require(callable(getattr(base, "set_attr", None)),
            f"DeimosGoalWrapper: goal_attr={name!r} needs a vector env with set_attr "
            f"(SyncVectorEnv, AsyncVectorEnv); {type(base).__name__} has none: pass "
            "set_goals=")
    try:
        base.get_attr(name)
    except AttributeError:
        raise ValueError(f"DeimosGoalWrapper: the sub-envs have no attribute "
                         f"goal_attr={name!r} to hold their goal; give them one or pass "
                         "set_goals=") from None
    except TypeError:
        raise ValueError(f"DeimosGoalWrapper: goal_attr={name!r} is a method of the sub-envs; "
                         "goal_attr names an attribute (use set_goals= to call a "
                         "method)") from None
    return name

def no_setter_message(env: VectorEnv) -> str:
    """Why a wrapper without a goal setter cannot work, with a hint where the env has one."""
    hint = ""
    single = env.single_observation_space
    if isinstance(single, spaces.Dict) and "desired_goal" in single.spaces:
        hint = " (its observations have a 'desired_goal': goal_key='desired_goal')"
    return ("DeimosGoalWrapper: no way to give the env its goals: pass set_goals="
            "(vec_env, goals, env_ids) -> None, goal_attr='<sub-env attribute>' or "
            f"goal_key='<Dict observation key>' | slice{hint}")


def state_tensor(raw: Any, n: int, what: str = "state(obs)") -> Tensor:
    """What ``state(obs)`` returned as ``(n, S)`` float32, refused if not finite per env."""
    try:
        x = torch.as_tensor(raw if isinstance(raw, Tensor) else np.asarray(raw))
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"DeimosGoalWrapper: {what} returned {type(raw).__name__}, not an "
                         f"(E, S) array") from exc
    require(x.ndim == 2 and x.shape[0] == n,
            f"DeimosGoalWrapper: {what} has shape {tuple(x.shape)}; expected ({n}, S), "
            "one row per env")
    x = x.to(torch.float32)
    bad = nonfinite_rows(x)
    require(not bad, f"DeimosGoalWrapper: {what} is NaN/inf for env ids {bad[:50]} "
            "(a blown-up simulation?)")
    return x


def goal_reward_tensor(raw: Any, n: int, space: GoalSpace) -> Tensor:
    """What ``goal_reward`` returned as ``(n, n_groups)`` float32 (``(n,)`` for one group)."""
    try:
        r = torch.as_tensor(raw if isinstance(raw, Tensor) else np.asarray(raw, dtype=float))
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"DeimosGoalWrapper: goal_reward returned {type(raw).__name__}, "
                         "not an (E, n_groups) array") from exc
    k = space.n_groups
    if r.shape == (n,) and k == 1:
        r = r.reshape(n, 1)
    require(tuple(r.shape) == (n, k),
            f"DeimosGoalWrapper: goal_reward returned shape {tuple(r.shape)}; expected "
            f"({n}, {k}): one row per env, one column per goal group "
            f"{list(space.group_names)}")
    return r.to(torch.float32)
