"""How large a difference the primary cell's runs can find, and the paper's beside it.

The power line of the report: the runs' spreads give the difference found with 80 % power at
:data:`~deimos.study.analysis.verdict_rules.POWER_SEEDS` seeds, and the power for the paper's
relative difference scaled to the study's crashes. Beside them, the paper's ratio is tested
directly (Welch, method against the baseline's runs scaled by the ratio), a reading beside
the plan's verdicts, not one of them.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping
from dataclasses import dataclass

from deimos.study.analysis.inference import Difference, welch_interval
from deimos.study.analysis.stats import detectable_difference, power_for
from deimos.study.analysis.verdict_rules import ALPHA, POWER_SEEDS
from deimos.study.definition import BASELINE, METHOD

__all__ = ["Power", "primary_power"]


@dataclass(frozen=True)
class Power:
    """How large a difference in the primary cell the runs' spreads let a study find."""

    sd_baseline: float
    sd_method: float
    runs_baseline: int
    runs_method: int
    mean_baseline: float
    paper_relative: float
    """The paper's relative difference of the method from the baseline there (1 - ratio)."""
    found: dict[int, float]
    """Seeds per method -> the difference found with 80 % power."""
    power: dict[int, float]
    """Seeds per method -> the power for the paper's relative difference."""
    welch: Difference
    """method − (1 − ``paper_relative``) · baseline there, per run, with its Welch interval at
    :data:`~deimos.study.analysis.verdict_rules.ALPHA`: a test of the paper's ratio."""

    @property
    def paper_ratio(self) -> float:
        """The paper's method crashes as a share of the baseline's (1 − ``paper_relative``)."""
        return 1 - self.paper_relative

    @property
    def paper_reading(self) -> str:
        """Where the interval of method − ratio · baseline lies against 0.

        ``within`` (it holds 0: the paper's ratio is not ruled out), ``short`` (a difference
        as large as the paper's is ruled out: above 0 where the paper's method crashes less,
        below 0 where it crashes more), ``beyond`` (a larger one, the other side), or ``none``
        where the runs have no spread to give an interval.
        """
        if math.isnan(self.welch.low) or math.isnan(self.welch.high):
            return "none"
        above, below = self.welch.low > 0, self.welch.high < 0
        if self.paper_relative < 0:  # the paper's method crashes more than its baseline
            above, below = below, above
        return "short" if above else "beyond" if below else "within"


def primary_power(baseline: list[float], method: list[float],
                  paper: Mapping[str, tuple[float, float]]) -> Power:
    """The :class:`Power` of the primary cell's runs.

    ``baseline`` and ``method`` are their paper aggregates, ``paper`` the paper's (mean, SE)
    per method there.
    """
    sd_b, sd_m = statistics.stdev(baseline), statistics.stdev(method)
    mean_b = statistics.fmean(baseline)
    relative = 1 - paper[METHOD][0] / paper[BASELINE][0]
    return Power(sd_b, sd_m, len(baseline), len(method), mean_b, relative,
                 {n: detectable_difference(sd_b, sd_m, n, ALPHA) for n in POWER_SEEDS},
                 {n: power_for(relative * mean_b, sd_b, sd_m, n, ALPHA) for n in POWER_SEEDS},
                 welch_interval(method, [(1 - relative) * b for b in baseline], ALPHA))
