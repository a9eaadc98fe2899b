"""The README block's main-cell table across study versions, and the block of a study under way.

``deimos report STUDY --readme README.md --beside EARLIER`` shows the crashes of STUDY's
methods (run or planned) in the paper's main cell for both studies side by side
(:func:`main_cell_table`), each column
naming its study, task version and env-steps, beside the paper's. Until the baseline and the
proposed method each have two runs there, no claim is judged: the block then says what has
finished and what has not (:func:`progress_lines`).
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from deimos.study.analysis.analyse import Analysis
from deimos.study.analysis.claims import ALPHA, MIN_RUNS, shortfall
from deimos.study.analysis.commits import method_commits
from deimos.study.analysis.plan import departures
from deimos.study.analysis.stats import mean_se
from deimos.study.definition import BASELINE, METHOD, PRIMARY_CELL, primary_first
from deimos.study.report import templates as t
from deimos.study.report.commits import commits_line
from deimos.study.report.phrases import cell_text, machine_time_lines, unfinished_note
from deimos.study.report.tables import md_row, md_rule, pm, readme_path

__all__ = ["labels", "main_cell_lines", "main_cell_table", "progress_lines", "under_way"]

LEGACY_TASK_VERSION = "v1"
"""The task version of a run whose ``config.json`` names none: it predates task v2."""


def labels(*roots: Path) -> list[str]:
    """Each study folder's name where its path first differs from the others'.

    ``results/v1/quad-arm`` and ``results/v2/quad-arm`` are ``v1`` and ``v2``; where those names
    would repeat, the paths as given. ValueError where two are the same folder.
    """
    parts = [Path(os.path.abspath(r)).parts for r in roots]  # symbolic links as named
    if len(set(parts)) < len(parts):
        raise ValueError(f"--beside names the study itself ({roots[0]})")
    at = next(i for i in itertools.count()
              if len({p[i] if i < len(p) else None for p in parts}) > 1)
    names = [p[at] if at < len(p) else p[-1] for p in parts]
    return names if len(set(names)) == len(names) else [str(r) for r in roots]


def _setting(configs: Mapping[Any, Any]) -> str:
    """``"task v2, 20 M env-steps"`` from a study's runs (a range where they differ)."""
    found = [c for c in configs.values() if isinstance(c, dict)]
    versions = sorted({str(c.get("task_version", LEGACY_TASK_VERSION)) for c in found})
    steps = sorted({float(c["steps"]) for c in found if isinstance(c.get("steps"), int | float)})
    task = "task " + " and ".join(versions) if versions else "task ?"
    if not steps:
        return task
    span = f"{steps[0] / 1e6:g}" + (f"–{steps[-1] / 1e6:g}" if len(steps) > 1 else "")
    return f"{task}, {span} M env-steps"


def _cell(values: Sequence[float], planned: int | None = None) -> str:
    """One study's crashes of a method in the main cell, ``mean ± SE (n)``.

    ``(n of planned)`` where the plan's count differs; ``none yet (0 of planned)`` where a
    planned method has no run evaluated there yet.
    """
    n = len(values)
    count = f"{n} of {planned}" if planned and n != planned else f"{n}"
    if not values:
        return t.MAIN_CELL_NONE.format(count=count) if planned else "-"
    return f"{pm(*mean_se(values), 1)} ({count})"


def _methods(a: Analysis) -> set[str]:
    """The methods a study has run in the main cell or plans to run."""
    return set(a.agg.counts(PRIMARY_CELL)) | (set(dict(a.plan.seeds)) if a.plan else set())


def main_cell_table(studies: Sequence[tuple[str, Analysis]]) -> list[str]:
    """Crashes in the main cell per method, one column per ``(label, study)``, and the paper's.

    The rows are the last study's methods, run or planned: an earlier study's other methods
    are in its own report. The last study's counts say how many of its planned runs are in.
    """
    table, paper = studies[-1][1].paper_study.cell(PRIMARY_CELL)
    methods = primary_first(_methods(studies[-1][1]))
    head = [t.MAIN_CELL_COLUMN.format(label=label, setting=_setting(a.data.configs))
            for label, a in studies]
    lines = [t.MAIN_CELL_HEADER.format(columns=" | ".join(head), seeds=table.seeds),
             md_rule(len(studies) + 2)]
    planned = dict(studies[-1][1].plan.seeds) if studies[-1][1].plan else {}
    for method in methods:
        cells = [_cell(a.agg.values(PRIMARY_CELL, method)) for _, a in studies[:-1]]
        cells.append(_cell(studies[-1][1].agg.values(PRIMARY_CELL, method), planned.get(method)))
        ours = paper.get(method)
        lines.append(md_row(method, *cells, pm(*ours, 2) if ours else "-"))
    return lines


def main_cell_lines(a: Analysis, earlier: Analysis, target: Path) -> list[str]:
    """The sentence and table the block opens with where a study is shown beside ``earlier``."""
    first, second = labels(earlier.root, a.root)
    left = primary_first(set(earlier.agg.counts(PRIMARY_CELL)) - _methods(a))
    named = [f"`{m}`" for m in left]
    others = t.MAIN_CELL_OTHERS.format(
        methods=" and ".join([", ".join(named[:-1]), named[-1]] if len(named) > 1 else named),
        label=second) if left else ""
    return [t.MAIN_CELL.format(cell_text=cell_text(PRIMARY_CELL), earlier=first, label=second,
                               report=readme_path(earlier.root / "report.md", target),
                               table=a.paper_study.cell(PRIMARY_CELL)[0].name, others=others),
            "",
            *main_cell_table([(first, earlier), (second, a)]), ""]


def progress_lines(a: Analysis, earlier: Analysis | None, target: Path, study: str,
                   ) -> list[str]:
    """The block of a study whose main comparison has too few runs to be judged yet."""
    counts = a.agg.counts(PRIMARY_CELL)
    plan = a.plan
    planned = dict(plan.seeds) if plan else {}
    order = list(planned) + primary_first([m for m in counts if m not in planned])
    have = [t.PROGRESS_OF.format(n=counts[m], of=planned[m], method=m) if m in planned
            else (t.PROGRESS_RUNS if plan else t.PROGRESS_COUNT).format(n=counts[m], method=m)
            for m in order if counts.get(m)]
    waiting = [t.PROGRESS_PLANNED.format(of=planned[m], method=m) for m in order
               if not counts.get(m)]
    report = a.root / "report.md"
    lines = [t.PROGRESS.format(
        runs=", ".join(have) or t.NO_RUNS, cell_text=cell_text(PRIMARY_CELL),
        waiting=t.PROGRESS_WAITING.format(methods=", ".join(waiting)) if waiting else "",
        unfinished=unfinished_note(a),
        report="" if target == report else t.PROGRESS_REPORT.format(
            report=readme_path(report, target))), ""]
    if earlier is not None:
        lines += main_cell_lines(a, earlier, target)
    else:
        lines += [t.MAIN_CELL_ALONE.format(cell_text=cell_text(PRIMARY_CELL),
                                           table=a.paper_study.cell(PRIMARY_CELL)[0].name),
                  "",
                  *main_cell_table([(t.HERE, a)]), ""]
    missing = shortfall(counts)
    short = (t.SHORT_ONE if len(missing) == 1 else t.SHORT_EACH).format(
        methods=" and ".join(f"`{m}`" for m in missing), n=MIN_RUNS)
    if plan is None:
        lines.append(t.PROGRESS_NO_PLAN.format(short=short))
    else:
        off = departures(plan, planned, ALPHA,  # the analysis' departures, not the counts'
                         a.paper_study.secondary_cells)
        lines.append(t.PROGRESS_PLAN.format(
            plan=readme_path(a.root / "PLAN.md", target), primary=cell_text(plan.primary_cell),
            short=short, departures="; ".join(off) or t.NO_DEPARTURE))
    commits = method_commits(a.data.configs, a.agg.crashes.get(PRIMARY_CELL, {}))
    if commits:
        lines[-1] += " " + commits_line(commits)
    lines.append("")
    return lines + machine_time_lines(a, study)


def under_way(a: Analysis) -> list[str] | None:
    """``report.md``'s claims section while the main comparison is too small to be judged.

    None where it can be judged; ``[]`` (no section) where the study is not of the paper's
    task, or has neither a plan nor a run of the baseline or the proposed method.
    """
    counts = a.agg.counts(PRIMARY_CELL)
    if not shortfall(counts):
        return None
    try:
        a.paper_study  # noqa: B018 - the property checks the task
    except ValueError:
        return []
    if a.plan is None and not set(counts) & {BASELINE, METHOD}:
        return []
    return progress_lines(a, None, a.root / "report.md", str(a.root))
