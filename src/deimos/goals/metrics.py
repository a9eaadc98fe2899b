"""Small ranking metrics used to judge learned samplers."""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["roc_auc"]


def roc_auc(scores: Tensor, labels: Tensor) -> float:
    """Area under the ROC curve: P(score of a positive > score of a negative), ties count 1/2.

    Computed exactly from average ranks (the Mann-Whitney U statistic).

    Args:
        scores: ``(B,)`` real scores.
        labels: ``(B,)`` bool or {0, 1} labels.

    Raises:
        ValueError: If shapes differ, scores are not finite, labels are not 0/1, or one class
            is absent.

    """
    scores = scores.detach().flatten().double().cpu()
    raw_labels = labels.detach().flatten().cpu()
    if scores.shape != raw_labels.shape:
        raise ValueError(f"roc_auc: scores {tuple(scores.shape)} and labels "
                         f"{tuple(raw_labels.shape)} differ in shape")
    if not bool(torch.isfinite(scores).all()):
        raise ValueError("roc_auc: scores contain NaN/inf")
    if raw_labels.dtype != torch.bool and not bool(((raw_labels == 0) | (raw_labels == 1)).all()):
        raise ValueError(f"roc_auc: labels must be bool or 0/1, got values "
                         f"{raw_labels.unique().tolist()[:5]}")
    labels = raw_labels.bool()
    n_pos = int(labels.sum())
    n_neg = labels.numel() - n_pos
    if n_pos == 0 or n_neg == 0:
        raise ValueError(f"roc_auc needs both classes; got {n_pos} positives, {n_neg} negatives")
    order = torch.argsort(scores)
    sorted_scores = scores[order]
    _, inverse, counts = torch.unique_consecutive(sorted_scores, return_inverse=True,
                                                  return_counts=True)
    ends = torch.cumsum(counts, 0).double()
    avg_rank_of_group = ends - (counts.double() - 1) / 2  # 1-based average rank of each tie group
    ranks = torch.empty_like(scores)
    ranks[order] = avg_rank_of_group[inverse]
    u = ranks[labels].sum() - n_pos * (n_pos + 1) / 2
    return float(u / (n_pos * n_neg))
