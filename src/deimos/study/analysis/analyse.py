"""A study analysed in memory: every table of the report and the claims' verdicts, once.

:func:`analyse` reads the study (:func:`~deimos.study.analysis.load.load_study`) and computes
each table the report shows as rows of plain values; :meth:`Analysis.judgement` judges the
paper's claims on the same numbers. Nothing here writes a file: :mod:`deimos.study.report`
renders an :class:`Analysis` as ``report.md``, its CSVs, its figures and the README block.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from deimos.study.analysis.claims import Judgement, check_task, judge
from deimos.study.analysis.early import Point, early_points, early_table
from deimos.study.analysis.equal_tracking import BOOTSTRAP_REPS, ancova_table, difference_table
from deimos.study.analysis.fear_thresholds import ThresholdSummary, summarise
from deimos.study.analysis.learning import trend_table, walk_correlations
from deimos.study.analysis.load import Cell, Run, StudyData, load_study
from deimos.study.analysis.paper import (
    Aggregates,
    aggregate,
    final_table,
    paper_table,
    robust_table,
)
from deimos.study.analysis.per_run import correlation_table, run_table
from deimos.study.analysis.plan import Plan, parse_plan
from deimos.study.analysis.training import Runs, fear_methods, fear_table, terrain_table
from deimos.study.definition import METHOD, PRIMARY_CELL, PaperStudy
from deimos.study.grid.machine_time import MachineTime, machine_time

__all__ = ["Analysis", "analyse"]


@dataclass(frozen=True)
class Analysis:
    """One study's numbers: its data, the paper aggregates and every table built on them."""

    data: StudyData
    reference: str
    """The method whose probability of improvement over each other the robust table gives."""
    agg: Aggregates
    paper: list[dict]
    robust: list[dict]
    runs: list[dict]
    correlations: list[dict]
    equal_tracking: tuple[list[dict], list[Cell]] | None
    """The equal-tracking rows and the cells whose line is not determined; None where no
    cell has two baseline runs or no goal groups."""
    reps: int
    """Bootstrap resamples of each equal-tracking interval."""
    ancova: list[dict]
    """Per cell and method, the ANCOVA over runs of crashes at equal tracking."""
    learning: list[dict]
    """Per run in the primary cell, its walk start, crashes and tail trend."""
    walk: list[dict]
    """Spearman ρ of walk start with crashes there, per method and pooled."""
    plan: Plan | None
    """The study's pre-registered plan (its ``PLAN.md``), None where it has none."""
    early: dict[Cell, dict[Run, list[Point]]]
    early_rows: list[dict]
    final: list[dict]
    curves: dict[str, Runs]
    terrain: list[dict]
    fear_variants: list[str]
    """The fear methods with training logs."""
    fear: list[dict]
    thresholds: dict[str, ThresholdSummary]

    @property
    def root(self) -> Path:
        """The study's directory."""
        return self.data.root

    @cached_property
    def paper_study(self) -> PaperStudy:
        """The paper's study of the runs' task (ValueError where the paper reports none)."""
        return check_task(self.root, self.data.configs)

    @cached_property
    def judgement(self) -> Judgement:
        """The paper's claims judged on this study (ValueError where they cannot be)."""
        return judge(self.root, self.data.configs, self.agg, self.robust,
                     None if self.equal_tracking is None else self.equal_tracking[0],
                     ancova=self.ancova, walk=self.walk, trends=self.learning, plan=self.plan)

    def machine_time(self) -> MachineTime | None:
        """The finished runs' machine time from their clocks; None where none finished."""
        return machine_time(self.root) if self.data.finished else None


def analyse(study: str | Path, reference: str = METHOD, min_points: int = 0,
            reps: int = BOOTSTRAP_REPS) -> Analysis:
    """Read ``study`` and compute every table of its report (see :class:`Analysis`)."""
    data = load_study(study, min_points)
    agg = aggregate(data.evals)
    curves = data.curves()
    variants = [m for m in fear_methods(data.samplers) if m in curves]
    early = early_points(data.evals, agg.groups)
    learning = trend_table(data.evals, agg, data.progress, PRIMARY_CELL)
    plan = None if data.plan_text is None else parse_plan(data.plan_text)
    return Analysis(
        data=data, reference=reference, agg=agg, paper=paper_table(agg),
        robust=robust_table(agg, reference), runs=run_table(agg, data.progress),
        correlations=correlation_table(agg) if agg.groups else [],
        equal_tracking=difference_table(data.evals, agg.groups, reps=reps), reps=reps,
        ancova=ancova_table(agg) if agg.groups else [], learning=learning,
        walk=walk_correlations(learning), plan=plan,
        early=early, early_rows=early_table(early, agg.groups), final=final_table(data.finals),
        curves=curves, terrain=terrain_table(curves), fear_variants=variants,
        fear=fear_table(curves, variants), thresholds=summarise(data.rescored))
