"""The ``rnd`` baseline: Random Network Distillation over interaction space."""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from deimos.goals.nets import InteractionMLP
from deimos.goals.samplers.base import is_int, require
from deimos.goals.samplers.learned import LearnedSampler
from deimos.goals.space import GoalSpace

__all__ = ["RNDSampler"]


class RNDSampler(LearnedSampler):
    """Picks the most *surprising* candidate: RND (Burda et al., 2018) on ``[s_t, g_t, g_{t+1}]``.

    A fixed, randomly initialised target MLP embeds interaction vectors; a predictor MLP is
    trained with MSE to reproduce the embedding on the same FIFO of labelled interactions the
    fear network uses. The novelty of a candidate is the predictor's squared error, averaged over
    the embedding; the sampler takes the argmax, as the paper inverts RND like the fear network.
    Uniform until the FIFO holds ``min_samples`` interactions.

    Args:
        embedding_dim: Output width of target and predictor.
        **kwargs: See :class:`~deimos.goals.samplers.learned.LearnedSampler`.

    """

    name = "rnd"

    def __init__(self, space: GoalSpace, state_dim: int, *, embedding_dim: int = 32,
                 **kwargs: Any) -> None:
        require(is_int(embedding_dim) and embedding_dim >= 1,
                f"embedding_dim={embedding_dim!r} must be an int >= 1")
        self.embedding_dim = embedding_dim
        super().__init__(space, state_dim, **kwargs)

    def _build(self, generator: torch.Generator) -> None:
        args = (self.state_dim, self.space.dim, self.hidden_dims, self.embedding_dim, generator)
        self.target = InteractionMLP(*args)
        self.predictor = InteractionMLP(*args)
        self.target.requires_grad_(False)

    def _networks(self) -> dict[str, nn.Module]:
        return {"target": self.target, "predictor": self.predictor}

    def _trainable_parameters(self) -> list[nn.Parameter]:
        return list(self.predictor.parameters())

    def _score_inputs(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        err = (self.predictor.forward_candidates(states, goals, candidates)
               - self.target.forward_candidates(states, goals, candidates))
        return err.square().mean(dim=-1)

    def _loss(self, x: Tensor, labels: Tensor) -> Tensor:
        with torch.no_grad():
            target = self.target(x)
        return F.mse_loss(self.predictor(x), target)

    def _choose(self, scores: Tensor) -> Tensor:
        return scores.argmax(dim=1)

    def _diagnostics(self, x: Tensor, labels: Tensor) -> dict[str, float]:
        err = (self.predictor(x) - self.target(x)).square().mean(dim=-1)
        return {"buffer_novelty": float(err.mean())}

    def statistic_names(self) -> tuple[str, ...]:
        """The learned-sampler statistics plus ``buffer_novelty``."""
        return (*super().statistic_names(), "buffer_novelty")
