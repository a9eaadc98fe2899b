"""A 1-D point mass that must track a goal velocity: the real Gymnasium env of the wrapper tests.

The action is the velocity, ``x <- x + 0.25 a`` (exact in float32), and the episode
*terminates* (a crash) once ``|x| > 1``: a constant action 1 crashes on the 5th step
(x = 0.25, 0.5, 0.75, 1.0, 1.25). ``TimeLimit`` truncates at ``limit`` steps. The env holds
its goal velocity in ``goal`` (also ``set_goal(g)``); its own reset goal is 0. Info carries
``x`` (after the step or reset) so that tests can read positions from info too.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers import TimeLimit

from deimos.goals.recording import record_observed as record  # noqa: F401 (re-exported)

DT = 0.25


class PointMass(gym.Env):
    """Velocity-controlled point mass on a line; crash outside [-1, 1]."""

    metadata = {"render_modes": []}  # noqa: RUF012

    def __init__(self, dict_obs: bool = False) -> None:
        self.dict_obs = dict_obs
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        if dict_obs:
            self.observation_space = spaces.Dict({
                "observation": spaces.Box(-np.inf, np.inf, (2,), np.float32),
                "achieved_goal": spaces.Box(-1.0, 1.0, (1,), np.float32),
                "desired_goal": spaces.Box(-1.0, 1.0, (1,), np.float32),
            })
        else:  # [x, v, goal]
            self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.goal = np.zeros(1, np.float32)
        self.x = 0.0
        self.v = 0.0

    def set_goal(self, goal: np.ndarray) -> None:
        self.goal = np.asarray(goal, np.float32).reshape(1).copy()

    def _obs(self) -> np.ndarray | dict[str, np.ndarray]:
        if self.dict_obs:
            return {"observation": np.array([self.x, self.v], np.float32),
                    "achieved_goal": np.array([self.v], np.float32),
                    "desired_goal": self.goal.copy()}
        return np.array([self.x, self.v, self.goal[0]], np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.x, self.v = 0.0, 0.0
        self.goal = np.zeros(1, np.float32)
        return self._obs(), {"x": self.x}

    def step(self, action):
        self.v = float(np.clip(np.asarray(action, np.float32).reshape(-1)[0], -1, 1))
        self.x += DT * self.v
        crashed = abs(self.x) > 1.0
        reward = -abs(self.v - float(self.goal[0]))
        return self._obs(), reward, crashed, False, {"x": self.x}


def make_vec(num_envs: int = 2, mode: AutoresetMode = AutoresetMode.NEXT_STEP,
             limit: int | Sequence[int] = 1000, dict_obs: bool = False) -> SyncVectorEnv:
    """``num_envs`` point masses under ``TimeLimit(limit)`` (one limit or one per env)."""
    limits = [limit] * num_envs if isinstance(limit, int) else list(limit)
    return SyncVectorEnv([lambda n=n: TimeLimit(PointMass(dict_obs), n) for n in limits],
                         autoreset_mode=mode)


class SetGoalsLog:
    """A ``set_goals`` callback that calls each sub-env's ``set_goal`` and logs the calls."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, list[int], np.ndarray]] = []
        self.t = 0  # the test's step counter, 0 during reset

    def __call__(self, vec_env: SyncVectorEnv, goals: np.ndarray, env_ids: np.ndarray) -> None:
        assert goals.shape == (len(env_ids), 1) and goals.dtype == np.float32
        assert env_ids.dtype == np.int64
        for g, i in zip(goals, env_ids, strict=True):
            vec_env.envs[i].get_wrapper_attr("set_goal")(g)
        self.calls.append((self.t, env_ids.tolist(), goals.copy()))

    def steps_of(self, env_id: int) -> list[int]:
        """The steps at which env ``env_id`` got a goal."""
        return [t for t, ids, _ in self.calls if env_id in ids]


def env_goals(vec_env: SyncVectorEnv) -> np.ndarray:
    """The goal each sub-env holds, ``(E, 1)``."""
    return np.stack(vec_env.get_attr("goal"))


def x_reward(obs, info, goals) -> np.ndarray:
    """Goal reward = the position x (hand-computable means over a window)."""
    return np.asarray(obs)[:, :1]


def info_x_reward(obs, info, goals) -> np.ndarray:
    """Goal reward = info["x"], to check which info a step's reward sees."""
    return np.asarray(info["x"], np.float32).reshape(-1, 1)


def tracking_reward(obs, info, goals) -> np.ndarray:
    """1 - |v - goal|, per env, one group."""
    return 1.0 - np.abs(np.asarray(obs)[:, 1:2] - goals)


def constant(actions: Sequence[float]) -> np.ndarray:
    return np.asarray(actions, np.float32).reshape(-1, 1)


def as_list(t: torch.Tensor) -> list:
    return t.tolist()
