"""Multi-seed studies (local or Ray backends) and paper-style reports.

:class:`StudyConfig` imports without the tasks extra; the rest loads on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["RunSpec", "StudyConfig", "parse_seeds", "run_study", "study_runs"]

_HOME = {"StudyConfig": "deimos.study.config", "parse_seeds": "deimos.cli_types",
         "RunSpec": "deimos.study.runner", "run_study": "deimos.study.runner",
         "study_runs": "deimos.study.runner"}


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'deimos.study' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), name)
    # Bind it here: loading a submodule of the same name (deimos.train.evaluate) set the
    # package's attribute to the module, which must not shadow the function.
    globals()[name] = value
    return value
