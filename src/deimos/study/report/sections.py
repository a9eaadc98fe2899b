"""The sections of ``report.md``, in order, each rendered from an :class:`Analysis`.

A section is its markdown lines and the tables it shows (CSV name -> rows, written beside
``report.md``); figures are drawn into the study directory as the section names them. A section
without data gives no lines and no table. The prose is :mod:`deimos.study.report.templates`'.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from deimos.study.analysis.analyse import Analysis
from deimos.study.analysis.commits import commit_table
from deimos.study.analysis.equal_tracking import MIN_BOOTSTRAP_BASELINE
from deimos.study.analysis.fear_thresholds import TAIL
from deimos.study.analysis.learning import EXACT_SPEARMAN, TAIL_BAND, TAIL_SHARE
from deimos.study.analysis.stats import PAPER_POINTS
from deimos.study.analysis.training import FEAR_QUANTITIES
from deimos.study.definition import BASELINE, PRIMARY_CELL, WALK_TRACKING
from deimos.study.grid.rescore import CSV_NAME
from deimos.study.report import figures
from deimos.study.report import templates as t
from deimos.study.report.figures import image, save
from deimos.study.report.tables import md_row, md_rule, pm, preset_levels

__all__ = ["FEAR_MAP_CHECKPOINTS", "SECTIONS", "Section", "preset_levels"]


class Section(NamedTuple):
    """A section's markdown lines and its tables (CSV file stem -> rows)."""

    lines: list[str]
    tables: dict[str, list[dict]]


_EMPTY = Section([], {})


def _signed(value: float) -> str:
    """``value`` with a sign and 2 decimals; a rounding -0.00 shows as +0.00."""
    return pm(value, math.nan, 2, sign=True)


def head(a: Analysis) -> Section:
    """The title, how the numbers are aggregated, and the warnings."""
    lines = [t.TITLE.format(study=a.root), "", t.INTRO, ""]
    if a.data.warnings:
        lines += [t.WARNINGS, "", *(f"- {w}" for w in a.data.warnings),
                  *([f"- {t.LEFT_OUT.format(min_points=a.data.min_points)}"]
                    if a.data.min_points else []), ""]
    return Section(lines, {})


def runs(a: Analysis) -> Section:
    """Per method: its runs, how many finished, how many the plan asks for, and their commits."""
    rows = commit_table(a.data.configs, a.data.finished, a.plan.seeds if a.plan else None)
    lines = [t.RUNS, "", t.RUNS_TEXT, "", t.RUNS_HEADER, "|---|---|---|---|---|"]
    lines += [f"| {r['method']} | {r['runs']} ({r['finished']}) | {r['planned'] or '-'} | "
              f"{r['seeds'] or '-'} | {r['commits'] or '-'} |" for r in rows]
    return Section([*lines, ""], {"table_commits": rows})


def paper(a: Analysis) -> Section:
    """One table per cell: the paper aggregate of crashes and rewards, mean ± SE."""
    groups = a.agg.groups
    lines = []
    rows = {(r["terrain"], r["goal_period"], r["method"]): r for r in a.paper}
    for cell in sorted(a.agg.crashes):
        lines += [t.CELL.format(terrain=cell[0], period=cell[1]), "",
                  md_row("method", "seeds", "crashes ± SE",
                         *(f"{g} reward (0–10) ± SE" for g in groups)),
                  md_rule(3 + len(groups))]
        for s in a.agg.methods:
            r = rows.get((*cell, s))
            if r is None:
                continue
            cells = [pm(r["crashes_mean"], r["crashes_se"], 2)]
            cells += [pm(r[f"reward_{g}_mean"], r[f"reward_{g}_se"], 3) for g in groups]
            lines.append(md_row(s, r["seeds"], *cells))
        lines.append("")
    return Section(lines, {"table_paper": a.paper})


def robust(a: Analysis) -> Section:
    """IQM, bootstrap CI and P(improvement) per cell and method, and the box plot."""
    lines = [t.ROBUST, "", t.ROBUST_TEXT.format(reference=a.reference), "",
             "| terrain | T | method | IQM | 95 % CI | P(improvement) |",
             "|---|---|---|---|---|---|"]
    for r in a.robust:
        poi, low, high = r["p_improvement"], r["ci_low"], r["ci_high"]
        ci = "-" if math.isnan(low) else f"[{low:.2f}, {high:.2f}]"  # one seed: none
        lines.append(f"| {r['terrain']} | {r['goal_period']} | {r['method']} | {r['iqm']:.2f} | "
                     f"{ci} | {'-' if poi is None else f'{poi:.2f}'} |")
    plot = figures.crashes_boxplot(a.agg.crashes, a.agg.methods, a.root / "crashes_boxplot.png")
    lines += ["", t.BOXPLOT, "", image(plot), ""]
    return Section(lines, {"table_robust": a.robust})


def per_run(a: Analysis) -> Section:
    """Each run's aggregates per cell beside its terrain level, the figure, the correlations."""
    crashes, rewards = a.agg.crashes, a.agg.rewards
    cells = sorted(crashes)
    runs = sorted({run for cell in cells for run in crashes[cell]})
    if not runs:
        return _EMPTY
    groups = sorted(rewards)
    rows = {(r["terrain"], r["goal_period"], r["method"], r["seed"]): r for r in a.runs}
    lines = [t.PER_RUN, "", t.PER_RUN_TEXT, "",
             md_row("method", "seed", *(f"crashes {c[0]}, T = {c[1]} s" for c in cells),
                    *(f"{g} reward (0–10)" for g in groups), "terrain level (train)",
                    "lowest level at"),
             md_rule(len(cells) + len(groups) + 4)]
    for run in runs:
        counts = [f"{crashes[c][run]:.1f}" if run in crashes[c] else "-" for c in cells]
        means = []
        for g in groups:
            vals = [rewards[g][c][run] for c in cells if run in rewards[g].get(c, {})]
            means.append(f"{sum(vals) / len(vals):.2f}" if vals else "-")
        row = next(rows[(*c, *run)] for c in cells if (*c, *run) in rows)
        level, turn = row["train_terrain_level"], row["train_lowest_level_iteration"]
        terrain = "-" if math.isnan(level) else f"{level:.2f}"
        lowest = "-" if turn is None else str(turn)
        lines.append(md_row(*run, *counts, *means, terrain, lowest))
    tables = {"table_runs": a.runs}
    if groups:
        name = figures.crashes_vs_reward(crashes, rewards, a.root / "crashes_vs_reward.png")
        lines += ["", f"![{name}]({name})"]
        lines += _correlation_lines(a, cells)
        tables["table_correlations"] = a.correlations
    return Section([*lines, ""], tables)


def _correlation_lines(a: Analysis, cells: list) -> list[str]:
    lines = ["", t.CORRELATION_TEXT, "",
             md_row("method", "group", "runs (most in a cell)",
                    *(f"{c[0]}, T = {c[1]} s" for c in cells)),
             md_rule(3 + len(cells))]
    by_row: dict[tuple[str, str], list[dict]] = {}
    for r in a.correlations:
        by_row.setdefault((r["method"], r["group"]), []).append(r)
    for (m, g), rows in by_row.items():
        values = ["-" if math.isnan(r["pearson_r"]) else f"{r['pearson_r']:.2f}" for r in rows]
        lines.append(md_row(m, g, max(r["runs"] for r in rows), *values))
    return lines


def equal_tracking(a: Analysis) -> Section:
    """Per cell, each method's crashes against the baseline's at the same goal rewards."""
    if a.equal_tracking is None:
        return _EMPTY
    table, undetermined = a.equal_tracking
    lines = [t.EQUAL_TRACKING, "",
             t.EQUAL_TRACKING_TEXT.format(groups=", ".join(a.agg.groups), baseline=BASELINE,
                                          reps=a.reps, min_baseline=MIN_BOOTSTRAP_BASELINE), "",
             "| terrain | T | method | runs | residual per evaluation ± SE | difference ± SE | "
             "95 % interval | raw difference ± SE | inside range |",
             "|---|---|---|---|---|---|---|---|---|"]
    shown_rows = [((r["terrain"], r["goal_period"]), r) for r in table]
    shown_rows += [(cell, None) for cell in undetermined]
    for cell, r in sorted(shown_rows, key=lambda item: item[0]):
        if r is None:
            lines.append(f"| {cell[0]} | {cell[1]} | - | - | "
                         f"{t.UNDETERMINED.format(baseline=BASELINE)} | - | - | - | - |")
            continue
        shown = ["-", "-", "-"] if r["method"] == BASELINE else [
            pm(r["difference"], r["difference_se"], 2, sign=True),
            "-" if math.isnan(r["difference_ci_low"])
            else f"[{_signed(r['difference_ci_low'])}, {_signed(r['difference_ci_high'])}]",
            pm(r["raw_difference"], r["raw_difference_se"], 2, sign=True)]
        lines.append(md_row(*cell, r["method"], r["runs"],
                            pm(r["residual_mean"], r["residual_se"], 2, sign=True), *shown,
                            f"{r['inside_range']:.2f}"))
    tables = {"table_equal_tracking": table}
    if a.ancova:
        lines += ["", t.ANCOVA_TEXT.format(groups=", ".join(a.agg.groups), baseline=BASELINE),
                  "", "| terrain | T | method | runs | difference ± SE | 95 % interval | df | "
                  "raw difference |", "|---|---|---|---|---|---|---|---|"]
        for r in a.ancova:
            interval = "-" if math.isnan(r["ci_low"]) else (
                f"[{_signed(r['ci_low'])}, {_signed(r['ci_high'])}]")
            lines.append(f"| {r['terrain']} | {r['goal_period']} | {r['method']} | "
                         f"{r['runs']} + {r['baseline_runs']} | "
                         f"{pm(r['difference'], r['difference_se'], 2, sign=True)} | "
                         f"{interval} | {r['df']} | {_signed(r['raw_difference'])} |")
        tables["table_ancova"] = a.ancova
    return Section([*lines, ""], tables)


def learning(a: Analysis) -> Section:
    """Per run in the primary cell: walk start, crashes, tail trend; and Spearman's ρ."""
    if not a.learning:
        return _EMPTY

    def num(v: float, digits: int = 1) -> str:
        return "-" if math.isnan(v) else f"{v:+.{digits}f}"

    lines = [t.LEARNING_SECTION.format(terrain=PRIMARY_CELL[0], period=PRIMARY_CELL[1]), "",
             t.LEARNING_TEXT.format(share=100 * TAIL_SHARE, band=100 * TAIL_BAND,
                                    exact=EXACT_SPEARMAN, walk_tracking=WALK_TRACKING), "",
             "| method | seed | walk start | crashes | tail from (points) | largest departure | "
             "slope per 100 iterations [95 %] | within | rising | converged |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in a.learning:
        if r["converged"] is None:
            check = ["-", "-", "-", "-", "-", "-"]
        else:
            check = [f"{r['tail_from']} ({r['tail_points']})", f"{r['max_deviation']:.2f}",
                     f"{num(r['slope_per_100'])} [{num(r['slope_low_per_100'])}, "
                     f"{num(r['slope_high_per_100'])}]",
                     *("yes" if r[k] else "no" for k in ("within", "rising", "converged"))]
        walk = "-" if r["walk_start"] is None else str(r["walk_start"])
        lines.append(md_row(r["method"], r["seed"], walk, f"{r['crashes']:.1f}", *check))
    tables = {"table_learning": a.learning}
    if a.walk:
        lines += ["", "| runs of | runs | Spearman ρ | p |", "|---|---|---|---|"]
        lines += [f"| {r['method']} | {r['runs']} | {r['rho']:+.2f} | {r['p']:.3f} |"
                  for r in a.walk]
        tables["table_walk"] = a.walk
    return Section([*lines, ""], tables)


def early(a: Analysis) -> Section:
    """The evaluations before the tail, per run, in the primary cell (else the first)."""
    points, groups = a.early, a.agg.groups
    shown = [cell for cell in sorted(points) if any(points[cell].values())]
    if not groups or not shown:
        return _EMPTY
    cell = PRIMARY_CELL if PRIMARY_CELL in shown else shown[0]
    runs = points[cell]
    iterations = sorted({p[0] for pts in runs.values() for p in pts})
    lines = [t.EARLY.format(terrain=cell[0], period=cell[1]), "",
             t.EARLY_TEXT.format(points=PAPER_POINTS, groups=", ".join(groups)), "",
             md_row("method", "seed", *(f"iteration {it}" for it in iterations)),
             md_rule(2 + len(iterations))]
    for run in sorted(runs):
        at = {it: (crashes, rewards) for it, crashes, rewards in runs[run]}
        cells = ["-" if it not in at else f"{at[it][0]:.0f} ("
                 + ", ".join(f"{r:.2f}" for r in at[it][1]) + ")" for it in iterations]
        lines.append(md_row(*run, *cells))
    return Section([*lines, ""], {"table_early": a.early_rows})


def final(a: Analysis) -> Section:
    """The final policies' table; none where no run has ``final_eval.jsonl``."""
    if not a.final:
        return _EMPTY
    groups = a.data.finals.goal_groups()
    lines = [t.FINAL, "", t.FINAL_TEXT, "",
             md_row("terrain", "T", "method", "seeds", "crashes ± SE",
                    *(f"{g} reward (0–1) ± SE" for g in groups)),
             md_rule(5 + len(groups))]
    for r in a.final:
        cells = [pm(r["crashes_mean"], r["crashes_se"], 2)]
        cells += [pm(r[f"reward_{g}_mean"], r[f"reward_{g}_se"], 3) for g in groups]
        lines.append(md_row(r["terrain"], r["goal_period"], r["method"], r["seeds"], *cells))
    return Section([*lines, ""], {"table_final": a.final})


def training(a: Analysis) -> Section:
    """Training crashes and goal rewards per iteration (``training_curves.png``)."""
    fig = figures.training_figure(a.curves)
    if fig is None:
        return _EMPTY
    return Section([t.TRAINING, "", t.TRAINING_TEXT, "",
                    image(save(fig, a.root / "training_curves.png")), ""], {})


def terrain(a: Analysis) -> Section:
    """The training curriculum's level per method (``terrain_levels.png``) and its table."""
    fig = figures.terrain_figure(a.curves)
    if fig is None:
        return _EMPTY
    levels = preset_levels()
    lines = [t.TERRAIN, "", t.TERRAIN_TEXT.format(**levels), "",
             "| method | seeds | terrain level, last 10 % ± SE | iteration of the lowest level "
             "± SE |", "|---|---|---|---|"]
    for r in a.terrain:
        lines.append(f"| {r['method']} | {r['seeds']} | "
                     f"{pm(r['terrain_level_mean'], r['terrain_level_se'], 2)} | "
                     f"{pm(r['turn_mean'], r['turn_se'], 1)} |")
    return Section([*lines, "", image(save(fig, a.root / "terrain_levels.png")), ""],
                   {"table_terrain": a.terrain})


def fear(a: Analysis) -> Section:
    """Fear-network diagnostics of the fear methods (``fear_diagnostics.png``) and a table."""
    fig = figures.fear_figure(a.curves, a.fear_variants)
    if fig is None:
        return _EMPTY
    shown = [(key, label) for key, label in FEAR_QUANTITIES
             if a.fear and f"{key}_mean" in a.fear[0]]
    lines = [t.FEAR, "", t.FEAR_TEXT.format(baseline=BASELINE), "",
             md_row("method", "seeds", *(label for _, label in shown)),
             md_rule(2 + len(shown))]
    for r in a.fear:
        cells = [pm(r[f"{key}_mean"], r[f"{key}_se"], 3) for key, _ in shown]
        lines.append(md_row(r["method"], r["seeds"], *cells))
    return Section([*lines, "", image(save(fig, a.root / "fear_diagnostics.png")), ""],
                   {"table_fear": a.fear})


def thresholds(a: Analysis) -> Section:
    """The collected runs' fear at other thresholds, per method, mean ± SE over seeds."""
    lines = []
    for variant, s in a.thresholds.items():
        seeds = f"{s.seeds} seed{'s' if s.seeds != 1 else ''}"
        lines += [t.THRESHOLDS_METHOD.format(method=variant, seeds=seeds,
                                             share=pm(*s.state_share, 2)), "",
                  "| τ | pass | fallback | mixed |", "|---|---|---|---|"]
        for tau, cells in s.fractions.items():
            lines.append(md_row(f"{tau:g}", *(pm(m, se, 2) for m, se in cells)))
        lines.append("")
    if not lines:
        return _EMPTY
    return Section([t.THRESHOLDS, "", t.THRESHOLDS_TEXT.format(csv=CSV_NAME, tail=TAIL), "",
                    *lines], {})


FEAR_MAP_CHECKPOINTS = 4
"""Checkpoints per fear-map figure in the report (evenly spread over the run)."""


def fear_maps(a: Analysis) -> Section:
    """Per fear method, the fear maps of one seed's checkpoints over training.

    Only where run directories hold checkpoints (``<run>/checkpoints/model_*.pt``; collected
    results do not): the lowest such seed of each method, :data:`FEAR_MAP_CHECKPOINTS`
    checkpoints evenly spread, a coarse grid and short rollouts to keep the cost small.
    """
    from deimos.study.analysis.training import fear_methods

    shown = []
    for variant in (a.root / m for m in fear_methods(a.data.samplers)):
        runs = sorted((int(p.name[4:]), p) for p in variant.glob("seed*")
                      if p.name[4:].isdigit() and any((p / "checkpoints").glob("model_*.pt")))
        if not runs:
            continue
        from deimos.viz.fearmap import FearMapConfig, write_fear_maps

        seed, run = runs[0]
        path = write_fear_maps(FearMapConfig(
            checkpoint=str(run), out=str(a.root / f"fear_maps_{variant.name}.png"),
            resolution=25, max_checkpoints=FEAR_MAP_CHECKPOINTS, rollout_seconds=3.0))
        shown += [f"{variant.name}, seed {seed}:", "", image(path.name), ""]
    if not shown:
        return _EMPTY
    return Section([t.FEAR_MAPS, "", t.FEAR_MAPS_TEXT, "", *shown], {})


def claims(a: Analysis) -> Section:
    """The paper's claims judged on the study, as in the README block.

    Where the baseline or the proposed method has fewer than two runs in the main cell, what
    has finished instead; none where the claims cannot be judged for another reason.
    """
    from deimos.study.report.claims import claim_lines
    from deimos.study.report.main_cell import under_way

    waiting = under_way(a)
    if waiting is not None:
        return Section([t.CLAIMS, "", *waiting], {}) if waiting else _EMPTY
    try:
        judgement = a.judgement
    except ValueError:
        return _EMPTY
    return Section([t.CLAIMS, "", t.CLAIMS_TEXT, "",
                    *claim_lines(a, judgement, a.root / "report.md", boxplot=False), ""], {})


SECTIONS: tuple[Callable[[Analysis], Section], ...] = (
    head, runs, paper, robust, per_run, equal_tracking, early, learning, final, training, terrain,
    fear,
    thresholds, fear_maps, claims)
"""The sections of ``report.md``, in order."""


def render(a: Analysis) -> tuple[list[str], dict[str, list[dict]]]:
    """``report.md``'s lines and every table it shows, drawing its figures on the way."""
    lines: list[str] = []
    tables: dict[str, list[dict]] = {}
    for section in SECTIONS:
        found = section(a)
        lines += found.lines
        tables.update(found.tables)
    return lines, tables

