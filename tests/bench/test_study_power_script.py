"""bench/study_power.py turns two methods' spreads into detectable differences and power."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest


def _table(study: Path, runs: list[tuple[str, str, float, float]], task: str = "quad-arm",
           ) -> None:
    """One run of ``task`` per entry whose paper aggregate of crashes is the entry's (14 equal
    points)."""
    for old in study.glob("*/"):
        shutil.rmtree(old)
    for seed, (terrain, method, period, crashes) in enumerate(runs):
        run = study / method / f"seed{seed}"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps({"task": task, "sampler": method}))
        (run / "eval.jsonl").write_text("".join(json.dumps({
            "iteration": it, "terrain": terrain, "goal_period": period, "crashes": crashes / 10,
            "goal_reward/base": 0.5}) + "\n" for it in range(14)))


def test_detectable_difference_and_power_match_the_normal_formula(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # uniform 100, 200 (SD 70.71, mean 150); deimos 100, 300 (SD 141.42): SD² sum 25 000.
    # n = 10: SE 50, detectable (1.95996 + 0.84162) * 50 = 140.08 (93 % of 150); power for
    # 50 % of 150 = 75: Phi(75 / 50 - 1.95996) = 0.323. n = 5: SE 70.71, 198.1, Phi(-0.899) = 0.184.
    # Rows of another cell or method must not count.
    _table(tmp_path, [("medium", "uniform", 2.0, 100), ("medium", "uniform", 2.0, 200),
                      ("medium", "deimos", 2.0, 100), ("medium", "deimos", 2.0, 300),
                      ("easy", "uniform", 2.0, 9000), ("medium", "uniform", 0.5, 9000),
                      ("medium", "rnd", 2.0, 9000)])
    lines = run_bench("study_power", tmp_path, "--effect", "0.5", "--seeds", "5,10")
    assert lines[0] == ("medium:2: uniform 150.0 crashes (SD 70.7, n = 2), "
                        "deimos 200.0 (SD 141.4, n = 2)")
    assert lines[1].endswith("power for 50% (75 crashes)")
    assert "".join(lines[2].split()) == "5|198(132%ofuniform'smean)|18%"
    assert "".join(lines[3].split()) == "10|140(93%ofuniform'smean)|32%"


def test_a_method_with_one_run_no_table_or_a_bad_cell_is_refused(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    with pytest.raises(SystemExit, match=r"no evaluation records under"):
        run_bench("study_power", tmp_path)
    _table(tmp_path, [("medium", "uniform", 2.0, 100), ("medium", "uniform", 2.0, 200),
                      ("medium", "deimos", 2.0, 100)])
    with pytest.raises(SystemExit, match=r"1 run.* of 'deimos' at medium:2; a spread needs"):
        run_bench("study_power", tmp_path)
    with pytest.raises(SystemExit, match=r"cell 'medium': use terrain:T pairs"):
        run_bench("study_power", tmp_path, "--cell", "medium")
    with pytest.raises(SystemExit, match=r"seed counts >= 1 \(got '0,5'\)"):
        run_bench("study_power", tmp_path, "--seeds", "0,5")


def test_a_baseline_that_never_crashed_has_no_relative_figure(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # The demo's short runs never crash: no spread, no mean, so no share of it and a 0 %
    # relative difference found at the test's near-tail rate (2.5 %, printed as 2 %).
    study = tmp_path / "study"
    _table(study, [("medium", m, 2.0, 0.0) for m in ("uniform", "uniform", "deimos", "deimos")])
    out = run_bench("study_power", study, "--seeds", "5")
    assert out[-1] == "               5 |      0 (uniform never crashed) | 2%"


def test_the_default_effect_is_the_papers_for_the_studys_task(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    runs = [("medium", m, 2.0, c) for m, c in (("uniform", 100), ("uniform", 200),
                                               ("deimos", 100), ("deimos", 300))]
    _table(tmp_path, runs)  # quad-arm, Table 2: 1 - 120.65 / 209.6 = 0.424 -> 42 % of 150: 64
    assert run_bench("study_power", tmp_path, "--seeds", "5")[1].endswith(
        "power for 42% (64 crashes)")
    _table(tmp_path, runs, task="quad")  # Table 5: 1 - 92.17 / 72.96 = -0.263: more crashes
    assert run_bench("study_power", tmp_path, "--seeds", "5")[1].endswith(
        "power for -26% (-39 crashes)")
    _table(tmp_path, [("flat", m, 2.0, c) for _, m, _, c in runs], task="quad")
    with pytest.raises(SystemExit, match=r"no paper value to default --effect to \(the paper "
                                         r"has no quad table cell flat:2\); give --effect"):
        run_bench("study_power", tmp_path, "--cell", "flat:2")
