"""The Holm families a study's claims are read over: the secondary cells and the primary cell's.

A claim about a secondary cell is read at its Holm-adjusted p over the paper study's secondary
cells (the proposed method against the baseline in each); the orderings of the primary cell
that the paper study names as a family (the quad's two) at their Holm-adjusted p over it. In
both, a comparison not run yet, or with no spread to test, counts with p = 1, so that the
correction is always over the family the plan names, never over the comparisons run so far.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from deimos.study.analysis.inference import Difference, holm, welch_interval
from deimos.study.analysis.paper import Aggregates
from deimos.study.analysis.verdict_rules import ALPHA
from deimos.study.definition import BASELINE, METHOD, Cell, PaperStudy

__all__ = ["SecondaryCell", "primary_family", "secondary_cells"]


@dataclass(frozen=True)
class SecondaryCell:
    """The proposed method against the baseline in one secondary cell (Holm over them)."""

    cell: Cell
    welch: Difference
    """method − baseline crashes, Welch 95 % interval (unadjusted) and p."""
    p_holm: float
    paper_difference: float
    """method − baseline in the paper's table."""


def primary_family(paper: PaperStudy, agg: Aggregates) -> dict[str, float]:
    """Holm's p of each claim of ``paper``'s primary family, by claim key, over the family."""
    claims = [c for c in paper.claims if c.key in paper.primary_family]
    ps = []
    for c in claims:
        assert c.cell is not None and c.other is not None
        x, y = agg.values(c.cell, c.subject), agg.values(c.cell, c.other)
        p = welch_interval(x, y, ALPHA).p if min(len(x), len(y)) >= 2 else math.nan
        ps.append(1.0 if math.isnan(p) else p)
    return dict(zip((c.key for c in claims), holm(ps), strict=True))


def secondary_cells(agg: Aggregates, paper: PaperStudy) -> list[SecondaryCell]:
    """The proposed method against the baseline in each secondary cell with two runs of each.

    In ``paper``'s order, Holm over all of ``paper``'s cells (NaN where a cell has no spread).
    """
    cells = [c for c in paper.secondary_cells if min(len(agg.values(c, METHOD)),
                                                     len(agg.values(c, BASELINE))) >= 2]
    diffs = [welch_interval(agg.values(c, METHOD), agg.values(c, BASELINE), ALPHA)
             for c in cells]
    known = [1.0 if math.isnan(d.p) else d.p for d in diffs]
    adjusted = holm(known + [1.0] * (len(paper.secondary_cells) - len(cells)))[:len(cells)]
    out = []
    for cell, d, q in zip(cells, diffs, adjusted, strict=True):
        table = paper.cell(cell)[1]
        out.append(SecondaryCell(cell, d, math.nan if math.isnan(d.p) else q,
                                 table[METHOD][0] - table[BASELINE][0]))
    return out
