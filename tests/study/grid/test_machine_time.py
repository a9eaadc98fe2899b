"""deimos.study.grid.machine_time: a study's running time from its runs' own clocks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from deimos.study.grid.machine_time import machine_time, stretches, union_seconds


def test_stretches_and_union_by_hand() -> None:
    assert stretches([0, 5, 30, 31, 100], 10) == [(0, 5), (30, 31), (100, 100)]
    assert union_seconds([(0, 10), (5, 20), (30, 40), (32, 35)]) == 30
    with pytest.raises(ValueError, match="goes back from 5 to 3"):
        stretches([0, 5, 3], 10)
    with pytest.raises(ValueError, match="not finite: inf"):
        stretches([0, float("inf")], 10)


def test_machine_time_of_a_pair_and_a_run_alone(tmp_path: Path) -> None:
    # a/seed0 ticks 0..3000 every 300 s, finishes at 3600; b/seed0 ticks 1800..3000 too, finishes at
    # 4800: 1.0 + 0.833 run-hours; the machine ran 0-4800, 1.333 h.
    for name, times, finished in (("a/seed0", range(0, 3001, 300), 3600),
                                  ("b/seed0", range(1800, 3001, 300), 4800)):
        run = tmp_path / name
        run.mkdir(parents=True)
        (run / "progress.csv").write_text(
            "iteration,time\n" + "".join(f"{i},{t}\n" for i, t in enumerate(times)))
        (run / "done.json").write_text(json.dumps({"finished": finished}))
    found = machine_time(tmp_path)
    assert found.spans == {"a/seed0": [(0, 3600)], "b/seed0": [(1800, 4800)]}
    assert found.run_hours == pytest.approx(1 + 5 / 6)
    assert found.machine_hours == pytest.approx(4 / 3)
    with pytest.raises(ValueError, match="must be > 0"):
        machine_time(tmp_path, 0)
    (tmp_path / "b/seed0/progress.csv").unlink()
    with pytest.raises(ValueError, match=r"b/seed0/progress\.csv: cannot be read"):
        machine_time(tmp_path)
