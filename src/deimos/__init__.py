"""deimos-rl: DEIMOS, a fear-network director that picks training goals for goal-conditioned RL.

Public API::

    from deimos import GoalSpace, Interactions, Director, make_sampler, SAMPLERS
"""

from deimos.goals import (
    SAMPLERS,
    Director,
    GoalSampler,
    GoalSpace,
    Interactions,
    hyperparameters,
    make_sampler,
    roc_auc,
)

__version__ = "0.1.0"

__all__ = [
    "SAMPLERS",
    "Director",
    "GoalSampler",
    "GoalSpace",
    "Interactions",
    "__version__",
    "hyperparameters",
    "make_sampler",
    "roc_auc",
]
