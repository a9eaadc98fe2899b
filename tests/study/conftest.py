"""Fixtures shared by the study tests (helpers that write studies: ``study_files``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from deimos.study.report import write_report

TINY_STUDY = Path(__file__).parent / "fixtures" / "tiny_study"


@pytest.fixture(scope="session")
def reported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny study with its report written once; tests that change it take a copy."""
    study = tmp_path_factory.mktemp("reported") / "tiny_study"
    shutil.copytree(TINY_STUDY, study)
    write_report(study)
    return study
