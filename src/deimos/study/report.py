"""``deimos report``: a study's evaluation series aggregated as in the paper, plus robust stats.

Paper (appendix 7.2.3): per run and cell (terrain, T), the evaluation series of crashes (and of
goal reward) gets a rolling average of window 5, and the last 10 values of that are summed;
then mean ± standard error over seeds (SE = sample std / sqrt(n)).

Beyond the paper, with rliable's definitions (Agarwal et al., 2021) computed with numpy (rliable
itself pins old numpy/arch versions): the interquartile mean (IQM, the mean of the middle 50 %
after trimming 25 % per side) over seeds with a 95 % percentile-bootstrap confidence interval
(resampling seeds with replacement, per cell: the stratified bootstrap with one stratum), and
the probability of improvement P(X < Y) + ½ P(X = Y) that a DEIMOS run has fewer crashes than a
baseline run.

From each run's ``final_eval.jsonl`` (the final policy, 5x each cell's env-steps), a table of
crashes and goal rewards, mean ± SE over seeds. Each run's crashes beside its goal reward
(:mod:`deimos.study.per_run`), and its crashes against Uniform's at equal goal reward
(:mod:`deimos.study.equal_tracking`). From each run's ``progress.csv``: training curves
(crashes per 1 000 env-steps, goal reward per group), the training curriculum's terrain level,
and the fear network's diagnostics for the DEIMOS variants, each per iteration as mean ± SE over
seeds, with tables of each run's mean over its last 10 % of iterations (mean ± SE over seeds).
Columns an older run lacks are skipped. From each DEIMOS run's ``fear_thresholds.csv``, its
fear at other thresholds (:mod:`deimos.study.fear_thresholds`). Where run directories hold
checkpoints, fear maps of one seed per DEIMOS variant over training (:mod:`deimos.viz.fearmap`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from deimos.atomic import write_atomic, write_text_atomic

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "bootstrap_ci",
    "iqm",
    "load_evals",
    "mean_se",
    "paper_aggregate",
    "probability_of_improvement",
    "write_report",
]


def paper_aggregate(series: Sequence[float], window: int = 5, last: int = 10) -> float:
    """Rolling mean of ``window`` (shorter at the start), then the sum of the last ``last``."""
    x = np.asarray(series, dtype=float)
    if x.size == 0:
        raise ValueError("paper_aggregate: empty evaluation series")
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, x.size + 1)
    start = np.maximum(0, idx - window)
    rolling = (csum[idx] - csum[start]) / (idx - start)
    return float(rolling[-last:].sum())


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error (sample std / sqrt(n); 0 for a single value)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("mean_se: no values")
    se = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else 0.0
    return float(x.mean()), se


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: drop ``int(0.25 n)`` values from each end, average the rest."""
    x = np.sort(np.asarray(values, dtype=float))
    k = int(0.25 * x.size)
    return float(x[k:x.size - k].mean())


def bootstrap_ci(values: Sequence[float], stat: object = iqm, reps: int = 2000,
                 alpha: float = 0.05, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap ``1 - alpha`` interval of ``stat`` over resampled values."""
    x = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    samples = x[rng.integers(0, x.size, size=(reps, x.size))]
    stats = np.array([stat(s) for s in samples])  # type: ignore[operator]
    return float(np.quantile(stats, alpha / 2)), float(np.quantile(stats, 1 - alpha / 2))


def probability_of_improvement(x: Sequence[float], y: Sequence[float]) -> float:
    """P(X < Y) + ½ P(X = Y) over all pairs (lower is better, e.g. crashes)."""
    a = np.asarray(x, dtype=float)[:, None]
    b = np.asarray(y, dtype=float)[None, :]
    return float(((a < b) + 0.5 * (a == b)).mean())


def load_evals(study: str | Path, name: str = "eval.jsonl",
               warnings: list[str] | None = None) -> list[dict]:
    """Every record of every run's ``name`` under ``study`` (``<sampler>/seed<k>/<name>``).

    ``name`` is ``eval.jsonl`` (the evaluations during training) or ``final_eval.jsonl``. A line
    that is not a JSON record (e.g. cut mid-write) is skipped; ``file:line`` and why are
    appended to ``warnings``.
    """
    rows = []
    for path in sorted(Path(study).glob(f"*/seed*/{name}")):
        sampler, seed = path.parent.parent.name, int(path.parent.name[4:])
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                if not isinstance(record, dict):
                    raise ValueError("not an object")
            except ValueError as exc:
                if warnings is not None:
                    warnings.append(f"{path}:{number}: skipped, not a JSON record ({exc})")
                continue
            rows.append({"sampler": sampler, "seed": seed, **record})
    return rows


def _series(rows: Iterable[dict], metric: str) -> dict[tuple, dict[tuple, list[float]]]:
    """Cell -> (sampler, seed) -> ``metric`` by iteration (sorted)."""
    # iteration -> value: a run killed between an evaluation and its next checkpoint repeats
    # that evaluation after --resume; the later record replaces the earlier one.
    series: dict[tuple, dict[tuple, dict[int, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if metric in r:
            series[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])][
                int(r["iteration"])] = r[metric]
    return {cell: {run: [points[i] for i in sorted(points)] for run, points in runs.items()}
            for cell, runs in series.items()}


def _per_run(rows: Iterable[dict], metric: str) -> dict[tuple, dict[tuple, float]]:
    """Cell -> (sampler, seed) -> paper aggregate of ``metric``."""
    return {cell: {run: paper_aggregate(values) for run, values in runs.items()}
            for cell, runs in _series(rows, metric).items()}


PAPER_POINTS = 14
"""Evaluation points the paper's aggregation reads (rolling window 5, then the last 10)."""


def _short_series(rows: list[dict], min_points: int, warnings: list[str]) -> set[tuple]:
    """Warn where a cell's series differ in length or are shorter than :data:`PAPER_POINTS`.

    Returns the ``(cell, run)`` pairs with fewer than ``min_points`` points, to leave out.
    """
    excluded = set()
    for cell, runs in sorted(_series(rows, "crashes").items()):
        lengths = {run: len(v) for run, v in runs.items()}
        short = sorted(f"{s} seed {k} ({n})" for (s, k), n in lengths.items()
                       if n < PAPER_POINTS)
        if len(set(lengths.values())) > 1 or short:
            warnings.append(
                f"{cell[0]}, T = {cell[1]} s: evaluation series of {min(lengths.values())}"
                f"-{max(lengths.values())} points; shorter than the paper's {PAPER_POINTS}: "
                f"{', '.join(short) or 'none'}")
        excluded |= {(cell, run) for run, n in lengths.items() if n < min_points}
    return excluded


Runs = list[dict[str, np.ndarray]]
"""One ``{column: values by iteration}`` per run of a method, as :func:`_training_curves` gives."""

Curve = tuple[Runs, str, str, dict[str, Any]]
"""Runs, progress column, legend label, line style: one mean ± SE band."""

Panel = tuple[str, str, list[Curve]]
"""Title, y label and the curves of one subplot."""

_FEAR_QUANTITIES: tuple[tuple[str, str], ...] = (
    ("sampler/buffer_auc", "buffer AUC"),
    ("sampler/heldout_auc", "held-out AUC"),
    ("sampler/pass_fraction", "pass fraction"),
    ("sampler/fallback_fraction", "fallback fraction"),
    ("director/mean_chosen_score", "fear of chosen goals"),
    ("sampler/mean_candidate_score", "fear of all candidates"),
    ("director/crash_fraction", "crash fraction of chosen"),
)
"""Progress columns of the fear diagnostics and their table headers, in the figure's order."""

_PRESET_LEVELS = {"easy": "1–3", "medium": "4–6", "hard": "7–9"}
"""Curriculum levels of the evaluation presets (``deimos.tasks.terrain.PRESETS``; not imported:
``deimos.tasks`` loads torch and MuJoCo)."""


def write_report(study: str | Path, reference: str = "deimos", min_points: int = 0) -> Path:
    """Write ``report.md``, CSV tables and PNG figures into the study directory.

    Runs whose evaluation series in a cell has fewer than ``min_points`` points are left out of
    that cell. Skipped lines and unequal or short series are listed under "Warnings" and
    printed to standard error.
    """
    study = Path(study)
    warnings: list[str] = []
    rows = load_evals(study, warnings=warnings)
    if not rows:
        raise ValueError(f"no evaluation records under {study} (<sampler>/seed<k>/eval.jsonl)")
    excluded = _short_series(rows, min_points, warnings)
    rows = [r for r in rows if ((r["terrain"], r["goal_period"]), (r["sampler"], r["seed"]))
            not in excluded]
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    groups = _groups(rows)
    crashes = _per_run(rows, "crashes")
    rewards = {g: _per_run(rows, f"goal_reward/{g}") for g in groups}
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
            cells = [_pm(m, se, 2)]
            row = {"terrain": cell[0], "goal_period": cell[1], "method": s, "seeds": len(vals),
                   "crashes_mean": m, "crashes_se": se}
            for g in groups:
                rv = [v for (name, _), v in rewards[g].get(cell, {}).items() if name == s]
                rm, rse = mean_se(rv) if rv else (float("nan"), float("nan"))
                cells.append(_pm(rm, rse, 3))
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
            lines.append(f"| {s} | {len(vals)} | " + " | ".join(cells) + " |")
            table_rows.append(row)
        lines.append("")
    _write_csv(study / "table_paper.csv", table_rows)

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
    _write_csv(study / "table_robust.csv", robust)
    lines += ["", "The paper aggregate of crashes over seeds, one box per method and cell:", "",
              _image(_crashes_boxplot(study, crashes, samplers)), ""]
    from deimos.study.per_run import report_section as per_run_section
    lines += per_run_section(study, crashes, rewards)
    from deimos.study.equal_tracking import report_section as equal_tracking_section
    lines += equal_tracking_section(study, rows, groups)

    curves = _training_curves(study)
    lines += _final_section(study)
    lines += _training_section(study, curves)
    lines += _terrain_section(study, curves)
    lines += _fear_section(study, curves)
    from deimos.study.fear_thresholds import report_section
    lines += report_section(study)
    lines += _fear_map_section(study)
    write_text_atomic(study / "report.md", "\n".join(lines).rstrip("\n") + "\n")
    return study / "report.md"


def _groups(records: Iterable[dict]) -> list[str]:
    """The goal groups named by ``goal_reward/<group>`` keys, sorted."""
    return sorted({k[len("goal_reward/"):] for r in records for k in r
                   if k.startswith("goal_reward/")})


def _pm(mean: float, se: float, digits: int) -> str:
    """``"mean ± se"`` with ``digits`` decimals; ``"-"`` for a missing (NaN) value."""
    return "-" if math.isnan(mean) else f"{mean:.{digits}f} ± {se:.{digits}f}"


def _image(name: str) -> str:
    """The markdown line showing the figure ``name`` (beside report.md)."""
    return f"![{name}]({name})"


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, lambda p: p.write_text(buf.getvalue(), newline=""))


def _final_section(study: Path) -> list[str]:
    """The final-policy table (also ``table_final.csv``); none where no run has the file."""
    records = load_evals(study, "final_eval.jsonl")
    if not records:
        return []
    runs: dict[tuple, dict[tuple[str, int], dict]] = defaultdict(dict)
    for r in records:  # a cell repeated within one run keeps its later record
        runs[(r["terrain"], r["goal_period"])][(r["sampler"], r["seed"])] = r
    groups = _groups(records)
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
            cells = [_pm(m, se, 2)]
            for g in groups:
                vals = [r[f"goal_reward/{g}"] for r in recs if f"goal_reward/{g}" in r]
                rm, rse = mean_se(vals) if vals else (float("nan"), float("nan"))
                row[f"reward_{g}_mean"], row[f"reward_{g}_se"] = rm, rse
                cells.append(_pm(rm, rse, 3))
            lines.append(f"| {cell[0]} | {cell[1]} | {s} | {len(recs)} | " + " | ".join(cells)
                         + " |")
            table.append(row)
    _write_csv(study / "table_final.csv", table)
    return [*lines, ""]


def _training_section(study: Path, curves: dict[str, Runs]) -> list[str]:
    """Training crashes and goal rewards per iteration (``training_curves.png``)."""
    fig = _training_figure(curves)
    if fig is None:
        return []
    return ["## Training curves", "",
            "Per PPO iteration, mean ± SE band over seeds: crashes per 1 000 training env-steps "
            "and the mean goal-matching reward per group of the interaction windows closed in "
            "that iteration.", "", _image(_save(fig, study / "training_curves.png")), ""]


def _terrain_section(study: Path, curves: dict[str, Runs]) -> list[str]:
    """The training curriculum's level per method (``terrain_levels.png``) and its table."""
    fig = _terrain_figure(curves)
    if fig is None:
        return []
    levels = _PRESET_LEVELS
    lines = ["## Training terrain level", "",
             "The training curriculum's mean terrain level (0 to 9) per iteration, mean ± SE "
             "over seeds; the table: each run's mean over its last 10 % of iterations, then "
             "mean ± SE over seeds. The evaluation's `medium` preset uses curriculum levels "
             f"{levels['medium']} (of 0–9), `easy` lower ones ({levels['easy']}) and `hard` "
             f"higher ones ({levels['hard']}): compare them with the levels reached to see "
             "whether a method trained on the terrain it is judged on. The level falls while "
             "the robots cannot yet walk their goals (every level starts above 0) and rises "
             "once they can: the iteration of its lowest value says when a run started to "
             "walk.", "",
             "| method | seeds | terrain level, last 10 % ± SE | iteration of the lowest level "
             "± SE |", "|---|---|---|---|"]
    for s in sorted(curves):
        tail = _tail_mean_se(curves[s], "train/terrain_level")
        turns = [t for run in curves[s] if (t := _lowest_level_iteration(run)) is not None]
        if tail is not None:
            turn = _pm(*mean_se(turns), 1) if turns else "-"
            lines.append(f"| {s} | {tail[2]} | {_pm(tail[0], tail[1], 2)} | {turn} |")
    return [*lines, "", _image(_save(fig, study / "terrain_levels.png")), ""]


def _lowest_level_iteration(run: dict[str, np.ndarray]) -> int | None:
    """The iteration of the run's lowest training terrain level (the first, if tied).

    None where the run did not log the level, or where the level is lowest at the run's last
    logged iteration (still falling: the run has not turned).
    """
    level = run.get("train/terrain_level")
    if level is None or np.isnan(level).all():
        return None
    lowest = int(np.nanargmin(level))
    return None if lowest == int(np.flatnonzero(~np.isnan(level))[-1]) else lowest


def _fear_section(study: Path, curves: dict[str, Runs]) -> list[str]:
    """Fear-network diagnostics of the DEIMOS variants (``fear_diagnostics.png``) and a table."""
    fig = _fear_figure(curves)
    if fig is None:
        return []
    methods = [s for s in sorted(curves) if s.startswith("deimos")]
    methods += ["uniform"] if "uniform" in curves else []
    tails = {s: {key: _tail_mean_se(curves[s], key) for key, _ in _FEAR_QUANTITIES}
             for s in methods}
    shown = [(key, label) for key, label in _FEAR_QUANTITIES
             if any(tails[s][key] is not None for s in methods)]
    lines = ["## Fear-network diagnostics", "",
             "Per DEIMOS variant over training, mean ± SE over seeds: (a) ROC AUC of the fear "
             "network on the buffer it was just trained on and on the newly closed interactions "
             "before training on them (held out); (b) the share of candidates passing the "
             "threshold and of goal changes where none passed (fallback); (c) the mean fear of "
             "the chosen goals against the mean over all scored candidates; (d) the crash "
             "fraction of the chosen interactions (labelled closed windows) against the uniform "
             "runs' at the same iteration (it reads 1.0 early in every run: before T has passed "
             "only crashed windows can close). The fear is the network's ranking of goals, not a "
             "calibrated crash probability. The table: each run's mean over its last 10 % of "
             "iterations, then mean ± SE over seeds.", "",
             "| method | seeds | " + " | ".join(label for _, label in shown) + " |",
             "|---|---|" + "---|" * len(shown)]
    for s in methods:
        cells = ["-" if (t := tails[s][key]) is None else _pm(t[0], t[1], 3) for key, _ in shown]
        lines.append(f"| {s} | {len(curves[s])} | " + " | ".join(cells) + " |")
    return [*lines, "", _image(_save(fig, study / "fear_diagnostics.png")), ""]


FEAR_MAP_CHECKPOINTS = 4
"""Checkpoints per fear-map figure in the report (evenly spread over the run)."""


def _fear_map_section(study: Path) -> list[str]:
    """Per DEIMOS variant, the fear maps of one seed's checkpoints over training.

    Only where run directories hold checkpoints (``<run>/checkpoints/model_*.pt``; collected
    results do not): the lowest such seed of each variant, :data:`FEAR_MAP_CHECKPOINTS`
    checkpoints evenly spread, a coarse grid and short rollouts to keep the cost small.
    """
    figures = []
    for variant in sorted(p for p in study.glob("deimos*") if p.is_dir()):
        runs = sorted((int(p.name[4:]), p) for p in variant.glob("seed*")
                      if p.name[4:].isdigit() and any((p / "checkpoints").glob("model_*.pt")))
        if not runs:
            continue
        from deimos.viz.fearmap import FearMapConfig, write_fear_maps

        seed, run = runs[0]
        path = write_fear_maps(FearMapConfig(
            checkpoint=str(run), out=str(study / f"fear_maps_{variant.name}.png"),
            resolution=25, max_checkpoints=FEAR_MAP_CHECKPOINTS, rollout_seconds=3.0))
        figures += [f"{variant.name}, seed {seed}:", "", _image(path.name), ""]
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


def _colours(methods: Iterable[str]) -> dict[str, str]:
    """One colour per method (name, or a dict keyed by name), the same in every figure."""
    return {s: f"C{i % 10}" for i, s in enumerate(sorted(methods))}


def _training_figure(curves: dict[str, Runs]) -> Figure | None:
    """Crashes per 1 000 env-steps and goal reward per group, one line per method."""
    colour = _colours(curves)
    groups = sorted({k[len("director/goal_reward/"):] for runs in curves.values()
                     for run in runs for k in run if k.startswith("director/goal_reward/")})
    keys = [("training crashes", "crashes per 1 000 env-steps", "train/crashes_per_1k_steps"),
            *((f"training goal reward: {g}", "goal reward", f"director/goal_reward/{g}")
              for g in groups)]
    return _panel_figure([(title, ylabel, [(runs, key, s, {"color": colour[s]})
                                           for s, runs in sorted(curves.items())])
                          for title, ylabel, key in keys])


def _terrain_figure(curves: dict[str, Runs]) -> Figure | None:
    """The training curriculum's mean terrain level, one line per method."""
    colour = _colours(curves)
    return _panel_figure([("training terrain level", "mean curriculum level (0–9)",
                           [(runs, "train/terrain_level", s, {"color": colour[s]})
                            for s, runs in sorted(curves.items())])])


def _fear_figure(curves: dict[str, Runs]) -> Figure | None:
    """Panels (a)-(d) of the fear diagnostics for the methods named ``deimos*``."""
    variants = [s for s in sorted(curves) if s.startswith("deimos")]
    if not variants:
        return None
    colour = _colours(curves)

    def pair(first: str, second: str, label_first: str, label_second: str) -> list[Curve]:
        return [c for v in variants for c in (
            (curves[v], first, f"{v} {label_first}", {"color": colour[v]}),
            (curves[v], second, f"{v} {label_second}", {"color": colour[v], "linestyle": "--"}))]

    crash = [(curves[v], "director/crash_fraction", v, {"color": colour[v]}) for v in variants]
    if "uniform" in curves:
        crash.append((curves["uniform"], "director/crash_fraction", "uniform",
                      {"color": colour["uniform"], "linestyle": ":"}))
    return _panel_figure([
        ("(a) fear-network ROC AUC", "AUC",
         pair("sampler/buffer_auc", "sampler/heldout_auc", "buffer", "held-out")),
        ("(b) threshold", "fraction",
         pair("sampler/pass_fraction", "sampler/fallback_fraction", "pass", "fallback")),
        ("(c) mean fear", "fear (ranking score)",
         pair("director/mean_chosen_score", "sampler/mean_candidate_score", "chosen",
              "candidates")),
        ("(d) crash fraction of chosen interactions", "crash fraction", crash)])


def _pyplot() -> Any:
    """``matplotlib.pyplot`` on the file-only Agg backend (imported late: the CLI stays fast)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panel_figure(panels: list[Panel]) -> Figure | None:
    """One subplot per panel with data, each curve a mean ± SE band over the runs per iteration.

    Curves whose column no run has are left out, then panels without curves; None if none is
    left.
    """
    kept = [(title, ylabel, [c for c in cs if any(c[1] in run for run in c[0])])
            for title, ylabel, cs in panels]
    kept = [p for p in kept if p[2]]
    if not kept:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(kept), figsize=(3.8 * len(kept), 3.4), squeeze=False)
    for ax, (title, ylabel, cs) in zip(axes[0], kept, strict=True):
        for runs, key, label, style in cs:
            arr = _stack(runs, key)
            mean, se = _nan_mean_se(arr)
            x = np.arange(arr.shape[1])
            (line,) = ax.plot(x, mean, label=label, **style)
            ax.fill_between(x, mean - se, mean + se, alpha=0.25, color=line.get_color())
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("iteration")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _save(fig: Figure, path: Path) -> str:
    """Write ``fig`` as PNG to ``path`` atomically, close it, and return the file name."""
    write_atomic(path, lambda p: fig.savefig(p, dpi=120, format="png"))
    _pyplot().close(fig)
    return path.name


def _crashes_boxplot(study: Path, crashes: dict, samplers: list[str]) -> str:
    """Per cell, the paper aggregate of crashes per seed as one box per method."""
    plt = _pyplot()
    cells = sorted(crashes)
    fig, axes = plt.subplots(1, len(cells), figsize=(3.2 * len(cells), 3.2), squeeze=False)
    for ax, cell in zip(axes[0], cells, strict=True):
        data = [[v for (n, _), v in crashes[cell].items() if n == s] for s in samplers]
        ax.boxplot(data)
        ax.set_xticks(range(1, len(samplers) + 1), samplers, rotation=45, ha="right")
        ax.set_title(f"{cell[0]}, T={cell[1]} s", fontsize=9)
        ax.set_ylabel("total evaluation crashes")
    fig.tight_layout()
    return _save(fig, study / "crashes_boxplot.png")


def _nan_mean_se(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error over axis 0, ignoring NaN (NaN where no run has a value)."""
    count = np.sum(~np.isnan(arr), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(arr, axis=0) / np.where(count > 0, count, np.nan)
        dev = np.nansum((arr - mean) ** 2, axis=0)
        se = np.where(count > 1, np.sqrt(dev / np.maximum(count - 1, 1)) / np.sqrt(count), 0.0)
    return mean, se


def _stack(runs: Runs, key: str) -> np.ndarray:
    """Runs x iterations of column ``key`` from the runs that have it.

    A run shorter than the longest (still running, or failed) is NaN past its end, so each
    iteration's mean is over the runs that reached it.
    """
    series = [run[key] for run in runs if key in run]
    arr = np.full((len(series), max((x.size for x in series), default=0)), np.nan)
    for row, x in zip(arr, series, strict=True):
        row[:x.size] = x
    return arr


def _tail_mean(values: np.ndarray) -> float | None:
    """A run's mean over the last ``ceil(n / 10)`` of its ``n`` values, ignoring NaN.

    None where the tail holds no value.
    """
    tail = values[-math.ceil(values.size / 10):]
    return None if np.isnan(tail).all() else float(np.nanmean(tail))


def _tail_mean_se(runs: Runs, key: str) -> tuple[float, float, int] | None:
    """Each run's :func:`_tail_mean` of ``key``, then mean ± SE over runs.

    Runs with no value there are left out. Returns (mean, SE, runs counted), or None if no run
    counts.
    """
    per_run = [m for run in runs if key in run and (m := _tail_mean(run[key])) is not None]
    if not per_run:
        return None
    m, se = mean_se(per_run)
    return m, se, len(per_run)


def _training_curves(study: Path) -> dict[str, Runs]:
    """Sampler -> one :func:`_run_columns` per run that logged an iteration."""
    out: dict[str, Runs] = defaultdict(list)
    for path in sorted(study.glob("*/seed*/progress.csv")):
        cols = _run_columns(path)
        if cols:
            out[path.parent.parent.name].append(cols)
    return out


def _run_columns(path: Path) -> dict[str, np.ndarray]:
    """One run's ``progress.csv`` as ``{column: values by iteration}`` (NaN where empty).

    Rows repeated by a resume (same iteration) keep the last one; ``{}`` without rows.
    """
    with path.open() as f:
        by_it = {int(float(r["iteration"])): r for r in csv.DictReader(f) if r.get("iteration")}
    if not by_it:
        return {}
    n = max(by_it) + 1
    cols: dict[str, np.ndarray] = {}
    for it, r in by_it.items():
        for k, v in r.items():
            if k in ("iteration", "time") or v in (None, ""):
                continue
            cols.setdefault(k, np.full(n, np.nan))[it] = float(v)
    return cols
