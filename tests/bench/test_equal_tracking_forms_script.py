"""bench/equal_tracking_forms.py refits the equal-tracking line in other forms."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest


def _write(study: Path, method: str, seed: int, points: list[tuple[float, float, float]]) -> None:
    run = study / method / f"seed{seed}"
    run.mkdir(parents=True)
    run.joinpath("eval.jsonl").write_text("".join(
        json.dumps({"iteration": i, "terrain": "medium", "goal_period": 2.0, "crashes": c,
                    "goal_reward/base": b, "goal_reward/arm": a}) + "\n"
        for i, (b, a, c) in enumerate(points)))


def test_a_curved_relation_is_fitted_by_the_quadratic_form(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # Uniform's crashes are 10 + 100 base² + 20 arm exactly; deimos's runs sit 5 below it at
    # rewards inside uniform's range. Only the forms with the square recover -5 exactly.
    def crashes(b: float, a: float) -> float:
        return 10 + 100 * b * b + 20 * a

    grid = [(b, a) for b in (0.1, 0.3, 0.5, 0.7) for a in (0.2, 0.4, 0.6)]
    for seed in range(3):
        _write(tmp_path, "uniform", seed, [(b, a, crashes(b, a)) for b, a in grid[seed:]])
    for seed, (b, a) in enumerate([(0.2, 0.3), (0.6, 0.5)]):
        _write(tmp_path, "deimos", seed, [(b, a, crashes(b, a) - 5), (b + 0.05, a, crashes(
            b + 0.05, a) - 5)])
    lines = run_bench("equal_tracking_forms", tmp_path, "--reps", "50")
    assert lines[0].endswith("goal groups: arm, base")
    (row,) = [line for line in lines if line.startswith("| medium | 2.0 | deimos |")]
    linear, squares, quadratic = (c.strip() for c in row.strip("|").split("|")[4:])
    assert squares.startswith("-5.0 ± 0.0 [-5.0, -5.0]")
    assert quadratic.startswith("-5.0 ± 0.0 [-5.0, -5.0]")
    assert not linear.startswith("-5.0 ± 0.0")  # the straight line misfits the curve


def test_a_study_without_two_baseline_runs_is_refused(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    with pytest.raises(SystemExit, match="no evaluation records"):
        run_bench("equal_tracking_forms", tmp_path)
    _write(tmp_path, "uniform", 0, [(0.1, 0.2, 5.0), (0.3, 0.2, 8.0), (0.5, 0.6, 9.0)])
    with pytest.raises(SystemExit, match="two 'uniform' runs whose points determine it"):
        run_bench("equal_tracking_forms", tmp_path)
