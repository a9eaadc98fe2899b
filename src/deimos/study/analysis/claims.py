"""The paper's quad-arm claims judged on a study: each :class:`Claim` gets a :class:`Verdict`.

Each claim of the paper's appendix 7.3 (:data:`~deimos.study.definition.PAPER_CLAIMS`) is an
ordering between methods; its verdict comes from a two-sided Welch test at :data:`ALPHA` over
the runs' paper aggregates (equality claims: two one-sided tests within
:data:`EQUIVALENCE_MARGIN`). Beside the verdicts, :class:`Judgement` holds what the README block
and the report's claims section show with them: the paper's table beside the study's, robust
statistics, the τ sweep and the power of the runs' spreads. Both render the same object.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scipy import stats

from deimos.study.analysis.load import Cell, Run
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.stats import (
    detectable_difference,
    mean_se,
    power_for,
    probability_of_improvement,
)
from deimos.study.analysis.sweep import thresholds
from deimos.study.definition import (
    BASELINE,
    METHOD,
    PAPER_CLAIMS,
    PRIMARY_CELL,
    TASK,
    Claim,
    PaperTable,
    paper_cell,
)

__all__ = ["ALPHA", "EQUIVALENCE_MARGIN", "POWER_SEEDS", "Judgement", "Power", "SweepPoint",
           "Verdict", "equivalence_verdict", "fewer_verdict", "judge", "welch_p"]

ALPHA = 0.05
"""Significance level of every verdict."""
EQUIVALENCE_MARGIN = 0.10
"""Goal rewards count as "nearly the same" within this fraction of the baseline's mean."""
POWER_SEEDS = (5, 10)
"""Seeds per method the power line is worked out for."""


def welch_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Two-sided Welch p-value of mean(x) = mean(y); nan where a spread is undefined."""
    if len(x) < 2 or len(y) < 2:
        return math.nan
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def fewer_verdict(x: Sequence[float], y: Sequence[float]) -> tuple[str, float]:
    """Verdict on "x has fewer than y", with the Welch p-value.

    It holds where the test rejects equality and x's mean is the lower, does not hold where it
    rejects it and x's is the higher, and is inconclusive otherwise.
    """
    p = welch_p(x, y)
    if p < ALPHA:
        return ("holds" if sum(x) / len(x) < sum(y) / len(y) else "does not hold"), p
    return "inconclusive", p


def equivalence_verdict(x: Sequence[float], y: Sequence[float],
                        margin: float = EQUIVALENCE_MARGIN) -> str:
    """Verdict on "mean(x) is nearly mean(y)".

    With m = ``margin`` · |mean(y)|, it holds where the 90 % Welch interval of the difference
    lies within ± m (two one-sided tests at :data:`ALPHA`), does not hold where it lies wholly
    outside ± m (the difference exceeds the margin, one-sided at :data:`ALPHA`), and is
    inconclusive otherwise: a significant difference smaller than m still counts as near.
    """
    if len(x) < 2 or len(y) < 2:
        return "inconclusive"
    m = margin * abs(statistics.fmean(y))
    if statistics.stdev(x) == statistics.stdev(y) == 0:  # no interval: the means decide
        return "holds" if abs(statistics.fmean(x) - statistics.fmean(y)) <= m else "does not hold"
    low, high = stats.ttest_ind(x, y, equal_var=False).confidence_interval(1 - 2 * ALPHA)
    if -m <= low and high <= m:
        return "holds"
    return "does not hold" if low > m or high < -m else "inconclusive"


@dataclass(frozen=True)
class Verdict:
    """A claim's outcome and the numbers it rests on.

    ``outcome``: ``holds``, ``does not hold``, ``inconclusive``, ``holds for the mean, not for
    the SE,`` (a ``smaller_se`` claim whose SE is not the smaller), ``not evaluated`` (too few
    runs) or ``not run yet`` (the subject has no runs).
    """

    claim: Claim
    outcome: str
    numbers: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SweepPoint:
    """One τ of the sweep against the baseline in the primary cell."""

    method: str
    tau: float
    values: list[float]
    outcome: str
    """:func:`fewer_verdict`'s word on "fewer crashes than the baseline"."""
    p: float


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


@dataclass(frozen=True)
class Judgement:
    """The claims judged on one study, and what their verdicts are shown beside."""

    agg: Aggregates
    counts: dict[str, int]
    """Runs per method in the primary cell."""
    others: list[str]
    """The methods there other than the baseline and the proposed one, sorted."""
    table: PaperTable
    """The paper table of the primary cell."""
    iqm: dict[str, tuple[float, float, float]]
    """Method -> IQM and its 95 % bootstrap CI in the primary cell (the report's robust table)."""
    verdicts: list[Verdict]
    sweep: list[SweepPoint] | None
    """Each τ tried, sorted by τ; None with fewer than two."""
    listed: list[str]
    """The other methods that are not points of the sweep."""
    power: Power
    equal_tracking: list[dict]
    """The proposed method's rows of the equal-tracking table, in its order."""

    def values(self, cell: Cell, method: str, key: str = "crashes") -> list[float]:
        """``method``'s runs' paper aggregates of ``key`` in ``cell``, by seed."""
        return self.agg.values(cell, method, key)

    def summary(self, cell: Cell, method: str, key: str = "crashes") -> tuple[float, float]:
        """Mean and SE over ``method``'s runs in ``cell``."""
        return mean_se(self.values(cell, method, key))

    def p_fewer(self, method: str) -> float:
        """P(the proposed method has fewer crashes than ``method``) in the primary cell."""
        return probability_of_improvement(self.values(PRIMARY_CELL, METHOD),
                                          self.values(PRIMARY_CELL, method))


def _check_task(root: Path, configs: Mapping[Run, Any]) -> None:
    if not configs:
        raise ValueError(f"{root} holds no run's config.json (<method>/seed<k>/config.json)")
    for (method, seed), config in sorted(configs.items(), key=lambda kv: (kv[0][0],
                                                                          f"seed{kv[0][1]}")):
        path = root / method / f"seed{seed}" / "config.json"
        try:
            if isinstance(config, Exception):
                raise config
            task = config["task"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{path}: cannot read the run's task ({exc})") from None
        if task != TASK:
            raise ValueError(f"the README block compares with the paper's {TASK} tables; "
                             f"{path} ran task '{task}'")


def _check_values(agg: Aggregates) -> None:
    for cell in sorted(agg.crashes):
        for run in sorted(agg.crashes[cell]):
            keys = {"crashes": agg.crashes[cell][run],
                    **{f"reward_{g}": agg.rewards[g].get(cell, {}).get(run, math.nan)
                       for g in sorted(agg.rewards)}}
            bad = sorted(k for k, v in keys.items() if not math.isfinite(v))
            if bad:
                raise ValueError(f"{', '.join(bad)} not finite ({run[0]} seed {run[1]} at "
                                 f"{cell[0]}:{cell[1]:g})")


def _fewer(claim: Claim, agg: Aggregates) -> Verdict:
    assert claim.cell is not None and claim.other is not None
    x, y = agg.values(claim.cell, claim.subject), agg.values(claim.cell, claim.other)
    numbers = {"subject": x, "other": y}
    if min(len(x), len(y)) < 2:
        return Verdict(claim, "not evaluated", numbers)
    outcome, p = fewer_verdict(x, y)
    smaller = mean_se(x)[1] < mean_se(y)[1]
    if claim.smaller_se and outcome == "holds" and not smaller:
        outcome = "holds for the mean, not for the SE,"
    return Verdict(claim, outcome, {**numbers, "p": p, "smaller_se": smaller})


def _most(claim: Claim, agg: Aggregates) -> Verdict:
    """"``subject`` crashes more than every other method, in every cell"."""
    name = claim.subject
    cells = [c for c in sorted(agg.crashes) if any(run[0] == name for run in agg.crashes[c])]
    if not cells:
        return Verdict(claim, "not run yet")
    pairs = []
    for cell in sorted(agg.crashes):
        mine = agg.values(cell, name)
        for method in sorted({run[0] for run in agg.crashes[cell]}):
            theirs = agg.values(cell, method)
            if method != name and len(theirs) >= 2 and len(mine) >= 2:
                pairs.append(fewer_verdict(theirs, mine))
    total = len(pairs)
    # "More than every method": every comparison must be significant (no correction needed).
    # Its refutation needs one, so that side is Bonferroni-corrected over the comparisons.
    higher = sum(v == "holds" for v, _ in pairs)
    lower = sum(v == "does not hold" and p < ALPHA / total for v, p in pairs)
    outcome = ("does not hold" if lower else "holds" if total and higher == total
               else "inconclusive")
    return Verdict(claim, outcome, {
        "seeds": min(len(agg.values(c, name)) for c in cells), "higher": higher,
        "lower": lower, "total": total,
        "worst": max(v for c in cells for v in agg.values(c, name))})


def _near(claim: Claim, agg: Aggregates) -> Verdict:
    assert claim.cell is not None and claim.other is not None
    groups = sorted(agg.rewards)
    verdicts = [equivalence_verdict(agg.values(claim.cell, claim.subject, f"reward_{g}"),
                                    agg.values(claim.cell, claim.other, f"reward_{g}"))
                for g in groups]
    outcome = ("does not hold" if "does not hold" in verdicts else
               "holds" if all(v == "holds" for v in verdicts) else "inconclusive")
    return Verdict(claim, outcome, {"groups": dict(zip(groups, verdicts, strict=True))})


_JUDGES = {"fewer": _fewer, "most": _most, "near": _near}


def _sweep(root: Path, configs: Mapping[Run, Any], agg: Aggregates,
           methods: list[str]) -> list[SweepPoint] | None:
    seeds = {m: sorted(s for (name, s) in agg.crashes[PRIMARY_CELL] if name == m)
             for m in methods}
    taus = thresholds(root, configs, seeds)
    if len(set(taus.values())) < 2:
        return None
    baseline = agg.values(PRIMARY_CELL, BASELINE)
    points = []
    for method, tau in sorted(taus.items(), key=lambda kv: (kv[1], kv[0])):
        values = agg.values(PRIMARY_CELL, method)
        outcome, p = fewer_verdict(values, baseline)
        points.append(SweepPoint(method, tau, values, outcome, p))
    return points


def _power(baseline: list[float], method: list[float], paper: Mapping[str, tuple[float, float]],
           ) -> Power:
    sd_b, sd_m = statistics.stdev(baseline), statistics.stdev(method)
    mean_b = statistics.fmean(baseline)
    relative = 1 - paper[METHOD][0] / paper[BASELINE][0]
    return Power(sd_b, sd_m, len(baseline), len(method), mean_b, relative,
                 {n: detectable_difference(sd_b, sd_m, n, ALPHA) for n in POWER_SEEDS},
                 {n: power_for(relative * mean_b, sd_b, sd_m, n, ALPHA) for n in POWER_SEEDS})


def judge(root: Path, configs: Mapping[Run, Any], agg: Aggregates, robust: list[dict],
          equal_tracking: list[dict] | None) -> Judgement:
    """Every claim's verdict on a study's aggregates, with what the block shows beside them.

    ``robust`` and ``equal_tracking`` are the report's tables of the same study (the latter None
    where the study has none). ValueError where the study did not run :data:`TASK`, has fewer
    than two runs of the baseline or the proposed method in the primary cell, or an aggregate
    that is not finite.
    """
    _check_task(root, configs)
    counts = agg.counts(PRIMARY_CELL)
    for method in (BASELINE, METHOD):
        if counts.get(method, 0) < 2:
            raise ValueError(f"{root}: the README block needs >= 2 runs of '{method}' at "
                             f"{PRIMARY_CELL[0]}:{PRIMARY_CELL[1]:g} (the paper's main cell)")
    _check_values(agg)
    others = sorted(m for m in counts if m not in (BASELINE, METHOD))
    iqm = {r["method"]: (r["iqm"], r["ci_low"], r["ci_high"]) for r in robust
           if (r["terrain"], r["goal_period"]) == PRIMARY_CELL}
    # The τ sweep's methods have their own line, against the baseline.
    sweep = _sweep(root, configs, agg, [*others, METHOD])
    taus = {p.method for p in sweep or []}
    table, paper = paper_cell(PRIMARY_CELL)
    return Judgement(
        agg=agg, counts=counts, others=others, table=table, iqm=iqm,
        verdicts=[_JUDGES[c.kind](c, agg) for c in PAPER_CLAIMS], sweep=sweep,
        listed=[m for m in others if m not in taus],
        power=_power(agg.values(PRIMARY_CELL, BASELINE), agg.values(PRIMARY_CELL, METHOD),
                     paper),
        equal_tracking=[r for r in equal_tracking or [] if r["method"] == METHOD])
