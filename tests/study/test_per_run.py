import csv
from pathlib import Path

import pytest

from deimos.study.per_run import report_section

MEDIUM, HARD = ("medium", 2.0), ("hard", 2.0)


def test_per_run_table_lists_each_run_with_its_mean_reward_over_cells(tmp_path: Path) -> None:
    crashes = {MEDIUM: {("uniform", 0): 30.0, ("deimos", 0): 10.0, ("deimos", 1): 25.0},
               HARD: {("uniform", 0): 80.0, ("deimos", 0): 40.0}}
    rewards = {"base": {MEDIUM: {("uniform", 0): 6.0, ("deimos", 0): 4.0, ("deimos", 1): 7.0},
                        HARD: {("uniform", 0): 5.0, ("deimos", 0): 3.0}}}
    lines = report_section(tmp_path, crashes, rewards)
    assert lines[0] == "## Per run: crashes against goal reward"
    assert "| method | seed | crashes hard, T = 2.0 s | crashes medium, T = 2.0 s | " \
        "base reward (0–10) |" in lines
    # Rows sorted by method and seed; the reward is the mean over the run's cells:
    # deimos 0 (4 + 3) / 2 = 3.5, uniform 0 (6 + 5) / 2 = 5.5; deimos 1 has medium only.
    rows = [line for line in lines if line.startswith("| deimos") or line.startswith("| uniform")]
    assert rows == ["| deimos | 0 | 40.0 | 10.0 | 3.50 |", "| deimos | 1 | - | 25.0 | 7.00 |",
                    "| uniform | 0 | 80.0 | 30.0 | 5.50 |"]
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
