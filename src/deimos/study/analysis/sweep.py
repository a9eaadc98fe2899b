"""The τ of each method of a sweep over DEIMOS's threshold, read from its runs' configs.

The paper does not give τ, so a verdict on DEIMOS must not hang on one value. Every method of
a study whose runs use the ``deimos`` sampler (``deimos`` itself, ``deimos-tau0.3=deimos``...)
is one point of the sweep; its τ comes from the runs' ``config.json`` (``sampler_kwargs``,
else the sampler's default), so a label cannot misstate it. Runs that took the default record
no τ, so the default read is today's: a test pins it (``test_registry_and_inputs``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from deimos.goals.samplers.registry import hyperparameters
from deimos.study.analysis.load import Run
from deimos.study.definition import SWEPT_SAMPLER

__all__ = ["thresholds"]


def thresholds(study: Path, configs: Mapping[Run, Any],
               seeds: Mapping[str, list[int]]) -> dict[str, float]:
    """τ of each method (with the seeds listed) whose runs use :data:`SWEPT_SAMPLER`.

    ``configs``: each run's parsed ``config.json`` (or why it could not be read), as
    :func:`~deimos.study.analysis.load.load_study` holds them under ``study``.

    A method that also changes another of the sampler's hyper-parameters (``warmup_updates``,
    say) is a variant of its own, not a point of the sweep.

    Raises:
        ValueError: a run's ``config.json`` is missing or damaged, or one method's runs
            disagree on their sampler or τ.

    """
    default = float(hyperparameters(SWEPT_SAMPLER)["threshold"].default)
    out: dict[str, float] = {}
    for method, method_seeds in sorted(seeds.items()):
        found: set[tuple[str, float | None]] = set()  # (sampler, τ where a sweep point)
        for seed in method_seeds:
            path = study / method / f"seed{seed}" / "config.json"
            try:
                config = configs.get((method, seed))
                if config is None:
                    raise FileNotFoundError(path)
                if isinstance(config, Exception):
                    raise config
                sampler, kwargs = config["sampler"], config.get("sampler_kwargs") or {}
                if not isinstance(sampler, str) or not isinstance(kwargs, dict):
                    raise TypeError("'sampler' must be a name and 'sampler_kwargs' a mapping")
            except FileNotFoundError:
                raise ValueError(f"{path} does not exist: the τ sweep reads each run's "
                                 "sampler from it") from None
            except (ValueError, KeyError, AttributeError, TypeError) as exc:
                raise ValueError(f"{path} is damaged or has no 'sampler' ({exc!r})") from None
            tau = None
            if sampler == SWEPT_SAMPLER and set(kwargs) <= {"threshold"}:
                try:
                    tau = float(kwargs.get("threshold", default))
                except (TypeError, ValueError):
                    raise ValueError(f"{path}: threshold {kwargs['threshold']!r} is not a "
                                     "number") from None
                if not 0.0 <= tau <= 1.0:  # NaN too
                    raise ValueError(f"{path}: threshold {tau} is outside [0, 1]")
            found.add((sampler, tau))
        if len(found) > 1:
            raise ValueError(f"{study / method}: its runs differ in sampler or threshold "
                             f"({sorted(found, key=str)}); one method is one configuration")
        if found and (tau := found.pop()[1]) is not None:
            out[method] = tau
    return out
