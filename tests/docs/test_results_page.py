"""docs/results.md, the study's interpretation, quotes only numbers of the generated report.

The rule, for ``docs/results.md``'s prose and for the hand-written part of the README's Results
section: every *number* in it appears in ``results/v1/quad-arm/report.md``, the generated
report (``tests/study/report/test_same_numbers.py`` keeps that file what ``deimos report``
writes). A number is a decimal (``0.5``, ``409.9``) or an integer of 10 or more, with its minus
sign where it has one: ``2.82`` and ``+2.82`` are one number, ``-2.82`` (or ``−2.82``) another.
Not numbers: integers below 10 (seeds, cells, "3 seeds"), dates, commit hashes, digits inside
a word (``tau0.3``), and anything in fenced or inline code, HTML comments or links (text and
target). Prose "appears" when the report holds the same number token anywhere, which catches a
retyped or a made-up figure, not one quoted in the wrong place.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from markdown_text import checked, numbers, prose

ROOT = Path(__file__).parents[2]
PAGE = ROOT / "docs" / "results.md"
STUDY = ROOT / "results" / "v1" / "quad-arm"


def _unreported(text: str) -> list[str]:
    """The numbers of ``text``'s prose that the generated report does not hold."""
    reported = set(numbers((STUDY / "report.md").read_text()))
    return [n for n in checked(numbers(prose(text))) if n not in reported]


def _readme_results_prose() -> str:
    """The README's Results section without its generated block."""
    readme = (ROOT / "README.md").read_text()
    section = re.search(r"^## Results.*?(?=^## )", readme, re.M | re.S)
    assert section is not None, "README.md has no Results section"
    return re.sub(r"<!-- results: begin.*?<!-- results: end -->", " ", section.group(0), flags=re.S)


def test_every_number_on_the_results_page_is_in_the_report() -> None:
    text = PAGE.read_text()
    assert len(checked(numbers(prose(text)))) > 30  # the page does quote the report
    assert _unreported(text) == []


def test_a_number_typed_by_hand_is_caught() -> None:
    text = PAGE.read_text()
    assert _unreported(text + "\nDEIMOS crashes 409.8 times, uniform 538.2.\n") == ["409.8"]
    assert _unreported(text + "\nthe difference is −2.82, not −2.83\n") == ["-2.83"]
    # The report has -2.82 and -8.07 only: a number without its minus sign is another number.
    assert _unreported(text + "\na lead of 2.82, at most +8.07\n") == ["2.82", "8.07"]
    assert _unreported(text + "\n`409.8` [409.8](report.md) 7 of 9\n") == []  # code, links


def test_the_readmes_hand_written_results_text_quotes_the_report_only() -> None:
    assert _unreported(_readme_results_prose()) == []


def test_the_page_names_every_commit_the_runs_were_made_from() -> None:
    commits = {json.loads(c.read_text())["code"]["git_commit"]
               for c in STUDY.glob("*/seed*/config.json")}
    assert len(commits) == 2
    text = PAGE.read_text()
    assert all(commit in text for commit in commits), commits
