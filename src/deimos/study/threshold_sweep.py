"""DEIMOS's rule at each threshold a study tried, judged against Uniform in the main cell.

The paper does not give τ, so a verdict on DEIMOS must not hang on one value. Every method of
a study whose runs use the ``deimos`` sampler (``deimos`` itself, ``deimos-tau0.3=deimos``...)
is one point of the sweep; its τ comes from the runs' ``config.json`` (``sampler_kwargs``,
else the sampler's default), so a label cannot misstate it. Runs that took the default record
no τ, so the default read is today's: a test pins it (``test_registry_and_inputs``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path

from deimos.goals.samplers.registry import hyperparameters
from deimos.study.stats import mean_se
from deimos.study.tables import pm

__all__ = ["SWEPT_SAMPLER", "sweep_line", "thresholds"]

SWEPT_SAMPLER = "deimos"
"""The sampler whose threshold the sweep varies (the paper's DEIMOS rule)."""

LISTED_RUNS = 5
"""A point of the sweep with at most this many runs lists them (more: the mean ± SE alone)."""


def thresholds(study: Path, seeds: Mapping[str, list[int]]) -> dict[str, float]:
    """τ of each method (with the seeds listed) whose runs use :data:`SWEPT_SAMPLER`.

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
                config = json.loads(path.read_text())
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


def sweep_line(taus: Mapping[str, float], crashes: Callable[[str], list[float]],
               verdict: Callable[[list[float], list[float]], tuple[str, float]],
               alpha: float) -> str | None:
    """The README's line on the sweep at medium, T = 2 s; None with fewer than two τ.

    ``taus`` is :func:`thresholds`' answer, ``crashes(method)`` a method's per-run crashes in
    that cell (``"uniform"`` included) and ``verdict(x, y)`` the verdict on "x has fewer than
    y" with its p-value (``paper_claims.fewer_verdict``).
    """
    if len(set(taus.values())) < 2:
        return None
    uniform = crashes("uniform")
    parts, tested, fewer, more = [], 0, 0, 0
    for method, tau in sorted(taus.items(), key=lambda kv: (kv[1], kv[0])):
        values = crashes(method)
        word, p = verdict(values, uniform)
        if math.isnan(p):
            judged = "one run: no test" if len(values) < 2 else "no spread: no test"
        else:
            judged = f"p = {p:.2f}, " + {"holds": "fewer", "does not hold": "more"}.get(
                word, "no significant difference")
            tested += 1
            fewer += word == "holds"
            more += word == "does not hold"
        runs = ("; runs " + ", ".join(f"{v:.1f}" for v in values)
                if 1 < len(values) <= LISTED_RUNS else "")
        parts.append(f"τ = {tau:g} (`{method}`) {pm(*mean_se(values), 1)} "
                     f"(n = {len(values)}{runs}; {judged})")
    return (f"The τ sweep (DEIMOS's rule at each threshold tried; medium, T = 2 s, against "
            f"uniform's {pm(*mean_se(uniform), 1)}, two-sided Welch at α = {alpha} each, "
            "uncorrected): " + "; ".join(parts) + ". Significantly fewer crashes than "
            f"uniform at {fewer} of the {tested} tested, more at {more}.")
