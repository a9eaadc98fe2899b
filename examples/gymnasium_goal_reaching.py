"""Goal reaching with a pit: PPO (CleanRL-style, plain torch) with uniform and DEIMOS goals.

A point mass with inertia must reach goal positions in ``[-1, 1]^2``. Leaving the arena
(``|x|`` or ``|y| > 1.2``) or entering the pit (radius 0.25 around the origin) is a crash: the
episode terminates, with no penalty, as in the paper. Goals across the pit are dangerous — the
straight line runs through it — and so are goals near the walls (overshoot). Every
``--goal-period`` steps the director draws a new goal; :class:`DeimosGoalWrapper` hands it to
the env (``set_goals``) and writes it into the observation (``goal_key=slice(4, 6)``), the env's
``terminated`` is the director's crash and ``truncated`` (``TimeLimit``) its time-out.

Each sampler trains its own policy for ``--steps`` env-steps; each policy is then evaluated
deterministically on *uniform* goals (the evaluation distribution) with the same seed, and the
script prints crashes and goal reward per sampler::

    python examples/gymnasium_goal_reaching.py --steps 120000 --seed 0 --samplers uniform,deimos

The default budget (120 000 env-steps per sampler) is sized to finish within 2 minutes on one
core; what it took and printed: ``docs/gymnasium.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers import TimeLimit
from torch import nn

from deimos import SAMPLERS, GoalSpace
from deimos.integrations.gymnasium import DeimosGoalWrapper

ARENA = 1.2
PIT_RADIUS = 0.25
DT = 0.1
REACH_SCALE = 0.25  # goal reward exp(-|p - g|^2 / REACH_SCALE)
SPACE = GoalSpace([-1.0, -1.0], [1.0, 1.0], names=["x", "y"], groups={"reach": [0, 1]})
EVAL_SEED = 10_000


# ---------------------------------------------------------------------- the env
class PitReach(gym.Env):
    """A 2-D point mass (acceleration control, damping) that must reach its goal position.

    Observation ``[x, y, vx, vy, gx, gy]``; action: acceleration in ``[-1, 1]^2``; reward
    ``exp(-|p - g|^2 / 0.25)``; terminates on leaving the arena or entering the pit.
    """

    metadata = {"render_modes": []}  # noqa: RUF012

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, (6,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.pos = np.zeros(2)
        self.vel = np.zeros(2)
        self.goal = np.zeros(2)

    def set_goal(self, goal: np.ndarray) -> None:
        """The goal the director chose (in the goal space's values: positions)."""
        self.goal = np.asarray(goal, dtype=np.float64).copy()

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.pos, self.vel, self.goal]).astype(np.float32)

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Spawn at rest at a random spot at least 0.4 from the pit's centre."""
        super().reset(seed=seed)
        while True:
            self.pos = self.np_random.uniform(-1.0, 1.0, 2)
            if np.linalg.norm(self.pos) > 0.4:
                break
        self.vel = np.zeros(2)
        self.goal = self.pos.copy()  # until the director's first goal arrives
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Integrate one 0.1 s step; a crash terminates."""
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self.vel = 0.8 * self.vel + DT * 4.0 * a
        self.pos = self.pos + DT * self.vel
        crashed = bool(np.abs(self.pos).max() > ARENA or np.linalg.norm(self.pos) < PIT_RADIUS)
        reward = math.exp(-float(np.sum((self.pos - self.goal) ** 2)) / REACH_SCALE)
        return self._obs(), reward, crashed, False, {}


def set_goals(vec_env: SyncVectorEnv, goals: np.ndarray, env_ids: np.ndarray) -> None:
    """Give sub-envs ``env_ids`` their new goals."""
    for goal, i in zip(goals, env_ids, strict=True):
        vec_env.envs[i].get_wrapper_attr("set_goal")(goal)


def goal_reward(obs: np.ndarray, info: dict[str, Any], goals: np.ndarray) -> np.ndarray:
    """The director's goal reward (one group, ``reach``): how close each env is to its goal."""
    return np.exp(-np.sum((obs[:, :2] - goals) ** 2, axis=1, keepdims=True) / REACH_SCALE)


def make_env(num_envs: int, sampler: str, goal_period: int, seed: int,
             sampler_kwargs: dict[str, Any] | None = None) -> DeimosGoalWrapper:
    """``num_envs`` PitReach envs (200-step episodes, same-step autoreset) with a director."""
    vec = SyncVectorEnv([lambda: TimeLimit(PitReach(), 200) for _ in range(num_envs)],
                        autoreset_mode=AutoresetMode.SAME_STEP)
    return DeimosGoalWrapper(vec, SPACE, sampler, goal_period_steps=goal_period,
                             set_goals=set_goals, goal_key=slice(4, 6),
                             goal_reward=goal_reward, state=lambda obs: obs[:, :4],
                             sampler_kwargs=sampler_kwargs, seed=seed)


# ---------------------------------------------------------------------- PPO (CleanRL-style)
def layer_init(layer: nn.Linear, std: float = math.sqrt(2), bias: float = 0.0) -> nn.Linear:
    """Orthogonal weights, constant bias (CleanRL's initialisation)."""
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, bias)
    return layer


class Agent(nn.Module):
    """Gaussian actor and value critic, two tanh layers of 64 each."""

    def __init__(self, obs_dim: int, act_dim: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)),
            nn.Tanh(), layer_init(nn.Linear(64, 1), std=1.0))
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)),
            nn.Tanh(), layer_init(nn.Linear(64, act_dim), std=0.01))
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def value(self, x: torch.Tensor) -> torch.Tensor:
        """V(x), ``(B,)``."""
        return self.critic(x).squeeze(-1)

    def act(self, x: torch.Tensor, action: torch.Tensor | None = None
            ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sample (or score) an action: ``(action, log_prob, entropy, value)``."""
        mean = self.actor_mean(x)
        dist = torch.distributions.Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.value(x)


@dataclass
class PPOArgs:
    """CleanRL's ``ppo_continuous_action`` defaults, except a shorter rollout."""

    num_steps: int = 64
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    num_minibatches: int = 4
    update_epochs: int = 4
    clip_coef: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5


def train(env: DeimosGoalWrapper, steps: int, seed: int, ppo: PPOArgs, label: str,
          log_every: int = 0) -> tuple[Agent, dict[str, float]]:
    """PPO for ``steps`` env-steps; the director's ``update()`` runs once per iteration."""
    torch.manual_seed(seed)
    n = env.num_envs
    obs_dim = env.single_observation_space.shape[0]
    act_dim = env.single_action_space.shape[0]
    agent = Agent(obs_dim, act_dim)
    optimizer = torch.optim.Adam(agent.parameters(), lr=ppo.learning_rate, eps=1e-5)
    iterations = max(1, steps // (n * ppo.num_steps))
    batch = n * ppo.num_steps
    minibatch = batch // ppo.num_minibatches
    b_obs = torch.zeros((ppo.num_steps, n, obs_dim))
    b_act = torch.zeros((ppo.num_steps, n, act_dim))
    b_logp, b_rew, b_done, b_val = (torch.zeros((ppo.num_steps, n)) for _ in range(4))
    obs_np, _ = env.reset(seed=seed)
    obs = torch.as_tensor(obs_np)
    crashes, stats = 0, {}
    for it in range(1, iterations + 1):
        for group in optimizer.param_groups:  # linear annealing
            group["lr"] = (1.0 - (it - 1.0) / iterations) * ppo.learning_rate
        for t in range(ppo.num_steps):
            b_obs[t] = obs
            with torch.no_grad():
                action, logp, _, value = agent.act(obs)
            b_act[t], b_logp[t], b_val[t] = action, logp, value
            obs_np, reward, term, trunc, info = env.step(action.numpy())
            reward = torch.as_tensor(reward, dtype=torch.float32)
            cut = trunc & ~term  # bootstrap a time-out from its final observation
            if cut.any():
                final = torch.as_tensor(np.stack(info["final_obs"][cut]))
                with torch.no_grad():
                    reward[torch.as_tensor(cut)] += ppo.gamma * agent.value(final)
            b_rew[t] = reward
            b_done[t] = torch.as_tensor(term | trunc, dtype=torch.float32)
            crashes += int(term.sum())
            obs = torch.as_tensor(obs_np)
        with torch.no_grad():  # GAE; b_done[t] ends the episode after step t
            next_value = agent.value(obs)
            adv = torch.zeros_like(b_rew)
            last = torch.zeros(n)
            for t in reversed(range(ppo.num_steps)):
                nv = next_value if t == ppo.num_steps - 1 else b_val[t + 1]
                alive = 1.0 - b_done[t]
                delta = b_rew[t] + ppo.gamma * nv * alive - b_val[t]
                last = delta + ppo.gamma * ppo.gae_lambda * alive * last
                adv[t] = last
            ret = adv + b_val
        f_obs, f_act = b_obs.reshape(batch, obs_dim), b_act.reshape(batch, act_dim)
        f_logp, f_adv = b_logp.reshape(-1), adv.reshape(-1)
        f_ret, f_val = ret.reshape(-1), b_val.reshape(-1)
        for _ in range(ppo.update_epochs):
            perm = torch.randperm(batch)
            for start in range(0, batch, minibatch):
                mb = perm[start:start + minibatch]
                _, logp, entropy, value = agent.act(f_obs[mb], f_act[mb])
                ratio = (logp - f_logp[mb]).exp()
                a = f_adv[mb]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio,
                                    -a * ratio.clamp(1 - ppo.clip_coef, 1 + ppo.clip_coef)).mean()
                v_clipped = f_val[mb] + (value - f_val[mb]).clamp(-ppo.clip_coef, ppo.clip_coef)
                v_loss = 0.5 * torch.max((value - f_ret[mb]) ** 2,
                                         (v_clipped - f_ret[mb]) ** 2).mean()
                loss = pg_loss - ppo.ent_coef * entropy.mean() + ppo.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), ppo.max_grad_norm)
                optimizer.step()
        stats = env.update()  # the director: trains the fear network (deimos)
        if log_every and (it % log_every == 0 or it == iterations):
            auc = stats.get("sampler/buffer_auc")
            print(f"  {label} iteration {it}/{iterations}: {crashes} crashes so far, "
                  f"goal reward {stats.get('director/goal_reward/reach', 0.0):.3f}"
                  + (f", fear AUC (buffer) {auc:.2f}" if auc is not None else ""), flush=True)
    return agent, {"train_crashes": float(crashes), "train_env_steps": float(iterations * batch)}


def evaluate(agent: Agent, num_envs: int, goal_period: int, steps: int) -> dict[str, float]:
    """The deterministic policy on uniform goals: crashes and mean goal reward."""
    env = make_env(num_envs, "uniform", goal_period, seed=EVAL_SEED)
    obs, _ = env.reset(seed=EVAL_SEED)
    crashes, reward_sum, count = 0, 0.0, 0
    for _ in range(max(1, steps // num_envs)):
        goals = env.goals
        with torch.no_grad():
            action = agent.actor_mean(torch.as_tensor(obs)).numpy()
        obs, _, term, trunc, info = env.step(action)
        step_obs = obs.copy()  # the goal reward of this step needs the final positions
        for i in np.flatnonzero(term | trunc):
            step_obs[i] = info["final_obs"][i]
        reward_sum += float(goal_reward(step_obs, info, goals).sum())
        crashes += int(term.sum())
        count += num_envs
    env.close()
    return {"eval_crashes": float(crashes), "eval_env_steps": float(count),
            "eval_crashes_per_1k_steps": 1000.0 * crashes / count,
            "eval_goal_reward": reward_sum / count}


# ---------------------------------------------------------------------- the command line
def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """The command line."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--steps", type=float, default=120_000, help="training env-steps per sampler")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samplers", default="uniform,deimos",
                   help=f"comma-separated, from {', '.join(SAMPLERS)}")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--goal-period", type=int, default=25, help="T in control steps (0.1 s)")
    p.add_argument("--eval-steps", type=int, default=16_000, help="evaluation env-steps")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--json", default=None, help="also write the results to this file")
    p.add_argument("--log-every", type=int, default=20, help="iterations between log lines")
    args = p.parse_args(argv)
    args.samplers = [s.strip() for s in args.samplers.split(",") if s.strip()]
    unknown = [s for s in args.samplers if s not in SAMPLERS]
    if not args.samplers or unknown:
        p.error(f"--samplers: unknown {unknown or 'empty list'}; known: {', '.join(SAMPLERS)}")
    for name in ("steps", "num_envs", "goal_period", "eval_steps", "threads"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')}={getattr(args, name)} must be >= 1")
    return args


def main(argv: Sequence[str] | None = None) -> dict[str, dict[str, float]]:
    """Train and evaluate one policy per sampler; print and return the results."""
    args = parse_args(argv)
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(args.threads)
    results: dict[str, dict[str, float]] = {}
    try:
        for name in args.samplers:
            start = time.perf_counter()
            env = make_env(args.num_envs, name, args.goal_period, args.seed)
            agent, res = train(env, int(args.steps), args.seed, PPOArgs(), name, args.log_every)
            env.close()
            res.update(evaluate(agent, args.num_envs, args.goal_period, args.eval_steps))
            results[name] = res
            print(f"{name}: trained {int(res['train_env_steps'])} env-steps and evaluated "
                  f"{int(res['eval_env_steps'])} in {time.perf_counter() - start:.1f} s",
                  flush=True)
    finally:
        torch.set_num_threads(previous_threads)
    print(f"\nresults (seed {args.seed}; evaluation: deterministic policy, uniform goals, "
          f"T = {args.goal_period} steps)")
    print(f"{'sampler':<22}{'train crashes':>14}{'eval crashes':>14}{'per 1k steps':>14}"
          f"{'eval goal reward':>18}")
    for name, r in results.items():
        print(f"{name:<22}{int(r['train_crashes']):>14d}{int(r['eval_crashes']):>14d}"
              f"{r['eval_crashes_per_1k_steps']:>14.2f}{r['eval_goal_reward']:>18.4f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"args": {k: v for k, v in vars(args).items() if k != "json"},
                       "ppo": asdict(PPOArgs()), "results": results}, fh, indent=2)
    return results


if __name__ == "__main__":
    main(sys.argv[1:])
