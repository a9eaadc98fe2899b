"""A quad study is judged on the paper's quad claims (appendix 7.3.2), not the quad-arm's."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from deimos.study.analysis.analyse import analyse
from deimos.study.analysis.families import primary_family
from deimos.study.analysis.inference import Difference, welch_interval
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.power import Power
from deimos.study.definition import PAPER_STUDIES, PRIMARY_CELL, QUAD_PAPER
from deimos.study.report.power_line import power_reading
from deimos.study.report.readme import results_block


@pytest.fixture
def quad(tmp_path: Path, reported: Path) -> Path:
    """The tiny study as a quad study, with ``rnd`` runs that copy ``uniform``'s numbers.

    Medium, T = 2 s: uniform and rnd 30, 50 (40 ± 10); deimos 10, 20 (15 ± 5).
    """
    study = Path(shutil.copytree(reported, tmp_path / "quad"))
    shutil.copytree(study / "uniform", study / "rnd")
    for path in study.glob("*/seed*/config.json"):
        config = {**json.loads(path.read_text()), "task": "quad"}
        if path.parts[-3] == "rnd":
            config["sampler"] = "rnd"
        path.write_text(json.dumps(config))
    return study


def test_the_paper_studies_hold_the_tables_they_judge_on() -> None:
    assert set(PAPER_STUDIES) == {"quad-arm", "quad"}
    table, paper = QUAD_PAPER.cell(PRIMARY_CELL)
    assert (table.name, paper["uniform"], paper["deimos"], paper["rnd"]) == \
        ("Table 5", (72.96, 1.7), (92.17, 2.54), (65.16, 0.64))
    for claim in QUAD_PAPER.claims:  # every claim's methods are in its cell's table
        assert claim.cell is not None and {claim.subject, claim.other} <= \
            set(QUAD_PAPER.cell(claim.cell)[1])
    assert set(QUAD_PAPER.primary_family) <= {c.key for c in QUAD_PAPER.claims}
    with pytest.raises(KeyError, match="no quad table cell flat:2"):
        QUAD_PAPER.cell(("flat", 2.0))


def test_a_quad_study_is_judged_on_the_quad_claims_with_holm_over_the_two(
        tmp_path: Path, quad: Path) -> None:
    text = results_block(quad, tmp_path / "README.md")
    # Welch of (30, 50) against (10, 20): +25.0, t = 2.236 on 1.47 df, p = 0.199, printed
    # deimos first, as the plan writes it; Holm over the two orderings (the same p twice): 0.397.
    for subject in ("uniform", "rnd"):
        assert f"deimos − {subject}: -25.0, Welch 95 % CI [-94.2, +44.2], p = 0.20, Holm's p " \
            "over the 2 orderings of the primary cell 0.40; exact permutation p = 0.33; the " \
            "point estimate is opposite to the paper's" in text
    assert "- Uniform has fewer crashes than DEIMOS on medium terrain at T = 2 s (paper: " \
        "uniform 72.96 ± 1.70, deimos 92.17 ± 2.54): *inconclusive at 2 seeds of deimos, 2 " \
        "of uniform*" in text
    assert "- RND has fewer crashes than DEIMOS on medium terrain at T = 2 s (paper: rnd " \
        "65.16 ± 0.64, deimos 92.17 ± 2.54): *inconclusive at 2 seeds of deimos, 2 of rnd*" \
        in text
    assert "the 2 orderings of the primary cell at Holm's p over the 2;" in text
    assert "`deimos-canonical`" not in text and "DEIMOS has fewer crashes than Uniform" not in text
    # The paper's DEIMOS crashes 26 % more than its Uniform there (92.17 / 72.96 = 1.263).
    assert "the paper's relative difference (+26 %, 11 crashes here)" in text
    assert "(deimos at 126 % of uniform's crashes), the Welch 95 % CI of deimos − 1.26 × " \
        "uniform there, [-136.7, +65.6], holds 0: the paper's ratio is not ruled out" in text


def test_the_family_is_the_papers_even_before_every_method_has_run(
        tmp_path: Path, quad: Path) -> None:
    shutil.rmtree(quad / "rnd" / "seed1")
    text = results_block(quad, tmp_path / "README.md")
    assert "- RND has fewer crashes than DEIMOS on medium terrain at T = 2 s (paper: rnd " \
        "65.16 ± 0.64, deimos 92.17 ± 2.54): *not evaluated* (it needs >= 2 runs of each at " \
        "medium:2)." in text
    # rnd's comparison counts with p = 1: Holm over [0.199, 1] still doubles the first.
    assert "deimos − uniform: -25.0, Welch 95 % CI [-94.2, +44.2], p = 0.20, Holm's p over " \
        "the 2 orderings of the primary cell 0.40" in text
    verdicts = {v.claim.key: v for v in analyse(quad).judgement.verdicts}
    assert verdicts["uniform-safer"].numbers["p_holm"] == pytest.approx(2 * 0.1987273889, 1e-6)


def test_a_quad_study_is_not_shown_beside_a_quad_arm_one(tmp_path: Path, quad: Path,
                                                         reported: Path) -> None:
    with pytest.raises(ValueError, match=r"--beside .*ran task 'quad-arm', .*quad 'quad': the "
                                         r"block compares one task's studies"):
        results_block(quad, tmp_path / "README.md", beside=reported)


def _scale(run: Path, factor: float) -> None:
    """Multiply every evaluation's crashes of ``run`` by ``factor`` (its aggregates follow)."""
    path = run / "eval.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    path.write_text("".join(json.dumps({**r, "crashes": r["crashes"] * factor}) + "\n"
                            for r in rows))


def test_holm_steps_down_where_bonferroni_would_double_both(tmp_path: Path, quad: Path) -> None:
    for seed in (0, 1):
        _scale(quad / "rnd" / f"seed{seed}", 0.8)  # rnd 24, 40 against deimos 10, 20
    p_rnd = welch_interval([24, 40], [10, 20]).p
    p_uniform = welch_interval([30, 50], [10, 20]).p
    assert p_uniform < p_rnd < 2 * p_uniform  # Holm: both 2 * p_uniform; Bonferroni: 2 * p_rnd
    verdicts = {v.claim.key: v for v in analyse(quad).judgement.verdicts}
    assert verdicts["uniform-safer"].numbers["p_holm"] == pytest.approx(2 * p_uniform)
    assert verdicts["rnd-safer"].numbers["p_holm"] == pytest.approx(2 * p_uniform)
    assert "deimos − rnd: -17.0" in results_block(quad, tmp_path / "README.md")


@pytest.mark.filterwarnings("ignore:Precision loss occurred:RuntimeWarning")  # deimos constant
def test_a_comparison_without_spread_counts_as_p_1_in_the_family() -> None:
    cell = PRIMARY_CELL
    runs = {("uniform", 0): 10.0, ("uniform", 1): 12.0, ("uniform", 2): 11.0,
            ("deimos", 0): 30.0, ("deimos", 1): 30.0, ("deimos", 2): 30.0,
            ("rnd", 0): 20.0, ("rnd", 1): 20.0, ("rnd", 2): 20.0}  # rnd, deimos: no spread
    agg = Aggregates({cell: runs}, {}, [], ["deimos", "rnd", "uniform"])
    family = primary_family(QUAD_PAPER, agg)
    assert family["rnd-safer"] == 1.0
    assert family["uniform-safer"] == pytest.approx(2 * welch_interval([10, 12, 11],
                                                                       [30, 30, 30]).p)


@pytest.mark.parametrize(("relative", "low", "high", "reading"), [
    (0.42, 5.0, 9.0, "short"), (0.42, -9.0, -5.0, "beyond"), (0.42, -1.0, 1.0, "within"),
    (-0.26, -9.0, -5.0, "short"), (-0.26, 5.0, 9.0, "beyond"), (-0.26, -1.0, 1.0, "within")])
def test_the_papers_ratio_is_read_in_its_own_direction(relative: float, low: float, high: float,
                                                       reading: str) -> None:
    # Method − ratio × baseline above 0: short of a reduction (ratio < 1), beyond an increase.
    power = Power(1.0, 1.0, 3, 3, 10.0, relative, {}, {}, Difference(0.0, low, high, 0.5))
    assert power.paper_reading == reading
    words = {(0.42, "short"): "lies above 0: a reduction as large as the paper's is ruled out",
             (0.42, "beyond"): "lies below 0: a larger reduction than the paper's",
             (-0.26, "short"): "lies below 0: an increase as large as the paper's is ruled out",
             (-0.26, "beyond"): "lies above 0: a larger increase than the paper's"}
    assert power_reading(power).startswith(words.get((relative, reading), "holds 0: the "
                                                                           "paper's ratio"))


def test_a_short_method_of_a_quad_claim_is_named_provisional(tmp_path: Path, quad: Path) -> None:
    plan = (Path(__file__).parents[3] / "results" / "v2" / "quad" / "PLAN.md").read_text()
    (quad / "PLAN.md").write_text(plan.replace("uniform 3; deimos 3; rnd 3",
                                               "uniform 2; deimos 2; rnd 3"))
    text = results_block(quad, tmp_path / "README.md")
    assert "*inconclusive at 2 seeds of deimos, 2 of rnd; `rnd`: n = 2 of the planned 3: " \
        "provisional*" in text
    assert "*inconclusive at 2 seeds of deimos, 2 of uniform*" in text  # both at their plan
    assert "Departures from it: `rnd`: n = 2 of the planned 3: provisional." in text


def test_the_learning_stage_names_every_method_a_quad_claim_compares(
        tmp_path: Path, quad: Path) -> None:
    text = results_block(quad, tmp_path / "README.md")
    assert "Tail trend over the last 40 % of each run's iterations" in text
    assert "uniform converged in 2 of 2, rising in 0; deimos converged in 2 of 2, rising in 0; " \
        "rnd converged in 2 of 2, rising in 0." in text


def test_a_secondary_cell_not_run_yet_counts_with_p_1() -> None:
    from deimos.study.analysis.families import secondary_cells
    from deimos.study.definition import QUAD_ARM_PAPER

    easy = ("easy", 2.0)  # the only secondary cell with runs; medium 0.5 and 10 s have none
    runs = {("uniform", 0): 10.0, ("uniform", 1): 14.0, ("uniform", 2): 12.0,
            ("deimos", 0): 30.0, ("deimos", 1): 26.0, ("deimos", 2): 31.0}
    agg = Aggregates({easy: runs}, {}, [], ["deimos", "uniform"])
    (held,) = secondary_cells(agg, QUAD_ARM_PAPER)
    p = welch_interval([30, 26, 31], [10, 14, 12]).p
    assert held.cell == easy and held.p_holm == pytest.approx(min(1.0, 3 * p))  # Holm over 3


def test_the_table_beside_the_papers_has_a_column_pair_per_compared_method(
        tmp_path: Path, quad: Path) -> None:
    assert QUAD_PAPER.compared == ("uniform", "deimos", "rnd")
    assert PAPER_STUDIES["quad-arm"].compared == ("uniform", "deimos")
    lines = results_block(quad, tmp_path / "README.md").splitlines()
    at = lines.index("| T | uniform here (n) | deimos here (n) | rnd here (n) | uniform, paper "
                     "(n = 30) | deimos, paper (n = 30) | rnd, paper (n = 30) |")
    assert lines[at + 1] == "|---|---|---|---|---|---|---|"
    # rnd's runs copy uniform's: 30, 50 at medium, T = 2 s.
    assert "| 2 s | 40.0 ± 10.0 (2) | 15.0 ± 5.0 (2) | 40.0 ± 10.0 (2) | 72.96 ± 1.70 | " \
        "92.17 ± 2.54 | 65.16 ± 0.64 |" in lines
