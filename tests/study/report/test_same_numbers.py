"""The redesigned report gives the numbers of the report before it, to 1e-9.

``fixtures/tiny_study_tables`` holds the tiny study's tables as the report wrote them before
``study/`` became grid, analysis and report (commit d08e218); ``results/v1/quad-arm``'s
committed tables were written then too, and its ``report.md`` is what ``deimos report
results/v1/quad-arm`` writes now; the README's Results block is what the command in its first
line writes now.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from pathlib import Path

import pytest

from deimos.study.report import write_report
from deimos.study.report.readme import BEGIN, END, block_study, results_block

ROOT = Path(__file__).parents[3]
FIXTURES = Path(__file__).parents[1] / "fixtures"
RESULTS = ROOT / "results" / "v1" / "quad-arm"
CopyStudy = Callable[[Path, Path], Path]


def _same(a: str, b: str) -> bool:
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    return (math.isnan(x) and math.isnan(y)) or math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-9)


def _assert_same_tables(before: Path, after: Path, new: tuple[str, ...] = ()) -> None:
    """``before``'s tables are ``after``'s, which may add the tables ``new``."""
    names = sorted(p.name for p in before.glob("table_*.csv"))
    assert names and names == sorted(p.name for p in after.glob("table_*.csv")
                                     if p.name not in new)
    for name in names:
        with (before / name).open(newline="") as f:
            old = list(csv.reader(f))
        with (after / name).open(newline="") as f:
            new = list(csv.reader(f))
        assert old[0] == new[0], name  # the columns, in order
        assert len(old) == len(new), name
        for i, (a, b) in enumerate(zip(old[1:], new[1:], strict=True), 2):
            bad = [(k, x, y) for k, x, y in zip(old[0], a, b, strict=True) if not _same(x, y)]
            assert not bad, f"{name}:{i}: {bad}"


def test_the_tiny_studys_tables_are_the_pre_redesign_ones(tmp_path: Path,
                                                          copy_study: CopyStudy) -> None:
    study = copy_study(FIXTURES / "tiny_study", tmp_path / "tiny_study")
    write_report(study)
    # Issue 31 added the ANCOVA, commits, per-run learning-stage and walk-start tables.
    _assert_same_tables(FIXTURES / "tiny_study_tables", study,
                        new=("table_ancova.csv", "table_commits.csv", "table_learning.csv",
                             "table_walk.csv"))


@pytest.mark.skipif(not RESULTS.is_dir(), reason="results/v1/quad-arm is not checked out")
def test_the_committed_v1_report_and_tables_are_regenerated(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, copy_study: CopyStudy) -> None:
    # As `deimos report results/v1/quad-arm` runs in the repository's root.
    monkeypatch.chdir(tmp_path)
    study = copy_study(RESULTS, Path("results") / "v1" / "quad-arm")
    report = write_report(study).read_text()
    _assert_same_tables(RESULTS, study)
    assert report == (RESULTS / "report.md").read_text()


def test_the_readme_block_is_the_one_its_command_writes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, copy_study: CopyStudy) -> None:
    # As the command in the block's first line runs in the repository's root.
    readme = (ROOT / "README.md").read_text()
    named, named_beside = block_study(ROOT / "README.md")
    study, beside = Path(named), None if named_beside is None else Path(named_beside)
    if not all((ROOT / p).is_dir() for p in (study, beside) if p is not None):
        pytest.skip(f"{study} or {beside} is not checked out")
    monkeypatch.chdir(tmp_path)
    for path in (study, beside):
        if path is not None:
            copy_study(ROOT / path, path)
    start, end = readme.index(BEGIN), readme.index(END) + len(END)
    assert results_block(study, Path("README.md"), beside) == readme[start:end]
