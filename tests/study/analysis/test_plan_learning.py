"""The pre-registered plan and the learning-stage checks, on hand-made cases."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from deimos.study.analysis.learning import (
    POOLED,
    learning_flag,
    spearman,
    tail_trend,
    walk_correlations,
)
from deimos.study.analysis.load import run_columns
from deimos.study.analysis.plan import departures, parse_plan, provisional
from deimos.study.analysis.training import walk_start
from deimos.study.definition import PRIMARY_CELL, SECONDARY_CELLS, WALK_TRACKING

TEMPLATE = Path(__file__).parents[3] / "docs" / "study_plan_template.md"


def test_the_template_plan_is_the_analysis_plan() -> None:
    plan = parse_plan(TEMPLATE.read_text())
    assert plan.primary_cell == PRIMARY_CELL and set(plan.secondary_cells) == set(SECONDARY_CELLS)
    assert plan.seeds["uniform"] == 10 and plan.seeds["deimos-minmax-threshold"] == 5
    counts = dict(plan.seeds)
    assert departures(plan, counts, 0.05) == []  # every planned run there, nothing else
    assert provisional(plan, counts, "deimos") is None


def test_departures_name_missing_runs_unplanned_methods_and_other_rules() -> None:
    text = TEMPLATE.read_text().replace("secondary_correction: holm",
                                        "secondary_correction: bonferroni")
    plan = parse_plan(text)
    counts = {"uniform": 3, "deimos": 10, "cl": 3, "rnd": 3, "deimos-canonical": 3,
              "deimos-min-threshold": 4, "deimos-tau0.3": 3}
    found = departures(plan, counts, 0.05)
    assert "the plan's secondary correction is 'bonferroni', the analysis' 'holm'" in found
    assert "`uniform`: n = 3 of the planned 10: provisional" in found
    assert "`deimos-min-threshold`: n = 4, more than the planned 3" in found
    assert "`deimos-minmax-threshold`: none of the planned 5 runs yet" in found
    assert "`deimos-tau0.3`: not in the plan (3 runs)" in found
    assert len(found) == 5
    assert provisional(plan, counts, "uniform") == "n = 3 of the planned 10: provisional"
    assert provisional(None, counts, "uniform") is None


def test_a_malformed_plan_is_refused_by_line() -> None:
    with pytest.raises(ValueError, match="no fenced ```plan block"):
        parse_plan("# a plan\n\nprimary_cell: medium, 2\n")
    good = TEMPLATE.read_text()
    with pytest.raises(ValueError, match="line 2: 'primary_tset: welch' is not one of"):
        parse_plan(good.replace("primary_test: welch", "primary_tset: welch"))
    with pytest.raises(ValueError, match="lacks read_at"):
        parse_plan(good.replace("read_at: planned counts\n", ""))
    with pytest.raises(ValueError, match="'uniform ten' is not 'method count'"):
        parse_plan(good.replace("uniform 10", "uniform ten"))


def test_a_study_with_a_plan_reports_its_departures(reported: Path, tmp_path: Path) -> None:
    import shutil

    from deimos.study.report.readme import results_block

    study = Path(shutil.copytree(reported, tmp_path / "tiny_study"))
    (study / "PLAN.md").write_text(TEMPLATE.read_text())
    text = results_block(study, tmp_path / "README.md")
    # The tiny study has 2 runs each of uniform and deimos in the primary cell.
    assert "Pre-registration: the study's PLAN.md (primary cell medium, T = 2 s, Holm over 3 " \
        "secondary cells" in text
    assert "`uniform`: n = 2 of the planned 10: provisional" in text
    assert "*inconclusive at 2 seeds of deimos, 2 of uniform; `deimos`: n = 2 of the planned " \
        "10: provisional; `uniform`: n = 2 of the planned 10: provisional*" in text


def test_spearman_is_exact_for_few_runs() -> None:
    # 3 runs in reverse order: ρ = -1; of the 3! = 6 pairings only the reverse one reaches
    # |ρ| = 1 besides the identity: p = 2/6 (scipy's t approximation would give 0).
    rho, p = spearman([1, 2, 3], [30, 20, 10])
    assert rho == pytest.approx(-1) and p == pytest.approx(1 / 3)
    rows = [{"method": m, "walk_start": w, "crashes": c} for m, w, c in [
        ("uniform", 100, 50.0), ("uniform", 120, 40.0), ("uniform", 140, 30.0),
        ("deimos", 150, 20.0), ("deimos", 160, 25.0), ("deimos", 170, 10.0),
        ("deimos", None, 5.0)]]  # not turned: left out
    found = {r["method"]: r for r in walk_correlations(rows)}
    assert found["uniform"]["rho"] == pytest.approx(-1) and found["deimos"]["runs"] == 3
    # Pooled, 6 runs: walk starts 100..170 against crashes 50, 40, 30, 20, 25, 10: ranks
    # (1..6) against (6, 5, 4, 2, 3, 1): d² = 25 + 9 + 1 + 4 + 4 + 25 = 68,
    # ρ = 1 - 6 * 68 / (6 * 35) = -0.943; exact p over 720 pairings is small (< 0.05).
    pooled = found[POOLED]
    assert pooled["runs"] == 6 and pooled["rho"] == pytest.approx(1 - 6 * 68 / 210)
    assert pooled["p"] < 0.05 and learning_flag(list(found.values())) == pooled
    assert learning_flag([{**pooled, "rho": 0.9}]) is None


def test_tail_trend_flat_and_rising_by_hand() -> None:
    # 10 evaluations at iterations 0..90; the tail is iterations >= 54: 60, 70, 80, 90.
    flat = [(10 * i, 50.0 + (i % 2)) for i in range(10)]
    check = tail_trend(flat)
    assert check is not None and check["tail_from"] == 60 and check["tail_points"] == 4
    assert check["within"] and not check["rising"] and check["converged"]
    rising = [(10 * i, 10.0 * i) for i in range(10)]
    check = tail_trend(rising)
    assert check is not None and check["rising"] and not check["converged"]
    # Slope 1 crash per iteration: 100 per 100 iterations.
    assert check["slope_per_100"] == pytest.approx(100)
    assert tail_trend([(0, 1.0), (10, 2.0)]) is None  # too few points in the tail


def test_walk_start_is_the_first_iteration_above_the_walking_base_tracking() -> None:
    nan = float("nan")
    tracking = np.array([0.28, 0.30, nan, 0.36, 0.37, 0.34, 0.50])  # 0.36 itself does not pass
    level = np.array([3.0, 2.0, 1.0, 1.0, 2.0, 3.0, 4.0])
    assert WALK_TRACKING == 0.36
    assert walk_start({"train/base_tracking": tracking, "train/terrain_level": level}) == 4
    assert walk_start({"train/base_tracking": np.full(4, 0.3)}) is None  # stands throughout
    # v1's runs logged no base tracking: their curriculum turn (lowest level, then rising) stands in
    assert walk_start({"train/terrain_level": level}) == 2
    assert walk_start({"train/base_tracking": np.full(7, nan), "train/terrain_level": level}) == 2
    assert walk_start({"train/terrain_level": np.array([3.0, 2.0, 1.0])}) is None  # not turned


def test_a_narrowing_samplers_walk_start_counts_only_its_whole_box_iterations() -> None:
    # cl's tracking is on its own goals: at half the box standing earns 0.6. Only from
    # iteration 3, where its base range is the whole box, does 0.36 mean walking.
    tracking = np.array([0.60, 0.62, 0.65, 0.33, 0.40, 0.45])
    box = np.array([0.5, 0.5, 0.9, 1.0, 1.0, 1.0])
    assert walk_start({"train/base_tracking": tracking, "sampler/range/base": box}) == 4
    assert walk_start({"train/base_tracking": tracking,
                       "sampler/range/base": np.full(6, 0.5)}) is None  # never the whole box
    # Against the committed cl run of the first rule, whose range stopped at 0.4 of the box.
    run = run_columns(Path(__file__).parents[3] / "results/task-v2/quad-arm/cl-rule1/seed0"
                      / "progress.csv")
    assert run["train/base_tracking"][0] > WALK_TRACKING and walk_start(run) is None
