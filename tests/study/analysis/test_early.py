"""The early evaluations: each run's evaluations before the paper's tail, and their section."""

from __future__ import annotations

import csv
from pathlib import Path

from study_files import report_section

from deimos.study.analysis.early import early_points
from deimos.study.analysis.load import Observations
from deimos.study.analysis.stats import PAPER_POINTS


def _record(sampler: str, seed: int, it: int, terrain: str = "medium", period: float = 2.0,
            crashes: float = 0.0, base: float = 0.3) -> dict:
    return {"sampler": sampler, "seed": seed, "iteration": it, "terrain": terrain,
            "goal_period": period, "crashes": crashes, "goal_reward/base": base}


def _series(sampler: str, seed: int, early: dict[int, tuple[float, float]], **cell) -> list[dict]:
    """``early`` iterations, then the 14 tail points 100, 101, ... (1 crash, base 0.9)."""
    return ([_record(sampler, seed, it, crashes=c, base=b, **cell) for it, (c, b) in early.items()]
            + [_record(sampler, seed, 100 + k, crashes=1, base=0.9, **cell)
               for k in range(PAPER_POINTS)])


def test_the_points_before_the_last_14_per_run_the_later_record_winning() -> None:
    rows = _series("uniform", 0, {47: (0, 0.31), 95: (3, 0.36)})
    rows.append(_record("uniform", 0, 95, crashes=8, base=0.40))  # a resume repeated 95
    rows += _series("deimos", 1, {47: (1, 0.30)})
    assert early_points(Observations.from_records(rows), ["base"]) == {("medium", 2.0): {
        ("uniform", 0): [(47, 0.0, [0.31]), (95, 8.0, [0.40])],
        ("deimos", 1): [(47, 1.0, [0.30])]}}


def test_the_section_shows_medium_at_2_s_and_writes_every_cell(tmp_path: Path) -> None:
    rows = (_series("uniform", 0, {47: (0, 0.31), 95: (12, 0.43)})
            + _series("deimos", 0, {95: (4, 0.34)})  # no evaluation at 47: "-"
            + _series("uniform", 0, {47: (5, 0.2)}, terrain="easy", period=2.0))
    lines = report_section(tmp_path, rows, "early")
    assert lines[0] == "## Before the tail: when the runs start to walk (terrain medium, T = 2.0 s)"
    assert "| method | seed | iteration 47 | iteration 95 |" in lines
    assert "| deimos | 0 | - | 4 (0.34) |" in lines
    assert "| uniform | 0 | 0 (0.31) | 12 (0.43) |" in lines
    with (tmp_path / "table_early.csv").open() as f:
        table = [(r["terrain"], r["method"], r["iteration"], r["crashes"], r["reward_base"])
                 for r in csv.DictReader(f)]
    assert table == [("easy", "uniform", "47", "5.0", "0.2"),
                     ("medium", "deimos", "95", "4.0", "0.34"),
                     ("medium", "uniform", "47", "0.0", "0.31"),
                     ("medium", "uniform", "95", "12.0", "0.43")]


def test_a_run_stopped_early_shows_its_points_and_a_cell_without_any_is_not_shown(
        tmp_path: Path) -> None:
    # Medium at 2 s holds only a stopped run's tail-length series: its 14 iterations 47-60 are
    # the cell's last 14, so nothing is before them, and the table shows hard at 10 s instead,
    # where the stopped run's 47 and 95 come before the finished run's tail.
    rows = [_record("deimos", 2, 47 + k) for k in range(PAPER_POINTS)]
    rows += _series("uniform", 0, {47: (0, 0.31)}, terrain="hard", period=10.0)
    rows += [_record("deimos", 2, it, terrain="hard", period=10.0, crashes=c, base=0.32)
             for it, c in ((47, 1), (95, 2))]
    lines = report_section(tmp_path, rows, "early")
    assert lines[0].endswith("(terrain hard, T = 10.0 s)")
    assert "| method | seed | iteration 47 | iteration 95 |" in lines
    assert "| deimos | 2 | 1 (0.32) | 2 (0.32) |" in lines
    assert "| uniform | 0 | 0 (0.31) | - |" in lines
    rows = [{k: v for k, v in r.items() if k != "goal_reward/base"} for r in rows]
    assert report_section(tmp_path / "no-groups", rows, "early") == []


def test_without_medium_at_2_s_the_first_cell_shows_and_a_tail_only_study_has_none(
        tmp_path: Path) -> None:
    rows = _series("uniform", 0, {10: (2, 0.5)}, terrain="hard", period=10.0)
    assert report_section(tmp_path, rows, "early")[0].endswith("(terrain hard, T = 10.0 s)")
    assert report_section(tmp_path / "none", _series("uniform", 0, {}), "early") == []
    assert not (tmp_path / "none" / "table_early.csv").exists()
