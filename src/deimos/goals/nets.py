"""Networks and data structures shared by the learned samplers (fear network, RND)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

__all__ = ["InteractionFIFO", "InteractionMLP", "RunningMeanStd"]


class RunningMeanStd(nn.Module):
    """Running mean and variance of a feature vector (parallel Welford / Chan et al. update).

    Used to normalise states ``s_t`` before they enter the learned samplers' networks. The
    statistics live in buffers, so they are part of ``state_dict()``.
    """

    def __init__(self, dim: int, eps: float = 1e-4, clip: float = 5.0) -> None:
        super().__init__()
        self.eps = eps
        self.clip = clip
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        # 1 / sqrt(var + eps), derived from var: not saved, refreshed on update and on load.
        self.register_buffer("inv_std", torch.rsqrt(self.var + eps), persistent=False)
        self.register_load_state_dict_post_hook(lambda module, _keys: module._refresh())

    @torch.no_grad()
    def update(self, x: Tensor) -> None:
        """Fold a batch ``(B, dim)`` into the statistics."""
        if x.shape[0] == 0:
            return
        b = float(x.shape[0])
        batch_mean = x.mean(dim=0)
        batch_var = x.var(dim=0, unbiased=False)
        n = float(self.count)
        total = n + b
        delta = batch_mean - self.mean
        self.mean += delta * (b / total)
        self.var.copy_((self.var * n + batch_var * b + delta.square() * (n * b / total)) / total)
        self.count.fill_(total)
        self._refresh()

    @torch.no_grad()
    def _refresh(self) -> None:
        self.inv_std.copy_(torch.rsqrt(self.var + self.eps))

    def forward(self, x: Tensor) -> Tensor:
        """Normalise and clip ``x`` to ``±clip`` standard deviations."""
        return ((x - self.mean) * self.inv_std).clamp_(-self.clip, self.clip)


class InteractionMLP(nn.Module):
    """An MLP over an interaction vector ``[s_t, g_t, g_{t+1}]`` with a split first layer.

    :meth:`forward` takes the concatenated vector (training). :meth:`forward_candidates` scores
    ``N`` candidate next goals per state in one pass: the first layer's state-and-current-goal
    part is computed once per row and broadcast over the candidates, so the cost of a candidate is
    one ``G x H`` product instead of ``(S + 2G) x H``.

    Args:
        state_dim: ``S``.
        goal_dim: ``G``.
        hidden_dims: Hidden layer widths (at least one).
        out_dim: Output width (1 for a logit).
        generator: Generator for the weight initialisation (reproducible networks).

    """

    def __init__(self, state_dim: int, goal_dim: int, hidden_dims: Sequence[int], out_dim: int,
                 generator: torch.Generator | None = None) -> None:
        super().__init__()
        dims = [int(h) for h in hidden_dims]
        if not dims or any(h < 1 for h in dims):
            raise ValueError(
                f"hidden_dims={tuple(hidden_dims)!r} must be one or more positive ints")
        self.state_dim, self.goal_dim = state_dim, goal_dim
        self.first = nn.Linear(state_dim + 2 * goal_dim, dims[0])
        layers: list[nn.Module] = [nn.LeakyReLU(0.01)]
        for a, b in itertools.pairwise(dims):
            layers += [nn.Linear(a, b), nn.LeakyReLU(0.01)]
        layers.append(nn.Linear(dims[-1], out_dim))
        self.rest = nn.Sequential(*layers)
        self._init(generator)

    @torch.no_grad()
    def _init(self, generator: torch.Generator | None) -> None:
        # PyTorch's default Linear init (Kaiming-uniform a=sqrt(5) == U(±1/sqrt(fan_in))), drawn
        # from an explicit generator so that a seed fixes the network.
        for m in self.modules():
            if isinstance(m, nn.Linear):
                bound = 1.0 / m.in_features ** 0.5
                for p in (m.weight, m.bias):
                    p.copy_(torch.rand(p.shape, generator=generator, device=p.device)
                            * 2 * bound - bound)

    def forward(self, x: Tensor) -> Tensor:
        """``(B, S + 2G) -> (B, out_dim)``."""
        return self.rest(self.first(x))

    def forward_candidates(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        """``states (B, S)``, ``goals (B, G)``, ``candidates (B, N, G) -> (B, N, out_dim)``."""
        s, g = self.state_dim, self.goal_dim
        w = self.first.weight
        base = torch.addmm(self.first.bias, torch.cat([states, goals], dim=1), w[:, : s + g].T)
        h = base.unsqueeze(1) + candidates @ w[:, s + g:].T
        return self.rest(h)


class InteractionFIFO:
    """A bounded first-in-first-out store of labelled interaction vectors.

    Holds the normalisation-free inputs ``(states, goals, next_goals)`` and a float label; the
    oldest rows are dropped once ``capacity`` is reached. The learned samplers train on its
    contents: the interactions closed since the last update plus the most recent older ones.
    """

    def __init__(self, capacity: int, state_dim: int, goal_dim: int,
                 device: torch.device | str = "cpu") -> None:
        self.capacity = int(capacity)
        self.states = torch.zeros((0, state_dim), device=device)
        self.goals = torch.zeros((0, goal_dim), device=device)
        self.next_goals = torch.zeros((0, goal_dim), device=device)
        self.labels = torch.zeros(0, device=device)

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def add(self, states: Tensor, goals: Tensor, next_goals: Tensor, labels: Tensor) -> None:
        """Append rows, then keep only the newest ``capacity``."""
        keep = -self.capacity
        self.states = torch.cat([self.states, states])[keep:]
        self.goals = torch.cat([self.goals, goals])[keep:]
        self.next_goals = torch.cat([self.next_goals, next_goals])[keep:]
        self.labels = torch.cat([self.labels, labels.float()])[keep:]

    def state_dict(self) -> dict[str, Any]:
        """Contents in chronological order."""
        return {"states": self.states.clone(), "goals": self.goals.clone(),
                "next_goals": self.next_goals.clone(), "labels": self.labels.clone()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore contents written by :meth:`state_dict`."""
        device = self.labels.device
        for key in ("states", "goals", "next_goals", "labels"):
            setattr(self, key, state[key].to(device).clone())
