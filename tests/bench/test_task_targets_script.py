"""bench/task_targets.py reads the task issue's targets from a run's files."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest


def _run(root: Path, sampler: str, tracking: list[float], levels: list[float],
         medium: dict[int, float], extra: dict[str, list[float]] | None = None,
         task: str = "quad-arm", base: dict[str, float] | None = None) -> Path:
    """A finished 10-iteration run: 100 envs x 24 steps, sparse evaluations every 3, 2 tail ones
    every 2 (iterations 9 and 7), medium / easy / flat at T = 2 s with 0.6 base (or ``base``'s
    per terrain), 0.7 arm (none on the quad)."""
    run = root / sampler / "seed0"
    run.mkdir(parents=True)
    config = {"task": task, "sampler": sampler, "seed": 0, "task_version": "v2", "steps": 24_000,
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
                "goal_reward/base": (base or {}).get(t, 0.6),
                **({} if task == "quad" else {"goal_reward/arm": 0.7})}
               for it, crashes in medium.items() for t in ("medium", "easy", "flat")]
    (run / "eval.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return run


def test_a_good_run_meets_every_target_and_a_bad_one_none(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # Walks at iteration 2 (0.37 > 0.36); the last 10 % is iteration 9 (level 4.0). The tail
    # schedule is 9 and 7: 20 crashes each, <= 27. The study's tail-trend check reads the
    # evaluations at iterations >= 0.6 x 9 (7, 8, 9); the rolled means (window 5) there are
    # 52 / 3, 72 / 4 and 92 / 5 (17.33, 18.0, 18.4), mean 17.91, largest deviation
    # 0.58 / 17.91 = 3 %; the raw crashes 20, 20, 20 have slope 0: converged.
    good = _run(tmp_path / "a", "uniform", [0.3, 0.3, 0.37] + [0.5] * 7, [4.0] * 10,
                {2: 10.0, 5: 22.0, 7: 20.0, 8: 20.0, 9: 20.0})
    out = run_bench("task_targets", good)
    assert out[1:4] == [
        "  walks early: iteration 2: met",
        "  trains on the band: mean level 4.00 over the last 1 iterations: met",
        "  competent on medium: 2 tail evaluations: 20.0 crashes, base 0.600, arm 0.700 "
        "(T = 2 s crashes: flat 1.0, easy 1.0): met"]
    assert out[4].startswith("  converged: 3 evaluations from iteration 7: rolled mean 17.9, "
                             "largest deviation 3 %, Theil-Sen slope +0.0 per 100 iterations")
    assert out[4].endswith(": met")
    assert out[-1].startswith("every run: walks early met (1 of 1)")
    # Never walks, level 3.9, 28 crashes at the tail: none of the first three is met.
    bad = _run(tmp_path / "b", "uniform", [0.3] * 10, [3.9] * 10,
               {2: 0.0, 5: 0.0, 7: 28.0, 8: 20.0, 9: 28.0})
    out = run_bench("task_targets", bad)
    assert [line.rsplit(": ", 1)[1] for line in out[1:5]] == ["not met"] * 4
    assert out[1] == "  walks early: never passes 0.36: not met"
    # Crashes 0, 0, 10, 20, 30: the rolled means at 7, 8, 9 are 3.33, 7.5 and 12 (mean 7.61,
    # 4.39 / 7.61 = 58 % off) and the slope is 10 per iteration: not converged, rising.
    rising = _run(tmp_path / "c", "uniform", [0.5] * 10, [5.0] * 10,
                  {2: 0.0, 5: 0.0, 7: 10.0, 8: 20.0, 9: 30.0})
    line = run_bench("task_targets", rising)[4]
    assert "rolled mean 7.6, largest deviation 58 %, Theil-Sen slope +1000.0" in line
    assert line.endswith(", rising: not met")


def test_a_quad_run_is_judged_on_flat_and_easy_base_tracking(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # Tail evaluations at 9 and 7; flat 0.85 and easy 0.8 pass 0.8, medium is only printed.
    good = _run(tmp_path / "a", "uniform", [0.5] * 10, [4.0] * 10, {7: 30.0, 9: 30.0},
                task="quad", base={"flat": 0.85, "easy": 0.8, "medium": 0.5})
    out = run_bench("task_targets", good)
    assert "(quad, uniform, seed 0, task v2)" in out[0]
    assert out[3] == ("  quad on flat and easy: 2 tail evaluations: T = 2 s base flat 0.850, "
                      "easy 0.800 (medium: 30.0 crashes, base 0.500): met")
    low = _run(tmp_path / "b", "uniform", [0.5] * 10, [4.0] * 10, {7: 0.0, 9: 0.0},
               task="quad", base={"flat": 0.9, "easy": 0.79})
    assert run_bench("task_targets", low)[3].endswith("easy 0.790 (medium: 0.0 crashes, "
                                                      "base 0.600): not met")


def test_a_cl_run_is_judged_on_walking_and_its_ranges(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    run = _run(tmp_path, "cl", [0.6] * 10, [2.0] * 10, {9: 5.0},
               extra={"sampler/range/base": [1.0] * 10, "sampler/range/arm": [0.9] * 9 + [1.0]})
    out = run_bench("task_targets", run)
    assert out[1] == ("  cl walks and widens: base tracking 0.600, ranges base 1.00 / arm 1.00; "
                      "the whole box at medium T = 2 s, 1 tail evaluations: base 0.600: met")
    assert out[-1] == "every run: cl walks and widens met (1 of 1)"


def test_a_run_without_rows_is_refused_by_name(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    run = _run(tmp_path, "uniform", [0.3] * 10, [1.0] * 10, {9: 1.0})
    (run / "progress.csv").write_text("iteration,train/base_tracking\n")
    with pytest.raises(SystemExit, match=r"progress\.csv has no rows"):
        run_bench("task_targets", run)


def test_an_unfinished_run_is_read_as_far_as_it_goes(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # Only the sparse evaluations at 2 and 5 exist: the latest (5) stands in for the tail.
    run = _run(tmp_path, "uniform", [0.3] * 10, [1.0] * 10, {2: 4.0, 5: 30.0})
    rows = (run / "progress.csv").read_text().splitlines()
    (run / "progress.csv").write_text("\n".join(rows[:7]) + "\n")  # iterations 0-5
    out = run_bench("task_targets", run)
    assert out[0].endswith("6 of 10 iterations (unfinished: read as far as it goes)")
    assert out[3].startswith("  competent on medium: 1 evaluation at iteration 5 (no tail yet): "
                             "30.0 crashes")
    assert out[1] == "  walks early: has not passed 0.36 by iteration 5: not met"
