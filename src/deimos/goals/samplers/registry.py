"""Sampler names -> classes, and the factory that builds them from keyword hyper-parameters."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import torch

from deimos.goals.samplers.base import GoalSampler
from deimos.goals.samplers.curriculum import CurriculumSampler
from deimos.goals.samplers.fear import (
    DeimosCanonicalSampler,
    DeimosMinMaxThresholdSampler,
    DeimosMinThresholdSampler,
    DeimosSampler,
    FearSampler,
)
from deimos.goals.samplers.rnd import RNDSampler
from deimos.goals.samplers.uniform import UniformSampler
from deimos.goals.space import GoalSpace

__all__ = ["FEAR_SAMPLERS", "SAMPLERS", "THRESHOLD_SAMPLERS", "hyperparameters", "make_sampler",
           "samplers_of"]

_CLASSES: tuple[type[GoalSampler], ...] = (
    UniformSampler,
    CurriculumSampler,
    RNDSampler,
    DeimosSampler,
    DeimosCanonicalSampler,
    DeimosMinThresholdSampler,
    DeimosMinMaxThresholdSampler,
)

SAMPLERS: Mapping[str, type[GoalSampler]] = MappingProxyType({c.name: c for c in _CLASSES})
"""Registered sampler names -> classes: ``uniform``, ``cl``, ``rnd``, ``deimos``,
``deimos-canonical``, ``deimos-min-threshold`` (the paper's six) and
``deimos-minmax-threshold`` (an extra variant)."""



def samplers_of(kind: type[GoalSampler]) -> tuple[str, ...]:
    """The registered sampler names whose class is ``kind`` or derives from it, in order."""
    return tuple(name for name, cls in SAMPLERS.items() if issubclass(cls, kind))


FEAR_SAMPLERS = samplers_of(FearSampler)
"""The samplers that learn a fear network (the DEIMOS variants)."""
THRESHOLD_SAMPLERS = samplers_of(DeimosSampler)
"""The fear samplers that choose by a threshold rule (``_thresholded``, then ``>= threshold``)."""

_COMMON = ("self", "space", "state_dim", "device", "seed")


def _lookup(name: str) -> type[GoalSampler]:
    try:
        return SAMPLERS[name]
    except (KeyError, TypeError):
        known = ", ".join(SAMPLERS)
        raise ValueError(f"unknown sampler {name!r}; known samplers: {known}") from None


def hyperparameters(name: str) -> dict[str, inspect.Parameter]:
    """The tunable keyword arguments of sampler ``name`` (name -> parameter with its default).

    A subclass that forwards ``**kwargs`` to its base inherits the base's keyword arguments.
    """
    out: dict[str, inspect.Parameter] = {}
    for cls in _lookup(name).__mro__:
        if "__init__" not in vars(cls):
            continue
        params = inspect.signature(vars(cls)["__init__"]).parameters
        for key, p in params.items():
            if key not in _COMMON and p.kind is p.KEYWORD_ONLY:
                out.setdefault(key, p)
        if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
            break
    return out


def make_sampler(name: str, space: GoalSpace, state_dim: int, *,
                 device: torch.device | str = "cpu", seed: int = 0,
                 **hyperparams: Any) -> GoalSampler:
    """Build the sampler registered as ``name``.

    Args:
        name: One of :data:`SAMPLERS`.
        space: The goal space.
        state_dim: Size ``S`` of the state ``s_t`` the director hands over.
        device: Torch device.
        seed: Seed of the sampler's randomness.
        **hyperparams: The sampler's own keyword arguments (see :func:`hyperparameters`).

    Raises:
        ValueError: For an unknown name, an unknown hyper-parameter or an invalid value.

    """
    cls = _lookup(name)
    known = hyperparameters(name)
    unknown = sorted(set(hyperparams) - set(known))
    if unknown:
        raise ValueError(f"sampler {name!r} has no hyper-parameter(s) {unknown}; it accepts: "
                         f"{', '.join(known) or '(none)'}")
    return cls(space, state_dim, device=device, seed=seed, **hyperparams)
