"""bench/study_machine_time.py adds up a study's running time from its runs' own clocks."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest


def _run_dir(study: Path, name: str, times: list[float], finished: float | None) -> None:
    run = study / name
    run.mkdir(parents=True)
    (run / "progress.csv").write_text(
        "iteration,time,entropy\n" + "".join(f"{it},{t},1.0\n" for it, t in enumerate(times)))
    if finished is not None:
        (run / "done.json").write_text(json.dumps({"finished": finished, "iterations": 9}))


def test_a_pair_counts_once_and_a_stop_is_left_out(
        tmp_path: Path, run_bench: Callable[..., list[str]]) -> None:
    # uniform/seed0 ticks every 300 s from 0 to 6900 and finishes at 7200: 2 h in one stretch.
    # deimos/seed0 runs 3600-5400 beside it, stops for 3600 s (over 7.5 min), runs 9000-10200
    # and finishes at 10800: its final evaluation's 600 s count although over 7.5 min, so
    # 1800 + 1800 s (60 min) in two stretches. Together 3.0 run-hours; the machine ran 0-7200
    # and 9000-10800, 2.5 h. An unfinished run does not count.
    _run_dir(tmp_path, "uniform/seed0", [300.0 * k for k in range(24)], 7200.0)
    _run_dir(tmp_path, "deimos/seed0", [3600.0 + 300 * k for k in range(7)]
             + [9000.0 + 300 * k for k in range(5)], 10800.0)
    _run_dir(tmp_path, "deimos/seed1", [0.0, 50_000.0], None)
    assert run_bench("study_machine_time", tmp_path) == [
        "deimos/seed0: 60 min in 2 stretches", "uniform/seed0: 120 min",
        "2 finished run(s): 3.0 run-hours, 2.5 h of machine time (gaps over 7.5 min left out)"]
    # With stops counted from an hour on, deimos's 3600 s gap is running time: 3600-10800.
    assert run_bench("study_machine_time", tmp_path, "--max-gap", "60")[-1] == (
        "2 finished run(s): 4.0 run-hours, 3.0 h of machine time (gaps over 60 min left out)")


@pytest.mark.parametrize(("times", "done", "message"), [
    ([0.0, 1.0], {"iterations": 2}, "done.json: no 'finished' time"),
    ([0.0, 5.0, 3.0], {"finished": 9.0}, "progress.csv: the clock goes back"),
    ([0.0, float("nan")], {"finished": 9.0}, "progress.csv: a time is not finite"),
    ([0.0, 5.0], {"finished": 4.0}, "done.json: finished 4.0 is not after the last row"),
    ([], {"finished": 9.0}, "progress.csv has no rows"),
])
def test_a_damaged_run_stops_the_script_with_its_name(
        tmp_path: Path, run_bench: Callable[..., list[str]], times: list[float], done: dict,
        message: str) -> None:
    _run_dir(tmp_path, "uniform/seed3", times, None)
    (tmp_path / "uniform/seed3/done.json").write_text(json.dumps(done))
    with pytest.raises(SystemExit) as stop:
        run_bench("study_machine_time", tmp_path)
    assert message in str(stop.value) and "uniform/seed3" in str(stop.value)


def test_a_study_without_finished_runs_or_a_bad_gap_is_refused(
        tmp_path: Path, run_bench: Callable[..., list[str]],
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match="holds no finished run"):
        run_bench("study_machine_time", tmp_path)
    with pytest.raises(SystemExit):
        run_bench("study_machine_time", tmp_path, "--max-gap", "0")
    assert "must be > 0" in capsys.readouterr().err
