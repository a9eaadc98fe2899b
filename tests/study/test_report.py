import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from deimos.cli import main
from deimos.study.report import (
    _training_curves,
    bootstrap_ci,
    iqm,
    load_evals,
    mean_se,
    paper_aggregate,
    probability_of_improvement,
    write_report,
)


def test_paper_aggregate_is_rolling_5_then_sum_of_last_10() -> None:
    series = list(range(1, 13))  # 1..12
    # rolling means (window 5, shorter at the start):
    # 1, 1.5, 2, 2.5, 3, 4, 5, 6, 7, 8, 9, 10 -> last 10 from 2 .. 10 sum to 57
    assert paper_aggregate(series) == pytest.approx(2 + 2.5 + 3 + 4 + 5 + 6 + 7 + 8 + 9 + 10)
    assert paper_aggregate([4.0]) == 4.0
    assert paper_aggregate([2.0, 4.0]) == pytest.approx(2 + 3)
    with pytest.raises(ValueError, match="empty"):
        paper_aggregate([])


def test_mean_se_iqm_and_improvement_by_hand() -> None:
    m, se = mean_se([1.0, 2.0, 3.0, 4.0])
    assert m == 2.5 and se == pytest.approx(math.sqrt(5 / 3) / 2)  # std(ddof=1) = 1.29
    assert mean_se([7.0]) == (7.0, 0.0)
    # IQM of 8 values drops 2 per side: mean(3, 4, 5, 6) = 4.5; agrees with scipy's trim_mean.
    x = [1, 2, 3, 4, 5, 6, 7, 100]
    assert iqm(x) == 4.5 == pytest.approx(stats.trim_mean(x, 0.25))
    # P(X < Y) + 1/2 P(X = Y): pairs (1,2) (1,3) (2,2) (2,3) -> (1 + 1 + 0.5 + 1) / 4
    assert probability_of_improvement([1, 2], [2, 3]) == pytest.approx(3.5 / 4)
    lo, hi = bootstrap_ci([5.0] * 10)
    assert lo == hi == 5.0
    sample = np.random.default_rng(0).normal(0, 1, 40)
    lo, hi = bootstrap_ci(list(sample), stat=np.mean)
    # It contains the sample mean and is about 2 x 1.96 x s / sqrt(n) wide.
    assert lo < sample.mean() < hi
    assert hi - lo == pytest.approx(2 * 1.96 * sample.std(ddof=1) / math.sqrt(40), rel=0.2)


def _write_study(root: Path) -> None:
    # Two samplers x two seeds, one cell, three evaluations each (iterations 0, 1, 2).
    crashes = {("uniform", 0): [10, 8, 6], ("uniform", 1): [12, 10, 8],
               ("deimos", 0): [9, 5, 1], ("deimos", 1): [7, 5, 3]}
    for (sampler, seed), series in crashes.items():
        run = root / sampler / f"seed{seed}"
        run.mkdir(parents=True)
        with (run / "eval.jsonl").open("w") as f:
            for it, c in enumerate(series):
                f.write(json.dumps({"iteration": it, "terrain": "medium", "goal_period": 2.0,
                                    "crashes": c, "goal_reward/base": 0.5 + 0.1 * seed,
                                    "env_steps": 100}) + "\n")
        (run / "progress.csv").write_text(
            "iteration,director/crash_fraction,director/goal_reward/base\n"
            "0,0.5,0.1\n1,0.4,0.2\n2,0.3,0.3\n")


def test_report_tables_match_hand_computed_aggregates(tmp_path: Path) -> None:
    _write_study(tmp_path)
    assert len(load_evals(tmp_path)) == 12
    path = write_report(tmp_path)
    text = path.read_text()
    # uniform seed 0: rolling [10, 9, 8] summed = 27; seed 1: [12, 11, 10] = 33 -> 30 ± 3
    # deimos  seed 0: [9, 7, 5] = 21; seed 1: [7, 6, 5] = 18 -> 19.5 ± 1.5
    assert "| uniform | 2 | 30.00 ± 3.00 |" in text
    assert "| deimos | 2 | 19.50 ± 1.50 |" in text
    # base reward: seed 0 -> 3 x 0.5 = 1.5, seed 1 -> 3 x 0.6 = 1.8 -> 1.65 ± 0.15
    assert "1.650 ± 0.150" in text
    # deimos beats uniform in every pair of seeds: P(improvement) = 1
    assert "| medium | 2.0 | uniform | 30.00 |" in text and "| 1.00 |" in text
    for name in ("table_paper.csv", "table_robust.csv", "crashes_boxplot.png",
                 "training_curves.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_repeated_evaluation_after_resume_counts_once(tmp_path: Path) -> None:
    _write_study(tmp_path)
    # A run killed between its evaluation at iteration 2 and the next checkpoint evaluates
    # iteration 2 again after --resume: the later record replaces the earlier one.
    with (tmp_path / "uniform" / "seed0" / "eval.jsonl").open("a") as f:
        f.write(json.dumps({"iteration": 2, "terrain": "medium", "goal_period": 2.0,
                            "crashes": 0, "goal_reward/base": 0.5, "env_steps": 100}) + "\n")
    text = write_report(tmp_path).read_text()
    # uniform seed 0 is now [10, 8, 0] -> rolling [10, 9, 6] = 25; seed 1 = 33 -> 29 ± 4
    assert "| uniform | 2 | 29.00 ± 4.00 |" in text


def test_training_curves_align_by_iteration(tmp_path: Path) -> None:
    run = tmp_path / "deimos" / "seed0"
    run.mkdir(parents=True)
    # Iteration 0 has no crash fraction yet (no window closed); iteration 1 was repeated by a
    # resume; the later row wins and empty cells become NaN instead of shifting the series.
    (run / "progress.csv").write_text(
        "iteration,time,director/crash_fraction,director/goal_reward/base\n"
        "0,1.0,,0.1\n1,2.0,0.9,0.2\n1,3.0,0.8,0.25\n2,4.0,0.7,0.3\n")
    (curves,) = _training_curves(tmp_path)["deimos"]
    np.testing.assert_array_equal(curves["director/crash_fraction"], [np.nan, 0.8, 0.7])
    np.testing.assert_array_equal(curves["director/goal_reward/base"], [0.1, 0.25, 0.3])
    assert "time" not in curves


def test_report_cli_and_empty_study(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write_study(tmp_path / "s")
    main(["report", str(tmp_path / "s")])
    assert "report written to" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="no evaluation records"):
        main(["report", str(tmp_path / "empty")])
