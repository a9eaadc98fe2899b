"""Framework-agnostic goal selection: goal space, interactions, director and samplers."""

from deimos.goals.director import Director
from deimos.goals.interactions import Interactions
from deimos.goals.metrics import roc_auc
from deimos.goals.samplers import SAMPLERS, GoalSampler, hyperparameters, make_sampler
from deimos.goals.space import GoalSpace

__all__ = [
    "SAMPLERS",
    "Director",
    "GoalSampler",
    "GoalSpace",
    "Interactions",
    "hyperparameters",
    "make_sampler",
    "roc_auc",
]
