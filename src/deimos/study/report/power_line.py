"""The claims' power line: how large a difference the primary cell's runs can find.

It renders :class:`~deimos.study.analysis.power.Power` (the spreads' detectable differences at
:data:`~deimos.study.analysis.verdict_rules.POWER_SEEDS` seeds, the power for the paper's
relative difference, and the paper's ratio tested), worded in the paper's direction: a
reduction where the paper's method crashes less than its baseline (the quad-arm), an increase
where more (the quad).
"""

from __future__ import annotations

from deimos.study.analysis.claims import ALPHA, POWER_SEEDS, Judgement, Power
from deimos.study.definition import BASELINE, METHOD, PRIMARY_CELL
from deimos.study.report import templates as t
from deimos.study.report.phrases import cell_text

__all__ = ["power_line", "power_reading"]


def power_line(j: Judgement, study: str) -> str:
    """The power line: what the primary cell's spreads can find, and the paper's ratio tested."""
    p = j.power
    n0, n1 = POWER_SEEDS
    sign = "−" if p.paper_relative >= 0 else "+"  # the paper's method: fewer or more crashes
    if p.mean_baseline == 0:
        return t.POWER_NO_CRASHES.format(cell_text=cell_text(PRIMARY_CELL), baseline=BASELINE,
                                         n_b=p.runs_baseline, sign=sign,
                                         paper=100 * abs(p.paper_relative))
    return t.POWER.format(
        cell_text=cell_text(PRIMARY_CELL), alpha=ALPHA, sd_b=p.sd_baseline, baseline=BASELINE,
        n_b=p.runs_baseline, sd_m=p.sd_method, method=METHOD, n_m=p.runs_method, n0=n0, n1=n1,
        found0=p.found[n0], found1=p.found[n1], pct0=100 * p.found[n0] / p.mean_baseline,
        pct1=100 * p.found[n1] / p.mean_baseline, mean_b=p.mean_baseline,
        sign=sign, paper=100 * abs(p.paper_relative),
        paper_crashes=abs(p.paper_relative) * p.mean_baseline,
        power0=100 * p.power[n0], power1=100 * p.power[n1], study=study,
        interval="" if p.paper_reading == "none" else t.POWER_INTERVAL.format(
            method=METHOD, baseline=BASELINE, ratio_pct=100 * p.paper_ratio, ratio=p.paper_ratio,
            level=100 * (1 - ALPHA), low=p.welch.low, high=p.welch.high,
            reading=power_reading(p)))


def power_reading(p: Power) -> str:
    """Where the interval of method − ratio × baseline lies, in words of the paper's direction.

    A reduction where the paper's method crashes less than its baseline, an increase where more.
    """
    words = t.POWER_READING if p.paper_relative >= 0 else t.POWER_READING_INCREASE
    return words[p.paper_reading].format(alpha=ALPHA)
