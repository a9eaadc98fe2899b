"""The README block's training lines: curriculum, fear diagnostics, correlations, machine time."""

from __future__ import annotations

from pathlib import Path

import pytest

from deimos.study.training_claims import training_lines


def _write(path: Path, rows: list[list[object]]) -> None:
    path.write_text("\n".join(",".join(map(str, r)) for r in rows) + "\n")


def test_the_tiny_studys_training_lines_by_hand(reported: Path) -> None:
    lines = training_lines(reported, reported.parent / "README.md")
    # Terrain level over the last 10 % (iterations 18, 19): uniform 4.1 and 4.5, deimos 5.1 and
    # 5.6; held-out AUC 0.65 and 0.55 (seed 1's 19 is empty), pass 0.4 and 0.2, fallback 0.1
    # and 0.3. Every level ramps up from iteration 0, so each run's lowest level is at 0.
    assert "| uniform | 2 | 0.0 ± 0.0 | 4.30 ± 0.20 | - | - | - |" in lines
    assert "| deimos | 2 | 0.0 ± 0.0 | 5.35 ± 0.25 | 0.60 ± 0.05 | 0.30 ± 0.10 | 0.20 ± 0.10 |" \
        in lines
    # Two runs give r = ±1 or none (their rewards are constant here): no correlation line.
    assert not any(line.startswith("Per run, how crashes follow") for line in lines)
    # Each run ticks 10 s for 190 s and finishes 60 s later: 4 x 250 s = 0.28 run-hours; the
    # two pairs run 1000-1250 and 1400-1650: 500 s = 0.14 h.
    (machine,) = [line for line in lines if line.startswith("Machine time")]
    assert machine.startswith("Machine time: the 4 finished runs took 0.1 h (0.3 run-hours; "
                              "`python bench/study_machine_time.py tiny_study`")


def test_turn_ranges_unturned_runs_and_correlation_ranges(tmp_path: Path) -> None:
    study = tmp_path / "study"
    study.mkdir()
    _write(study / "table_terrain.csv", [
        ["method", "seeds", "terrain_level_mean", "terrain_level_se", "turned_runs", "turn_mean",
         "turn_se", "turn_min", "turn_max"],
        ["rnd", 3, 1.0, 0.1, 2, 130.0, 10.0, 120, 140],  # one run still falling
        ["deimos", 1, 0.5, "nan", 1, 160.0, "nan", 160, 160],  # one run: no SE, no range
        ["uniform", 2, 0.8, 0.05, 0, "nan", "nan", "nan", "nan"]])  # none turned
    _write(study / "table_correlations.csv", [
        ["method", "group", "terrain", "goal_period", "runs", "pearson_r"],
        ["deimos", "base", "medium", 2.0, 3, 0.5], ["deimos", "base", "easy", 2.0, 3, 0.9],
        ["deimos", "base", "hard", 2.0, 3, "nan"], ["uniform", "base", "medium", 2.0, 3, -0.25],
        ["rnd", "base", "medium", 2.0, 3, 0.99]])  # other methods: not shown
    lines = training_lines(study, tmp_path / "README.md")
    rows = [line for line in lines if line.startswith("| ") and "method" not in line]
    assert rows == ["| uniform | 2 | - (0 of 2 turned) | 0.80 ± 0.05 | - | - | - |",
                    "| deimos | 1 | 160.0 | 0.50 | - | - | - |",
                    "| rnd | 3 | 130.0 ± 10.0 (120–140; 2 of 3 turned) | 1.00 ± 0.10 | - | - | - |"]
    assert ("Pearson r over a method's runs, lowest to highest over the cells): against base "
            "tracking deimos +0.50 to +0.90, uniform -0.25 to -0.25.") in " ".join(lines)
    assert not any(line.startswith("Machine time") for line in lines)  # no run has finished


def test_the_early_evaluations_median_and_range_per_iteration(tmp_path: Path) -> None:
    columns = ["terrain", "goal_period", "method", "seed", "iteration", "crashes", "reward_arm",
               "reward_base"]
    _write(tmp_path / "table_early.csv", [
        columns,
        ["medium", 2.0, "uniform", 0, 47, 1, 0.4, 0.30],
        ["medium", 2.0, "uniform", 1, 47, 3, 0.4, 0.34],
        ["medium", 2.0, "uniform", 2, 47, 8, 0.4, 0.32],
        ["medium", 2.0, "deimos", 0, 47, 0, 0.4, 0.31],
        ["medium", 2.0, "deimos", 0, 95, 5, 0.4, 0.40],
        ["medium", 2.0, "deimos", 1, 95, 9, 0.4, "nan"],  # no base reward: left out of its range
        ["easy", 2.0, "deimos", 0, 47, 99, 0.4, 0.99],  # another cell
        ["medium", 2.0, "rnd", 0, 47, 99, 0.4, 0.99]])  # another method
    lines = training_lines(tmp_path, tmp_path / "README.md")
    assert "| iteration | uniform base reward | deimos base reward | uniform crashes | " \
        "deimos crashes |" in lines
    # uniform at 47: base 0.30, 0.32, 0.34 -> median 0.32; crashes 1, 3, 8 -> median 3.
    assert "| 47 | 0.32 (0.30–0.34) | 0.31 (0.31–0.31) | 3 (1–8) | 0 (0–0) |" in lines
    assert "| 95 | - | 0.40 (0.40–0.40) | - | 7 (5–9) |" in lines


def test_damaged_tables_are_refused_by_name(tmp_path: Path) -> None:
    _write(tmp_path / "table_terrain.csv", [["method", "seeds"], ["uniform", 2]])
    with pytest.raises(ValueError, match=r"table_terrain\.csv has no 'turn_mean' column"):
        training_lines(tmp_path, tmp_path / "README.md")
    _write(tmp_path / "table_terrain.csv", [
        ["method", "seeds", "terrain_level_mean", "terrain_level_se", "turned_runs", "turn_mean",
         "turn_se", "turn_min", "turn_max"], ["uniform", 2, "high", 0.1, 2, 1, 1, 1, 1]])
    with pytest.raises(ValueError, match=r"'terrain_level_mean' of uniform is not a number"):
        training_lines(tmp_path, tmp_path / "README.md")
    _write(tmp_path / "table_terrain.csv", [
        ["method", "seeds", "terrain_level_mean", "terrain_level_se", "turned_runs", "turn_mean",
         "turn_se", "turn_min", "turn_max"], ["uniform", 2, 0.5, 0.1, "", 1, 1, 1, 1]])
    with pytest.raises(ValueError, match=r"'turned_runs' of uniform is not a whole number"):
        training_lines(tmp_path, tmp_path / "README.md")
    _write(tmp_path / "table_terrain.csv", [["seeds"], [2]])
    with pytest.raises(ValueError, match="has no 'method' column"):
        training_lines(tmp_path, tmp_path / "README.md")
    (tmp_path / "table_terrain.csv").unlink()
    _write(tmp_path / "table_correlations.csv", [["method", "pearson_r"], ["deimos", 0.5]])
    with pytest.raises(ValueError, match=r"table_correlations\.csv has no 'group' column"):
        training_lines(tmp_path, tmp_path / "README.md")
