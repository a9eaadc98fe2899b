"""The report layer: renders an analysis, computes nothing.

``report.md`` with its sections in order and one CSV per table it shows, the figures, and the
README's Results block, all from one :class:`~deimos.study.analysis.analyse.Analysis`; every
sentence is a template in :mod:`deimos.study.report.templates`.
"""

from __future__ import annotations

from deimos.study.report.readme import update_readme
from deimos.study.report.write import write_report

__all__ = ["update_readme", "write_report"]
