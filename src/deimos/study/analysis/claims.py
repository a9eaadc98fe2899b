"""The paper's claims judged on a study: each :class:`Claim` gets a :class:`Verdict`.

The claims are those of the paper's appendix 7.3 for the study's task (its
:class:`~deimos.study.definition.PaperStudy`: the quad-arm's or the quad's). Each is an
ordering between methods; its verdict comes from a two-sided Welch test at :data:`ALPHA` over
the runs' paper aggregates, with the complete permutation test beside it (equality claims: two
one-sided tests within :data:`EQUIVALENCE_MARGIN`). An ordering holds where the test rejects
equality in the paper's direction, is :data:`OPPOSITE` where it rejects it the other way (the
Welch interval then excludes 0 on the other side), and is inconclusive otherwise, with the side
the point estimate leans to said. A claim about a secondary cell is read at its Holm-adjusted p
over those cells, and a claim of the primary cell's family at its Holm-adjusted p over that
family. Beside the verdicts, :class:`Judgement` holds what the README block and the report's
claims section show with them: the paper's table beside the study's, robust statistics, the τ
sweep, the power of the runs' spreads, the equal-tracking readings, the learning-stage checks
and the pre-registered plan with the analysis' departures from it. Both render the same object.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from deimos.study.analysis.commits import method_commits
from deimos.study.analysis.equal_tracking import combined_reading, reading
from deimos.study.analysis.families import SecondaryCell, primary_family, secondary_cells
from deimos.study.analysis.inference import holm, permutation_p, welch_interval
from deimos.study.analysis.learning import learning_flag
from deimos.study.analysis.load import Cell, Run
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.plan import Plan, departures
from deimos.study.analysis.power import Power, primary_power
from deimos.study.analysis.stats import mean_se, probability_of_improvement
from deimos.study.analysis.sweep import thresholds
from deimos.study.analysis.verdict_rules import (
    ALPHA,
    EQUIVALENCE_MARGIN,
    OPPOSITE,
    POWER_SEEDS,
    equivalence_verdict,
    fewer_verdict,
    welch_p,
)
from deimos.study.definition import (
    BASELINE,
    METHOD,
    PAPER_STUDIES,
    PRIMARY_CELL,
    Claim,
    PaperStudy,
    PaperTable,
)

# The verdict rules are re-exported for readers.
__all__ = ["ALPHA", "EQUIVALENCE_MARGIN", "MIN_RUNS", "OPPOSITE", "POWER_SEEDS", "EqualReading",
           "Judgement", "Power", "SecondaryCell", "SweepPoint", "Verdict", "check_task",
           "equivalence_verdict", "fewer_verdict", "judge", "shortfall", "welch_p"]

@dataclass(frozen=True)
class Verdict:
    """A claim's outcome and the numbers it rests on.

    ``outcome``: ``holds``, ``does not hold``, :data:`OPPOSITE` (an ordering refuted the other
    way), ``inconclusive``, ``holds for the mean, not for the SE,`` (a ``smaller_se`` claim
    whose SE is not the smaller), ``not evaluated`` (too few runs) or ``not run yet`` (the
    subject has no runs).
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
class EqualReading:
    """The proposed method's crashes at equal tracking in one cell, read by both forms."""

    cell: Cell
    line: dict | None
    """The equal-tracking table's row (the line fit), None where it has none."""
    ancova: dict | None
    """The ANCOVA table's row, None where it has none."""
    line_reading: str
    ancova_reading: str
    reading: str
    """Both forms' reading where they agree, else not resolved."""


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
    secondary: list[SecondaryCell] = field(default_factory=list)
    """The secondary cells with two runs or more of both methods, in the definition's order."""
    equal: list[EqualReading] = field(default_factory=list)
    """The equal-tracking readings, the primary cell first."""
    walk: list[dict] = field(default_factory=list)
    """Spearman ρ of walk start with crashes in the primary cell, per method and pooled."""
    learning_flag: dict | None = None
    """The pooled ρ row where it is significantly negative (a later walker crashed less)."""
    trends: list[dict] = field(default_factory=list)
    """The tail-trend check per run in the primary cell."""
    plan: Plan | None = None
    departures: list[str] = field(default_factory=list)
    """Where the analysis departs from ``plan`` (empty without one)."""
    paper: PaperStudy = PAPER_STUDIES["quad-arm"]
    """The paper's study of the task: its tables and claims."""
    commits: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Method -> the commits of its runs in the primary cell (:mod:`.commits`)."""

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


MIN_RUNS = 2
"""Runs the baseline and the proposed method each need in the main cell to be judged."""


def shortfall(counts: Mapping[str, int]) -> list[str]:
    """The baseline and proposed method with fewer than :data:`MIN_RUNS` runs in ``counts``."""
    return [m for m in (BASELINE, METHOD) if counts.get(m, 0) < MIN_RUNS]


def check_task(root: Path, configs: Mapping[Run, Any]) -> PaperStudy:
    """The paper's study of the task every run's ``config.json`` ran (the loader refuses a mix).

    ValueError, naming the file, where a run's task cannot be read or is one the paper has no
    tables for.
    """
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
        if task not in PAPER_STUDIES:
            raise ValueError(f"the claims compare with the paper's tables of "
                             f"{' and '.join(PAPER_STUDIES)}; {path} ran task '{task}'")
    return PAPER_STUDIES[task]  # every run's: the loader refuses a study of two tasks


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


def _fewer(claim: Claim, agg: Aggregates, secondary: Sequence[SecondaryCell] = (),
           family: Mapping[str, float] | None = None) -> Verdict:
    """"``subject`` has fewer crashes than ``other``", read at a Holm-adjusted p where it has one.

    That is the secondary cells' p in a secondary cell, or the primary cell's ``family``'s
    (claim key -> Holm's p, :func:`~deimos.study.analysis.families.primary_family`).
    """
    assert claim.cell is not None and claim.other is not None
    x, y = agg.values(claim.cell, claim.subject), agg.values(claim.cell, claim.other)
    numbers: dict[str, Any] = {"subject": x, "other": y}
    if min(len(x), len(y)) < 2:
        return Verdict(claim, "not evaluated", numbers)
    welch = welch_interval(x, y, ALPHA)
    if family and claim.key in family:
        adjusted, size, over = family[claim.key], len(family), "primary"
    else:
        held = next((s for s in secondary if s.cell == claim.cell), None)
        adjusted, size, over = (None if held is None else held.p_holm), len(secondary), \
            "secondary"
    outcome, _ = fewer_verdict(x, y, adjusted)
    smaller = mean_se(x)[1] < mean_se(y)[1]
    if claim.smaller_se and outcome == "holds" and not smaller:
        outcome = "holds for the mean, not for the SE,"
    perm = permutation_p(x, y)
    lean = ("paper" if welch.difference < 0 else "opposite" if welch.difference > 0
            else "none")
    return Verdict(claim, outcome, {**numbers, "p": welch.p, "p_holm": adjusted,
                                    "holm_family": size, "holm_over": over,
                                    "smaller_se": smaller,
                                    "welch": welch, "permutation": perm, "lean": lean})


def _most(claim: Claim, agg: Aggregates) -> Verdict:
    """"``subject`` crashes more than every other method, in every cell"."""
    name = claim.subject
    cells = [c for c in sorted(agg.crashes) if any(run[0] == name for run in agg.crashes[c])]
    if not cells:
        return Verdict(claim, "not run yet")
    pairs = []  # (canonical's mean is the higher, Welch p)
    for cell in sorted(agg.crashes):
        mine = agg.values(cell, name)
        for method in sorted({run[0] for run in agg.crashes[cell]}):
            theirs = agg.values(cell, method)
            if method != name and len(theirs) >= 2 and len(mine) >= 2:
                pairs.append((statistics.fmean(mine) > statistics.fmean(theirs),
                              welch_p(theirs, mine)))
    total = len(pairs)
    seeds = min(len(agg.values(c, name)) for c in cells)
    if not total:  # too few runs of it, or of every other method, in each cell it ran in
        return Verdict(claim, "not evaluated", {"seeds": seeds})
    adjusted = holm([p for _, p in pairs])
    # "More than every method": every comparison must be significant, so the claim holds only
    # where each is, uncorrected (an intersection-union test needs no correction). Its
    # refutation needs one comparison, so that side is Holm-corrected over the comparisons.
    higher = sum(up and p < ALPHA for up, p in pairs)
    higher_holm = sum(up and p < ALPHA for (up, _), p in zip(pairs, adjusted, strict=True))
    lower = sum(not up and p < ALPHA for (up, _), p in zip(pairs, adjusted, strict=True))
    lower_raw = sum(not up and p < ALPHA for up, p in pairs)
    outcome = ("does not hold" if lower else "holds" if total and higher == total
               else "inconclusive")
    return Verdict(claim, outcome, {
        "seeds": seeds, "higher": higher,
        "higher_holm": higher_holm, "lower": lower, "lower_raw": lower_raw, "total": total,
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


def _equal(line_rows: list[dict], ancova_rows: list[dict]) -> list[EqualReading]:
    """The proposed method's equal-tracking readings per cell, the primary cell first."""
    lines = {(r["terrain"], r["goal_period"]): r for r in line_rows if r["method"] == METHOD}
    fits = {(r["terrain"], r["goal_period"]): r for r in ancova_rows
            if r["method"] == METHOD and not math.isnan(r["ci_low"])}  # determined fits only
    cells = sorted(set(lines) | set(fits), key=lambda c: (c != PRIMARY_CELL, c))
    out = []
    for cell in cells:
        line, fit = lines.get(cell), fits.get(cell)
        by_line = reading(line["difference_ci_low"], line["difference_ci_high"],
                          line["raw_difference"]) if line else reading(math.nan, math.nan,
                                                                       math.nan)
        by_fit = reading(fit["ci_low"], fit["ci_high"], fit["raw_difference"]) if fit else \
            reading(math.nan, math.nan, math.nan)
        out.append(EqualReading(cell, line, fit, by_line, by_fit,
                                combined_reading([by_line, by_fit])))
    return out


def judge(root: Path, configs: Mapping[Run, Any], agg: Aggregates, robust: list[dict],
          equal_tracking: list[dict] | None, ancova: list[dict] | None = None,
          walk: list[dict] | None = None, trends: list[dict] | None = None,
          plan: Plan | None = None) -> Judgement:
    """Every claim's verdict on a study's aggregates, with what the block shows beside them.

    ``robust``, ``equal_tracking``, ``ancova``, ``walk`` (Spearman rows) and ``trends`` are the
    report's tables of the same study (None where the study has none); ``plan`` its
    pre-registered plan. ValueError where the study's runs are not of one task the paper
    reports (:func:`check_task`), has fewer
    than two runs of the baseline or the proposed method in the primary cell, or an aggregate
    that is not finite.
    """
    study = check_task(root, configs)
    counts = agg.counts(PRIMARY_CELL)
    for method in shortfall(counts):
        raise ValueError(f"{root}: the README block needs >= {MIN_RUNS} runs of '{method}' at "
                         f"{PRIMARY_CELL[0]}:{PRIMARY_CELL[1]:g} (the paper's main cell)")
    _check_values(agg)
    others = sorted(m for m in counts if m not in (BASELINE, METHOD))
    iqm = {r["method"]: (r["iqm"], r["ci_low"], r["ci_high"]) for r in robust
           if (r["terrain"], r["goal_period"]) == PRIMARY_CELL}
    # The τ sweep's methods have their own line, against the baseline.
    sweep = _sweep(root, configs, agg, [*others, METHOD])
    taus = {p.method for p in sweep or []}
    table, paper = study.cell(PRIMARY_CELL)
    secondary = secondary_cells(agg, study)
    family = primary_family(study, agg)
    verdicts = [_fewer(c, agg, secondary if c.cell != PRIMARY_CELL else (), family)
                if c.kind == "fewer" else _JUDGES[c.kind](c, agg) for c in study.claims]
    return Judgement(
        agg=agg, counts=counts, others=others, table=table, iqm=iqm,
        verdicts=verdicts, sweep=sweep,
        listed=[m for m in others if m not in taus],
        power=primary_power(agg.values(PRIMARY_CELL, BASELINE), agg.values(PRIMARY_CELL, METHOD),
                     paper),
        equal_tracking=[r for r in equal_tracking or [] if r["method"] == METHOD],
        secondary=secondary, equal=_equal(equal_tracking or [], ancova or []),
        walk=list(walk or []), learning_flag=learning_flag(walk or [], ALPHA),
        trends=list(trends or []), plan=plan,
        departures=[] if plan is None else departures(plan, counts, ALPHA,
                                                      study.secondary_cells),
        paper=study,
        commits=method_commits(configs, agg.crashes[PRIMARY_CELL]))
