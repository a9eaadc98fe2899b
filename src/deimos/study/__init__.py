"""Multi-seed studies in three layers: grid (run), analysis (compute), report (render).

:mod:`deimos.study.grid` runs a grid of methods x seeds (local or Ray backends),
:mod:`deimos.study.analysis` computes a study's numbers in memory and
:mod:`deimos.study.report` renders them; :mod:`deimos.study.definition` is the paper's study as
data. :class:`StudyConfig` imports without the tasks extra; the rest loads on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["RunSpec", "StudyConfig", "analyse", "parse_seeds", "run_study", "study_runs",
           "write_report"]

_HOME = {"StudyConfig": "deimos.study.grid.config", "parse_seeds": "deimos.cli_types",
         "RunSpec": "deimos.study.grid.runner", "run_study": "deimos.study.grid.runner",
         "study_runs": "deimos.study.grid.runner", "analyse": "deimos.study.analysis.analyse",
         "write_report": "deimos.study.report.write"}


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'deimos.study' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), name)
    # Bind it here: loading a submodule of the same name (deimos.train.evaluate) set the
    # package's attribute to the module, which must not shadow the function.
    globals()[name] = value
    return value
