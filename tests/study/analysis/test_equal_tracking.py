"""Crashes at equal tracking and its section, on hand-made evaluation points."""

import csv
from pathlib import Path

import numpy as np
import pytest
from study_files import report_section as study_section

from deimos.study.analysis.equal_tracking import (
    _points,
    difference_interval,
    difference_table,
    fit_line,
)
from deimos.study.analysis.load import Observations


def report_section(root: Path, rows: list[dict], groups: list[str], **kw: object) -> list[str]:
    if not groups:
        rows = [{k: v for k, v in r.items() if not k.startswith("goal_reward/")} for r in rows]
    return study_section(root, rows, "equal_tracking", **kw)


def _row(sampler: str, seed: int, iteration: int, base: float, crashes: float,
         terrain: str = "medium") -> dict:
    return {"sampler": sampler, "seed": seed, "iteration": iteration, "terrain": terrain,
            "goal_period": 2.0, "crashes": crashes, "goal_reward/base": base}


# uniform's points lie on crashes = 10 + 100 base; deimos's run 0 sits 5 below the line, run 1
# 3 below (its point at base 0.5 lies outside uniform's range 0.1-0.4).
ROWS = [_row("uniform", 0, 1, 0.1, 20.0), _row("uniform", 0, 2, 0.3, 40.0),
        _row("uniform", 0, 3, 0.35, 45.0),
        _row("uniform", 1, 1, 0.2, 30.0), _row("uniform", 1, 2, 0.4, 50.0),
        _row("uniform", 1, 3, 0.25, 35.0),
        _row("deimos", 0, 1, 0.1, 15.0), _row("deimos", 0, 2, 0.2, 25.0),
        _row("deimos", 1, 1, 0.3, 37.0), _row("deimos", 1, 2, 0.5, 57.0)]


def test_residuals_differences_and_range_hand_computed(tmp_path: Path) -> None:
    lines = report_section(tmp_path, ROWS, ["base"])
    assert lines[0] == "## Crashes at equal tracking"
    # deimos residuals -5, -3 -> -4 ± 1 (std sqrt(2) / sqrt(2)); uniform's are 0 ± 0 (each
    # run on the other's line, the same line). Raw: deimos mean crashes 20, 47 -> 33.5 ± 13.5;
    # uniform 35, 115 / 3 -> 110 / 3 ± 5 / 3, so -19 / 6 ± hypot(13.5, 5 / 3). Inside range:
    # 3 of deimos's 4 points.
    raw_se = float(np.hypot(13.5, 5 / 3))
    # No bootstrap interval with two uniform runs: every usable resample would hold both.
    assert f"| medium | 2.0 | deimos | 2 | -4.00 ± 1.00 | -4.00 ± 1.00 | - | " \
        f"-3.17 ± {raw_se:.2f} | 0.75 |" in lines
    assert "| medium | 2.0 | uniform | 2 | +0.00 ± 0.00 | - | - | - | 1.00 |" in lines
    with (tmp_path / "table_equal_tracking.csv").open() as f:
        table = {r["method"]: r for r in csv.DictReader(f)}
    assert float(table["deimos"]["difference"]) == pytest.approx(-4.0)
    assert float(table["deimos"]["raw_difference_se"]) == pytest.approx(raw_se)
    assert [float(table["uniform"][k]) for k in ("coef_intercept", "coef_base")] == \
        pytest.approx([10.0, 100.0])
    assert table["uniform"]["difference"] == "nan"
    assert table["deimos"]["difference_ci_low"] == "nan"
    assert table["deimos"]["difference_ci_resamples"] == "0"


def test_the_bootstrap_interval_with_an_exact_line(tmp_path: Path) -> None:
    # A third uniform run on the same line: every resample with two distinct uniform runs has
    # the exact line (one with a single run is drawn again), so the difference is deimos's
    # drawn mean: -5, -4 or -3 (P = 1/4, 1/2, 1/4), whose 2.5 % and 97.5 % quantiles are -5
    # and -3.
    rows = [*ROWS, _row("uniform", 2, 1, 0.15, 25.0), _row("uniform", 2, 2, 0.3, 40.0)]
    lines = report_section(tmp_path, rows, ["base"], reps=400)
    assert any(line.startswith("| medium | 2.0 | deimos | 2 | -4.00 ± 1.00 | -4.00 ± 1.00 | "
                               "[-5.00, -3.00] |") for line in lines)
    with (tmp_path / "table_equal_tracking.csv").open() as f:
        (row,) = [r for r in csv.DictReader(f) if r["method"] == "deimos"]
    assert [float(row[k]) for k in ("difference_ci_low", "difference_ci_high")] == \
        pytest.approx([-5.0, -3.0])
    assert row["difference_ci_resamples"] == "400"


def test_the_bootstrap_refits_the_line_with_each_resample_of_runs(tmp_path: Path) -> None:
    # Noisy runs: the interval must match a brute-force bootstrap that refits fit_line on the
    # drawn runs' points (duplicates included) with the same draws, and hold the estimate.
    rng = np.random.default_rng(3)
    rows = [_row(s, k, i, b, 10 + 100 * b + off + rng.normal(0, 4))
            for s, off in (("uniform", 0.0), ("deimos", -6.0)) for k in range(4)
            for i, b in enumerate(rng.uniform(0.1, 0.5, 6))]
    runs = _points(Observations.from_records(rows), ["base"])[("medium", 2.0)]
    base = [r for r in runs if r[0] == "uniform"]
    own = [r for r in runs if r[0] == "deimos"]
    low, high, kept = difference_interval(runs, base, own, reps=300, seed=5)
    assert kept == 300

    def resid(run: tuple[str, int], fitted: list[tuple[str, int]]) -> float:
        pts = [p for f in fitted for p in runs[f]]
        coef = fit_line([p[0] for p in pts], [p[1] for p in pts])
        return float(np.mean([c - coef[0] - coef[1] * r[0] for r, c in runs[run]]))

    draws, brute = np.random.default_rng(5), []
    while len(brute) < 300:
        drawn = [base[i] for i in draws.integers(0, 4, 4)]
        mine = [own[i] for i in draws.integers(0, 4, 4)]
        if len(set(drawn)) < 2:
            continue
        ref = np.mean([resid(r, [o for o in drawn if o != r]) for r in drawn])
        brute.append(np.mean([resid(r, drawn) for r in mine]) - ref)
    assert (low, high) == pytest.approx(tuple(np.quantile(brute, [0.025, 0.975])))
    report_section(tmp_path, rows, ["base"])
    with (tmp_path / "table_equal_tracking.csv").open() as f:
        (row,) = [r for r in csv.DictReader(f) if r["method"] == "deimos"]
    assert low < float(row["difference"]) < high
    assert float(row["difference_ci_low"]) < float(row["difference"])


def test_a_baseline_run_that_alone_fixes_no_line_is_never_left_alone(tmp_path: Path) -> None:
    # uniform seed 1 has one constant reward: a resample that leaves it alone (seed 0 or 2 left
    # out, seed 1 all that is left) has no line and is drawn again. Seeds 0 and 2 span rewards
    # 0-100, so a left-out sum formed by subtracting from the total would keep rounding error
    # that passes for rank; the interval must match the brute force that refits each line.
    rng = np.random.default_rng(7)
    rows = [_row("uniform", k, i, b, 10 + 100 * b + rng.normal(0, 4))
            for k in (0, 2) for i, b in enumerate(rng.uniform(0, 100, 30))]
    rows += [_row("uniform", 1, i, 0.1, 20 + rng.normal(0, 4)) for i in range(6)]
    rows += [_row("deimos", k, i, b, 5 + 100 * b + rng.normal(0, 4))
             for k in (0, 1) for i, b in enumerate(rng.uniform(0, 1, 6))]
    runs = _points(Observations.from_records(rows), ["base"])[("medium", 2.0)]
    base = [r for r in runs if r[0] == "uniform"]
    own = [r for r in runs if r[0] == "deimos"]
    low, high, kept = difference_interval(runs, base, own, reps=200, seed=1)

    def line(fitted: list[tuple[str, int]]) -> np.ndarray | None:
        pts = [p for f in fitted for p in runs[f]]
        return fit_line([p[0] for p in pts], [p[1] for p in pts]) if pts else None

    def resid(run: tuple[str, int], coef: np.ndarray) -> float:
        return float(np.mean([c - coef[0] - coef[1] * r[0] for r, c in runs[run]]))

    draws, brute = np.random.default_rng(1), []
    for _ in range(400):
        drawn = [base[i] for i in draws.integers(0, 3, 3)]
        mine = [own[i] for i in draws.integers(0, 2, 2)]
        coef = line(drawn)
        left = {r: line([o for o in drawn if o != r]) for r in set(drawn)}
        if len(brute) == 200 or coef is None or any(c is None for c in left.values()):
            continue
        ref = np.mean([resid(r, left[r]) for r in drawn])  # type: ignore[arg-type]
        brute.append(np.mean([resid(r, coef) for r in mine]) - ref)
    # Fewer than 200 of the 400 draws have every line: the interval rests on those.
    assert kept == len(brute) and 100 < kept < 200
    assert (low, high) == pytest.approx(tuple(np.quantile(brute, [0.025, 0.975])))
    assert -15 < low < high < 5  # deimos sits 5 below the line


def test_each_baseline_run_is_measured_against_the_others_line(tmp_path: Path) -> None:
    # Three uniform runs at rewards 0.1, 0.2, 0.3, offset +2, -2 and 0 from 10 + 100 base. The
    # line of two runs with the same rewards is the base line plus their mean offset, so the
    # left-out residuals are 2 - (-1) = 3, -2 - 1 = -3 and 0: 0 ± std(3, -3, 0) / sqrt(3) =
    # 0 ± 1.73 (in sample they would be 2, -2, 0: ± 1.15).
    rows = [_row("uniform", k, i, 0.1 * i, 10.0 + 10.0 * i + offset)
            for k, offset in enumerate((2.0, -2.0, 0.0)) for i in (1, 2, 3)]
    lines = report_section(tmp_path, rows, ["base"])
    assert "| medium | 2.0 | uniform | 3 | +0.00 ± 1.73 | - | - | - | 1.00 |" in lines


def test_a_repeated_iteration_counts_once_with_its_later_record(tmp_path: Path) -> None:
    # A resumed run repeats an evaluation: the later record replaces the earlier one, so
    # deimos run 0's first point is 5 below the line (not the stale 100 crashes).
    rows = [_row("deimos", 0, 1, 0.1, 100.0), *ROWS]
    assert "| medium | 2.0 | deimos | 2 | -4.00 ± 1.00 |" in " ".join(
        report_section(tmp_path, rows, ["base"]))


def test_cells_and_studies_the_line_cannot_be_fitted_for(tmp_path: Path) -> None:
    # One uniform run: no section at all; two, but every point at one reward: named as such.
    one = [r for r in ROWS if not (r["sampler"] == "uniform" and r["seed"] == 1)]
    assert report_section(tmp_path, one, ["base"]) == []
    assert report_section(tmp_path, ROWS, []) == []
    flat = [_row("uniform", k, i, 0.2, 10.0 + i, terrain="hard") for k in (0, 1) for i in (1, 2)]
    lines = report_section(tmp_path, [*ROWS, *flat], ["base"])
    assert "| hard | 2.0 | - | - | uniform's points do not determine the line | - | - | - | - |" \
        in lines
    assert any(line.startswith("| medium | 2.0 | deimos |") for line in lines)
    # The numbers without the markdown: the medium rows, and hard named as left out.
    table, undetermined = difference_table(Observations.from_records([*ROWS, *flat]), ["base"])
    assert undetermined == [("hard", 2.0)]
    assert [(r["terrain"], r["method"]) for r in table] == [("medium", "deimos"),
                                                             ("medium", "uniform")]
    assert table[0]["difference"] == pytest.approx(-4.0)
    assert difference_table(Observations.from_records(one), ["base"]) is None


def test_fit_line_recovers_a_plane_and_refuses_bad_input() -> None:
    rewards = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.2]]
    crashes = [3.0 + 2.0 * a - 4.0 * b for a, b in rewards]
    assert fit_line(rewards, crashes) == pytest.approx([3.0, 2.0, -4.0])
    assert fit_line([[0.1], [0.1], [0.1]], [1.0, 2.0, 3.0]) is None  # constant reward
    assert fit_line([[0.1, 0.2]], [1.0]) is None  # fewer points than coefficients
    assert fit_line([[0.1], [0.2]], [1.0, 2.0]) is None  # as many: nothing left to judge by
    with pytest.raises(ValueError, match="3 reward rows but 2 crash counts"):
        fit_line([[0.1], [0.2], [0.3]], [1.0, 2.0])
