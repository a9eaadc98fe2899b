"""Per run: each run's aggregates beside its terrain level, the correlations, their section."""

import csv
from pathlib import Path
from types import SimpleNamespace

import pytest

from deimos.study.analysis.load import run_columns
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.per_run import correlation_table, pearson, run_table
from deimos.study.report import sections
from deimos.study.report.tables import write_csv


def report_section(root: Path, crashes: dict, rewards: dict) -> list[str]:
    """The per-run section of these aggregates, the runs' progress.csv under ``root``."""
    progress = {(p.parent.parent.name, int(p.parent.name[4:])): run_columns(p)
                for p in sorted(root.glob("*/seed*/progress.csv"))}
    agg = Aggregates(crashes, rewards, sorted(rewards),
                     sorted({run[0] for cell in crashes.values() for run in cell}))
    analysis = SimpleNamespace(agg=agg, runs=run_table(agg, progress), root=root,
                               correlations=correlation_table(agg) if rewards else [])
    found = sections.per_run(analysis)  # type: ignore[arg-type]
    for name, rows in found.tables.items():
        write_csv(root / f"{name}.csv", rows)
    return found.lines

MEDIUM, HARD = ("medium", 2.0), ("hard", 2.0)


def test_per_run_table_lists_each_run_with_its_mean_reward_over_cells(tmp_path: Path) -> None:
    crashes = {MEDIUM: {("uniform", 0): 30.0, ("deimos", 0): 10.0, ("deimos", 1): 25.0},
               HARD: {("uniform", 0): 80.0, ("deimos", 0): 40.0}}
    rewards = {"base": {MEDIUM: {("uniform", 0): 6.0, ("deimos", 0): 4.0, ("deimos", 1): 7.0},
                        HARD: {("uniform", 0): 5.0, ("deimos", 0): 3.0}}}
    lines = report_section(tmp_path, crashes, rewards)
    assert lines[0] == "## Per run: crashes against goal reward"
    assert "| method | seed | crashes hard, T = 2.0 s | crashes medium, T = 2.0 s | " \
        "base reward (0–10) | terrain level (train) | lowest level at |" in lines
    # Rows sorted by method and seed; the reward is the mean over the run's cells:
    # deimos 0 (4 + 3) / 2 = 3.5, uniform 0 (6 + 5) / 2 = 5.5; deimos 1 has medium only.
    rows = [line for line in lines if line.startswith(("| deimos | 0", "| deimos | 1",
                                                       "| uniform | 0"))]
    # No progress.csv: no terrain level.
    assert rows == ["| deimos | 0 | 40.0 | 10.0 | 3.50 | - | - |",
                    "| deimos | 1 | - | 25.0 | 7.00 | - | - |",
                    "| uniform | 0 | 80.0 | 30.0 | 5.50 | - | - |"]
    assert "![crashes_vs_reward.png](crashes_vs_reward.png)" in lines
    assert (tmp_path / "crashes_vs_reward.png").stat().st_size > 0
    with (tmp_path / "table_runs.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [(r["terrain"], r["method"], r["seed"]) for r in table] == [
        ("hard", "deimos", "0"), ("hard", "uniform", "0"), ("medium", "deimos", "0"),
        ("medium", "deimos", "1"), ("medium", "uniform", "0")]
    assert float(table[3]["crashes"]) == 25.0
    assert float(table[3]["reward_base"]) == pytest.approx(7.0)


def test_per_run_section_is_empty_without_runs(tmp_path: Path) -> None:
    assert report_section(tmp_path, {}, {}) == []
    assert not list(tmp_path.iterdir())


def _progress(path: Path, levels: list[float | None]) -> None:
    path.mkdir(parents=True)
    rows = "".join(f"{i},{'' if v is None else v}\n" for i, v in enumerate(levels))
    (path / "progress.csv").write_text("iteration,train/terrain_level\n" + rows)


def test_terrain_level_is_the_runs_mean_over_its_last_tenth(tmp_path: Path) -> None:
    # 20 iterations: the last 10 % are iterations 18 and 19 -> (2 + 3) / 2, lowest at 18;
    # 11 iterations: the last 2 are 9, 10, and an empty cell is skipped -> 5, lowest at 8.
    _progress(tmp_path / "deimos" / "seed0", [9.0] * 18 + [2.0, 3.0])
    _progress(tmp_path / "deimos" / "seed1", [9.0] * 8 + [4.0, None, 5.0])
    crashes = {MEDIUM: {("deimos", 0): 10.0, ("deimos", 1): 20.0, ("uniform", 0): 30.0}}
    rewards = {"base": {MEDIUM: {("deimos", 0): 4.0, ("deimos", 1): 5.0, ("uniform", 0): 6.0}}}
    lines = report_section(tmp_path, crashes, rewards)
    assert "| deimos | 0 | 10.0 | 4.00 | 2.50 | 18 |" in lines
    assert "| deimos | 1 | 20.0 | 5.00 | 5.00 | 8 |" in lines
    assert "| uniform | 0 | 30.0 | 6.00 | - | - |" in lines
    with (tmp_path / "table_runs.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [float(r["train_terrain_level"]) for r in table[:2]] == [2.5, 5.0]
    assert [r["train_lowest_level_iteration"] for r in table] == ["18", "8", ""]


def test_pearson_hand_computed() -> None:
    # x 1, 2, 3; y 2, 4, 7: sxy = 5, sxx = 2, syy = 114 / 9 -> r = 5 / sqrt(228 / 9).
    assert pearson([1, 2, 3], [2, 4, 7]) == pytest.approx(5 / (228 / 9) ** 0.5)
    assert pearson([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)
    assert pearson([1, 2], [1, 2]) is None  # fewer than 3 pairs
    assert pearson([1, 2, 3], [5, 5, 5]) is None  # constant
    assert pearson([0.1] * 3, [1, 2, 3]) is None  # constant, where float sums leave a residue
    with pytest.raises(ValueError, match="3 x values but 2 y values"):
        pearson([1, 2, 3], [1, 2])


def test_correlation_table_per_method_group_and_cell(tmp_path: Path) -> None:
    runs = [("deimos", k) for k in range(3)] + [("uniform", 0), ("uniform", 1)]
    crashes = {MEDIUM: dict(zip(runs, [10.0, 20.0, 30.0, 5.0, 6.0], strict=True)),
               HARD: dict(zip(runs, [1.0, 2.0, 3.0, 5.0, 6.0], strict=True))}
    rewards = {"base": {MEDIUM: dict(zip(runs, [2.0, 4.0, 7.0, 1.0, 2.0], strict=True)),
                        HARD: dict(zip(runs, [3.0, 2.0, 1.0, 1.0, 2.0], strict=True))}}
    lines = report_section(tmp_path, crashes, rewards)
    assert "| method | group | runs (most in a cell) | hard, T = 2.0 s | medium, T = 2.0 s |" \
        in lines
    assert "| deimos | base | 3 | -1.00 | 0.99 |" in lines
    assert "| uniform | base | 2 | - | - |" in lines  # two runs: no r
    with (tmp_path / "table_correlations.csv").open() as f:
        table = {(r["method"], r["terrain"]): r for r in csv.DictReader(f)}
    assert float(table[("deimos", "medium")]["pearson_r"]) == pytest.approx(
        5 / (228 / 9) ** 0.5)
    assert table[("uniform", "hard")]["runs"] == "2"
    assert table[("uniform", "hard")]["pearson_r"] == "nan"


def test_a_run_still_falling_or_stuck_at_its_lowest_has_no_turn(tmp_path: Path) -> None:
    _progress(tmp_path / "deimos" / "seed0", [3.0, 2.0, 1.0, 1.5])  # turned at iteration 2
    _progress(tmp_path / "deimos" / "seed1", [3.0, 2.0, 1.5, 1.0])  # lowest at its last row
    _progress(tmp_path / "deimos" / "seed2", [3.0, 0.0, 0.0, 0.0])  # stuck at 0 since 1
    crashes = {MEDIUM: {("deimos", 0): 10.0, ("deimos", 1): 20.0, ("deimos", 2): 1.0}}
    rewards = {"base": {MEDIUM: {("deimos", 0): 4.0, ("deimos", 1): 5.0, ("deimos", 2): 3.0}}}
    lines = report_section(tmp_path, crashes, rewards)
    assert "| deimos | 0 | 10.0 | 4.00 | 1.50 | 2 |" in lines
    assert "| deimos | 1 | 20.0 | 5.00 | 1.00 | - |" in lines
    assert "| deimos | 2 | 1.0 | 3.00 | 0.00 | - |" in lines
