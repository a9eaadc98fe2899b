"""The report's sections from the runs' training logs: training curves, terrain level, fear.

Each is a figure of mean ± SE bands over seeds per iteration and, where it says more, a table of
each run's mean over its last 10 % of iterations (mean ± SE over seeds), also written as CSV
(``table_terrain.csv``, ``table_fear.csv``) for the README's block. Columns an older run
lacks are skipped; a section without data gives no lines.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from deimos.study.figures import Curve, colours, image, panel_figure, save
from deimos.study.stats import mean_se
from deimos.study.tables import pm, write_csv
from deimos.study.training_logs import Runs, fear_methods, lowest_level_iteration, tail_mean_se

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FEAR_QUANTITIES", "PRESET_LEVELS", "fear_figure", "fear_section", "terrain_figure",
           "terrain_section", "training_figure", "training_section"]

FEAR_QUANTITIES: tuple[tuple[str, str], ...] = (
    ("sampler/buffer_auc", "buffer AUC"),
    ("sampler/heldout_auc", "held-out AUC"),
    ("sampler/pass_fraction", "pass fraction"),
    ("sampler/fallback_fraction", "fallback fraction"),
    ("director/mean_chosen_score", "fear of chosen goals"),
    ("sampler/mean_candidate_score", "fear of all candidates"),
    ("director/crash_fraction", "crash fraction of chosen"),
)
"""Progress columns of the fear diagnostics and their table headers, in the figure's order."""

PRESET_LEVELS = {"easy": "1–3", "medium": "4–6", "hard": "7–9"}
"""Curriculum levels of the evaluation presets (``deimos.tasks.terrain.PRESETS``; not imported:
``deimos.tasks`` loads torch and MuJoCo)."""


def training_section(study: Path, curves: dict[str, Runs]) -> list[str]:
    """Training crashes and goal rewards per iteration (``training_curves.png``)."""
    fig = training_figure(curves)
    if fig is None:
        return []
    return ["## Training curves", "",
            "Per PPO iteration, mean ± SE band over seeds: crashes per 1 000 training env-steps "
            "and the mean goal-matching reward per group of the interaction windows closed in "
            "that iteration.", "", image(save(fig, study / "training_curves.png")), ""]


def terrain_section(study: Path, curves: dict[str, Runs]) -> list[str]:
    """The training curriculum's level per method (``terrain_levels.png``) and its table."""
    fig = terrain_figure(curves)
    if fig is None:
        return []
    levels = PRESET_LEVELS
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
    table = []
    for s in sorted(curves):
        tail = tail_mean_se(curves[s], "train/terrain_level")
        turns = [t for run in curves[s] if (t := lowest_level_iteration(run)) is not None]
        if tail is not None:
            turn = mean_se(turns) if turns else (math.nan, math.nan)
            lines.append(f"| {s} | {tail[2]} | {pm(tail[0], tail[1], 2)} | {pm(*turn, 1)} |")
            table.append({"method": s, "seeds": tail[2], "terrain_level_mean": tail[0],
                          "terrain_level_se": tail[1], "turned_runs": len(turns),
                          "turn_mean": turn[0], "turn_se": turn[1],
                          "turn_min": min(turns, default=math.nan),
                          "turn_max": max(turns, default=math.nan)})
    write_csv(study / "table_terrain.csv", table)
    return [*lines, "", image(save(fig, study / "terrain_levels.png")), ""]


def fear_section(study: Path, curves: dict[str, Runs]) -> list[str]:
    """Fear-network diagnostics of the DEIMOS variants (``fear_diagnostics.png``) and a table."""
    variants = [m for m in fear_methods(study) if m in curves]
    fig = fear_figure(curves, variants)
    if fig is None:
        return []
    methods = list(variants)
    methods += ["uniform"] if "uniform" in curves else []
    tails = {s: {key: tail_mean_se(curves[s], key) for key, _ in FEAR_QUANTITIES}
             for s in methods}
    shown = [(key, label) for key, label in FEAR_QUANTITIES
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
    table = []
    for s in methods:
        cells = ["-" if (t := tails[s][key]) is None else pm(t[0], t[1], 3) for key, _ in shown]
        lines.append(f"| {s} | {len(curves[s])} | " + " | ".join(cells) + " |")
        row: dict[str, object] = {"method": s, "seeds": len(curves[s])}
        for key, _ in shown:
            t = tails[s][key] or (math.nan, math.nan, 0)
            row[f"{key}_mean"], row[f"{key}_se"] = t[0], t[1]
        table.append(row)
    write_csv(study / "table_fear.csv", table)
    return [*lines, "", image(save(fig, study / "fear_diagnostics.png")), ""]


def training_figure(curves: dict[str, Runs]) -> Figure | None:
    """Crashes per 1 000 env-steps and goal reward per group, one line per method."""
    colour = colours(curves)
    groups = sorted({k[len("director/goal_reward/"):] for runs in curves.values()
                     for run in runs for k in run if k.startswith("director/goal_reward/")})
    keys = [("training crashes", "crashes per 1 000 env-steps", "train/crashes_per_1k_steps"),
            *((f"training goal reward: {g}", "goal reward", f"director/goal_reward/{g}")
              for g in groups)]
    return panel_figure([(title, ylabel, [(runs, key, s, {"color": colour[s]})
                                           for s, runs in sorted(curves.items())])
                          for title, ylabel, key in keys])


def terrain_figure(curves: dict[str, Runs]) -> Figure | None:
    """The training curriculum's mean terrain level, one line per method."""
    colour = colours(curves)
    return panel_figure([("training terrain level", "mean curriculum level (0–9)",
                           [(runs, "train/terrain_level", s, {"color": colour[s]})
                            for s, runs in sorted(curves.items())])])


def fear_figure(curves: dict[str, Runs], variants: list[str] | None = None) -> Figure | None:
    """Panels (a)-(d) of the fear diagnostics for the DEIMOS ``variants`` (methods).

    ``variants`` None: the methods named ``deimos*``.
    """
    if variants is None:
        variants = [s for s in sorted(curves) if s.startswith("deimos")]
    if not variants:
        return None
    colour = colours(curves)

    def pair(first: str, second: str, label_first: str, label_second: str) -> list[Curve]:
        return [c for v in variants for c in (
            (curves[v], first, f"{v} {label_first}", {"color": colour[v]}),
            (curves[v], second, f"{v} {label_second}", {"color": colour[v], "linestyle": "--"}))]

    crash = [(curves[v], "director/crash_fraction", v, {"color": colour[v]}) for v in variants]
    if "uniform" in curves:
        crash.append((curves["uniform"], "director/crash_fraction", "uniform",
                      {"color": colour["uniform"], "linestyle": ":"}))
    return panel_figure([
        ("(a) fear-network ROC AUC", "AUC",
         pair("sampler/buffer_auc", "sampler/heldout_auc", "buffer", "held-out")),
        ("(b) threshold", "fraction",
         pair("sampler/pass_fraction", "sampler/fallback_fraction", "pass", "fallback")),
        ("(c) mean fear", "fear (ranking score)",
         pair("director/mean_chosen_score", "sampler/mean_candidate_score", "chosen",
              "candidates")),
        ("(d) crash fraction of chosen interactions", "crash fraction", crash)])
