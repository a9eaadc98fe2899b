"""bench/fear_thresholds.py rescores a run's fear at other thresholds."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest
import torch

from deimos import GoalSpace, make_sampler

THRESHOLDS = (0.0, 0.2, 0.5, 0.8, 1.0)


@pytest.mark.parametrize("sampler", ["deimos", "deimos-min-threshold"])
def test_pass_falls_and_fallback_rises_with_the_threshold(
        sampler: str, tmp_path: Path, load_bench: Callable[[str], ModuleType],
        tiny_fear_run: Callable[..., Path]) -> None:
    out = tiny_fear_run(tmp_path / "run", sampler)
    table = load_bench("fear_thresholds").rescore(out, THRESHOLDS)
    assert table, "the tiny run's later checkpoints have a warm fear network"
    for it, rescored in table.items():
        row = rescored.fractions
        assert 0.0 <= rescored.state_share <= 1.0 + 1e-6
        passes = [row[t][0] for t in THRESHOLDS]
        fallbacks = [row[t][1] for t in THRESHOLDS]
        assert row[0.0][2] == 0.0   # all pass: no decision point is mixed
        assert passes == sorted(passes, reverse=True), it
        assert fallbacks == sorted(fallbacks), it
        assert row[0.0][:2] == (1.0, 0.0)      # every fear is >= 0: all pass, none falls back
        for p, f, m in row.values():
            assert 0.0 <= p <= 1.0 and 0.0 <= f <= 1.0
            # Fallback, mixed and all-pass points partition the decision points; a point falls
            # back only when none of its candidates pass, so fallbacks never exceed failures.
            assert f + m <= 1.0 + 1e-9 and f <= 1.0 - p + 1e-9
    if sampler == "deimos-min-threshold":   # fear minus the row's minimum is 0 somewhere
        assert all(r.fractions[1.0] == (0.0, 1.0, 0.0) for r in table.values())


SCORES = torch.tensor([[0.1, 0.4, 0.6, 0.9], [0.2, 0.2, 0.3, 0.3]])


@pytest.mark.parametrize(("sampler", "want"), [
    # fear >= τ: τ = 0.25 passes 0.4, 0.6, 0.9 and 0.3, 0.3; τ = 0.55 passes 0.6, 0.9 only.
    ("deimos", {0.25: (5 / 8, 0.0, 1.0), 0.55: (2 / 8, 1 / 2, 1 / 2)}),
    # fear - row minimum: [0, 0.3, 0.5, 0.8] and [0, 0, 0.1, 0.1].
    ("deimos-min-threshold", {0.25: (3 / 8, 1 / 2, 1 / 2), 0.55: (1 / 8, 1 / 2, 1 / 2)}),
])
def test_fractions_of_a_hand_made_score_table(
        sampler: str, want: dict, load_bench: Callable[[str], ModuleType]) -> None:
    s = make_sampler(sampler, GoalSpace.symmetric(3), 4, seed=0)
    got = load_bench("fear_thresholds").fractions(s, SCORES, (0.25, 0.55))
    assert got == {t: pytest.approx(v) for t, v in want.items()}


def test_state_share_of_hand_made_fears(load_bench: Callable[[str], ModuleType]) -> None:
    bench = load_bench("fear_thresholds")
    # Rows differ, candidates do not: all variance is between decision points.
    assert bench.state_share(torch.tensor([[0.1, 0.1], [0.5, 0.5]])) == pytest.approx(1.0)
    # Equal row means: none is.
    assert bench.state_share(torch.tensor([[0.1, 0.5], [0.5, 0.1]])) == pytest.approx(0.0)
    # [[0, 0.2], [0.6, 0.6]]: row means 0.1, 0.6 (variance 0.0625); all values: mean 0.35,
    # variance (0.1225 + 0.0225 + 0.0625 + 0.0625) / 4 = 0.0675.
    assert bench.state_share(torch.tensor([[0.0, 0.2], [0.6, 0.6]])) == pytest.approx(
        0.0625 / 0.0675, rel=1e-5)


def test_a_run_of_another_sampler_is_refused(
        tmp_path: Path, load_bench: Callable[[str], ModuleType]) -> None:
    (tmp_path / "config.json").write_text(json.dumps({"sampler": "uniform", "task": "quad"}))
    with pytest.raises(SystemExit, match="ran 'uniform'"):
        load_bench("fear_thresholds").rescore(tmp_path, THRESHOLDS)
