"""See what a director hands to its sampler: a record of every observed interaction batch.

For tests and debugging of a task integration: after ``seen = record_observed(sampler)``, each
batch the director passes to ``sampler.observe`` is appended to ``seen`` (as a detached copy)
before the sampler sees it, so labels and windows can be checked against what the task did.
"""

from __future__ import annotations

from deimos.goals.interactions import Interactions
from deimos.goals.samplers.base import GoalSampler

__all__ = ["record_observed"]


def record_observed(sampler: GoalSampler) -> list[Interactions]:
    """Start recording ``sampler``'s observed batches; return the list they are appended to."""
    seen: list[Interactions] = []
    observe = sampler.observe

    def recording_observe(batch: Interactions) -> None:
        seen.append(batch.detach_clone())
        observe(batch)

    sampler.observe = recording_observe  # type: ignore[method-assign]
    return seen
