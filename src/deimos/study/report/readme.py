"""The README's generated Results block: the claims' lines between two marker lines.

``deimos report STUDY --readme README.md`` rewrites the block between :data:`BEGIN` and
:data:`END` from the same :class:`~deimos.study.analysis.analyse.Analysis` that the report has
just rendered, so that the README's numbers and verdicts are the report's and no one retypes
them.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from deimos.atomic import write_text_atomic
from deimos.study.analysis.analyse import Analysis, analyse
from deimos.study.analysis.claims import shortfall
from deimos.study.definition import PRIMARY_CELL
from deimos.study.report import templates as t
from deimos.study.report.claims import claim_lines
from deimos.study.report.main_cell import progress_lines
from deimos.study.report.tables import readme_path

__all__ = ["BEGIN", "END", "block_command", "block_study", "check_beside", "report_command",
           "results_block", "update_readme"]

BEGIN = "<!-- results: begin"
"""Prefix of the block's first line; the line names the command that wrote it."""
END = "<!-- results: end -->"


def results_block(study: str | Path | Analysis, readme: str | Path,
                  beside: str | Path | Analysis | None = None) -> str:
    """The README's Results block for a study (an analysis of it, or its directory).

    ``beside``: an earlier version of the study, its main cell shown beside this one's
    (:mod:`~deimos.study.report.main_cell`). Until the baseline and the proposed method each
    have two runs in the main cell, the block says what has run instead of judging the
    claims. ValueError where the claims cannot be judged for another reason (see
    :func:`~deimos.study.analysis.claims.judge`).
    """
    a = study if isinstance(study, Analysis) else analyse(study)
    earlier = beside if beside is None or isinstance(beside, Analysis) else \
        _earlier(a, Path(beside))
    readme = Path(readme)
    where = readme_path(a.root, readme)
    command = report_command(where, readme.name,
                             None if earlier is None else readme_path(earlier.root, readme))
    if shortfall(a.agg.counts(PRIMARY_CELL)):
        a.paper_study  # noqa: B018 - the property checks the task (judge does otherwise)
        body = progress_lines(a, earlier, readme, where)
    else:
        body = claim_lines(a, a.judgement, readme, where, full=False, beside=earlier)
    return "\n".join([t.BLOCK_BEGIN.format(begin=BEGIN, command=command), "", *body, END])


def report_command(study: str, readme: str, beside: str | None = None) -> str:
    """The ``deimos report`` command that writes a README's block: its first line names it."""
    return f"deimos report {study} --readme {readme}" + \
        ("" if beside is None else f" --beside {beside}")


def check_beside(study: Path, beside: Path) -> None:
    """ValueError where ``beside`` is not a folder, or is ``study`` itself."""
    if not beside.is_dir():
        raise ValueError(f"--beside {beside} is not a folder")
    if beside.resolve() == study.resolve():
        raise ValueError(f"--beside {beside} is the study itself")


def _earlier(a: Analysis, beside: Path) -> Analysis:
    """The ``--beside`` study, analysed as ``a`` is and checked to be of the paper's task."""
    check_beside(a.root, beside)
    try:
        earlier = analyse(beside, min_points=a.data.min_points, reps=a.reps)
        task = earlier.paper_study.task
    except ValueError as exc:
        raise ValueError(f"--beside {beside}: {exc}") from None
    own = a.paper_study.task
    if task != own:
        raise ValueError(f"--beside {beside} ran task '{task}', {a.root} '{own}': the block "
                         "compares one task's studies")
    return earlier


def block_study(readme: str | Path) -> tuple[str, str | None]:
    """The study folder, and the ``--beside`` one or None, that the README's block names.

    Read from the command in the block's first line, as the README's folder sees them, so that
    a tool can regenerate the block as it was generated. ValueError where the README has no
    such line.
    """
    readme = Path(readme)
    text = readme.read_text(encoding="utf-8") if readme.is_file() else ""
    line = next((x for x in text.splitlines() if x.startswith(BEGIN)), "")
    found = re.search(rf"`deimos report (\S+) --readme {re.escape(readme.name)}"
                      r"(?: --beside (\S+))?`", line)
    if found is None:
        raise ValueError(f"{readme} has no line starting '{BEGIN}' that names the "
                         f"`deimos report STUDY --readme {readme.name}` command that wrote it")
    return found[1], found[2]


def block_command(readme: str | Path, study: str | Path) -> str | None:
    """The command that wrote the README's block, where that block is ``study``'s; else None.

    For a tool that regenerates the block as it was generated, and only its own study's block
    (``tools/watch.sh``). ``study`` is a path as the README's folder sees it.
    """
    try:
        named, beside = block_study(readme)
    except ValueError:
        return None
    if os.path.normpath(named) != os.path.normpath(study):
        return None
    return report_command(named, Path(readme).name, beside)


def update_readme(study: str | Path | Analysis, readme: str | Path,
                  beside: str | Path | Analysis | None = None) -> Path:
    """Replace the README's Results block (between :data:`BEGIN` and :data:`END`)."""
    readme = Path(readme)
    if not readme.is_file():
        raise ValueError(f"--readme {readme} does not exist")
    with readme.open(encoding="utf-8", newline="") as f:
        lines = f.read().splitlines(keepends=True)
    begins, ends, fenced = [], [], False
    for i, line in enumerate(lines):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and line.startswith(BEGIN):
            begins.append(i)
        elif not fenced and line.rstrip("\r\n") == END:
            ends.append(i)
    if len(begins) != 1 or len(ends) != 1 or ends[0] < begins[0]:
        raise ValueError(f"{readme} must hold, outside code fences, one line starting "
                         f"'{BEGIN}' and after it one line '{END}'; the block is written "
                         f"between them (found {len(begins)} and {len(ends)})")
    (b,), (e,) = begins, ends
    newline = "\r\n" if lines[b].endswith("\r\n") else "\n"
    block = results_block(study, readme, beside).replace("\n", newline)
    tail = lines[e][len(END):]  # the end line's own line ending, if any
    write_text_atomic(readme, "".join(lines[:b]) + block + tail + "".join(lines[e + 1:]))
    return readme

