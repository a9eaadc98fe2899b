"""bench/task_targets.py reads the task issue's targets from a run's files."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest


def _run(root: Path, sampler: str, tracking: list[float], levels: list[float],
         medium: dict[int, float], extra: dict[str, list[float]] | None = None) -> Path:
    """A finished 10-iteration run: 100 envs x 24 steps, sparse evaluations every 3, 2 tail ones
    every 2 (iterations 9 and 7), medium / easy / flat at T = 2 s with 0.6 base, 0.7 arm."""
    run = root / sampler / "seed0"
    run.mkdir(parents=True)
    config = {"sampler": sampler, "seed": 0, "task_version": "v2", "steps": 24_000,
              "num_envs": 100, "ppo": {"num_steps_per_env": 24}, "eval_every": 3,
              "eval_tail": 2, "eval_tail_every": 2}
    (run / "config.json").write_text(json.dumps(config))
    extra = extra or {}
    names = ["iteration", "train/base_tracking", "train/terrain_level", *extra]
    lines = [",".join(names)] + [
        ",".join(map(str, [it, tracking[it], levels[it], *(v[it] for v in extra.values())]))
        for it in range(10)]
    (run / "progress.csv").write_text("\n".join(lines) + "\n")
    records = [{"iteration": it, "terrain": t, "goal_period": 2.0,
                "crashes": crashes if t == "medium" else 1.0,
                "goal_reward/base": 0.6, "goal_reward/arm": 0.7}
               for it, crashes in medium.items() for t in ("medium", "easy", "flat")]
    (run / "eval.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return run


def test_a_good_run_meets_every_target_and_a_bad_one_none(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # Walks at iteration 2 (0.37 > 0.36); the last 10 % is iteration 9 (level 4.0). The tail
    # schedule is 9 and 7: (20 + 26) / 2 = 23 <= 27 crashes. The sparse iterations are 2, 5, 8
    # ((it + 1) % 3 == 0) and only 8 is in the last 40 % (>= 6): one point, so not converged.
    good = _run(tmp_path / "a", "uniform", [0.3, 0.3, 0.37] + [0.5] * 7, [4.0] * 10,
                {2: 10.0, 5: 22.0, 7: 20.0, 8: 24.0, 9: 26.0})
    out = run_bench("task_targets", good)
    assert out[1:4] == [
        "  walks early: iteration 2: met",
        "  trains on the band: mean level 4.00 over the last 1 iterations: met",
        "  competent on medium: 2 tail evaluations: 23.0 crashes, base 0.600, arm 0.700 "
        "(T = 2 s crashes: flat 1.0, easy 1.0): met"]
    assert out[4] == ("  converged: 1 sparse evaluation(s) in the window, 3 needed: not met")
    bad = _run(tmp_path / "b", "uniform", [0.3] * 10, [3.9] * 10, {7: 28.0, 9: 28.0})
    out = run_bench("task_targets", bad)
    assert [line.rsplit(": ", 1)[1] for line in out[1:4]] == ["not met"] * 3
    assert out[1] == "  walks early: never passes 0.36: not met"


def test_convergence_needs_a_band_and_no_rise(load_bench: Callable[[str], ModuleType]) -> None:
    converged = load_bench("task_targets").converged
    # Mean 30, deviations within 6 (20 %), the line rises 0 across the window.
    assert converged([(10, 30.0), (20, 24.0), (30, 36.0), (40, 30.0)])[0] is True
    # Mean 30 but 37 is 7 above it: out of the band.
    assert converged([(10, 30.0), (20, 23.0), (30, 37.0), (40, 30.0)])[0] is False
    # Within the band (26, 30, 34 around 30) but rising: 0.4 per iteration x 20 = +8 > 6.
    ok, text = converged([(0, 26.0), (10, 30.0), (20, 34.0)])
    assert ok is False and "rises +8.0" in text
    assert converged([(0, 30.0), (10, 30.0)])[0] is False


def test_a_cl_run_is_judged_on_walking_and_its_ranges(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    run = _run(tmp_path, "cl", [0.6] * 10, [2.0] * 10, {9: 5.0},
               extra={"sampler/range/base": [1.0] * 10, "sampler/range/arm": [0.9] * 9 + [1.0]})
    out = run_bench("task_targets", run)
    assert out[1] == "  cl walks and widens: base tracking 0.600, ranges base 1.00 / arm 1.00: met"
    assert out[-1] == "every run: cl walks and widens met (1 of 1)"


def test_a_run_without_rows_is_refused_by_name(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    run = _run(tmp_path, "uniform", [0.3] * 10, [1.0] * 10, {9: 1.0})
    (run / "progress.csv").write_text("iteration,train/base_tracking\n")
    with pytest.raises(SystemExit, match=r"progress\.csv has no rows"):
        run_bench("task_targets", run)
