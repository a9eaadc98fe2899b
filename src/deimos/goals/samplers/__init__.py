"""Goal samplers: one module per method behind :class:`GoalSampler`, one registry."""

from deimos.goals.samplers.base import GoalSampler
from deimos.goals.samplers.curriculum import CurriculumSampler
from deimos.goals.samplers.fear import (
    DeimosCanonicalSampler,
    DeimosMinThresholdSampler,
    DeimosSampler,
    FearSampler,
)
from deimos.goals.samplers.learned import LearnedSampler
from deimos.goals.samplers.registry import FEAR_SAMPLERS, SAMPLERS, hyperparameters, make_sampler
from deimos.goals.samplers.rnd import RNDSampler
from deimos.goals.samplers.uniform import UniformSampler

__all__ = [
    "FEAR_SAMPLERS",
    "SAMPLERS",
    "CurriculumSampler",
    "DeimosCanonicalSampler",
    "DeimosMinThresholdSampler",
    "DeimosSampler",
    "FearSampler",
    "GoalSampler",
    "LearnedSampler",
    "RNDSampler",
    "UniformSampler",
    "hyperparameters",
    "make_sampler",
]
