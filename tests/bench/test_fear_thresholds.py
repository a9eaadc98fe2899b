"""bench/fear_thresholds.py rescores a run's fear at other thresholds."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

THRESHOLDS = (0.0, 0.2, 0.5, 0.8, 1.0)


@pytest.mark.parametrize("sampler", ["deimos", "deimos-min-threshold"])
def test_pass_falls_and_fallback_rises_with_the_threshold(
        sampler: str, tmp_path: Path, load_bench: Callable[[str], ModuleType],
        tiny_fear_run: Callable[..., Path]) -> None:
    out = tiny_fear_run(tmp_path / "run", sampler)
    table = load_bench("fear_thresholds").rescore(out, THRESHOLDS)
    assert table, "the tiny run's later checkpoints have a warm fear network"
    for it, row in table.items():
        passes = [row[t][0] for t in THRESHOLDS]
        fallbacks = [row[t][1] for t in THRESHOLDS]
        assert passes == sorted(passes, reverse=True), it
        assert fallbacks == sorted(fallbacks), it
        assert row[0.0] == (1.0, 0.0)          # every fear is >= 0: all pass, none falls back
        assert all(0.0 <= p <= 1.0 and 0.0 <= f <= 1.0 for p, f in row.values())
        # A decision point falls back only when none of its candidates pass, so the fallback
        # share can never exceed the share of candidates that fail.
        assert all(f <= 1.0 - p + 1e-9 for p, f in row.values())
    if sampler == "deimos-min-threshold":   # fear minus the row's minimum is 0 somewhere
        assert all(row[1.0] == (0.0, 1.0) for row in table.values())


def test_a_run_of_another_sampler_is_refused(
        tmp_path: Path, load_bench: Callable[[str], ModuleType]) -> None:
    (tmp_path / "config.json").write_text(json.dumps({"sampler": "uniform", "task": "quad"}))
    with pytest.raises(SystemExit, match="ran 'uniform'"):
        load_bench("fear_thresholds").rescore(tmp_path, THRESHOLDS)
