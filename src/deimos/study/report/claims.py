"""The paper's claims rendered: the lines the README block and ``report.md`` share.

:func:`claim_lines` renders a :class:`~deimos.study.analysis.claims.Judgement` (and the
analysis' training tables beside it) as markdown; the README block
(:mod:`deimos.study.report.readme`) wraps the lines in its markers, ``report.md`` in its last
section. Links and commands are relative to the file the lines go into.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable
from pathlib import Path

from deimos.study.analysis.analyse import Analysis
from deimos.study.analysis.claims import (
    ALPHA,
    EQUIVALENCE_MARGIN,
    Judgement,
    Verdict,
)
from deimos.study.analysis.inference import holm
from deimos.study.analysis.learning import POOLED, TAIL_BAND, TAIL_SHARE
from deimos.study.analysis.plan import provisional
from deimos.study.analysis.stats import mean_se
from deimos.study.definition import (
    BASELINE,
    METHOD,
    PRIMARY_CELL,
    WALK_GROUP,
    WALK_TRACKING,
    Cell,
    primary_first,
)
from deimos.study.report import templates as t
from deimos.study.report.commits import commits_line, compares
from deimos.study.report.main_cell import main_cell_lines
from deimos.study.report.phrases import cell_text, machine_time_lines, unfinished_note
from deimos.study.report.power_line import power_line
from deimos.study.report.tables import md_row, md_rule, pm, preset_levels

__all__ = ["LISTED_RUNS", "claim_lines"]

LISTED_RUNS = 5
"""A point of the sweep with at most this many runs lists them (more: the mean ± SE alone)."""
FEAR_COLUMNS = (("sampler/heldout_auc", "held-out AUC"), ("sampler/pass_fraction", "pass"),
                ("sampler/fallback_fraction", "fallback"))
"""The fear diagnostics the claims show beside the training table, and their headers."""



def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def claim_lines(a: Analysis, j: Judgement, target: Path, study: str | None = None,
                boxplot: bool = True, full: bool = True,
                beside: Analysis | None = None) -> list[str]:
    """The claims' lines for the file ``target`` (links relative to its folder).

    ``study``: how a command run in ``target``'s folder names the study (default: as the
    analysis was given it); ``boxplot``: show the crashes' box plot (``report.md`` has it);
    ``full``: with the table of evaluations before the tail and the per-run correlations (the
    README leaves them to ``report.md``, for its length); ``beside``: an earlier version of the
    study, whose main cell replaces the paper's table with a table of both (:mod:`.main_cell`).
    """
    from deimos.study.report.tables import readme_path

    def link(path: Path) -> str:
        return readme_path(path, target)

    study = str(a.root) if study is None else study

    def mse(cell: Cell, method: str, key: str = "crashes", digits: int = 1) -> str:
        return pm(*j.summary(cell, method, key), digits)

    others = (", and " + ", ".join(t.FINISHED_OTHER.format(n=j.counts[m], method=m)
                                   for m in j.others)) if j.others else ""
    numbers = dict(n_baseline=j.counts[BASELINE], baseline=BASELINE, n_method=j.counts[METHOD],
                   method=METHOD, others=others)
    late = unfinished_note(a)
    opening = (t.COMPLETE.format(**numbers, total=sum(j.plan.seeds.values()))
               if j.plan is not None and not late and j.counts == dict(j.plan.seeds)
               else t.SO_FAR.format(**numbers, unfinished=late, done=t.DONE[not late]))
    finished = dict(opening=opening, report=link(a.root / "report.md"))
    if beside is not None:
        lines = [t.FINISHED_ONLY.format(**finished), "", *main_cell_lines(a, beside, target)]
    else:
        shown = [m for m in j.paper.compared if all(m in p for p in j.table.crashes.values())]
        lines = [t.FINISHED.format(**finished, terrain_title=_capital(PRIMARY_CELL[0]),
                                   table=j.table.name), "",
                 md_row("T", *(t.PAPER_HERE.format(method=m) for m in shown),
                        *(t.PAPER_THERE.format(method=m, seeds=j.table.seeds) for m in shown)),
                 md_rule(1 + 2 * len(shown))]
        for period, paper in j.table.crashes.items():
            cell = (j.table.terrain, period)
            here = [f"{mse(cell, m)} ({len(j.values(cell, m))})" if j.values(cell, m) else "-"
                    for m in shown]
            lines.append(md_row(f"{period:g} s", *here, *(pm(*paper[m], 2) for m in shown)))
        lines.append("")
    lines += [t.BOXPLOT_LINK.format(path=link(a.root / "crashes_boxplot.png")), ""] if boxplot \
        else []

    def iqm(method: str) -> str:
        value, low, high = j.iqm[method]
        return t.IQM.format(iqm=value, low=low, high=high)  # judged: MIN_RUNS >= 2 seeds each

    lines.append(t.IQM_LINE.format(
        cell_title=_capital(cell_text(PRIMARY_CELL)), method=METHOD, baseline=BASELINE,
        iqm_method=iqm(METHOD), iqm_baseline=iqm(BASELINE), p=f"{j.p_fewer(BASELINE):.2f}"))
    if j.listed:
        lines += [t.OTHERS.format(methods="; ".join(t.OTHER.format(
            name=m, mse=mse(PRIMARY_CELL, m), n=j.counts[m],
            runs=", ".join(f"{v:.1f}" for v in j.values(PRIMARY_CELL, m)), method=METHOD,
            p=f"{j.p_fewer(m):.2f}") for m in j.listed), commits=compares(j, [METHOD, *j.listed]))]
    family = len(j.paper.primary_family)
    lines += ["", f"{_plan_line(j)} {commits_line(j.commits)}", "",
              t.CLAIMS_HEAD.format(alpha=ALPHA, margin=EQUIVALENCE_MARGIN,
                                   secondary=len(j.paper.secondary_cells),
                                   family=t.CLAIMS_FAMILY.format(n=family) if family else "")]
    lines += [_verdict_line(v, j, mse) for v in j.verdicts]
    if j.secondary:
        lines += ["", _secondary_line(j)]
    if j.sweep:
        lines += ["", _sweep_line(j)]
    lines += ["", power_line(j, study)]
    lines += _equal_tracking_lines(j, a.agg.groups)
    lines += _training_lines(a)
    lines += _early_lines(a) if full else []
    lines += _learning_lines(j)
    lines += _correlation_lines(a) if full else []
    lines += machine_time_lines(a, study)
    return lines



def _verdict_line(v: Verdict, j: Judgement, mse: Callable[..., str]) -> str:
    c, n = v.claim, v.numbers
    if v.outcome == "not run yet":
        return t.NOT_RUN.format(subject=c.subject)
    if c.kind == "most":
        seeds = f"{n['seeds']} seed" + "s" * (n["seeds"] != 1)
        if v.outcome == "not evaluated":
            return t.NOT_EVALUATED[c.key].format(subject=c.subject, seeds=seeds)
        return t.CLAIM[c.key].format(subject=c.subject, verdict=t.VERDICT.format(
            outcome=v.outcome, seeds=seeds) + compares(j, j.commits), higher=n["higher"],
            total=n["total"],
            higher_holm=n["higher_holm"], lower=n["lower"], lower_raw=n["lower_raw"],
            worst=n["worst"])
    assert c.cell is not None and c.other is not None
    x, y = j.values(c.cell, c.subject), j.values(c.cell, c.other)
    # The claim's seeds name the paper's method first, then the baseline.
    first, second = (c.subject, c.other) if c.subject == METHOD else (c.other, c.subject)
    seeds = t.SEEDS_TWO.format(n_subject=len(j.values(c.cell, first)), subject=first,
                               n_other=len(j.values(c.cell, second)), other=second)
    verdict = t.VERDICT.format(outcome=v.outcome, seeds=seeds) + compares(j, [first, second])
    common = {"subject": c.subject, "other": c.other, "verdict": verdict}
    cells = j.paper.cell(c.cell)[1]
    paper = {"paper_x": pm(*cells[c.subject], 2), "paper_y": pm(*cells[c.other], 2)} \
        if c.subject in cells and c.other in cells else {}
    if v.outcome == "not evaluated":
        return t.NOT_EVALUATED[c.key].format(**common, **paper,
                                             cell=f"{c.cell[0]}:{c.cell[1]:g}")
    short = [f"`{m}`: {note}" for m in (first, second)
             if (note := provisional(j.plan, j.counts, m))] if c.cell == PRIMARY_CELL else []
    if short:
        common["verdict"] += t.PROVISIONAL.format(text="; ".join(short))
    if c.kind == "near":
        groups = "; ".join(t.CLAIM_GROUP.format(
            group=g, subject=c.subject, x=mse(c.cell, c.subject, f"reward_{g}", 2),
            other=c.other, y=mse(c.cell, c.other, f"reward_{g}", 2), outcome=word)
            for g, word in n["groups"].items())
        return t.CLAIM[c.key].format(**common, groups=groups)
    w = n["welch"]
    # Printed as the paper's method minus its comparator, as the plans and the secondary
    # cells write it, whichever of the two the claim says has fewer crashes.
    sign = 1 if first == c.subject else -1
    low, high = sorted((sign * w.low + 0.0, sign * w.high + 0.0))  # + 0.0: no "-0.0"
    difference = t.DIFFERENCE.format(first=first, second=second,
                                     difference=sign * w.difference + 0.0, low=low, high=high,
                                     p=w.p)
    if n["p_holm"] is not None:
        difference += t.HOLM_P[n["holm_over"]].format(family=n["holm_family"], p=n["p_holm"])
    perm_p, exact = n["permutation"]
    # The flag is the pooled ρ of the baseline's and the method's runs: their comparison's.
    flag = j.learning_flag if c.cell == PRIMARY_CELL and {c.subject, c.other} == \
        {BASELINE, METHOD} else None
    return t.CLAIM[c.key].format(
        **common, **paper, x=mse(c.cell, c.subject), y=mse(c.cell, c.other),
        difference=difference,
        permutation=t.PERMUTATION.format(kind=t.PERMUTATION_KIND[exact], p=perm_p),
        lean=t.LEAN[n["lean"]] if v.outcome == "inconclusive" else "",
        se="smaller" if n["smaller_se"] else "larger",
        runs_x=", ".join(f"{v:.0f}" for v in x), runs_y=", ".join(f"{v:.0f}" for v in y),
        flag="" if flag is None else t.LEARNING_FLAG.format(
            rho=flag["rho"], p=flag["p"], runs=flag["runs"], pooled=POOLED))


def _sweep_line(j: Judgement) -> str:
    assert j.sweep is not None
    parts, tested, fewer, more = [], 0, 0, 0
    judged_points = [p for p in j.sweep if not math.isnan(p.p)]
    adjusted = holm([p.p for p in judged_points])
    fewer_holm = sum(q < ALPHA and p.outcome == "holds"
                     for p, q in zip(judged_points, adjusted, strict=True))
    more_holm = sum(q < ALPHA and p.outcome != "holds"
                    for p, q in zip(judged_points, adjusted, strict=True))
    for point in j.sweep:
        if math.isnan(point.p):
            judged = t.SWEEP_ONE_RUN if len(point.values) < 2 else t.SWEEP_NO_SPREAD
        else:
            judged = f"p = {point.p:.2f}, " + t.SWEEP_WORDS.get(point.outcome,
                                                              t.SWEEP_NO_DIFFERENCE)
            tested += 1
            fewer += point.outcome == "holds"
            more += point.outcome not in ("holds", "inconclusive")
        runs = ("; runs " + ", ".join(f"{v:.1f}" for v in point.values)
                if 1 < len(point.values) <= LISTED_RUNS else "")
        parts.append(t.SWEEP_POINT.format(tau=point.tau, method=point.method,
                                          mse=pm(*mean_se(point.values), 1),
                                          n=len(point.values), runs=runs, judged=judged))
    return t.SWEEP.format(cell_text=cell_text(PRIMARY_CELL), baseline=BASELINE,
                          mse=pm(*j.summary(PRIMARY_CELL, BASELINE), 1), alpha=ALPHA,
                          points="; ".join(parts), fewer=fewer, tested=tested, more=more,
                          fewer_holm=fewer_holm, more_holm=more_holm,
                          commits=compares(j, [BASELINE, *(p.method for p in j.sweep)]))


def _plan_line(j: Judgement) -> str:
    """Whether the study was pre-registered, and where the analysis departs from the plan."""
    if j.plan is None:
        return t.NO_PLAN
    return t.PLAN.format(
        primary=cell_text(j.plan.primary_cell), secondary=len(j.plan.secondary_cells),
        seeds=", ".join(f"{m} {n}" for m, n in j.plan.seeds.items()),
        departures="; ".join(j.departures) or t.NO_DEPARTURE)


def _secondary_line(j: Judgement) -> str:
    """The proposed method against the baseline in each secondary cell, Holm over them."""
    cells = [t.SECONDARY_CELL.format(cell_text=cell_text(s.cell), difference=s.welch.difference,
                                     low=s.welch.low, high=s.welch.high, p=s.welch.p,
                                     p_holm=s.p_holm, paper=s.paper_difference)
             for s in j.secondary]
    return t.SECONDARY.format(
        method=METHOD, baseline=BASELINE, n=len(j.secondary), cells="; ".join(cells),
        raw=sum(s.welch.p < ALPHA for s in j.secondary),
        holm=sum(s.p_holm < ALPHA for s in j.secondary),
        same=sum((s.welch.difference < 0) == (s.paper_difference < 0) for s in j.secondary),
        commits=compares(j, [METHOD, BASELINE]))


def _equal_tracking_lines(j: Judgement, groups: list[str]) -> list[str]:
    """Per cell, the line fit's and the ANCOVA's difference at equal tracking and their reading."""
    if not j.equal:
        return []

    def ci(r: dict) -> str:
        low, high = r["difference_ci_low"], r["difference_ci_high"]
        if math.isnan(low) or math.isnan(high):  # too few runs to resample
            return t.NO_INTERVAL
        return f"[{low:+.1f}, {high:+.1f}]"

    parts = []
    for e in j.equal:
        line, fit = e.line, e.ancova
        if line is None:
            diff, interval, raw = "-", "", "-"
        else:
            diff = pm(line["difference"], line["difference_se"], 1, sign=True)
            interval, raw = ci(line), pm(line["raw_difference"], line["raw_difference_se"], 1,
                                         sign=True)
        ancova = t.NO_ANCOVA if fit is None or math.isnan(fit["ci_low"]) else t.ANCOVA_FIT.format(
            difference=fit["difference"], low=fit["ci_low"], high=fit["ci_high"],
            raw=fit["raw_difference"])
        text = t.EQUAL_CELL.format(
            cell_text=cell_text(e.cell), difference=diff, ci=interval, raw=raw,
            line_reading=e.line_reading, ancova=ancova, ancova_reading=e.ancova_reading,
            reading=e.reading)
        if line is not None and line["difference"] < 0 \
                and line["raw_difference"] <= -2 * line["raw_difference_se"]:
            text += t.EQUAL_KEPT.format(kept=100 * line["difference"] / line["raw_difference"])
        parts.append(text)
    return ["", t.EQUAL.format(groups=" + ".join(groups)), "; ".join(parts) + ".", ""]


def _learning_lines(j: Judgement) -> list[str]:
    """Spearman ρ of walk start with crashes, and the tail-trend check, in the primary cell."""
    if not j.walk and not j.trends:
        return []
    # The methods the orderings and the rewards claim compare (the quad's: with rnd).
    compared = primary_first({m for c in j.paper.claims if c.kind != "most"
                              for m in (c.subject, c.other) if m is not None})
    order = [*compared, POOLED]
    shown = sorted((r for r in j.walk if r["method"] in order),
                   key=lambda r: order.index(r["method"]))
    walk = ", ".join(t.LEARNING_WALK.format(**r) for r in shown) or "-"
    trends = []
    for method in compared:
        rows = [r for r in j.trends if r["method"] == method and r["converged"] is not None]
        if rows:
            trends.append(t.LEARNING_TREND.format(
                method=method, runs=len(rows), converged=sum(r["converged"] for r in rows),
                rising=sum(r["rising"] for r in rows)))
    return [t.LEARNING.format(cell_text=cell_text(PRIMARY_CELL), walk=walk,
                              walk_tracking=WALK_TRACKING,
                              share=100 * TAIL_SHARE, band=100 * TAIL_BAND,
                              trends="; ".join(trends) or "-"), ""]


def _training_lines(a: Analysis) -> list[str]:
    """The curriculum's turn and level beside the fear diagnostics, per method."""
    if not a.terrain:
        return []
    terrain = {r["method"]: r for r in a.terrain}
    fear = {r["method"]: r for r in a.fear} if a.fear_variants else {}
    lines = [t.TRAINED.format(preset=PRIMARY_CELL[0], levels=preset_levels()[PRIMARY_CELL[0]]), "",
             t.TRAINED_HEADER.format(fear=" | ".join(h for _, h in FEAR_COLUMNS)),
             md_rule(4 + len(FEAR_COLUMNS))]
    for method in primary_first(terrain):
        r = terrain[method]
        turn = pm(r["turn_mean"], r["turn_se"], 1)
        turned, seeds = r["turned_runs"], r["seeds"]
        low, high = r["turn_min"], r["turn_max"]
        notes = [f"{low:.0f}–{high:.0f}"] if turned > 1 and low != high else []
        notes += [t.TURNED.format(turned=turned, seeds=seeds)] if turned < seeds else []
        turn += f" ({'; '.join(notes)})" if notes else ""
        f = fear.get(method, {})
        cells = [pm(f[f"{k}_mean"], f[f"{k}_se"], 2) if f"{k}_mean" in f else "-"
                 for k, _ in FEAR_COLUMNS]
        lines.append(md_row(method, seeds, turn,
                            pm(r["terrain_level_mean"], r["terrain_level_se"], 2), *cells))
    return [*lines, ""]


def _early_lines(a: Analysis) -> list[str]:
    """The baseline's and the method's walk reward and crashes before the primary cell's tail."""
    found: dict[int, dict[str, list[tuple[float, float]]]] = {}
    if WALK_GROUP not in a.agg.groups:
        return []
    for r in a.early_rows:
        if r["method"] in (BASELINE, METHOD) and (r["terrain"], r["goal_period"]) == PRIMARY_CELL:
            found.setdefault(r["iteration"], {}).setdefault(r["method"], []).append(
                (r[f"reward_{WALK_GROUP}"], r["crashes"]))
    if not found:
        return []

    def spread(values: list[float], digits: int) -> str:
        values = [v for v in values if not math.isnan(v)]  # a run not evaluated there
        if not values:
            return "-"
        return (f"{statistics.median(values):.{digits}f} "
                f"({min(values):.{digits}f}–{max(values):.{digits}f})")

    methods = [m for m in (BASELINE, METHOD) if any(m in v for v in found.values())]
    lines = [t.BEFORE_TAIL.format(cell_text=cell_text(PRIMARY_CELL)), "",
             md_row("iteration", *(f"{m} {WALK_GROUP} reward" for m in methods),
                    *(f"{m} crashes" for m in methods)),
             md_rule(1 + 2 * len(methods))]
    for it in sorted(found):
        at = found[it]
        cells = [spread([b for b, _ in at[m]], 2) if m in at else "-" for m in methods]
        cells += [spread([c for _, c in at[m]], 0) if m in at else "-" for m in methods]
        lines.append(md_row(it, *cells))
    return [*lines, ""]


def _correlation_lines(a: Analysis) -> list[str]:
    ranges: dict[str, dict[str, list[float]]] = {}
    for r in a.correlations:
        if r["method"] in (BASELINE, METHOD) and not math.isnan(r["pearson_r"]):
            ranges.setdefault(r["group"], {}).setdefault(r["method"], []).append(r["pearson_r"])
    if not ranges:
        return []
    parts = [t.CORRELATION.format(group=g, ranges=", ".join(
        f"{m} {min(v):+.2f} to {max(v):+.2f}" for m, v in sorted(ranges[g].items())))
        for g in sorted(ranges)]
    return [t.CORRELATIONS.format(parts="; ".join(parts)), ""]
