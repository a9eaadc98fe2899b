"""deimos.study.grid.machine_time: a study's running time from its runs' own clocks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from deimos.study.grid.machine_time import (
    long_final_evaluations,
    machine_time,
    stretches,
    union_seconds,
)
from deimos.study.report.phrases import long_final_note


def test_stretches_and_union_by_hand() -> None:
    assert stretches([0, 5, 30, 31, 100], 10) == [(0, 5), (30, 31), (100, 100)]
    assert union_seconds([(0, 10), (5, 20), (30, 40), (32, 35)]) == 30
    with pytest.raises(ValueError, match="goes back from 5 to 3"):
        stretches([0, 5, 3], 10)
    with pytest.raises(ValueError, match="not finite: inf"):
        stretches([0, float("inf")], 10)


def _finished_run(run: Path, times: range | list[float], finished: float) -> None:
    run.mkdir(parents=True)
    (run / "progress.csv").write_text(
        "iteration,time\n" + "".join(f"{i},{t}\n" for i, t in enumerate(times)))
    (run / "done.json").write_text(json.dumps({"finished": finished}))


def test_a_final_evaluation_long_enough_to_hold_a_stop_is_named(tmp_path: Path) -> None:
    # Final evaluations of 4, 5, 6 and 25 min: median 5.5, bound max(3 x 5.5, 5.5 + 7.5) = 16.5.
    for k, final in enumerate((4, 5, 6, 25)):
        _finished_run(tmp_path / f"m/seed{k}", [0.0, 60.0], 60.0 + 60 * final)
    found = machine_time(tmp_path)
    long, median = long_final_evaluations(found)
    assert (long, median) == ({"m/seed3": pytest.approx(25.0)}, pytest.approx(5.5))
    assert long_final_evaluations(found, factor=5) == ({}, pytest.approx(5.5))
    assert long_final_note(found) == (
        " The final evaluation of `m/seed3` (25.0 min) took over 3 times the runs' median of"
        " 5.5 min: it may hold a stop, which no clock shows and which counts.")
    _finished_run(tmp_path / "m/seed4", [0.0, 60.0], 60.0 + 60 * 30)  # median 6: bound 18
    assert long_final_note(machine_time(tmp_path)) == (
        " The final evaluations of `m/seed3` (25.0 min) and `m/seed4` (30.0 min) took over 3"
        " times the runs' median of 6.0 min: each may hold a stop, which no clock shows and"
        " which counts.")


def test_short_final_evaluations_are_not_named(tmp_path: Path) -> None:
    # Medians near 0 (no final evaluation, tiny runs): 0, 0, 0.5 and 7 min; the bound is
    # max(3 x 0.25, 0.25 + 7.5) = 7.75, so none is named, though 7 is 28 times the median.
    for k, final in enumerate((0, 0, 0.5, 7)):
        _finished_run(tmp_path / f"m/seed{k}", [0.0, 60.0], 60.0 + 60 * final)
    assert long_final_evaluations(machine_time(tmp_path)) == ({}, pytest.approx(0.25))
    assert long_final_note(machine_time(tmp_path)) == ""


def test_machine_time_of_a_pair_and_a_run_alone(tmp_path: Path) -> None:
    # a/seed0 ticks 0..3000 every 300 s, finishes at 3600; b/seed0 ticks 1800..3000 too, finishes at
    # 4800: 1.0 + 0.833 run-hours; the machine ran 0-4800, 1.333 h.
    for name, times, finished in (("a/seed0", range(0, 3001, 300), 3600),
                                  ("b/seed0", range(1800, 3001, 300), 4800)):
        _finished_run(tmp_path / name, times, finished)
    found = machine_time(tmp_path)
    assert found.spans == {"a/seed0": [(0, 3600)], "b/seed0": [(1800, 4800)]}
    assert found.final_minutes == {"a/seed0": 10.0, "b/seed0": 30.0}
    assert long_final_evaluations(found) == ({}, None)  # two runs: no median to judge by
    assert found.run_hours == pytest.approx(1 + 5 / 6)
    assert found.machine_hours == pytest.approx(4 / 3)
    with pytest.raises(ValueError, match="must be > 0"):
        machine_time(tmp_path, 0)
    (tmp_path / "b/seed0/progress.csv").unlink()
    with pytest.raises(ValueError, match=r"b/seed0/progress\.csv: cannot be read"):
        machine_time(tmp_path)
