"""deimos-rl: DEIMOS, a fear-network director that picks training goals for goal-conditioned RL.

Public API::

    from deimos import GoalSpace, Interactions, Director, make_sampler, SAMPLERS
"""

from typing import Any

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


def make_env(task: str, num_envs: int, **kwargs: Any) -> Any:
    """Build a MuJoCo goal-tracking task: see :func:`deimos.tasks.make_env`.

    Imported lazily, so that the goal-selection core loads neither MuJoCo nor rsl_rl.
    """
    from deimos.tasks import make_env as _make_env

    return _make_env(task, num_envs, **kwargs)


__all__ = [
    "SAMPLERS",
    "Director",
    "GoalSampler",
    "GoalSpace",
    "Interactions",
    "__version__",
    "hyperparameters",
    "make_env",
    "make_sampler",
    "roc_auc",
]
