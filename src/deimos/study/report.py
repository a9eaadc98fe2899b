"""``deimos report``: a study's evaluation series aggregated as in the paper, plus robust stats.

The paper's table (rolling 5, then the sum of the last 10, mean ± SE over seeds) and rliable's
IQM, bootstrap CI and probability of improvement per cell (:mod:`deimos.study.stats`); the
final-policy table from each run's ``final_eval.jsonl`` (5x each cell's env-steps). Then, so
that a safer method can be told from a slower one: each run's crashes beside its goal reward
(:mod:`deimos.study.per_run`) and against Uniform's at equal goal reward
(:mod:`deimos.study.equal_tracking`), and the early evaluations that say when each run began
to walk (:mod:`deimos.study.early_evaluations`); training curves, terrain level and fear
diagnostics from each run's ``progress.csv`` (:mod:`deimos.study.training_sections`); each
DEIMOS run's fear at other thresholds (:mod:`deimos.study.fear_thresholds`); and, where run
directories hold checkpoints, fear maps over training (:mod:`deimos.viz.fearmap`).
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.study.early_evaluations import report_section as early_section
from deimos.study.equal_tracking import report_section as equal_tracking_section
from deimos.study.evaluations import aggregates, goal_groups, load_evals, short_series
from deimos.study.figures import image, pyplot, save
from deimos.study.per_run import report_section as per_run_section
from deimos.study.stats import (
    bootstrap_ci,
    iqm,
    mean_se,
    paper_aggregate,
    probability_of_improvement,
)
from deimos.study.tables import pm, write_csv
from deimos.study.training_logs import fear_methods, training_curves
from deimos.study.training_sections import fear_section, terrain_section, training_section

__all__ = [
    "bootstrap_ci",
    "iqm",
    "load_evals",
    "mean_se",
    "paper_aggregate",
    "probability_of_improvement",
    "write_report",
]


REPORT_OUTPUTS = ("table_*.csv", "crashes_boxplot.png", "crashes_vs_reward.png",
                  "training_curves.png", "terrain_levels.png", "fear_diagnostics.png",
                  "fear_maps_*.png")
"""Glob patterns of the files a report writes beside ``report.md``; any it does not rewrite
this time are an earlier report's and are removed."""


def _check_runs(study: Path, warnings: list[str]) -> None:
    """Refuse runs of several tasks (a report is per task); warn of unfinished runs."""
    tasks: dict[str, list[str]] = {}
    for path in sorted(study.glob("*/seed*/config.json")):
        run = f"{path.parent.parent.name}/{path.parent.name}"
        try:
            task = str(json.loads(path.read_text()).get("task"))
        except (OSError, ValueError):
            warnings.append(f"{path}: not a readable config.json")
            continue
        tasks.setdefault(task, []).append(run)
        if not (path.parent / "done.json").exists():
            warnings.append(f"{run} is unfinished (no done.json): its numbers may still change")
    if len(tasks) > 1:
        raise ValueError(f"{study} holds runs of {len(tasks)} tasks, and a report is per task: "
                         + "; ".join(f"{t}: {', '.join(runs)}" for t, runs in tasks.items()))


def write_report(study: str | Path, reference: str = "deimos", min_points: int = 0) -> Path:
    """Write ``report.md``, CSV tables and PNG figures into the study directory.

    Runs whose evaluation series in a cell has fewer than ``min_points`` points are left out of
    that cell. Skipped lines and unequal or short series are listed under "Warnings" and
    printed to standard error.
    """
    study = Path(study)
    # Tables and figures from an earlier report that this one does not rewrite (a section
    # without data now) are removed at the end, so that no reader (the README block, someone
    # browsing the folder) takes them for new.
    earlier = {p: _identity(p) for pattern in REPORT_OUTPUTS for p in study.glob(pattern)}
    warnings: list[str] = []
    _check_runs(study, warnings)
    rows = load_evals(study, warnings=warnings)
    if not rows:
        raise ValueError(f"no evaluation records under {study} (<method>/seed<k>/eval.jsonl)")
    excluded = short_series(rows, min_points, warnings)
    rows = [r for r in rows if ((r["terrain"], r["goal_period"]), (r["sampler"], r["seed"]))
            not in excluded]
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    groups = goal_groups(rows)
    crashes = aggregates(rows, "crashes")
    rewards = {g: aggregates(rows, f"goal_reward/{g}") for g in groups}
    samplers = sorted({r["sampler"] for r in rows})
    lines = [f"# Study report: {study}", "",
             "Per run and cell, the evaluation series got a rolling average (window 5) and the "
             "last 10 values were summed (paper, app. 7.2.3); mean ± SE over seeds. Crashes: the "
             "sum of 10 rolled crash counts. Rewards: the sum of 10 rolled goal rewards, each a "
             "fraction of its maximum (0 to 1), so a reward column runs from 0 to 10.", ""]
    if warnings:
        lines += ["## Warnings", "", *(f"- {w}" for w in warnings),
                  *([f"- runs with fewer than {min_points} points in a cell are left out of it"]
                    if min_points else []), ""]
    table_rows = []
    for cell in sorted(crashes):
        lines += [f"## terrain {cell[0]}, T = {cell[1]} s", "",
                  "| method | seeds | crashes ± SE | " + " | ".join(
                      f"{g} reward (0–10) ± SE" for g in groups) + " |",
                  "|---|---|---|" + "---|" * len(groups)]
        for s in samplers:
            vals = [v for (name, _), v in crashes[cell].items() if name == s]
            if not vals:
                continue
            m, se = mean_se(vals)
            cells = [pm(m, se, 2)]
            row = {"terrain": cell[0], "goal_period": cell[1], "method": s, "seeds": len(vals),
                   "crashes_mean": m, "crashes_se": se}
            for g in groups:
                rv = [v for (name, _), v in rewards[g].get(cell, {}).items() if name == s]
                rm, rse = mean_se(rv) if rv else (float("nan"), float("nan"))
                cells.append(pm(rm, rse, 3))
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
            lines.append(f"| {s} | {len(vals)} | " + " | ".join(cells) + " |")
            table_rows.append(row)
        lines.append("")
    write_csv(study / "table_paper.csv", table_rows)

    robust = []
    lines += ["## Robust statistics (crashes)", "",
              "IQM over seeds with a 95 % bootstrap CI; P(improvement) = P(reference has fewer "
              f"crashes than the method) with reference `{reference}`.", "",
              "| terrain | T | method | IQM | 95 % CI | P(improvement) |",
              "|---|---|---|---|---|---|"]
    for cell in sorted(crashes):
        ref = [v for (name, _), v in crashes[cell].items() if name == reference]
        for s in samplers:
            vals = [v for (name, _), v in crashes[cell].items() if name == s]
            if not vals:
                continue
            lo, hi = bootstrap_ci(vals)
            poi = probability_of_improvement(ref, vals) if ref and s != reference else None
            robust.append({"terrain": cell[0], "goal_period": cell[1], "method": s,
                           "iqm": iqm(vals), "ci_low": lo, "ci_high": hi,
                           "p_improvement": poi})
            lines.append(f"| {cell[0]} | {cell[1]} | {s} | {iqm(vals):.2f} | [{lo:.2f}, "
                         f"{hi:.2f}] | {'-' if poi is None else f'{poi:.2f}'} |")
    write_csv(study / "table_robust.csv", robust)
    lines += ["", "The paper aggregate of crashes over seeds, one box per method and cell:", "",
              image(_crashes_boxplot(study, crashes, samplers)), ""]
    lines += per_run_section(study, crashes, rewards)
    lines += equal_tracking_section(study, rows, groups)
    lines += early_section(study, rows, groups)

    curves = training_curves(study)
    lines += _final_section(study)
    lines += training_section(study, curves)
    lines += terrain_section(study, curves)
    lines += fear_section(study, curves)
    from deimos.study.fear_thresholds import report_section as fear_thresholds_section
    lines += fear_thresholds_section(study)
    lines += _fear_map_section(study)
    write_text_atomic(study / "report.md", "\n".join(lines).rstrip("\n") + "\n")
    for path, identity in earlier.items():
        if path.exists() and _identity(path) == identity:  # written atomically: a new inode
            path.unlink()
    return study / "report.md"


def _identity(path: Path) -> tuple[int, int]:
    """A file's inode and modification time: an atomic rewrite changes both."""
    st = path.stat()
    return st.st_ino, st.st_mtime_ns


def _final_section(study: Path) -> list[str]:
    """The final-policy table (also ``table_final.csv``); none where no run has the file."""
    records = load_evals(study, "final_eval.jsonl")
    if not records:
        return []
    runs: dict[tuple, dict[tuple[str, int], dict]] = defaultdict(dict)
    for r in records:  # a cell repeated within one run keeps its later record
        runs[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])] = r
    groups = goal_groups(records)
    lines = ["## Final policy (5x env-steps per cell)", "",
             "Each run's final policy, evaluated once per cell with `final_eval_factor` (5) times "
             "the cell's env-steps: crashes are that evaluation's count, rewards the mean goal "
             "reward as a fraction of its maximum (0 to 1); mean ± SE over seeds.", "",
             "| terrain | T | method | seeds | crashes ± SE | " + " | ".join(
                 f"{g} reward (0–1) ± SE" for g in groups) + " |",
             "|---|---|---|---|---|" + "---|" * len(groups)]
    table = []
    for cell in sorted(runs):
        for s in sorted({name for name, _ in runs[cell]}):
            recs = [r for (name, _), r in sorted(runs[cell].items()) if name == s]
            m, se = mean_se([r["crashes"] for r in recs])
            row = {"terrain": cell[0], "goal_period": cell[1], "method": s, "seeds": len(recs),
                   "crashes_mean": m, "crashes_se": se}
            cells = [pm(m, se, 2)]
            for g in groups:
                vals = [r[f"goal_reward/{g}"] for r in recs if f"goal_reward/{g}" in r]
                rm, rse = mean_se(vals) if vals else (float("nan"), float("nan"))
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
                cells.append(pm(rm, rse, 3))
            lines.append(f"| {cell[0]} | {cell[1]} | {s} | {len(recs)} | " + " | ".join(cells)
                         + " |")
            table.append(row)
    write_csv(study / "table_final.csv", table)
    return [*lines, ""]


FEAR_MAP_CHECKPOINTS = 4
"""Checkpoints per fear-map figure in the report (evenly spread over the run)."""


def _fear_map_section(study: Path) -> list[str]:
    """Per DEIMOS variant, the fear maps of one seed's checkpoints over training.

    Only where run directories hold checkpoints (``<run>/checkpoints/model_*.pt``; collected
    results do not): the lowest such seed of each variant, :data:`FEAR_MAP_CHECKPOINTS`
    checkpoints evenly spread, a coarse grid and short rollouts to keep the cost small.
    """
    figures = []
    for variant in (study / m for m in fear_methods(study)):
        runs = sorted((int(p.name[4:]), p) for p in variant.glob("seed*")
                      if p.name[4:].isdigit() and any((p / "checkpoints").glob("model_*.pt")))
        if not runs:
            continue
        from deimos.viz.fearmap import FearMapConfig, write_fear_maps

        seed, run = runs[0]
        path = write_fear_maps(FearMapConfig(
            checkpoint=str(run), out=str(study / f"fear_maps_{variant.name}.png"),
            resolution=25, max_checkpoints=FEAR_MAP_CHECKPOINTS, rollout_seconds=3.0))
        figures += [f"{variant.name}, seed {seed}:", "", image(path.name), ""]
    if not figures:
        return []
    return ["## Fear maps over training", "",
            "One row per checkpoint (evenly spread over training), one map per kind of state "
            "met in a 3 s rollout of that checkpoint's policy on the medium preset (standing "
            "on flat ground, stairs up, stairs down, mid-gait on rough ground): the fear "
            "network's F(s, g, g') over next goals vx x vy, the other goal dims at the centre "
            "(`deimos fear-map`, docs/play.md). Each map has its own colour scale: the fear is "
            "the network's ranking of goals, not a calibrated crash probability. Beside each "
            "map, the network's ROC AUC on the buffer saved with the checkpoint.", "",
            *figures]


def _crashes_boxplot(study: Path, crashes: dict, samplers: list[str]) -> str:
    """Per cell, the paper aggregate of crashes per seed as one box per method."""
    plt = pyplot()
    cells = sorted(crashes)
    fig, axes = plt.subplots(1, len(cells), figsize=(3.2 * len(cells), 3.2), squeeze=False)
    for ax, cell in zip(axes[0], cells, strict=True):
        data = [[v for (n, _), v in crashes[cell].items() if n == s] for s in samplers]
        ax.boxplot(data)
        ax.set_xticks(range(1, len(samplers) + 1), samplers, rotation=45, ha="right")
        ax.set_title(f"{cell[0]}, T={cell[1]} s", fontsize=9)
        ax.set_ylabel("total evaluation crashes")
    fig.tight_layout()
    return save(fig, study / "crashes_boxplot.png")
