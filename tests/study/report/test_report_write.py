import csv
import importlib.util
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from deimos.cli import main
from deimos.study.analysis.load import load_evals, load_study, run_columns
from deimos.study.analysis.stats import (
    bootstrap_ci,
    iqm,
    mean_se,
    paper_aggregate,
    probability_of_improvement,
)
from deimos.study.analysis.training import fear_methods, stack, tail_mean_se
from deimos.study.report import write_report
from deimos.study.report.figures import fear_figure, training_figure
from deimos.study.report.tables import md_row, md_rule, pm, preset_levels


def training_curves(study: Path) -> dict[str, list[dict[str, np.ndarray]]]:
    """Method -> each run's progress columns (the runs of a study without evaluations)."""
    out: dict[str, list[dict[str, np.ndarray]]] = {}
    for path in sorted(study.glob("*/seed*/progress.csv")):
        cols = run_columns(path)
        if cols:
            out.setdefault(path.parent.parent.name, []).append(cols)
    return out


def test_paper_aggregate_is_rolling_5_then_sum_of_last_10() -> None:
    series = list(range(1, 13))  # 1..12
    # rolling means (window 5, shorter at the start):
    # 1, 1.5, 2, 2.5, 3, 4, 5, 6, 7, 8, 9, 10 -> last 10 from 2 .. 10 sum to 57
    assert paper_aggregate(series) == pytest.approx(2 + 2.5 + 3 + 4 + 5 + 6 + 7 + 8 + 9 + 10)
    assert paper_aggregate([4.0]) == 4.0
    assert paper_aggregate([2.0, 4.0]) == pytest.approx(2 + 3)
    with pytest.raises(ValueError, match="empty"):
        paper_aggregate([])


def test_pm_formats_mean_and_se_and_leaves_out_what_is_missing() -> None:
    nan = float("nan")
    assert pm(2.344, 0.5, 2) == "2.34 ± 0.50"
    assert pm(3.0, nan, 1) == "3.0"  # a single run: the mean alone
    assert pm(nan, 0.5, 1) == "-"
    assert pm(1.5, 0.25, 1, sign=True) == "+1.5 ± 0.2"  # round half to even
    assert pm(-0.004, nan, 2, sign=True) == "+0.00"  # a rounding -0 shows as +0
    assert pm(-2.0, 1.0, 0, sign=True) == "-2 ± 1"


def test_markdown_rows_and_rule_by_hand() -> None:
    assert md_row("uniform", 10, 2.0, "-") == "| uniform | 10 | 2.0 | - |"
    assert md_row("T") == "| T |"
    assert md_rule(3) == "|---|---|---|"


def test_mean_se_iqm_and_improvement_by_hand() -> None:
    m, se = mean_se([1.0, 2.0, 3.0, 4.0])
    assert m == 2.5 and se == pytest.approx(math.sqrt(5 / 3) / 2)  # std(ddof=1) = 1.29
    m, se = mean_se([7.0])  # one value has no SE
    assert m == 7.0 and math.isnan(se)
    # IQM of 8 values drops 2 per side: mean(3, 4, 5, 6) = 4.5; agrees with scipy's trim_mean.
    x = [1, 2, 3, 4, 5, 6, 7, 100]
    assert iqm(x) == 4.5 == pytest.approx(stats.trim_mean(x, 0.25))
    # P(X < Y) + 1/2 P(X = Y): pairs (1,2) (1,3) (2,2) (2,3) -> (1 + 1 + 0.5 + 1) / 4
    assert probability_of_improvement([1, 2], [2, 3]) == pytest.approx(3.5 / 4)
    lo, hi = bootstrap_ci([5.0] * 10)
    assert lo == hi == 5.0
    assert all(math.isnan(b) for b in bootstrap_ci([5.0]))  # one seed: no interval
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


def test_a_method_at_one_seed_gets_no_interval(tmp_path: Path) -> None:
    _write_study(tmp_path)
    shutil.copytree(tmp_path / "uniform" / "seed0", tmp_path / "rnd" / "seed0")
    text = write_report(tmp_path).read_text()
    # rnd seed 0 is uniform seed 0: 27 crashes; bootstrapping one value would give [27, 27].
    assert "| medium | 2.0 | rnd | 27.00 | - | 1.00 |" in text  # deimos 21 and 18 < 27
    assert "| medium | 2.0 | uniform | 30.00 | [27.00, 33.00] |" in text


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
    (curves,) = training_curves(tmp_path)["deimos"]
    np.testing.assert_array_equal(curves["director/crash_fraction"], [np.nan, 0.8, 0.7])
    np.testing.assert_array_equal(curves["director/goal_reward/base"], [0.1, 0.25, 0.3])
    assert "time" not in curves


def test_training_curves_leave_out_a_cut_row_and_name_a_corrupt_field(tmp_path: Path) -> None:
    run = tmp_path / "deimos" / "seed0"
    run.mkdir(parents=True)
    # The last row was cut mid-write (fields missing): left out, not read as empty values.
    (run / "progress.csv").write_text("iteration,time,loss\n0,1.0,0.5\n1,2.0,0.4\n2,3.0")
    (curves,) = training_curves(tmp_path)["deimos"]
    np.testing.assert_array_equal(curves["loss"], [0.5, 0.4])
    (run / "progress.csv").write_text("iteration,time,loss\n0,1.0,0.5\n1,2.0,0.4x\n")
    with pytest.raises(ValueError, match=r"seed0/progress.csv: iteration 1, column 'loss': "
                                         r"'0.4x' is not a number"):
        training_curves(tmp_path)
    (run / "progress.csv").write_text("")  # created, nothing written yet
    assert training_curves(tmp_path) == {}


def test_report_cli_and_empty_study(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write_study(tmp_path / "s")
    main(["report", str(tmp_path / "s")])
    assert "report written to" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="no evaluation records"):
        main(["report", str(tmp_path / "empty")])


FIXTURE = Path(__file__).parent.parent / "fixtures" / "tiny_study"
FIGURES = ("crashes_boxplot.png", "crashes_vs_reward.png", "training_curves.png",
           "terrain_levels.png", "fear_diagnostics.png")


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _section(text: str, heading: str) -> str:
    """The text under ``## heading`` up to the next second-level heading."""
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def _copy_fixture(tmp_path: Path) -> Path:
    study = tmp_path / "tiny_study"
    shutil.copytree(FIXTURE, study)
    return study


def test_fixture_is_what_its_generator_writes(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("make_tiny_study",
                                                  FIXTURE.parent / "make_tiny_study.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    gen.write(tmp_path / "tiny_study")
    assert _files(tmp_path / "tiny_study") == _files(FIXTURE)
    # The layout deimos study writes: 5 files per run, >= 14 evaluations per cell.
    assert sorted(_files(FIXTURE)) == sorted(
        f"{s}/seed{k}/{name}" for s in ("deimos", "uniform") for k in (0, 1)
        for name in ("config.json", "done.json", "eval.jsonl", "final_eval.jsonl",
                     "progress.csv"))
    evals = load_evals(FIXTURE)
    assert sum(r["terrain"] == "hard" and r["sampler"] == "deimos" and r["seed"] == 0
               for r in evals) == 16


def test_tiny_study_report_has_every_section_with_hand_computed_tables(tmp_path: Path) -> None:
    before = _files(FIXTURE)
    study = _copy_fixture(tmp_path)
    text = write_report(study).read_text()
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    assert headings == ["## Runs and code", "## terrain hard, T = 10.0 s",
                        "## terrain medium, T = 2.0 s",
                        "## Robust statistics (crashes)",
                        "## Per run: crashes against goal reward",
                        "## Crashes at equal tracking",
                        "## Before the tail: when the runs start to walk (terrain medium, "
                        "T = 2.0 s)",
                        "## Learning stage (terrain medium, T = 2.0 s)",
                        "## Final policy (5x env-steps per cell)", "## Training curves",
                        "## Training terrain level", "## Fear-network diagnostics",
                        "## The paper's claims"]

    # Runs and code: two runs per method, both with done.json, no PLAN.md, every config.json
    # recording commit 0000000 and a clean tree.
    runs = _section(text, "Runs and code")
    assert "| uniform | 2 (2) | - | 0 1 | 0000000 |" in runs
    assert "| deimos | 2 (2) | - | 0 1 | 0000000 |" in runs
    assert "Code: every run here was trained by commit 0000000." in text

    # Paper table: the 14-point tail is constant per run, so the aggregate is 10 x it
    # (the early points, 50 crashes, fall outside the last 10 rolled values).
    # medium crashes: uniform 30, 50 -> 40 ± 10; deimos 10, 20 -> 15 ± 5.
    # rewards (arm, base): uniform (4, 6), (5, 7); deimos (5, 8), (7, 9).
    medium = _section(text, "terrain medium, T = 2.0 s")
    assert "| method | seeds | crashes ± SE | arm reward (0–10) ± SE | base reward (0–10) ± SE |" \
        in medium
    assert "| uniform | 2 | 40.00 ± 10.00 | 4.500 ± 0.500 | 6.500 ± 0.500 |" in medium
    assert "| deimos | 2 | 15.00 ± 5.00 | 6.000 ± 1.000 | 8.500 ± 0.500 |" in medium
    assert "| deimos | 2 | 50.00 ± 10.00 |" in _section(text, "terrain hard, T = 10.0 s")
    assert "runs from 0 to 10" in text

    # Final policy: one record per run and cell.
    # medium crashes uniform 12, 16 -> 14 ± 2; hard deimos 10, 20 -> 15 ± 5;
    # base reward uniform 0.7, 0.8 -> 0.75 ± 0.05; arm deimos 0.65, 0.55 -> 0.60 ± 0.05.
    final = _section(text, "Final policy (5x env-steps per cell)")
    assert "| medium | 2.0 | uniform | 2 | 14.00 ± 2.00 | 0.550 ± 0.050 | 0.750 ± 0.050 |" in final
    assert "| hard | 10.0 | deimos | 2 | 15.00 ± 5.00 | 0.600 ± 0.050 | 0.850 ± 0.050 |" in final
    with (study / "table_final.csv").open() as f:
        table = {(r["terrain"], r["goal_period"], r["method"]): r for r in csv.DictReader(f)}
    assert len(table) == 4
    row = table[("hard", "10.0", "uniform")]  # crashes 30, 40; base 0.7, 0.8; arm 0.5, 0.6
    assert row["seeds"] == "2"
    assert [float(row[k]) for k in ("crashes_mean", "crashes_se", "reward_base_mean",
                                    "reward_base_se", "reward_arm_mean", "reward_arm_se")] \
        == pytest.approx([35.0, 5.0, 0.75, 0.05, 0.55, 0.05])

    # Terrain level over the last 10 % (iterations 18, 19) of 20:
    # uniform (4.0 + 4.2) / 2 = 4.1 and 4.5 -> 4.30 ± 0.20; deimos 5.1 and 5.6 -> 5.35 ± 0.25.
    terrain = _section(text, "Training terrain level")
    # Every fixture run's level ramps up from iteration 0, its lowest.
    assert "| uniform | 2 | 4.30 ± 0.20 | 0.0 ± 0.0 |" in terrain
    assert "| deimos | 2 | 5.35 ± 0.25 | 0.0 ± 0.0 |" in terrain
    assert "`medium` preset uses curriculum levels 4–6 (of 0–9)" in terrain

    # Fear diagnostics over iterations 18, 19 per seed, then mean ± SE over the two seeds:
    # buffer AUC 0.85, 0.65; held-out 0.65, 0.55 (seed 1 has no value at 19); pass 0.4, 0.2;
    # fallback 0.1, 0.3; chosen 0.7, 0.6; candidates 0.3, 0.2; crash fraction 0.5, 0.4;
    # uniform's crash fraction 0.2, 0.3.
    fear = _section(text, "Fear-network diagnostics")
    assert "| method | seeds | buffer AUC | held-out AUC | pass fraction | fallback fraction | " \
        "fear of chosen goals | fear of all candidates | crash fraction of chosen |" in fear
    assert "| deimos | 2 | 0.750 ± 0.100 | 0.600 ± 0.050 | 0.300 ± 0.100 | 0.200 ± 0.100 | " \
        "0.650 ± 0.050 | 0.250 ± 0.050 | 0.450 ± 0.050 |" in fear
    assert "| uniform | 2 | - | - | - | - | - | - | 0.250 ± 0.050 |" in fear
    assert "not a calibrated" in fear

    # Every figure is written and shown once, under its own section.
    pngs = sorted(p.name for p in study.glob("*.png"))
    assert pngs == sorted(FIGURES)
    for name in FIGURES:
        assert (study / name).stat().st_size > 0
        assert text.count(f"({name})") == 1
    # Per run: the tail constants x 10 (rewards alike in both cells).
    per_run = _section(text, "Per run: crashes against goal reward")
    # Training terrain levels as in the terrain table: uniform seed 1 4.5, deimos seed 0 5.1.
    assert "| uniform | 1 | 100.0 | 50.0 | 5.00 | 7.00 | 4.50 | 0 |" in per_run
    assert "| deimos | 0 | 40.0 | 10.0 | 5.00 | 8.00 | 5.10 | 0 |" in per_run
    assert "| deimos | base | 2 | - | - |" in per_run  # two seeds: no correlation
    # Each uniform run's points sit at 2 distinct (arm, base) rewards (early, tail): left out,
    # the other run's cannot place a plane in 3 coefficients.
    equal = _section(text, "Crashes at equal tracking")
    assert "| medium | 2.0 | - | - | uniform's points do not determine the line | - | - | - |" \
        in equal
    # Before the tail: the 16-point series' first two, iterations 2 and 5, 50 crashes at 0.1.
    early = _section(text, "Before the tail: when the runs start to walk (terrain medium, "
                           "T = 2.0 s)")
    assert "| method | seed | iteration 2 | iteration 5 |" in early
    assert "| uniform | 1 | 50 (0.10, 0.10) | 50 (0.10, 0.10) |" in early
    with (study / "table_early.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 2 * 4 * 2  # cells x runs x iterations 2 and 5
    for heading, name in (("Per run: crashes against goal reward", "crashes_vs_reward.png"),
                          ("Training curves", "training_curves.png"),
                          ("Training terrain level", "terrain_levels.png"),
                          ("Fear-network diagnostics", "fear_diagnostics.png")):
        assert f"![{name}]({name})" in _section(text, heading)
    assert _files(FIXTURE) == before  # the report went to the copy only


def test_final_table_counts_only_runs_with_final_eval(tmp_path: Path) -> None:
    study = _copy_fixture(tmp_path)
    (study / "uniform" / "seed1" / "final_eval.jsonl").unlink()
    text = write_report(study).read_text()
    # uniform seed 0 alone: medium crashes 12, arm 0.5, base 0.7, and no SE.
    assert "| medium | 2.0 | uniform | 1 | 12.00 | 0.500 | 0.700 |" in text


def test_figures_plot_mean_and_se_over_seeds_per_iteration() -> None:
    curves = load_study(FIXTURE).curves()
    fig = training_figure(curves)
    assert fig is not None
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["training crashes", "training goal reward: arm", "training goal reward: base"]
    crashes_ax = fig.axes[0]
    lines = {line.get_label(): line.get_ydata() for line in crashes_ax.lines}
    # crashes per 1k steps ramp from 20 + seed at iteration 0 to 5 (deimos) / 8 (uniform) at 17.
    assert lines["uniform"][0] == pytest.approx(20.5)
    assert lines["deimos"][17] == pytest.approx(5.0) and lines["uniform"][17] == pytest.approx(8.0)
    band = crashes_ax.collections[1].get_paths()[0].vertices  # uniform's mean ± SE at 0: 20, 21
    at_0 = band[np.isclose(band[:, 0], 0.0), 1]
    assert at_0.min() == pytest.approx(20.0) and at_0.max() == pytest.approx(21.0)

    fig = fear_figure(curves, ["deimos"])
    assert fig is not None
    assert [ax.get_title()[:3] for ax in fig.axes] == ["(a)", "(b)", "(c)", "(d)"]
    auc = {line.get_label(): line.get_ydata() for line in fig.axes[0].lines}
    # held-out AUC at 18: seeds 0.6, 0.55; at 19 seed 1 is empty -> seed 0's 0.7 alone.
    assert auc["deimos held-out"][18] == pytest.approx(0.575)
    assert auc["deimos held-out"][19] == pytest.approx(0.7)
    assert np.isnan(auc["deimos buffer"][0])  # the sampler was not warm yet
    crash = {line.get_label(): line.get_ydata() for line in fig.axes[3].lines}
    assert crash["uniform"][0] == 1.0 and crash["uniform"][18] == pytest.approx(0.2)
    assert crash["deimos"][19] == pytest.approx(0.55)


def test_fear_figure_leaves_out_panels_without_data() -> None:
    run = {"sampler/buffer_auc": np.array([0.5, 0.6]), "director/crash_fraction": np.ones(2)}
    fig = fear_figure({"deimos-canonical": [run], "uniform": [{"director/crash_fraction":
                                                                 np.ones(2)}]},
                      ["deimos-canonical"])
    assert fig is not None
    assert [ax.get_title()[:3] for ax in fig.axes] == ["(a)", "(d)"]
    assert [line.get_label() for line in fig.axes[0].lines] == ["deimos-canonical buffer"]
    assert fear_figure({"uniform": [run]}, []) is None  # no DEIMOS variant


def test_tail_mean_is_last_tenth_of_each_run_then_mean_se_over_runs() -> None:
    a = {"x": np.array([100.0] * 27 + [1.0, 2.0, 3.0])}  # 30 iterations: the last 3 -> 2
    b = {"x": np.array([100.0] * 22 + [4.0, np.nan, 8.0])}  # 25: ceil(2.5) = 3 -> 6
    c = {"x": np.array([1.0, np.nan])}  # 2: the last one, empty -> left out
    m, se, n = tail_mean_se([a, b, c, {"y": np.ones(3)}], "x")  # type: ignore[misc]
    assert (m, se, n) == (pytest.approx(4.0), pytest.approx(2.0), 2)
    assert tail_mean_se([c], "x") is None and tail_mean_se([a], "z") is None
    # stack pads the shorter run with NaN instead of cutting the longer one.
    arr = stack([c, {"x": np.array([1.0, 2.0, 3.0])}], "x")
    np.testing.assert_array_equal(arr, [[1.0, np.nan, np.nan], [1.0, 2.0, 3.0]])


def test_report_of_older_runs_without_new_columns_or_final_eval(tmp_path: Path) -> None:
    study = _copy_fixture(tmp_path)
    write_report(study)  # a report of the full runs first: its tables must not outlive them
    assert (study / "table_terrain.csv").exists() and (study / "table_final.csv").exists()
    assert (study / "terrain_levels.png").exists()
    (study / "notes.png").write_bytes(b"a user's own file")  # not a report's: it stays
    new = {"sampler/heldout_auc", "sampler/mean_candidate_score", "sampler/pass_fraction",
           "sampler/fallback_fraction", "train/crashes_per_1k_steps", "train/crash_share",
           "train/terrain_level"}
    for path in study.glob("*/seed*/progress.csv"):
        with path.open() as f:
            rows = list(csv.DictReader(f))
        keep = [k for k in rows[0] if k not in new]
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keep, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    for path in study.glob("*/seed*/final_eval.jsonl"):
        path.unlink()
    text = write_report(study).read_text()
    assert "| uniform | 2 | 40.00 ± 10.00 |" in text  # the paper table is as before
    assert "Final policy" not in text and not (study / "table_final.csv").exists()
    assert "Training terrain level" not in text and not (study / "table_terrain.csv").exists()
    assert not (study / "terrain_levels.png").exists() and (study / "notes.png").exists()
    fear = _section(text, "Fear-network diagnostics")
    assert "| method | seeds | buffer AUC | fear of chosen goals | crash fraction of chosen |" \
        in fear
    assert "| deimos | 2 | 0.750 ± 0.100 | 0.650 ± 0.050 | 0.450 ± 0.050 |" in fear
    fig = training_figure(training_curves(study))
    assert fig is not None and "training crashes" not in [ax.get_title() for ax in fig.axes]
    for name in ("crashes_boxplot.png", "training_curves.png", "fear_diagnostics.png"):
        assert text.count(f"({name})") == 1 and (study / name).exists()


def test_preset_levels_in_the_report_match_the_terrain_presets() -> None:
    from deimos.tasks.terrain import PRESETS

    assert {p: preset_levels()[p] for p in ("easy", "medium", "hard")} == {
        p: f"{min(PRESETS[p])}–{max(PRESETS[p])}" for p in ("easy", "medium", "hard")}


def test_a_labelled_deimos_variant_gets_the_fear_sections(tmp_path: Path) -> None:
    # A sweep's variant lives in a directory named by its label; its runs' config.json says
    # it trains deimos, so the fear diagnostics list it although its name is not deimos*.
    study = tmp_path / "study"
    shutil.copytree(FIXTURE, study)
    (study / "deimos").rename(study / "tau-low")
    assert fear_methods(load_study(study).samplers) == ["tau-low"]
    text = write_report(study).read_text()
    fear = text.split("## Fear-network diagnostics")[1].split("\n## ")[0]
    assert "| tau-low | 2 | 0.750 ± 0.100 |" in fear and "| uniform | 2 | - |" in fear
    (study / "tau-low" / "seed0" / "config.json").write_text("{not json")  # seed1's decides
    assert fear_methods(load_study(study).samplers) == ["tau-low"]
