"""The study the paper ran, as data: its tables, its cells and the roles of its methods.

Every fact the analysis and the report need about the paper lives here once: the baseline
every method is measured against, the method it proposes, the cell its main claim is about,
per task the tables it printed and the claims judged on them (:class:`PaperStudy`), and which
samplers learn a fear network.
The fear samplers are derived from the sampler classes (:mod:`deimos.goals.samplers`), not
listed, so a new DEIMOS variant counts without an edit here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from deimos.goals.samplers.registry import FEAR_SAMPLERS, THRESHOLD_SAMPLERS

__all__ = ["BASELINE", "CANONICAL", "EASY_CELL", "FEAR_SAMPLERS", "METHOD", "PAPER_CLAIMS",
           "PAPER_STUDIES", "PAPER_TABLES", "PRIMARY_CELL", "QUAD_ARM_PAPER", "QUAD_PAPER",
           "SECONDARY_CELLS", "SWEPT_SAMPLER", "TASK", "THRESHOLD_SAMPLERS", "WALK_GROUP",
           "WALK_TRACKING", "Cell", "Claim", "PaperStudy", "PaperTable", "paper_cell",
           "primary_first"]

Cell = tuple[str, float]
"""(terrain, goal period in s)."""

TASK = "quad-arm"
"""The task of the paper's main tables (:data:`QUAD_ARM_PAPER`), and of the README's block."""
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


@dataclass(frozen=True)
class PaperStudy:
    """The paper's results for one task: its tables and the claims a study of it is judged on.

    ``secondary_cells``: the cells where the proposed method is compared with the baseline
    beside the primary cell, at Holm's p over them; ``primary_family``: the keys of the claims
    in the primary cell read together, at Holm's p over them (none: each at its own p).
    """

    task: str
    tables: tuple[PaperTable, ...]
    claims: tuple[Claim, ...]
    secondary_cells: tuple[Cell, ...]
    primary_family: tuple[str, ...] = ()

    @property
    def compared(self) -> tuple[str, ...]:
        """The baseline, the proposed method, then the other methods the primary family compares.

        The README's table beside the paper's has a column pair for each.
        """
        family = [c for c in self.claims if c.key in self.primary_family]
        named = [m for c in family for m in (c.subject, c.other) if m is not None]
        return tuple(dict.fromkeys([BASELINE, METHOD, *named]))

    def cell(self, cell: Cell) -> tuple[PaperTable, Mapping[str, tuple[float, float]]]:
        """The table holding ``cell`` and its methods' (mean, SE) there; KeyError if none."""
        for table in self.tables:
            if table.terrain == cell[0] and cell[1] in table.crashes:
                return table, table.crashes[cell[1]]
        raise KeyError(f"the paper has no {self.task} table cell {cell[0]}:{cell[1]:g}")


QUAD_ARM_PAPER = PaperStudy(TASK, PAPER_TABLES, PAPER_CLAIMS, SECONDARY_CELLS)
"""The paper's main study (appendix 7.3.1, the quadruped with an arm)."""

_QUAD_METHODS = (BASELINE, METHOD, "rnd", "cl", CANONICAL, "deimos-min-threshold")


def _quad_table(name: str, terrain: str,
                rows: Mapping[float, tuple[tuple[float, float], ...]]) -> PaperTable:
    """A quad table from rows in :data:`_QUAD_METHODS`' order."""
    return PaperTable(name, terrain, MappingProxyType({
        period: MappingProxyType(dict(zip(_QUAD_METHODS, row, strict=True)))
        for period, row in rows.items()}))


QUAD_TABLES: tuple[PaperTable, ...] = (
    _quad_table("Table 4", "easy", {
        0.5: ((10.74, 1.16), (14.82, 0.57), (6.33, 0.75), (58.43, 13.7), (98.81, 16.56),
              (23.04, 0.86)),
        2.0: ((6.57, 0.42), (15.13, 0.86), (6.88, 0.5), (29.3, 5.48), (79.53, 9.07),
              (14.56, 0.53)),
        10.0: ((3.94, 0.11), (8.36, 0.6), (5.2, 0.24), (4.43, 0.09), (18.45, 2.17),
               (5.88, 0.19))}),
    _quad_table("Table 5", "medium", {
        0.5: ((43.98, 1.43), (70.43, 2.09), (34.16, 1.03), (109.75, 16.58), (249.69, 22.1),
              (77.29, 1.63)),
        2.0: ((72.96, 1.7), (92.17, 2.54), (65.16, 0.64), (103.06, 4.86), (226.14, 24.79),
              (94.7, 2.09)),
        10.0: ((62.97, 1.0), (69.12, 0.82), (64.51, 0.95), (83.05, 2.65), (147.79, 12.28),
               (80.24, 2.51))}),
    _quad_table("Table 6", "hard", {
        0.5: ((490.36, 24.95), (807.47, 30.84), (443.46, 22.48), (966.91, 65.46),
              (2658.74, 463.67), (535.8, 13.49)),
        2.0: ((742.06, 12.43), (909.2, 39.49), (725.64, 20.19), (1146.71, 56.07),
              (2851.77, 550.42), (714.18, 4.58)),
        10.0: ((602.64, 3.43), (675.52, 20.04), (591.11, 5.48), (854.23, 27.54),
               (1858.76, 314.89), (614.63, 5.98))}),
)
"""The paper's quad tables (appendix 7.3.2, no arm), crashes over 30 seeds."""

QUAD_PAPER = PaperStudy(
    "quad", QUAD_TABLES,
    (Claim("uniform-safer", "fewer", BASELINE, METHOD, PRIMARY_CELL),
     Claim("rnd-safer", "fewer", "rnd", METHOD, PRIMARY_CELL),
     Claim("tracking", "near", METHOD, BASELINE, PRIMARY_CELL)),
    secondary_cells=(("easy", 2.0), ("medium", 0.5), ("medium", 10.0)),
    primary_family=("uniform-safer", "rnd-safer"))
"""The quad: "DEIMOS performs competitively but is beat by both Uniform and RND" (Tables 4-6),
judged where results/v2/quad/PLAN.md pre-registers it, in the primary cell."""

PAPER_STUDIES: Mapping[str, PaperStudy] = MappingProxyType(
    {s.task: s for s in (QUAD_ARM_PAPER, QUAD_PAPER)})
"""The paper's study of each task it reports, by task name."""


def paper_cell(cell: Cell) -> tuple[PaperTable, Mapping[str, tuple[float, float]]]:
    """The quad-arm table holding ``cell`` and its methods' (mean, SE) there; KeyError if none."""
    return QUAD_ARM_PAPER.cell(cell)


def primary_first(methods: list[str] | set[str] | Mapping[str, object]) -> list[str]:
    """The baseline, then the proposed method, then the rest sorted (those present)."""
    first = [m for m in (BASELINE, METHOD) if m in methods]
    return first + sorted(m for m in methods if m not in first)
