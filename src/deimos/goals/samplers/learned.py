"""Shared machinery of samplers that learn a score over interactions (fear network, RND)."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

from deimos.goals.interactions import Interactions
from deimos.goals.nets import InteractionFIFO, RunningMeanStd
from deimos.goals.samplers.base import GoalSampler, is_int, is_real, require
from deimos.goals.space import GoalSpace

__all__ = ["LearnedSampler"]

_SCORE_ROWS_PER_CHUNK = 65536
"""At most this many (env, candidate) rows go through the network at once, bounding memory."""


class LearnedSampler(GoalSampler):
    """A sampler that scores ``num_candidates`` uniform candidates with a learned network.

    Data flow: :meth:`observe` queues closed interactions; :meth:`update` (once per PPO
    iteration) moves the labelled ones (not censored) into a bounded FIFO, folds their states
    into a running normaliser, and trains for ``epochs`` passes of minibatches over the FIFO.
    Inputs are ``[normalised s_t, g_t, g_{t+1}]`` with goals mapped to ``[-1, 1]^G``.

    Until the sampler is *warm* it samples uniformly. It becomes warm at the first update whose
    FIFO passes :meth:`_ready` (at least ``min_samples`` labelled interactions, plus whatever
    the subclass requires) and stays warm afterwards; an update whose FIFO is not ready skips
    training and reports ``trained = 0``. With ``warmup_updates``, it also keeps sampling
    uniformly for its first ``warmup_updates`` updates although its network trains, so that a
    policy's first iterations see uniform goals (the ``warm`` statistic stays 0 until then).

    Args:
        space: The goal space.
        state_dim: Size ``S`` of ``s_t``.
        device: Torch device.
        seed: Seed of the sampler's generator and of the network initialisation.
        num_candidates: Uniform candidates ``N`` scored per goal change (``>= 1``).
        hidden_dims: Hidden layer widths of the network(s).
        learning_rate: Adam learning rate.
        epochs: Passes over the FIFO per update. Each interaction stays in the FIFO for about
            ``buffer_size / (new interactions per update)`` updates (≈ 17 for a 1024-env run at
            T = 10 s), so it is trained on ``epochs`` times that many times in all.
        minibatch_size: Rows per gradient step.
        buffer_size: Capacity of the FIFO of recent labelled interactions.
        min_samples: Fewest labelled interactions in the FIFO before the first training.
        warmup_updates: Updates (PPO iterations) with uniform goals before the network's
            choices begin, whether or not it is warm earlier (``>= 0``; 0: as soon as warm).

    """

    learned = True

    def __init__(
        self,
        space: GoalSpace,
        state_dim: int,
        *,
        device: torch.device | str = "cpu",
        seed: int = 0,
        num_candidates: int = 128,
        hidden_dims: Sequence[int] = (64, 64),
        learning_rate: float = 1e-2,
        epochs: int = 2,
        minibatch_size: int = 1024,
        buffer_size: int = 2048,
        min_samples: int = 128,
        warmup_updates: int = 0,
    ) -> None:
        super().__init__(space, state_dim, device=device, seed=seed)
        for key, value in (("num_candidates", num_candidates), ("epochs", epochs),
                           ("minibatch_size", minibatch_size), ("buffer_size", buffer_size),
                           ("min_samples", min_samples)):
            require(is_int(value) and value >= 1,
                    f"{key}={value!r} must be an int >= 1")
        require(is_int(warmup_updates) and warmup_updates >= 0,
                f"warmup_updates={warmup_updates!r} must be an int >= 0")
        require(min_samples <= buffer_size,
                f"min_samples={min_samples} cannot exceed buffer_size={buffer_size}")
        require(is_real(learning_rate) and learning_rate > 0,
                f"learning_rate={learning_rate!r} must be a finite number > 0")
        require(not isinstance(hidden_dims, str | bytes) and isinstance(hidden_dims, Sequence)
                and len(hidden_dims) > 0 and all(is_int(h) and h >= 1 for h in hidden_dims),
                f"hidden_dims={hidden_dims!r} must be a sequence of ints >= 1, e.g. (64, 64)")
        self.num_candidates = num_candidates
        self.hidden_dims = tuple(int(h) for h in hidden_dims)
        self.epochs = epochs
        self.minibatch_size = minibatch_size
        self.min_samples = min_samples
        self.warmup_updates = warmup_updates
        self.updates = 0
        """Updates done so far (what ``warmup_updates`` counts)."""
        self.normalizer = RunningMeanStd(state_dim).to(self.device)
        self.buffer = InteractionFIFO(buffer_size, state_dim, space.dim, self.device)
        self._pending: list[Interactions] = []
        self.warm = False
        self._reset_choice_counts()
        init_gen = torch.Generator().manual_seed(self.seed)
        self._build(init_gen)
        for net in self._networks().values():
            net.to(self.device)
        # Fused Adam: one kernel per step instead of a loop over parameters (these updates are
        # a handful of small steps, where per-op overhead dominates on a CPU).
        self.optimizer = torch.optim.Adam(self._trainable_parameters(), lr=learning_rate,
                                          fused=True)

    # ------------------------------------------------------------------ subclass hooks
    @abstractmethod
    def _build(self, generator: torch.Generator) -> None:
        """Create the networks as attributes, initialised from ``generator``."""

    @abstractmethod
    def _networks(self) -> dict[str, nn.Module]:
        """Name -> network, for device moves and the state dict."""

    @abstractmethod
    def _trainable_parameters(self) -> list[nn.Parameter]:
        """Parameters the optimiser updates."""

    @abstractmethod
    def _score_inputs(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        """Scores ``(B, N)`` from normalised inputs (states normalised, goals in ``[-1, 1]``)."""

    @abstractmethod
    def _loss(self, x: Tensor, labels: Tensor) -> Tensor:
        """Training loss on a minibatch of concatenated normalised inputs ``(M, S + 2G)``."""

    @abstractmethod
    def _choose(self, scores: Tensor) -> Tensor:
        """Index ``(B,)`` of the chosen candidate per row of ``scores (B, N)``."""

    def _ready(self) -> bool:
        """Whether the FIFO holds enough data to train."""
        return len(self.buffer) >= self.min_samples

    def _diagnostics(self, x: Tensor, labels: Tensor) -> dict[str, float]:
        """Extra statistics over the whole FIFO after training."""
        return {}

    def _heldout_diagnostics(self, x: Tensor, labels: Tensor) -> dict[str, float]:
        """Statistics on the interactions closed since the last update, before training on them.

        Unlike :meth:`_diagnostics`, these judge the network on data it has not been fitted to.
        """
        return {}

    def _choice_statistics(self) -> dict[str, float]:
        """Statistics of the choices made since the last update (``mean_candidate_score``)."""
        c = self._choices
        return {"mean_candidate_score": c["score_sum"] / c["candidates"]} if c["candidates"] \
            else {}

    def _reset_choice_counts(self) -> None:
        self._choices: dict[str, float] = {"changes": 0, "candidates": 0, "score_sum": 0.0,
                                           "passed": 0, "fell_back": 0}

    def statistic_names(self) -> tuple[str, ...]:
        """The base statistics plus the FIFO's, the training loss and the choice statistics."""
        return (*super().statistic_names(), "new_labelled", "buffer", "buffer_crash_fraction",
                "trained", "loss", "mean_candidate_score")

    # ------------------------------------------------------------------ scoring
    def _normalise(self, states: Tensor) -> Tensor:
        return self.normalizer(states)

    @torch.no_grad()
    def _score_normalised(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        s = self._normalise(states)
        g = self.space.to_unit(goals)
        c = self.space.to_unit(candidates)
        rows = max(1, _SCORE_ROWS_PER_CHUNK // max(1, c.shape[1]))
        if s.shape[0] <= rows:
            return self._score_inputs(s, g, c)
        return torch.cat([self._score_inputs(s[i:i + rows], g[i:i + rows], c[i:i + rows])
                          for i in range(0, s.shape[0], rows)])

    def scores(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        """Score candidate next goals: ``(B, S), (B, G), (B, N, G) -> (B, N)``."""
        states, goals = self._check_inputs(states, goals)
        b = states.shape[0]
        if not isinstance(candidates, Tensor) or candidates.ndim != 3:
            raise ValueError(
                f"candidates must be a (B, N, G) tensor, got "
                f"{tuple(candidates.shape) if isinstance(candidates, Tensor) else candidates!r}")
        candidates = self.space.check(candidates, "candidates",
                                      batch_shape=(b, candidates.shape[1]))
        return self._score_normalised(states, goals, candidates.to(self.device))

    @property
    def choosing(self) -> bool:
        """Whether goals come from the network's scores: warm and past ``warmup_updates``."""
        return self.warm and self.updates >= self.warmup_updates

    def _sample(self, states: Tensor, goals: Tensor) -> tuple[Tensor, Tensor | None]:
        b = states.shape[0]
        if not self.choosing:
            return self.space.sample_uniform(b, generator=self.generator, device=self.device), None
        candidates = self.space.sample_uniform((b, self.num_candidates),
                                               generator=self.generator, device=self.device)
        scores = self._score_normalised(states, goals, candidates)
        self._choices["changes"] += b
        self._choices["candidates"] += scores.numel()
        self._choices["score_sum"] += float(scores.sum())
        idx = self._choose(scores)
        rows = torch.arange(b, device=self.device)
        return candidates[rows, idx], scores[rows, idx]

    # ------------------------------------------------------------------ learning
    def _observe(self, batch: Interactions) -> None:
        self._pending.append(batch)

    def _inputs(self, states: Tensor, goals: Tensor, next_goals: Tensor) -> Tensor:
        return torch.cat([self._normalise(states), self.space.to_unit(goals),
                          self.space.to_unit(next_goals)], dim=1)

    def _update(self) -> dict[str, float]:
        new = (Interactions.cat(self._pending) if self._pending else
               Interactions.empty(self.state_dim, self.space.dim, self.space.n_groups,
                                  self.device))
        self._pending = []
        labelled = new.select(new.labelled)
        stats = self._choice_statistics()
        self._reset_choice_counts()
        if self.warm and len(labelled):
            with torch.no_grad():
                stats.update(self._heldout_diagnostics(
                    self._inputs(labelled.states, labelled.goals, labelled.next_goals),
                    labelled.labels))
        self.normalizer.update(labelled.states)
        self.buffer.add(labelled.states, labelled.goals, labelled.next_goals, labelled.labels)
        stats.update({"new_labelled": float(len(labelled)), "buffer": float(len(self.buffer)),
                      "buffer_crash_fraction": float(self.buffer.labels.mean())
                      if len(self.buffer) else 0.0, "trained": 0.0})
        if self._ready():
            with torch.no_grad():
                x = self._inputs(self.buffer.states, self.buffer.goals, self.buffer.next_goals)
            y = self.buffer.labels
            stats["loss"] = self._train(x, y)
            stats["trained"] = 1.0
            self.warm = True
            with torch.no_grad():
                stats.update(self._diagnostics(x, y))
        self.updates += 1
        stats["warm"] = float(self.choosing)
        return stats

    def _train(self, x: Tensor, y: Tensor) -> float:
        n = x.shape[0]
        total, steps = torch.zeros((), device=self.device), 0
        for _ in range(self.epochs):
            perm = torch.randperm(n, generator=self.generator, device=self.device)
            for i in range(0, n, self.minibatch_size):
                idx = perm[i:i + self.minibatch_size]
                loss = self._loss(x[idx], y[idx])
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                total += loss.detach()
                steps += 1
        return float(total) / max(steps, 1)

    # ------------------------------------------------------------------ persistence
    def _extra_state(self) -> dict[str, Any]:
        pending = Interactions.cat(self._pending).as_dict() if self._pending else None
        return {
            "networks": {k: v.state_dict() for k, v in self._networks().items()},
            "optimizer": self.optimizer.state_dict(),
            "normalizer": self.normalizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            "pending": pending,
            "warm": self.warm,
            "updates": self.updates,
            "choices": dict(self._choices),
        }

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        for key, net in self._networks().items():
            net.load_state_dict(state["networks"][key])
        self.optimizer.load_state_dict(state["optimizer"])
        self.normalizer.load_state_dict(state["normalizer"])
        self.buffer.load_state_dict(state["buffer"])
        pending = state["pending"]
        self._pending = [] if pending is None else [Interactions(**pending).to(self.device)]
        self.warm = bool(state["warm"])
        self.updates = int(state.get("updates", 0))  # checkpoints from before warmup_updates
        if "choices" in state:  # checkpoints from before the choice statistics lack them
            self._choices = dict(state["choices"])
