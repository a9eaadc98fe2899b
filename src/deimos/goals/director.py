"""The director: per-env goal timers, interaction windows and their outcomes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor

from deimos.goals.checks import nonfinite_rows
from deimos.goals.interactions import Interactions
from deimos.goals.samplers.base import GoalSampler, check_states, is_int, require
from deimos.goals.space import GoalSpace

__all__ = ["Director"]


class Director:
    """Chooses every goal of ``num_envs`` batched envs through a sampler and labels the outcomes.

    A task calls :meth:`reset` for envs that start an episode and :meth:`step` once per control
    step, after physics. Each goal change opens an *interaction window* ``⟨s_t, g_t, g_{t+1}⟩``
    that closes

    - with label 1 (crashed) if the env crashes within ``goal_period_steps`` (``T``) steps of the
      change — a crash on the very step the window ends counts as within ``T``;
    - with label 0 (survived) once ``T`` steps have elapsed without a crash (also when the
      episode times out on that same step);
    - censored if the episode times out before ``T`` steps elapsed (outcome unknown);

    and hands every closed interaction to ``sampler.observe``. Where a window ran its full ``T``
    and the episode goes on, a new goal is drawn at once with ``s_t`` = the state given to that
    :meth:`step`. Envs that crashed or timed out get no new goal from :meth:`step`; the task
    resets them and calls :meth:`reset`, which draws their first goal.

    **First goal of an episode.** Its window's ``g_t`` is ``initial_goal`` (default: the centre
    of the goal space, i.e. zero velocity and a centred arm target in the paper's box): the robot
    is spawned at rest, so the first interaction is the change from "stand" to the first goal.

    Args:
        sampler: Any :class:`~deimos.goals.samplers.base.GoalSampler`.
        num_envs: Number of envs ``E``.
        goal_period_steps: Goal period ``T`` in control steps (``>= 1``).
        device: Torch device of the director's tensors; defaults to the sampler's device and
            must equal it. Inputs on other devices are moved.
        initial_goal: ``g_t`` of every episode's first interaction, shape ``(G,)``, inside the
            space; defaults to the space's centre.

    """

    def __init__(self, sampler: GoalSampler, num_envs: int, goal_period_steps: int, *,
                 device: torch.device | str | None = None,
                 initial_goal: Tensor | Sequence[float] | None = None) -> None:
        require(isinstance(sampler, GoalSampler),
                f"sampler must be a GoalSampler (see deimos.make_sampler), got {type(sampler)}")
        require(is_int(num_envs) and num_envs >= 1,
                f"num_envs={num_envs!r} must be an int >= 1")
        require(is_int(goal_period_steps) and goal_period_steps >= 1,
                f"goal_period_steps={goal_period_steps!r} must be an int >= 1")
        self.sampler = sampler
        self.num_envs = num_envs
        self.goal_period_steps = goal_period_steps
        self.device = sampler.device if device is None else torch.device(device)
        require(self.device == sampler.device,
                f"Director device {self.device} differs from the sampler's device "
                f"{sampler.device}; build both on the same device")
        space = sampler.space
        init = (space.centre if initial_goal is None
                else torch.as_tensor(initial_goal, dtype=torch.float32))
        init = space.check(init.reshape(1, -1), "initial_goal", batch_shape=(1,))
        require(bool(space.contains(init).all()),
                f"initial_goal={init.flatten().tolist()} lies outside the goal space")
        self.initial_goal = init[0].to(self.device)
        e, g, s, k = num_envs, space.dim, sampler.state_dim, space.n_groups
        self._goals = self.initial_goal.expand(e, g).clone()
        self._win_states = torch.zeros((e, s), device=self.device)
        self._win_goals = self._goals.clone()
        self._win_open = torch.zeros(e, dtype=torch.bool, device=self.device)
        self._win_steps = torch.zeros(e, dtype=torch.long, device=self.device)
        self._win_reward = torch.zeros((e, k), device=self.device)
        # (G, k): column j averages the dimensions of group j (per-group goal statistics).
        self._group_mean = torch.zeros((g, k), device=self.device)
        for j, idx in enumerate(space.groups.values()):
            self._group_mean[idx, j] = 1.0 / len(idx)
        self._reset_stats()

    # ------------------------------------------------------------------ properties
    @property
    def space(self) -> GoalSpace:
        """The sampler's goal space."""
        return self.sampler.space

    @property
    def goals(self) -> Tensor:
        """Current goal of every env, ``(E, G)`` (a copy)."""
        return self._goals.clone()

    @property
    def window_steps(self) -> Tensor:
        """Control steps elapsed in each env's open window, ``(E,)`` (a copy)."""
        return self._win_steps.clone()

    # ------------------------------------------------------------------ checks
    def _check_env_ids(self, env_ids: Tensor | Sequence[int]) -> Tensor:
        ids = torch.as_tensor(env_ids, device=self.device)
        if ids.numel() == 0:
            return ids.long().reshape(0)
        if ids.dtype == torch.bool:
            require(ids.shape == (self.num_envs,),
                    f"env_ids as a mask must have shape ({self.num_envs},), got {tuple(ids.shape)}")
            return ids.nonzero().flatten()
        require(ids.ndim == 1 and not ids.is_floating_point(),
                f"env_ids must be a 1-D integer tensor or list, got {tuple(ids.shape)} {ids.dtype}")
        ids = ids.long()
        bad = ((ids < 0) | (ids >= self.num_envs)).nonzero().flatten()
        require(bad.numel() == 0,
                f"env_ids {ids[bad].tolist()[:20]} are outside [0, {self.num_envs - 1}]")
        require(ids.unique().numel() == ids.numel(), f"env_ids {ids.tolist()[:20]} repeat an id")
        return ids

    def _check_flags(self, flags: Tensor, what: str) -> Tensor:
        require(isinstance(flags, Tensor) and flags.shape == (self.num_envs,),
                f"{what} must be a ({self.num_envs},) tensor, got "
                f"{tuple(flags.shape) if isinstance(flags, Tensor) else type(flags).__name__}")
        if flags.dtype != torch.bool:
            require(bool(((flags == 0) | (flags == 1)).all()),
                    f"{what} must be bool (or 0/1), got values {flags.unique().tolist()[:5]}")
            flags = flags.bool()
        return flags.to(self.device)

    # ------------------------------------------------------------------ the task's calls
    def reset(self, env_ids: Tensor | Sequence[int], states: Tensor) -> Tensor:
        """Draw first goals for envs starting an episode and open their windows.

        A window still open for one of these envs (the task reset it without a crash or
        time-out) closes as censored.

        Args:
            env_ids: ``(n,)`` env indices (or an ``(E,)`` bool mask).
            states: ``(n, S)`` states after the reset.

        Returns:
            The new goals, ``(n, G)``.

        """
        ids = self._check_env_ids(env_ids)
        try:
            states = check_states(states, self.sampler.state_dim, "Director.reset(): states",
                                  rows=ids.numel()).to(self.device)
        except ValueError:
            bad = nonfinite_rows(states) if isinstance(states, Tensor) and states.ndim == 2 else []
            if bad:  # name the env ids, not the row numbers of the reset batch
                raise ValueError(f"Director.reset(): states contain NaN/inf for env ids "
                                 f"{ids[bad].tolist()[:50]} (a blown-up simulation?)") from None
            raise
        if ids.numel() == 0:
            return torch.zeros((0, self.space.dim), device=self.device)
        still_open = self._win_open[ids]
        if bool(still_open.any()):
            cut = ids[still_open]
            self._close(cut, crashed=torch.zeros(cut.numel(), dtype=torch.bool,
                                                 device=self.device),
                        censored=torch.ones(cut.numel(), dtype=torch.bool, device=self.device))
        previous = self.initial_goal.expand(ids.numel(), -1)
        return self._open(ids, states, previous, renewal=False)

    def step(self, states: Tensor, crashed: Tensor, timed_out: Tensor,
             goal_reward: Tensor, active: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """Advance every window by one control step.

        Args:
            states: ``(E, S)`` states after this step's physics (``s_t`` for new windows).
            crashed: ``(E,)`` bool, the env reached a crash state this step.
            timed_out: ``(E,)`` bool, the episode hit its time limit this step.
            goal_reward: ``(E, n_groups)`` goal-matching reward of this step, per group.
            active: ``(E,)`` bool, the envs that took this step (default: all). The others are
                left as they are, and their rows of the other arguments are not read: e.g.
                envs that a vector env resets on this step instead of stepping them
                (Gymnasium's next-step autoreset), whose window their crash or time-out
                already closed.

        Returns:
            ``(goals (E, G), changed (E,) bool)``: the goals after this step and where they
            changed. Crashed or timed-out envs keep their goal until :meth:`reset`.

        """
        s_dim, k = self.sampler.state_dim, self.space.n_groups
        crashed = self._check_flags(crashed, "crashed")
        timed_out = self._check_flags(timed_out, "timed_out")
        require(isinstance(goal_reward, Tensor) and goal_reward.shape == (self.num_envs, k),
                f"goal_reward must be a ({self.num_envs}, {k}) tensor (one column per group "
                f"{list(self.space.group_names)}), got "
                f"{tuple(goal_reward.shape) if isinstance(goal_reward, Tensor) else goal_reward!r}")
        goal_reward = goal_reward.to(self.device, torch.float32)
        if active is None:
            states = check_states(states, s_dim, "Director.step(): states",
                                  rows=self.num_envs).to(self.device)
            bad = nonfinite_rows(goal_reward)
        else:
            active = self._check_flags(active, "active")
            require(isinstance(states, Tensor) and states.shape == (self.num_envs, s_dim),
                    f"Director.step(): states must be a ({self.num_envs}, {s_dim}) tensor, got "
                    f"{tuple(states.shape) if isinstance(states, Tensor) else states!r}")
            states = states.to(self.device).float()
            ids = active.nonzero().flatten().tolist()
            bad = [ids[i] for i in nonfinite_rows(states[ids])]
            require(not bad, f"Director.step(): states contain NaN/inf for env ids {bad[:50]} "
                    "(a blown-up simulation?)")
            bad = [ids[i] for i in nonfinite_rows(goal_reward[ids])]
            goal_reward = torch.where(active.unsqueeze(1), goal_reward, 0.0)
            crashed, timed_out = crashed & active, timed_out & active
        require(not bad, f"goal_reward is NaN/inf for env ids {bad[:50]}")
        closed = ~self._win_open if active is None else ~self._win_open & active
        if bool(closed.any()):
            raise ValueError(
                f"envs {closed.nonzero().flatten().tolist()[:20]} have no open interaction window: "
                "call Director.reset(env_ids, states) after their crash/time-out (and once at "
                "start-up for all envs) before the next step()")

        if active is None:
            self._win_steps += 1
        else:
            self._win_steps += active.long()
        self._win_reward += goal_reward
        full = self._win_steps >= self.goal_period_steps
        if active is not None:
            full &= active
        ending = crashed | timed_out | full
        if bool(ending.any()):
            ids = ending.nonzero().flatten()
            c = crashed[ids]
            self._close(ids, crashed=c, censored=timed_out[ids] & ~c & ~full[ids])
        renew = full & ~crashed & ~timed_out
        if bool(renew.any()):
            ids = renew.nonzero().flatten()
            self._open(ids, states[ids], self._goals[ids], renewal=True)
        return self._goals.clone(), renew

    def _open(self, ids: Tensor, states: Tensor, previous: Tensor, *, renewal: bool) -> Tensor:
        new, scores = self.sampler.sample_with_scores(states, previous)
        unit = self.space.to_unit(new)
        st = self._stats
        st["size_sum"] += (unit.abs() @ self._group_mean).sum(dim=0)
        st["sized"] += ids.numel()
        if renewal:
            jump = (unit - self.space.to_unit(previous)).abs() @ self._group_mean
            st["jump_sum"] += jump.sum(dim=0)
            st["renewals"] += ids.numel()
        self._win_states[ids] = states
        self._win_goals[ids] = previous
        self._goals[ids] = new
        self._win_open[ids] = True
        self._win_steps[ids] = 0
        self._win_reward[ids] = 0.0
        st["goal_changes"] += ids.numel()
        if scores is not None:
            st["score_sum"] += float(scores.sum())
            st["score_count"] += scores.numel()
        return new.clone()

    def _close(self, ids: Tensor, crashed: Tensor, censored: Tensor) -> None:
        steps = self._win_steps[ids].clamp(min=1).unsqueeze(1)
        batch = Interactions(
            states=self._win_states[ids], goals=self._win_goals[ids],
            next_goals=self._goals[ids], crashed=crashed, censored=censored,
            goal_reward=self._win_reward[ids] / steps)
        self._win_open[ids] = False
        st = self._stats
        st["closed"] += ids.numel()
        st["crashed"] += int(crashed.sum())
        st["censored"] += int(censored.sum())
        st["reward_sum"] += batch.goal_reward.sum(dim=0)
        self.sampler.observe(batch)

    # ------------------------------------------------------------------ learning
    def _reset_stats(self) -> None:
        self._stats: dict[str, Any] = {
            "closed": 0, "crashed": 0, "censored": 0, "goal_changes": 0,
            "score_sum": 0.0, "score_count": 0, "sized": 0, "renewals": 0,
            "reward_sum": torch.zeros(self.space.n_groups, device=self.device),
            "size_sum": torch.zeros(self.space.n_groups, device=self.device),
            "jump_sum": torch.zeros(self.space.n_groups, device=self.device)}

    def update(self) -> dict[str, float]:
        """Once per PPO iteration: train the sampler and return statistics to log.

        Keys: ``director/closed``, ``director/crash_fraction`` (crashed among labelled closed
        windows), ``director/censored``, ``director/goal_changes``,
        ``director/mean_chosen_score`` (mean fear — or novelty for rnd — of the goals chosen
        since the last update, while the sampler is warm), ``director/goal_reward/<group>``,
        ``director/goal_size/<group>`` (mean ``|g|`` of the drawn goals over the group's
        dimensions, in the unit box ``[-1, 1]``: 0.5 for uniform goals),
        ``director/goal_jump/<group>`` (mean ``|g_{t+1} - g_t|`` likewise, over goal changes
        within an episode: 2/3 for uniform goals), and the sampler's own statistics as
        ``sampler/<key>``. The last two show whether a sampler prefers smaller or larger
        goals and changes than Uniform does.
        """
        st = self._stats
        labelled = st["closed"] - st["censored"]
        out = {
            "director/closed": float(st["closed"]),
            "director/crash_fraction": st["crashed"] / labelled if labelled else 0.0,
            "director/censored": float(st["censored"]),
            "director/goal_changes": float(st["goal_changes"]),
        }
        if st["score_count"]:
            out["director/mean_chosen_score"] = st["score_sum"] / st["score_count"]
        if st["closed"]:
            for name, value in zip(self.space.group_names,
                                   (st["reward_sum"] / st["closed"]).tolist(), strict=True):
                out[f"director/goal_reward/{name}"] = value
        names = self.space.group_names
        if st["sized"]:
            sizes = (st["size_sum"] / st["sized"]).tolist()
            out.update({f"director/goal_size/{n}": v for n, v in zip(names, sizes, strict=True)})
        if st["renewals"]:
            jumps = (st["jump_sum"] / st["renewals"]).tolist()
            out.update({f"director/goal_jump/{n}": v for n, v in zip(names, jumps, strict=True)})
        self._reset_stats()
        out.update({f"sampler/{k}": float(v) for k, v in self.sampler.update().items()})
        return out

    def statistic_names(self) -> tuple[str, ...]:
        """Every key :meth:`update` can return (for logs with a fixed set of columns)."""
        return ("director/closed", "director/crash_fraction", "director/censored",
                "director/goal_changes", "director/mean_chosen_score",
                *(f"director/goal_{stat}/{g}" for stat in ("reward", "size", "jump")
                  for g in self.space.group_names),
                *(f"sampler/{k}" for k in self.sampler.statistic_names()))

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """Goals, open windows, statistics and the sampler's state."""
        return {
            "num_envs": self.num_envs, "goal_period_steps": self.goal_period_steps,
            "initial_goal": self.initial_goal.clone(), "goals": self._goals.clone(),
            "win_states": self._win_states.clone(), "win_goals": self._win_goals.clone(),
            "win_open": self._win_open.clone(), "win_steps": self._win_steps.clone(),
            "win_reward": self._win_reward.clone(),
            "stats": {k: (v.clone() if isinstance(v, Tensor) else v)
                      for k, v in self._stats.items()},
            "sampler": self.sampler.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` output from a director of the same shape."""
        # checkpoints written before the goal period got one name call it resample_steps
        period = state.get("goal_period_steps", state.get("resample_steps"))
        require(state["num_envs"] == self.num_envs and period == self.goal_period_steps,
                f"state_dict is for num_envs={state['num_envs']}, goal_period_steps={period}; "
                f"this director has {self.num_envs}, {self.goal_period_steps}")
        self.sampler.check_state_dict(state["sampler"])  # refuse before anything changes
        require(tuple(state["goals"].shape) == tuple(self._goals.shape),
                f"state_dict has goals of shape {tuple(state['goals'].shape)}; this director's "
                f"are {tuple(self._goals.shape)}")
        for key in ("goals", "win_states", "win_goals", "win_open", "win_steps", "win_reward"):
            setattr(self, f"_{key}", state[key].to(self.device).clone())
        self.initial_goal = state["initial_goal"].to(self.device).clone()
        self._reset_stats()  # checkpoints from before the goal size/jump statistics lack them
        self._stats.update({k: (v.to(self.device).clone() if isinstance(v, Tensor) else v)
                            for k, v in state["stats"].items()})
        self.sampler.load_state_dict(state["sampler"])
