"""DEIMOS: goals chosen by a fear network F(s_t, g_t, g_{t+1}) -> [0, 1] learned online."""

from __future__ import annotations

from typing import Any, Literal

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from deimos.goals.metrics import roc_auc
from deimos.goals.nets import InteractionMLP
from deimos.goals.samplers.base import is_real, require
from deimos.goals.samplers.learned import LearnedSampler
from deimos.goals.space import GoalSpace

__all__ = [
    "DeimosCanonicalSampler",
    "DeimosMinMaxThresholdSampler",
    "DeimosMinThresholdSampler",
    "DeimosSampler",
    "FearSampler",
]


class FearSampler(LearnedSampler):
    """Base of the DEIMOS variants: a fear network trained with binary cross-entropy.

    The label of an interaction is 1 when the policy crashed within ``T`` steps of the goal
    change, 0 when it survived them; censored interactions (cut by a time-out) are not training
    data. The fear is ``sigmoid(logit)``; it is not calibrated, only its ranking of candidates is
    used. The sampler is uniform until the FIFO holds ``min_samples`` labelled interactions with
    at least one crash and one survival (the default ``min_samples = 128`` is about one PPO
    iteration of a 1024-env run at T = 10 s, where ≈ 120 interactions close per iteration).

    Args:
        pos_weight: Weight of the crash class in the BCE loss (crashes can be rare): a float
            ``> 0``, or ``"balanced"`` for ``#survivals / #crashes`` of the current FIFO.
        **kwargs: See :class:`~deimos.goals.samplers.learned.LearnedSampler`.

    """

    def __init__(self, space: GoalSpace, state_dim: int, *,
                 pos_weight: float | Literal["balanced"] = 1.0, **kwargs: Any) -> None:
        require(pos_weight == "balanced" or (is_real(pos_weight) and pos_weight > 0),
                f"pos_weight={pos_weight!r} must be a float > 0 or 'balanced'")
        self.pos_weight = pos_weight
        super().__init__(space, state_dim, **kwargs)

    def _build(self, generator: torch.Generator) -> None:
        self.fear_net = InteractionMLP(self.state_dim, self.space.dim, self.hidden_dims, 1,
                                       generator)

    def _networks(self) -> dict[str, nn.Module]:
        return {"fear": self.fear_net}

    def _trainable_parameters(self) -> list[nn.Parameter]:
        return list(self.fear_net.parameters())

    def _ready(self) -> bool:
        n_crash = int(self.buffer.labels.sum())
        return super()._ready() and 0 < n_crash < len(self.buffer)

    def _score_inputs(self, states: Tensor, goals: Tensor, candidates: Tensor) -> Tensor:
        return torch.sigmoid(self.fear_net.forward_candidates(states, goals, candidates)[..., 0])

    def _current_pos_weight(self) -> Tensor:
        if self.pos_weight == "balanced":
            n_pos = self.buffer.labels.sum().clamp(min=1.0)
            return (len(self.buffer) - n_pos) / n_pos
        return torch.tensor(float(self.pos_weight), device=self.device)

    def _loss(self, x: Tensor, labels: Tensor) -> Tensor:
        logits = self.fear_net(x)[:, 0]
        return F.binary_cross_entropy_with_logits(logits, labels,
                                                  pos_weight=self._current_pos_weight())

    def _diagnostics(self, x: Tensor, labels: Tensor) -> dict[str, float]:
        fear = torch.sigmoid(self.fear_net(x)[:, 0])
        return {"buffer_auc": roc_auc(fear, labels), "mean_fear": float(fear.mean())}

    def _heldout_diagnostics(self, x: Tensor, labels: Tensor) -> dict[str, float]:
        """``heldout_auc``: how the network ranks the new interactions before it sees them."""
        n_crash = int(labels.sum())
        if not 0 < n_crash < labels.numel():
            return {}
        return {"heldout_auc": roc_auc(torch.sigmoid(self.fear_net(x)[:, 0]), labels)}

    def statistic_names(self) -> tuple[str, ...]:
        """The learned-sampler statistics plus the fear's buffer and held-out diagnostics."""
        return (*super().statistic_names(), "buffer_auc", "mean_fear", "heldout_auc")


class DeimosCanonicalSampler(FearSampler):
    """``deimos-canonical``: the most feared candidate (argmax), purely adversarial."""

    name = "deimos-canonical"

    def _choose(self, scores: Tensor) -> Tensor:
        return scores.argmax(dim=1)


class DeimosSampler(FearSampler):
    """``deimos`` (DEIMOS-threshold): a uniformly random candidate with fear ``>= threshold``.

    If no candidate of an env passes, ``fallback`` decides: ``"uniform"`` (default) picks a
    uniformly random candidate, so a policy the network no longer fears for sees uniform goals;
    ``"argmax"`` picks the most feared one.

    Args:
        threshold: Fear threshold in ``[0, 1]``.
        fallback: ``"uniform"`` or ``"argmax"``, used where no candidate passes.
        **kwargs: See :class:`FearSampler`.

    """

    name = "deimos"

    def __init__(self, space: GoalSpace, state_dim: int, *, threshold: float = 0.5,
                 fallback: Literal["uniform", "argmax"] = "uniform", **kwargs: Any) -> None:
        require(is_real(threshold) and 0.0 <= threshold <= 1.0,
                f"threshold={threshold!r} must be in [0, 1]")
        require(fallback in ("uniform", "argmax"),
                f"fallback={fallback!r} must be 'uniform' or 'argmax'")
        self.threshold = float(threshold)
        self.fallback = fallback
        super().__init__(space, state_dim, **kwargs)

    def _thresholded(self, scores: Tensor) -> Tensor:
        """The values compared with the threshold."""
        return scores

    def _choose(self, scores: Tensor) -> Tensor:
        passed = self._thresholded(scores) >= self.threshold
        any_passed = passed.any(dim=1)
        self._choices["passed"] += int(passed.sum())
        self._choices["fell_back"] += int((~any_passed).sum())
        # Random keys in [0, 1) lifted by 1 where the candidate passes: the argmax is a uniformly
        # random passing candidate, or a uniformly random one where none passes.
        keys = torch.rand(scores.shape, generator=self.generator, device=scores.device)
        idx = (keys + passed.float()).argmax(dim=1)
        if self.fallback == "argmax":
            idx = torch.where(any_passed, idx, scores.argmax(dim=1))
        return idx

    def _choice_statistics(self) -> dict[str, float]:
        """The base statistics, ``pass_fraction`` and ``fallback_fraction``.

        ``pass_fraction``: candidates at or above the threshold; ``fallback_fraction``: goal
        changes where none passed, so that ``fallback`` chose.
        """
        stats = super()._choice_statistics()
        c = self._choices
        if c["candidates"]:
            stats["pass_fraction"] = c["passed"] / c["candidates"]
            stats["fallback_fraction"] = c["fell_back"] / c["changes"]
        return stats

    def statistic_names(self) -> tuple[str, ...]:
        """The fear statistics plus ``pass_fraction`` and ``fallback_fraction``."""
        return (*super().statistic_names(), "pass_fraction", "fallback_fraction")


class DeimosMinThresholdSampler(DeimosSampler):
    """``deimos-min-threshold``: the threshold rule on fear minus the per-env minimum.

    Each env's candidate fears are shifted by their minimum before the threshold rule of
    :class:`DeimosSampler` (the paper's answer to the fear network not being calibrated).
    """

    name = "deimos-min-threshold"

    def _thresholded(self, scores: Tensor) -> Tensor:
        return scores - scores.min(dim=1, keepdim=True).values


class DeimosMinMaxThresholdSampler(DeimosSampler):
    """``deimos-minmax-threshold``: the threshold rule on fear rescaled over each decision.

    Each env's candidate fears are mapped to ``[0, 1]`` by their minimum and maximum before the
    threshold rule, so ``threshold`` is a position within that state's range of fears. Not a
    method of the paper: where the fear mostly tells states apart and hardly the goals at one
    state, a fixed threshold passes all or none of a decision's candidates and DEIMOS chooses
    like Uniform; this rule acts on every decision whose candidates differ at all. A decision
    whose fears are all equal has nothing to rank, so only a threshold of 0 passes them.
    """

    name = "deimos-minmax-threshold"

    def _thresholded(self, scores: Tensor) -> Tensor:
        low = scores.min(dim=1, keepdim=True).values
        span = scores.max(dim=1, keepdim=True).values - low
        return torch.where(span > 0, (scores - low) / span.clamp_min(1e-12),
                           torch.zeros_like(scores))
