"""The paper's claims judged on a study, and the README's Results block that shows them."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from deimos.cli import main
from deimos.study.analysis.analyse import analyse
from deimos.study.analysis.claims import OPPOSITE, _equal, equivalence_verdict, fewer_verdict
from deimos.study.analysis.inference import Difference
from deimos.study.analysis.power import Power
from deimos.study.analysis.stats import PAPER_POINTS, detectable_difference, power_for
from deimos.study.report import write_report
from deimos.study.report.claims import _equal_tracking_lines
from deimos.study.report.readme import BEGIN, END, results_block, update_readme


def test_fewer_verdict_follows_welchs_test() -> None:
    # 1,2,3 against 4,5,6: difference 3, SE sqrt(1/3 + 1/3) = 0.816, t = 3.674 on 4 degrees of
    # freedom, which lies between the 2.776 (two-sided 5 %) and 3.747 (2 %) of a t table.
    verdict, p = fewer_verdict([1, 2, 3], [4, 5, 6])
    assert verdict == "holds" and 0.02 < p < 0.05
    assert fewer_verdict([4, 5, 6], [1, 2, 3]) == (OPPOSITE, p)  # refuted the other way
    assert fewer_verdict([1, 2, 3], [4, 5, 6], p=0.06) == ("inconclusive", 0.06)  # e.g. Holm's
    # 1,2,3 against 2,3,4: t = 1.22, far from 2.776.
    assert fewer_verdict([1, 2, 3], [2, 3, 4])[0] == "inconclusive"
    verdict, p = fewer_verdict([1], [2, 3])  # one run has no spread
    assert verdict == "inconclusive" and p != p


def test_power_follows_the_normal_formula() -> None:
    # SDs 70.71 and 141.42, 10 runs each: SE sqrt(25 000 / 10) = 50, so the difference found
    # with 80 % power is (1.95996 + 0.84162) x 50 = 140.08; the power for 75 is
    # Phi(75 / 50 - 1.95996) = Phi(-0.46) = 0.323.
    sd_a, sd_b = 50 * 2**0.5, 100 * 2**0.5
    assert detectable_difference(sd_a, sd_b, 10) == pytest.approx(140.08, abs=0.01)
    assert power_for(75, sd_a, sd_b, 10) == pytest.approx(0.323, abs=0.001)
    assert power_for(-75, sd_a, sd_b, 10) == power_for(75, sd_a, sd_b, 10)


def test_equivalence_needs_the_interval_inside_the_margin() -> None:
    # Equal means, SE 0.129 on 2.9 degrees of freedom: the 90 % half-width, 2.37 x 0.129 =
    # 0.31, lies inside 10 % of 10.
    assert equivalence_verdict([10.0, 10.2, 9.8], [10.1, 9.9, 10.0]) == "holds"
    # Half of Uniform's reward, with small spreads: a significant difference.
    assert equivalence_verdict([5.0, 5.1, 4.9], [10.0, 10.1, 9.9]) == "does not hold"
    # Equal means but SE 1.16: the half-width (≈ 3.4) is wider than the margin (1.0).
    assert equivalence_verdict([8.0, 12.0, 10.0], [10.0, 10.1, 9.9]) == "inconclusive"
    assert equivalence_verdict([10.0, 10.0], [10.0, 10.0]) == "holds"  # no spread at all
    assert equivalence_verdict([10.0, 10.0], [5.0, 5.0]) == "does not hold"


@pytest.fixture
def study(tmp_path: Path, reported: Path) -> Path:
    """A copy of the reported tiny study under ``tmp_path/results``."""
    return Path(shutil.copytree(reported, tmp_path / "results" / "tiny_study"))


def test_the_tiny_studys_block_has_its_hand_computed_numbers(tmp_path: Path, study: Path) -> None:
    block = results_block(study, tmp_path / "README.md").splitlines()
    assert block[0].startswith(BEGIN) and block[-1] == END
    text = "\n".join(block)
    # medium, T = 2 s: uniform 30, 50 -> 40 ± 10; deimos 10, 20 -> 15 ± 5 (test_report's
    # fixture). Welch: t = 25 / 11.18 = 2.24 on 1.47 degrees of freedom: not significant.
    assert "**2 seeds of `uniform` and 2 of `deimos`** have finished (" in text
    assert "| 2 s | 40.0 ± 10.0 (2) | 15.0 ± 5.0 (2) | 209.60 ± 33.72 | 120.65 ± 8.75 |" in text
    assert "| 0.5 s | - | - | 218.69 ± 38.68 | 244.07 ± 39.48 |" in text  # not evaluated
    assert "(results/tiny_study/crashes_boxplot.png)" in text
    assert "P(deimos has fewer crashes than uniform) = 1.00." in text  # 10, 20 < 30, 50
    (claim,) = [line for line in block if line.startswith("- DEIMOS has fewer crashes")]
    # Welch: difference -25, SE 11.18, t = -2.24 on 1.47 df, p = 0.20. The 6 relabellings of
    # {10, 20, 30, 50} into 2 + 2 give d = -25, -15, 5, -5, 15, 25: |d| >= 25 in 2: p = 2/6.
    assert "*inconclusive at 2 seeds of deimos, 2 of uniform* (deimos 15.0 ± 5.0, uniform " \
        "40.0 ± 10.0; deimos − uniform: -25.0, Welch 95 % CI [" in claim
    assert "p = 0.20; exact permutation p = 0.33; the point estimate is on the paper's side, " \
        "its test does not separate it from 0;" in claim
    assert "Pre-registration: no pre-registered plan" in text
    assert "DEIMOS's SE is the smaller; runs: deimos 10, 20; uniform 30, 50)" in claim
    assert "on easy terrain (T = 2 s; paper: uniform 24.12 ± 2.53, deimos 54.27 ± 7.08): " \
        "*not evaluated* (it needs >= 2 runs of each at easy:2)." in text
    assert "- `deimos-canonical` crashes more than every other method: *not run yet*." in text
    # Rewards (arm, base): uniform (4, 6), (5, 7); deimos (5, 8), (7, 9): neither group's
    # difference is significant with two runs, and neither lies within 10 % of uniform's.
    (rewards,) = [line for line in block if line.startswith("- DEIMOS's goal rewards")]
    assert "*inconclusive at 2 seeds of deimos, 2 of uniform* (arm: deimos 6.00 ± 1.00, " \
        "uniform 4.50 ± 0.50, inconclusive; base: deimos 8.50 ± 0.50, uniform 6.50 ± 0.50, " \
        "inconclusive)" in rewards
    # Two runs per method fit no equal-tracking line, so the block has none.
    assert not (study / "table_equal_tracking.csv").exists()
    assert not any("At equal tracking" in line for line in block)
    # Then how the runs trained (tests/study/test_training_claims.py), the machine time last.
    assert any(line.startswith("How the runs trained") for line in block)
    assert block[-3].startswith("Machine time: the 4 finished runs took")


def test_equal_tracking_reading_rule_by_hand() -> None:
    from deimos.study.analysis.equal_tracking import NO_LEAD, NOT_RESOLVED, SAFER, reading

    assert reading(-8.0, -0.2, -12.7) == SAFER  # below 0
    assert reading(-9.0, 3.6, -10.9) == NO_LEAD  # holds 0, excludes the raw -10.9
    assert reading(-147.5, 43.5, -128.3) == NOT_RESOLVED  # holds 0 and the raw lead
    assert reading(0.5, 4.0, 2.0).startswith("more crashes")  # above 0: opposite
    assert reading(float("nan"), float("nan"), -5.0) == NOT_RESOLVED  # no interval


def test_equal_tracking_line_reads_both_forms_per_cell(study: Path) -> None:
    columns = ["terrain", "goal_period", "method", "difference", "difference_se",
               "difference_ci_low", "difference_ci_high", "raw_difference", "raw_difference_se"]
    rows = [["medium", 2.0, "deimos", -2.6, 3.7, -9.0, 3.6, -10.9, 5.0],
            ["medium", 10.0, "deimos", -4.2, 2.2, -8.0, -0.2, -12.7, 3.0],
            ["easy", 2.0, "deimos", 1.5, 2.0, 0.5, 4.0, 2.0, 1.0]]
    fits = [{"terrain": "medium", "goal_period": 2.0, "method": "deimos", "difference": -52.0,
             "ci_low": -147.5, "ci_high": 43.5, "raw_difference": -128.3},
            {"terrain": "medium", "goal_period": 10.0, "method": "deimos", "difference": -40.0,
             "ci_low": -90.0, "ci_high": -5.0, "raw_difference": -150.0}]
    judgement = analyse(study).judgement

    def line(table: list[list], ancova: list[dict]) -> str:
        found = dataclasses.replace(judgement, equal=_equal(
            [dict(zip(columns, r, strict=True)) for r in table], ancova))
        return _equal_tracking_lines(found, ["arm", "base"])[2]

    text = line(rows, fits)
    # The primary cell first: the line fit reads no lead, the ANCOVA not resolved: the cell is
    # not resolved. 2.6 of the raw 10.9 is 24 % of the lead.
    assert text.startswith(
        "medium, T = 2 s: line fit -2.6 ± 3.7 [-9.0, +3.6] against a raw -10.9 ± 5.0 per "
        "evaluation (no lead at equal tracking), ANCOVA -52.0 [-147.5, +43.5] against a raw "
        "-128.3 (not resolved): *not resolved*, 24 % of the raw lead kept by the line fit; ")
    assert "medium, T = 10 s: line fit -4.2 ± 2.2 [-8.0, -0.2] against a raw -12.7 ± 3.0 per " \
        "evaluation (safer at equal tracking), ANCOVA -40.0 [-90.0, -5.0] against a raw " \
        "-150.0 (safer at equal tracking): *safer at equal tracking*" in text
    # easy: no ANCOVA row, the line's interval above 0: the forms disagree.
    assert "easy, T = 2 s: line fit +1.5 ± 2.0 [+0.5, +4.0] against a raw +2.0 ± 1.0 per " \
        "evaluation (more crashes at equal tracking (opposite to the paper)), ANCOVA not " \
        "determined by the runs so far (not resolved): *not resolved*" in text
    # No share of a raw lead within twice its SE of 0: -7.6 of a raw -0.1 ± 7.7 is noise.
    rows[0][3:] = [-7.6, 9.9, -30.0, 10.0, -0.1, 7.7]
    assert line(rows, fits).startswith(
        "medium, T = 2 s: line fit -7.6 ± 9.9 [-30.0, +10.0] against a raw -0.1 ± 7.7 per "
        "evaluation (not resolved), ANCOVA -52.0 [-147.5, +43.5] against a raw -128.3 (not "
        "resolved): *not resolved*; ")
    # With fewer than 3 baseline runs the report has a difference but no interval.
    rows[0][5:7] = [float("nan"), float("nan")]
    assert "line fit -7.6 ± 9.9 (no bootstrap interval) against a raw" in line(rows, fits)
    assert _equal_tracking_lines(dataclasses.replace(judgement, equal=[]), []) == []


def test_report_cli_rewrites_only_the_block_and_is_idempotent(
        tmp_path: Path, study: Path, capsys: pytest.CaptureFixture[str]) -> None:
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\n\nbefore\n{BEGIN}stale -->\nold numbers\n{END}\nafter\n")
    main(["report", str(study), "--readme", str(readme)])
    assert "Results block rewritten in" in " ".join(capsys.readouterr().out.split())
    text = readme.read_text()
    assert text.startswith("# Title\n\nbefore\n" + BEGIN) and text.endswith(f"{END}\nafter\n")
    assert "old numbers" not in text and "| 2 s | 40.0 ± 10.0 (2) |" in text
    assert "`deimos report results/tiny_study --readme README.md` in the README's" in text
    update_readme(study, readme)
    assert readme.read_text() == text


def test_bad_readmes_and_studies_are_refused_by_name(tmp_path: Path, study: Path) -> None:
    readme = tmp_path / "README.md"
    with pytest.raises(ValueError, match=r"--readme .*README\.md does not exist"):
        update_readme(study, readme)
    readme.write_text("no markers\n")
    with pytest.raises(ValueError, match="one line starting '<!-- results: begin' and after it"):
        update_readme(study, readme)
    readme.write_text(f"{END}\n{BEGIN} -->\n")  # the end before the beginning
    with pytest.raises(ValueError, match=r"must hold, outside code fences, .*found 1 and 1"):
        update_readme(study, readme)
    assert readme.read_text() == f"{END}\n{BEGIN} -->\n"  # left as it was
    configs = sorted(study.glob("*/seed*/config.json"))
    for config in configs:  # a study of one task (the report refuses a mix), not the paper's
        config.write_text(json.dumps({**json.loads(config.read_text()), "task": "biped"}))
    with pytest.raises(ValueError, match=r"tables of quad-arm and quad; .*deimos/seed0/config"
                                         r"\.json ran task 'biped'"):
        results_block(study, readme)
    for config in configs:
        config.write_text(config.read_text().replace('"biped"', '"quad-arm"'))
    shutil.rmtree(study / "deimos" / "seed1")
    write_report(study)
    # Too few runs to judge: the block and the report say what has run, and judge nothing.
    with pytest.raises(ValueError, match=">= 2 runs of 'deimos' at medium:2"):
        analyse(study).judgement  # noqa: B018 - the property judges
    for text in (results_block(study, readme), (study / "report.md").read_text()):
        assert "Under way: the runs evaluated at medium, T = 2 s so far are `uniform` 2, " \
            "`deimos` 1" in text
        assert "No claim is judged until `deimos` has 2 runs there;" in text
        assert "| uniform | 40.0 ± 10.0 (2) | 209.60 ± 33.72 |" in text  # 30, 50
        assert "- DEIMOS has fewer crashes" not in text


def test_equivalence_agrees_with_scipys_one_sided_welch_tests() -> None:
    # TOST: near when both one-sided tests of |difference| < m reject; not near when the
    # one-sided test of |difference| > m rejects. scipy's Welch tests on shifted samples.
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(300):
        n, k = rng.integers(2, 8, size=2)
        y = rng.normal(10.0, rng.uniform(0.1, 2.0), size=k)
        x = rng.normal(10.0 + rng.uniform(-3, 3), rng.uniform(0.1, 2.0), size=n)
        m = 0.10 * abs(y.mean())

        def p(a: np.ndarray, side: str, y: np.ndarray = y) -> float:
            return stats.ttest_ind(a, y, equal_var=False, alternative=side).pvalue

        near = p(x + m, "greater") < 0.05 and p(x - m, "less") < 0.05
        far = p(x - m, "greater") < 0.05 or p(x + m, "less") < 0.05
        want = "holds" if near else "does not hold" if far else "inconclusive"
        assert equivalence_verdict(x.tolist(), y.tolist()) == want
        seen.add(want)
    assert seen == {"holds", "does not hold", "inconclusive"}


def _synthetic(tmp_path: Path, crashes: dict[tuple[str, str], list[float]],
               configs: dict[str, dict] | None = None) -> Path:
    """A study whose runs' paper aggregates are ``crashes`` (arm reward 5, base 5 + seed / 20).

    Each run's series is 14 equal evaluations, a tenth of its aggregate each. Each run's config
    names its method as its sampler unless ``configs[method]`` says else.
    """
    study = tmp_path / "study"
    for (cell, method), values in crashes.items():
        terrain, period = cell.split(":")
        for seed, c in enumerate(values):
            run = study / method / f"seed{seed}"
            run.mkdir(parents=True, exist_ok=True)
            with (run / "eval.jsonl").open("a") as f:
                for it in range(PAPER_POINTS):
                    f.write(json.dumps({
                        "iteration": it, "terrain": terrain, "goal_period": float(period),
                        "crashes": c / 10, "goal_reward/arm": 0.5,
                        "goal_reward/base": (5.0 + seed / 20) / 10}) + "\n")
            (run / "config.json").write_text(json.dumps({"task": "quad-arm", "sampler": method,
                                                         **(configs or {}).get(method, {})}))
    return study


GRID = {("medium:2", "uniform"): [100, 110, 120], ("medium:2", "deimos"): [10, 15, 20],
        ("easy:2", "uniform"): [10, 20, 30], ("easy:2", "deimos"): [100, 110, 120],
        ("medium:2", "rnd"): [500, 510, 520], ("easy:2", "rnd"): [500, 505, 515],
        ("medium:2", "deimos-canonical"): [1000, 1010, 1020],
        ("easy:2", "deimos-canonical"): [1000, 1010, 1020]}


def test_claims_that_hold_and_one_refuted_after_correction(tmp_path: Path) -> None:
    text = results_block(_synthetic(tmp_path / "a", GRID), tmp_path / "README.md")
    # deimos 15 ± 2.9 against 110 ± 5.8: t = 14.7 on 2.9 degrees of freedom; smaller SE.
    # The exact permutation test: of the 20 splits of 6 runs into 3 + 3, only the observed
    # split and its mirror reach |d| = 95, so p = 2/20.
    assert "Uniform on medium terrain at T = 2 s, with a smaller SE: *holds at 3 seeds of " \
        "deimos, 3 of uniform* (deimos 15.0 ± 2.9, uniform 110.0 ± 5.8; deimos − uniform: " \
        "-95.0, Welch 95 % CI [" in text
    assert "p = 0.00; exact permutation p = 0.10; DEIMOS's SE is the smaller;" in text
    # easy is the one secondary cell with runs here, so Holm over 1 leaves its p.
    assert "deimos 54.27 ± 7.08): *holds at 3 seeds of deimos, 3 of uniform* (uniform 20.0 ± " \
        "5.8, deimos 110.0 ± 5.8; deimos − uniform: +90.0, Welch 95 % CI [" in text
    # The claim names uniform first, but its difference is the secondary cell's, deimos first.
    assert "easy, T = 2 s +90.0 [" in text
    assert "Holm's p over the 1 secondary cells 0.00; exact permutation p = 0.10)." in text
    # canonical against uniform, deimos and rnd in two cells: 6 comparisons, all far above.
    assert "every cell (paper: ≈ 10 k crashes everywhere): *holds at 3 seeds* (significantly " \
        "more in 6 of 6 method-and-cell comparisons uncorrected, 6 with Holm over the 6; " \
        "significantly fewer in 0 with Holm over the 6, 0 uncorrected; its highest run " \
        "anywhere: 1020.0)." in text
    # The same rewards for both (arm 5; base 5, 5.05, 5.1): no spread in arm, equal base.
    assert "(arm: deimos 5.00 ± 0.00, uniform 5.00 ± 0.00, holds; base: deimos 5.05 ± 0.03, " \
        "uniform 5.05 ± 0.03, holds)" in text
    # Power: SDs 10 (uniform) and 5 (deimos): SE sqrt(125 / 5) = 5 at 5 seeds, so 2.80 x 5 =
    # 14 crashes (13 % of 110); the paper's -42 % of 110 is 46.7 crashes, far beyond it.
    assert "SD 10 for uniform over 3 runs, 5 for deimos over 3): 5 seeds each find a " \
        "difference of 14 crashes (13 % of uniform's 110) with 80 % power, 10 seeds each 10 " \
        "(9 %); the paper's relative difference (−42 %, 47 crashes here) is found with 100 % " \
        "power at 5 seeds and 100 % at 10 (`python bench/study_power.py a/study` for" in text
    # The paper's ratio, 120.65 / 209.60 = 0.58: deimos's 10, 15, 20 against 0.58 × uniform's
    # 100, 110, 120 (57.6, 63.3, 69.1), Welch: about -48 ± 12, wholly below 0.
    ratio = 120.65 / 209.60
    ci = stats.ttest_ind([10, 15, 20], [ratio * v for v in (100, 110, 120)],
                         equal_var=False).confidence_interval(0.95)
    assert ci.high < 0
    assert "Against the paper's ratio (deimos at 58 % of uniform's crashes), the Welch 95 % CI " \
        f"of deimos − 0.58 × uniform there, [{ci.low:+.1f}, {ci.high:+.1f}], lies below 0: a " \
        "larger reduction than the paper's, at α = 0.05 (a reading beside the plan's " \
        "verdicts, not one of them)." in text
    assert "The other methods there: `deimos-canonical` 1010.0 ± 5.8 (n = 3; runs 1000.0, " \
        "1010.0, 1020.0; P(deimos has fewer crashes than `deimos-canonical`) = 1.00); `rnd` " \
        "510.0 ± 5.8" in text
    # canonical at 0, 1, 2 on easy: far below deimos (t = 19, p = 0.003 < 0.05 / 6) and rnd,
    # not significantly below uniform's 10, 20, 30 (p = 0.08).
    low = {**GRID, ("easy:2", "deimos-canonical"): [0, 1, 2]}
    text = results_block(_synthetic(tmp_path / "b", low), tmp_path / "README.md")
    # Holm over the 6: the two far-below comparisons have the smallest p's (well below
    # 0.05 / 6), so both stay significant; uniform's (p = 0.08) is not, even uncorrected.
    assert "*does not hold at 3 seeds* (significantly more in 3 of 6 method-and-cell " \
        "comparisons uncorrected, 3 with Holm over the 6; significantly fewer in 2 with Holm " \
        "over the 6, 2 uncorrected" in text


def test_a_canonical_with_one_run_is_not_evaluated_rather_than_inconclusive(
        tmp_path: Path) -> None:
    # One run of canonical per cell: no Welch test against any method, so 0 comparisons,
    # which is no verdict (it read "inconclusive ... in 0 of 0" before).
    one = {**GRID, ("medium:2", "deimos-canonical"): [1000],
           ("easy:2", "deimos-canonical"): [1000]}
    text = results_block(_synthetic(tmp_path, one), tmp_path / "README.md")
    assert "- `deimos-canonical` crashes more than every other method in every cell (paper: " \
        "≈ 10 k crashes everywhere): *not evaluated* (it needs >= 2 runs of it and of " \
        "another method in one cell; it has 1 seed so far)." in text
    assert "0 of 0" not in text


def test_a_study_whose_robots_never_crash_is_reported(tmp_path: Path) -> None:
    # The quick start's demo (500 k env-steps on task v2): robots that stand never crash, so
    # every aggregate is 0 and neither spread nor mean scales a power figure.
    still = {(cell, method): [0, 0] for cell in ("medium:2", "easy:2")
             for method in ("uniform", "deimos")}
    study = _synthetic(tmp_path, still)
    text = results_block(study, tmp_path / "README.md")
    assert "Power at medium, T = 2 s: uniform's 2 runs did not crash there, so a " \
        "relative difference (the paper's −42 %) is no number of crashes and no power is " \
        "computed." in text
    assert write_report(study).exists()


def test_power_without_spread_is_certain_for_a_difference_only() -> None:
    assert power_for(1.0, 0.0, 0.0, 5) == 1.0
    assert power_for(0.0, 0.0, 0.0, 5) == 0.025


def test_the_tau_sweep_judges_each_threshold_read_from_the_configs(tmp_path: Path) -> None:
    assert "τ sweep" not in results_block(_synthetic(tmp_path / "a", GRID), tmp_path / "R.md")
    # A second method at deimos's own τ is no sweep: it stays among the other methods.
    same = {**GRID, ("medium:2", "deimos-again"): [20, 30]}
    text = results_block(_synthetic(tmp_path / "s", same, {"deimos-again": {
        "sampler": "deimos", "sampler_kwargs": {"threshold": 0.5}}}), tmp_path / "R.md")
    assert "τ sweep" not in text and "`deimos-again` 25.0 ± 5.0 (n = 2;" in text
    grid = {**GRID, ("medium:2", "deimos-tau0.3"): [200, 210, 220],
            ("medium:2", "deimos-tau0.1"): [100, 130, 100], ("medium:2", "deimos-tau0.9"): [40],
            ("medium:2", "deimos-warm60"): [300, 310]}
    configs = {f"deimos-tau{t}": {"sampler": "deimos", "sampler_kwargs": {"threshold": float(t)}}
               for t in ("0.1", "0.3", "0.9")}
    configs["deimos-warm60"] = {"sampler": "deimos", "sampler_kwargs": {"warmup_updates": 60}}
    text = results_block(_synthetic(tmp_path / "b", grid, configs), tmp_path / "README.md")
    (line,) = [x for x in text.splitlines() if x.startswith("The τ sweep")]
    assert "`deimos-tau0.3` 210" not in text.replace(line, "")  # not among "the other methods"
    assert "`deimos-canonical` 1010.0 ± 5.8" in text and "`deimos-warm60` 305.0 ± 5.0" in text
    # deimos (the sampler's default τ, 0.5) 15 ± 2.9 and τ = 0.3's 210 ± 5.8 against uniform's
    # 110 ± 5.8: t = 14.7 and 12.2, both p < 0.005. τ = 0.1's 110 ± 10 has uniform's mean
    # (t = 0). canonical is another rule: not a point of the sweep.
    assert line == (
        "The τ sweep (DEIMOS's rule at each threshold tried; medium, T = 2 s, against uniform's "
        "110.0 ± 5.8, two-sided Welch at α = 0.05 each, uncorrected): τ = 0.1 (`deimos-tau0.1`) "
        "110.0 ± 10.0 (n = 3; runs 100.0, 130.0, 100.0; p = 1.00, no significant difference); "
        "τ = 0.3 (`deimos-tau0.3`) 210.0 ± 5.8 (n = 3; runs 200.0, 210.0, 220.0; p = 0.00, "
        "more); τ = 0.5 (`deimos`) 15.0 ± 2.9 (n = 3; runs 10.0, 15.0, 20.0; p = 0.00, fewer); "
        "τ = 0.9 (`deimos-tau0.9`) 40.0 (n = 1; one run: no test). Significantly fewer crashes "
        "than uniform at 1 of the 3 tested, more at 1 (uncorrected); with Holm over the 3, "
        "fewer at 1, more at 1.")
    study = _synthetic(tmp_path / "c", grid, configs)
    config = study / "deimos-tau0.3" / "seed1" / "config.json"
    good = config.read_text()
    config.write_text(good.replace("0.3", "0.35"))
    with pytest.raises(ValueError, match=r"deimos-tau0\.3: its runs differ in sampler or thr"):
        results_block(study, tmp_path / "README.md")
    config.write_text(good.replace("0.3", '"high"'))
    with pytest.raises(ValueError, match=r"seed1/config\.json: threshold 'high' is not a numb"):
        results_block(study, tmp_path / "README.md")
    config.write_text(good.replace("0.3", "1.5"))
    with pytest.raises(ValueError, match=r"seed1/config\.json: threshold 1\.5 is outside"):
        results_block(study, tmp_path / "README.md")
    for bad in ({"task": "quad-arm"}, {"task": "quad-arm", "sampler": ["deimos"]},
                {"task": "quad-arm", "sampler": "deimos", "sampler_kwargs": "x"}):
        config.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=r"seed1/config\.json is damaged or has no 'sam"):
            results_block(study, tmp_path / "README.md")
    config.unlink()
    with pytest.raises(ValueError, match=r"seed1/config\.json does not exist"):
        results_block(study, tmp_path / "README.md")


def test_an_aggregate_that_is_not_a_number_is_refused_by_name(tmp_path: Path) -> None:
    study = _synthetic(tmp_path, GRID)
    evals = study / "rnd" / "seed1" / "eval.jsonl"
    evals.write_text(evals.read_text().replace('"crashes": 51.0', '"crashes": null', 1))
    with pytest.raises(ValueError, match=r"crashes not finite \(rnd seed 1 at medium:2\)"):
        results_block(study, tmp_path / "README.md")


def test_markers_in_a_fence_or_mid_line_do_not_count_and_crlf_is_kept(tmp_path: Path) -> None:
    study = _synthetic(tmp_path, GRID)
    readme = tmp_path / "README.md"
    fenced = f"Use `{BEGIN}` and `{END}`.\n```\n{BEGIN} -->\n{END}\n```\n"
    readme.write_text(fenced)
    with pytest.raises(ValueError, match=r"outside code fences.*\(found 0 and 0\)"):
        update_readme(study, readme)
    readme.write_bytes((fenced + f"{BEGIN} -->\nstale numbers\n{END}\nafter\n").replace(
        "\n", "\r\n").encode())
    update_readme(study, readme)
    data = readme.read_bytes().decode()
    assert data.startswith(fenced.replace("\n", "\r\n")) and data.endswith(f"{END}\r\nafter\r\n")
    assert "stale numbers" not in data and "\n" not in data.replace("\r\n", "")
    assert "| 2 s | 110.0 ± 5.8 (3) | 15.0 ± 2.9 (3) |" in data


@pytest.mark.parametrize(("low", "high", "reading"), [
    (3.0, 10.0, "short"), (-5.0, 10.0, "within"), (-5.0, 0.0, "within"),
    (-60.0, -0.5, "beyond"), (float("nan"), float("nan"), "none")])
def test_the_power_line_reads_the_papers_ratio_by_its_interval_against_0(
        low: float, high: float, reading: str) -> None:
    power = Power(10.0, 10.0, 3, 3, 100.0, 0.42, {}, {}, Difference(1.0, low, high, 0.5))
    assert power.paper_ratio == pytest.approx(0.58)
    assert power.paper_reading == reading
