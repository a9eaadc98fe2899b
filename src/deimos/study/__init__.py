"""Multi-seed studies (local or Ray backends) and paper-style reports."""

from deimos.study.runner import RunSpec, StudyConfig, parse_seeds, run_study, study_runs

__all__ = ["RunSpec", "StudyConfig", "parse_seeds", "run_study", "study_runs"]
