"""The claims' training lines: curriculum, fear diagnostics, correlations, machine time."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from deimos.study.analysis.analyse import analyse
from deimos.study.report import claims
from deimos.study.report.claims import _correlation_lines, _early_lines, _training_lines
from deimos.study.report.readme import results_block

NAN = float("nan")


def _rows(rows: list[list[object]]) -> list[dict]:
    return [dict(zip(rows[0], r, strict=True)) for r in rows[1:]]  # type: ignore[arg-type]


def test_the_tiny_studys_training_lines_by_hand(reported: Path) -> None:
    lines = results_block(reported, reported.parent / "README.md").splitlines()
    # Terrain level over the last 10 % (iterations 18, 19): uniform 4.1 and 4.5, deimos 5.1 and
    # 5.6; held-out AUC 0.65 and 0.55 (seed 1's 19 is empty), pass 0.4 and 0.2, fallback 0.1
    # and 0.3. Every level ramps up from iteration 0, so each run's lowest level is at 0.
    assert "| uniform | 2 | 0.0 ± 0.0 | 4.30 ± 0.20 | - | - | - |" in lines
    assert "| deimos | 2 | 0.0 ± 0.0 | 5.35 ± 0.25 | 0.60 ± 0.05 | 0.30 ± 0.10 | 0.20 ± 0.10 |" \
        in lines
    assert not any(line.startswith("Per run, how crashes follow") for line in lines)
    # Each run ticks 10 s for 190 s and finishes 60 s later: 4 x 250 s = 0.28 run-hours; the
    # two pairs run 1000-1250 and 1400-1650: 500 s = 0.14 h.
    (machine,) = [line for line in lines if line.startswith("Machine time")]
    assert machine.startswith("Machine time: the 4 finished runs took 0.1 h (0.3 run-hours; "
                              "`python bench/study_machine_time.py tiny_study`")


def test_turn_ranges_unturned_runs_and_correlation_ranges() -> None:
    terrain = _rows([
        ["method", "seeds", "terrain_level_mean", "terrain_level_se", "turned_runs", "turn_mean",
         "turn_se", "turn_min", "turn_max"],
        ["rnd", 3, 1.0, 0.1, 2, 130.0, 10.0, 120, 140],  # one run still falling
        ["deimos", 1, 0.5, NAN, 1, 160.0, NAN, 160, 160],  # one run: no SE, no range
        ["uniform", 2, 0.8, 0.05, 0, NAN, NAN, NAN, NAN]])  # none turned
    correlations = _rows([
        ["method", "group", "terrain", "goal_period", "runs", "pearson_r"],
        ["deimos", "base", "medium", 2.0, 3, 0.5], ["deimos", "base", "easy", 2.0, 3, 0.9],
        ["deimos", "base", "hard", 2.0, 3, NAN], ["uniform", "base", "medium", 2.0, 3, -0.25],
        ["rnd", "base", "medium", 2.0, 3, 0.99]])  # other methods: not shown
    lines = _training_lines(SimpleNamespace(terrain=terrain, fear=[], fear_variants=[]))
    rows = [line for line in lines if line.startswith("| ") and "method" not in line]
    assert rows == ["| uniform | 2 | - (0 of 2 turned) | 0.80 ± 0.05 | - | - | - |",
                    "| deimos | 1 | 160.0 | 0.50 | - | - | - |",
                    "| rnd | 3 | 130.0 ± 10.0 (120–140; 2 of 3 turned) | 1.00 ± 0.10 | - | - | - |"]
    assert ("Pearson r over a method's runs, lowest to highest over the cells): against base "
            "tracking deimos +0.50 to +0.90, uniform -0.25 to -0.25.") in " ".join(
        _correlation_lines(SimpleNamespace(correlations=correlations)))
    assert _training_lines(SimpleNamespace(terrain=[], fear=[], fear_variants=[])) == []


def test_the_early_evaluations_median_and_range_per_iteration() -> None:
    early = _rows([
        ["terrain", "goal_period", "method", "seed", "iteration", "crashes", "reward_arm",
         "reward_base"],
        ["medium", 2.0, "uniform", 0, 47, 1, 0.4, 0.30],
        ["medium", 2.0, "uniform", 1, 47, 3, 0.4, 0.34],
        ["medium", 2.0, "uniform", 2, 47, 8, 0.4, 0.32],
        ["medium", 2.0, "deimos", 0, 47, 0, 0.4, 0.31],
        ["medium", 2.0, "deimos", 0, 95, 5, 0.4, 0.40],
        ["medium", 2.0, "deimos", 1, 95, 9, 0.4, NAN],  # no base reward: left out of its range
        ["easy", 2.0, "deimos", 0, 47, 99, 0.4, 0.99],  # another cell
        ["medium", 2.0, "rnd", 0, 47, 99, 0.4, 0.99]])  # another method
    lines = _early_lines(SimpleNamespace(agg=SimpleNamespace(groups=["arm", "base"]),
                                         early_rows=early))
    assert "| iteration | uniform base reward | deimos base reward | uniform crashes | " \
        "deimos crashes |" in lines
    # uniform at 47: base 0.30, 0.32, 0.34 -> median 0.32; crashes 1, 3, 8 -> median 3.
    assert "| 47 | 0.32 (0.30–0.34) | 0.31 (0.31–0.31) | 3 (1–8) | 0 (0–0) |" in lines
    assert "| 95 | - | 0.40 (0.40–0.40) | - | 7 (5–9) |" in lines
    assert _early_lines(SimpleNamespace(agg=SimpleNamespace(groups=["arm"]),
                                        early_rows=early)) == []  # no walking group


def test_the_readme_leaves_the_correlations_and_the_early_table_to_the_report(
        reported: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The tiny study's two runs give no correlation: stand-ins show where each line goes.
    monkeypatch.setattr(claims, "_correlation_lines", lambda a: ["CORRELATIONS", ""])
    monkeypatch.setattr(claims, "_early_lines", lambda a: ["EARLY", ""])
    a = analyse(reported)
    report = claims.claim_lines(a, a.judgement, reported / "report.md")
    assert "CORRELATIONS" in report and "EARLY" in report
    block = results_block(a, reported.parent / "README.md").splitlines()
    assert "CORRELATIONS" not in block and "EARLY" not in block
    assert any(line.startswith("Machine time") for line in block)  # the block's last line stays
