"""mjlab's on-policy runner with the director's ``update()`` once per PPO iteration.

rsl_rl's ``OnPolicyRunner.learn`` has no per-iteration callback, but it builds its algorithm
from ``train_cfg["algorithm"]["class_name"]`` and calls its ``update()`` once per iteration,
right before ``logger.log``. The runner names a subclass of that algorithm (PPO for mjlab's
tasks) whose ``update`` calls a hook afterwards, as the core's ``deimos.train.runner`` does: each
:class:`DeimosVelocityCommand` term's director then trains its sampler, and the statistics join
the logger's episode extras of that iteration, so they reach TensorBoard / W&B and the console
as ``director/...`` and ``sampler/...`` (prefixed with the term name when an env has several
DEIMOS terms). Checkpoints carry the director's state (sampler, fear network, FIFO) under
``infos["deimos"]``; :meth:`DirectorRunnerMixin.load` restores it.
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from mjlab.rl.runner import MjlabOnPolicyRunner
from rsl_rl.utils import resolve_callable

from deimos.goals.samplers.base import require
from deimos.integrations.mjlab.command import DeimosVelocityCommand, deimos_terms

__all__ = ["DeimosOnPolicyRunner", "DirectorRunnerMixin", "directed", "with_director"]


def directed(algorithm: type) -> type:
    """A subclass of ``algorithm`` whose ``update()`` calls ``self.after_update()`` afterwards."""

    def update(self: Any, *args: Any, **kwargs: Any) -> Any:
        out = algorithm.update(self, *args, **kwargs)
        if self.after_update is not None:
            self.after_update()
        return out

    return type(f"Directed{algorithm.__name__}", (algorithm,),
                {"update": update, "after_update": None,
                 "__doc__": f"{algorithm.__name__} with a hook after each update."})


class DirectorRunnerMixin:
    """Mix into an rsl_rl ``OnPolicyRunner`` subclass (first base) to drive the directors."""

    def __init__(self, env: Any, train_cfg: dict, log_dir: str | None = None,
                 device: str = "cpu", **kwargs: Any) -> None:
        terms = deimos_terms(env)
        require(bool(terms),
                "the env has no DeimosVelocityCommand term: swap one in with "
                "deimos.integrations.mjlab.use_deimos_command(env_cfg) before building the env")
        cfg = copy.deepcopy(train_cfg)
        cfg["algorithm"]["class_name"] = directed(
            resolve_callable(cfg["algorithm"].get("class_name", "PPO")))
        super().__init__(env, cfg, log_dir, device, **kwargs)  # type: ignore[call-arg]
        self.deimos_terms: dict[str, DeimosVelocityCommand] = terms
        self.director_stats: dict[str, float] = {}
        """The statistics of the last director update."""
        self.alg.after_update = self.update_directors  # type: ignore[attr-defined]

    def update_directors(self) -> dict[str, float]:
        """Train every DEIMOS term's sampler and hand its statistics to the logger."""
        single = len(self.deimos_terms) == 1
        stats: dict[str, float] = {}
        for name, term in self.deimos_terms.items():
            for key, value in term.update().items():
                stats[key if single else f"{name}/{key}"] = float(value)
        self.director_stats = stats
        logger = self.logger  # type: ignore[attr-defined]
        if logger.writer is not None:  # the extras are only collected (and cleared) then
            logger.ep_extras.append({k: torch.tensor(v) for k, v in stats.items()})
        return stats

    def save(self, path: str, infos: dict | None = None) -> None:
        """Save the checkpoint with the directors' state under ``infos["deimos"]``."""
        deimos = {name: term.state_dict() for name, term in self.deimos_terms.items()}
        super().save(path, {**(infos or {}), "deimos": deimos})  # type: ignore[misc]

    def load(self, path: str, *args: Any, **kwargs: Any) -> dict:
        """Load a checkpoint and, when it has one, the directors' state."""
        infos = super().load(path, *args, **kwargs)  # type: ignore[misc]
        saved = (infos or {}).get("deimos", {})
        for name, state in saved.items():
            require(name in self.deimos_terms,
                    f"checkpoint {path} has director state for command {name!r}; this env's "
                    f"DEIMOS terms are {sorted(self.deimos_terms)}")
            self.deimos_terms[name].load_state_dict(state)
        return infos


def with_director(runner_cls: type) -> type:
    """``runner_cls`` (e.g. a task's registered runner) with :class:`DirectorRunnerMixin`."""
    if issubclass(runner_cls, DirectorRunnerMixin):
        return runner_cls
    return type(f"Deimos{runner_cls.__name__}", (DirectorRunnerMixin, runner_cls),
                {"__doc__": f"{runner_cls.__name__} with the DEIMOS director's update."})


class DeimosOnPolicyRunner(DirectorRunnerMixin, MjlabOnPolicyRunner):
    """``MjlabOnPolicyRunner`` with the DEIMOS director's update and checkpointed state."""
