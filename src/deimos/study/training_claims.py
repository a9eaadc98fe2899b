"""The README block's lines on how a study's runs trained, beside the paper's claims.

The curriculum turn and training terrain level (``table_terrain.csv``), the fear network's
held-out AUC and threshold shares (``table_fear.csv``), the evaluations before the tail that
say when the runs began to walk (``table_early.csv``), how crashes follow tracking per run
(``table_correlations.csv``) and the machine time the runs took (:mod:`deimos.study.machine_time`).
With these a verdict comes with the reasons a reader checks first: did the methods learn to
walk at the same time, does the fear rank, does the threshold pass anything.
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

from deimos.study.machine_time import MAX_GAP_MIN, machine_time
from deimos.study.tables import pm, readme_path
from deimos.study.training_sections import PRESET_LEVELS

__all__ = ["training_lines"]

FEAR_COLUMNS = (("sampler/heldout_auc", "held-out AUC"), ("sampler/pass_fraction", "pass"),
                ("sampler/fallback_fraction", "fallback"))
"""The fear diagnostics the block shows, as ``table_fear.csv`` column stems and headers."""


def training_lines(study: Path, readme: Path) -> list[str]:
    """The block's training table, correlation line and machine-time line (each if it has data).

    ValueError naming the file where a table lacks a column or a value is not a number.
    """
    lines: list[str] = []
    tpath, fpath = study / "table_terrain.csv", study / "table_fear.csv"
    terrain = _rows(tpath)
    if terrain:
        fear = _rows(fpath)
        lines += ["How the runs trained (report, \"Training terrain level\" and \"Fear-network "
                  "diagnostics\"; each run's mean over its last 10 % of iterations, then mean ± SE "
                  "over seeds; the curriculum turns, from demoting to promoting, at its lowest "
                  "level, when a run starts to walk its goals; `medium` evaluates levels "
                  f"{PRESET_LEVELS['medium']} of 0–9; pass and fallback: the shares of "
                  "candidates over τ and of goal changes with none):", "",
                  "| method | runs | curriculum turn, iteration (range) | training terrain level | "
                  + " | ".join(h for _, h in FEAR_COLUMNS) + " |",
                  "|---|---|---|---|" + "---|" * len(FEAR_COLUMNS)]
        for method in _ordered(terrain):
            def t(key: str, r: dict[str, str] = terrain[method]) -> float:
                return _num(r, key, tpath)

            turn = pm(t("turn_mean"), t("turn_se"), 1)
            turned, seeds = _count(terrain[method], "turned_runs", tpath), _count(
                terrain[method], "seeds", tpath)
            low, high = t("turn_min"), t("turn_max")
            notes = [f"{low:.0f}–{high:.0f}"] if turned > 1 and low != high else []
            notes += [f"{turned} of {seeds} turned"] if turned < seeds else []
            turn += f" ({'; '.join(notes)})" if notes else ""
            f = fear.get(method, {})
            cells = [pm(_num(f, f"{k}_mean", fpath), _num(f, f"{k}_se", fpath), 2)
                     if f"{k}_mean" in f else "-" for k, _ in FEAR_COLUMNS]
            lines.append(f"| {method} | {seeds} | {turn} | "
                         f"{pm(t('terrain_level_mean'), t('terrain_level_se'), 2)} | "
                         + " | ".join(cells) + " |")
        lines.append("")
    lines += _early_lines(study)
    lines += _correlation_lines(study)
    lines += _machine_time_lines(study, readme)
    return lines


def _early_lines(study: Path, cell: tuple[str, float] = ("medium", 2.0)) -> list[str]:
    """Uniform's and DEIMOS's base reward and crashes at each evaluation before the tail."""
    path = study / "table_early.csv"
    rows = _read(path, ("terrain", "goal_period", "method", "iteration", "crashes",
                        "reward_base"))
    found: dict[int, dict[str, list[tuple[float, float]]]] = {}
    for r in rows:
        if r.get("method") in ("uniform", "deimos") and (
                r.get("terrain"), _num(r, "goal_period", path)) == cell:
            it = _count(r, "iteration", path)
            found.setdefault(it, {}).setdefault(r["method"], []).append(
                (_num(r, "reward_base", path), _num(r, "crashes", path)))
    if not found:
        return []

    def spread(values: list[float], digits: int) -> str:
        values = [v for v in values if not math.isnan(v)]  # a run not evaluated there
        if not values:
            return "-"
        return (f"{statistics.median(values):.{digits}f} "
                f"({min(values):.{digits}f}–{max(values):.{digits}f})")

    methods = [m for m in ("uniform", "deimos") if any(m in v for v in found.values())]
    lines = [f"Before the tail (report, \"Before the tail\"; {cell[0]}, T = {cell[1]:g} s): the "
             "runs' base reward (0 to 1) and crashes at each earlier evaluation, median (lowest–"
             "highest); a policy that still stands has a low reward and few crashes:", "",
             "| iteration | " + " | ".join(f"{m} base reward" for m in methods) + " | "
             + " | ".join(f"{m} crashes" for m in methods) + " |",
             "|---|" + "---|" * 2 * len(methods)]
    for it in sorted(found):
        at = found[it]
        cells = [spread([b for b, _ in at[m]], 2) if m in at else "-" for m in methods]
        cells += [spread([c for _, c in at[m]], 0) if m in at else "-" for m in methods]
        lines.append(f"| {it} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _correlation_lines(study: Path) -> list[str]:
    path = study / "table_correlations.csv"
    rows = _read(path, ("method", "group", "pearson_r"))
    ranges: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        if r.get("method") in ("uniform", "deimos"):
            value = _num(r, "pearson_r", path)
            if not math.isnan(value):
                ranges.setdefault(r["group"], {}).setdefault(r["method"], []).append(value)
    if not ranges:
        return []
    parts = [f"against {g} tracking " + ", ".join(
        f"{m} {min(v):+.2f} to {max(v):+.2f}" for m, v in sorted(ranges[g].items()))
        for g in sorted(ranges)]
    return ["Per run, how crashes follow tracking (report, \"Per run\"; Pearson r over a "
            "method's runs, lowest to highest over the cells): " + "; ".join(parts) + ".", ""]


def _machine_time_lines(study: Path, readme: Path) -> list[str]:
    if not any(study.glob("*/seed*/done.json")):
        return []
    found = machine_time(study)
    command = f"python bench/study_machine_time.py {readme_path(study, readme)}"
    return [f"Machine time: the {len(found.spans)} finished runs took "
            f"{found.machine_hours:.1f} h ({found.run_hours:.1f} run-hours; `{command}`: each "
            f"run's own clock, a pair of runs at once counted once, stops over "
            f"{MAX_GAP_MIN:g} min left out).", ""]


def _ordered(rows: dict[str, dict[str, str]]) -> list[str]:
    first = [m for m in ("uniform", "deimos") if m in rows]
    return first + sorted(m for m in rows if m not in first)


def _read(path: Path, columns: tuple[str, ...]) -> list[dict[str, str]]:
    """A report table's rows (none where it is absent); ValueError naming a missing column."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in columns if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path} has no {', '.join(repr(c) for c in missing)} column; "
                             f"rerun `deimos report {path.parent}`")
        return list(reader)


def _rows(path: Path) -> dict[str, dict[str, str]]:
    """A per-method table (``table_terrain.csv``, ``table_fear.csv``) by method."""
    return {r["method"]: r for r in _read(path, ("method", "seeds"))}


def _num(row: dict[str, str], key: str, path: Path) -> float:
    """``row[key]`` as a float (NaN where empty); ValueError naming ``path`` otherwise."""
    if key not in row:
        raise ValueError(f"{path} has no '{key}' column; rerun `deimos report {path.parent}`")
    try:
        return float(row[key]) if row[key] != "" else math.nan
    except ValueError:
        raise ValueError(f"{path}: '{key}' of {row.get('method')} is not a number "
                         f"({row[key]!r})") from None


def _count(row: dict[str, str], key: str, path: Path) -> int:
    """``row[key]`` as a whole number >= 0 (runs, an iteration); ValueError naming ``path``."""
    value = _num(row, key, path)
    if not (value >= 0 and value == int(value)):
        raise ValueError(f"{path}: '{key}' of {row.get('method')} is not a whole number >= 0 "
                         f"({row[key]!r})")
    return int(value)
