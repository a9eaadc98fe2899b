"""The study the paper ran, as data: its tables, its cells and the roles of its methods.

Every fact the analysis and the report need about the paper lives here once: the task its
tables are for, the baseline every method is measured against, the method it proposes, the
cell its main claim is about, the tables it printed, and which samplers learn a fear network.
The fear samplers are derived from the sampler classes (:mod:`deimos.goals.samplers`), not
listed, so a new DEIMOS variant counts without an edit here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from deimos.goals.samplers.registry import FEAR_SAMPLERS, THRESHOLD_SAMPLERS

__all__ = ["BASELINE", "CANONICAL", "EASY_CELL", "FEAR_SAMPLERS", "METHOD", "PAPER_CLAIMS",
           "PAPER_TABLES", "PRIMARY_CELL", "SECONDARY_CELLS", "SWEPT_SAMPLER", "TASK",
           "THRESHOLD_SAMPLERS", "WALK_GROUP", "WALK_TRACKING", "Cell",
           "Claim", "PaperTable", "paper_cell", "primary_first"]

Cell = tuple[str, float]
"""(terrain, goal period in s)."""

TASK = "quad-arm"
"""The task the paper's tables are for; the claims are judged only on a study of it."""
BASELINE = "uniform"
"""The method every other is measured against (uniform goals)."""
METHOD = "deimos"
"""The method the paper proposes (DEIMOS-threshold)."""
CANONICAL = "deimos-canonical"
"""The paper's canonical DEIMOS, which it reports to crash more than every other method."""
SWEPT_SAMPLER = METHOD
"""The sampler whose threshold a τ sweep varies (the paper does not give τ)."""
PRIMARY_CELL: Cell = ("medium", 2.0)
"""The cell of the paper's main claim (Table 2, T = 2 s)."""
WALK_GROUP = "base"
"""The goal group whose reward says that a policy has begun to walk (the base's velocity)."""
WALK_TRACKING = 0.36
"""The training base-tracking fraction (``train/base_tracking``) above which a policy walks:
standing still earns about 0.28 of the base's goal reward on goals drawn from the whole box
(docs/measurements.md); on a narrowed box (``cl``'s) it earns more, up to 0.9."""


@dataclass(frozen=True)
class PaperTable:
    """One of the paper's crash tables: per goal period, each method's mean ± SE over seeds."""

    name: str
    terrain: str
    crashes: Mapping[float, Mapping[str, tuple[float, float]]]
    """Goal period -> method -> (mean, SE) of crashes, as the paper aggregates them."""
    seeds: int = 30

    def cells(self) -> list[Cell]:
        """The table's cells, in its order."""
        return [(self.terrain, period) for period in self.crashes]


PAPER_TABLES: tuple[PaperTable, ...] = (
    PaperTable("Table 1", "easy", MappingProxyType({
        2.0: {BASELINE: (24.12, 2.53), METHOD: (54.27, 7.08)}})),
    PaperTable("Table 2", "medium", MappingProxyType({
        0.5: {BASELINE: (218.69, 38.68), METHOD: (244.07, 39.48)},
        2.0: {BASELINE: (209.6, 33.72), METHOD: (120.65, 8.75)},
        10.0: {BASELINE: (153.15, 15.7), METHOD: (143.82, 9.08)}})),
)
"""The paper's quad+arm tables (easy and medium terrain), crashes over 30 seeds."""

EASY_CELL: Cell = PAPER_TABLES[0].cells()[0]
"""The cell of Table 1 (easy terrain, T = 2 s), where the paper finds Uniform the safer."""

SECONDARY_CELLS: tuple[Cell, ...] = tuple(
    cell for table in PAPER_TABLES for cell in table.cells() if cell != PRIMARY_CELL)
"""The paper's other cells: medium at T = 0.5 and 10 s, easy at T = 2 s."""


@dataclass(frozen=True)
class Claim:
    """One claim of the paper's appendix 7.3, as an ordering between methods.

    ``kind``: ``fewer`` (``subject`` has fewer crashes than ``other`` in ``cell``), ``most``
    (``subject`` crashes more than every other method in every cell) or ``near`` (``subject``'s
    goal rewards are nearly ``other``'s in ``cell``).
    """

    key: str
    kind: str
    subject: str
    other: str | None = None
    cell: Cell | None = None
    smaller_se: bool = False
    """``fewer`` only: the claim also says ``subject``'s SE over seeds is the smaller."""


PAPER_CLAIMS: tuple[Claim, ...] = (
    Claim("safer", "fewer", METHOD, BASELINE, PRIMARY_CELL, smaller_se=True),
    Claim("easy", "fewer", BASELINE, METHOD, EASY_CELL),
    Claim("canonical", "most", CANONICAL),
    Claim("tracking", "near", METHOD, BASELINE, PRIMARY_CELL),
)
"""The claims the README block and the report judge, in their order."""


def paper_cell(cell: Cell) -> tuple[PaperTable, Mapping[str, tuple[float, float]]]:
    """The paper table holding ``cell`` and its methods' (mean, SE) there; KeyError if none."""
    for table in PAPER_TABLES:
        if table.terrain == cell[0] and cell[1] in table.crashes:
            return table, table.crashes[cell[1]]
    raise KeyError(f"the paper has no table cell {cell[0]}:{cell[1]:g}")


def primary_first(methods: list[str] | set[str] | Mapping[str, object]) -> list[str]:
    """The baseline, then the proposed method, then the rest sorted (those present)."""
    first = [m for m in (BASELINE, METHOD) if m in methods]
    return first + sorted(m for m in methods if m not in first)
