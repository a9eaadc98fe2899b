"""deimos.study.grid.rescore: a run's fear networks rescored at other thresholds."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from deimos import GoalSpace, make_sampler
from deimos.study.grid.collect import collect_results
from deimos.study.grid.rescore import (
    CSV_NAME,
    fractions,
    read_threshold_csv,
    rescore,
    state_share,
    write_threshold_csv,
)

THRESHOLDS = (0.0, 0.2, 0.5, 0.8, 1.0)
SCORES = torch.tensor([[0.1, 0.4, 0.6, 0.9], [0.2, 0.2, 0.3, 0.3]])


@pytest.mark.parametrize(("sampler", "want"), [
    # fear >= τ: τ = 0.25 passes 0.4, 0.6, 0.9 and 0.3, 0.3; τ = 0.55 passes 0.6, 0.9 only.
    ("deimos", {0.25: (5 / 8, 0.0, 1.0), 0.55: (2 / 8, 1 / 2, 1 / 2)}),
    # fear - row minimum: [0, 0.3, 0.5, 0.8] and [0, 0, 0.1, 0.1].
    ("deimos-min-threshold", {0.25: (3 / 8, 1 / 2, 1 / 2), 0.55: (1 / 8, 1 / 2, 1 / 2)}),
    # fear rescaled per row: [0, 0.375, 0.625, 1] and [0, 0, 1, 1].
    ("deimos-minmax-threshold", {0.25: (5 / 8, 0.0, 1.0), 0.55: (4 / 8, 0.0, 1.0)}),
])
def test_fractions_of_a_hand_made_score_table(sampler: str, want: dict) -> None:
    s = make_sampler(sampler, GoalSpace.symmetric(3), 4, seed=0)
    got = fractions(s, SCORES, (0.25, 0.55))
    assert got == {t: pytest.approx(v) for t, v in want.items()}


def test_state_share_of_hand_made_fears() -> None:
    # Rows differ, candidates do not: all variance is between decision points.
    assert state_share(torch.tensor([[0.1, 0.1], [0.5, 0.5]])) == pytest.approx(1.0)
    # Equal row means: none is.
    assert state_share(torch.tensor([[0.1, 0.5], [0.5, 0.1]])) == pytest.approx(0.0)
    # [[0, 0.2], [0.6, 0.6]]: row means 0.1, 0.6 (variance 0.0625); all values: mean 0.35,
    # variance (0.1225 + 0.0225 + 0.0625 + 0.0625) / 4 = 0.0675.
    assert state_share(torch.tensor([[0.0, 0.2], [0.6, 0.6]])) == pytest.approx(
        0.0625 / 0.0675, rel=1e-5)
    assert state_share(torch.full((3, 4), 0.5)) == 0.0


@pytest.mark.parametrize("sampler", ["deimos", "deimos-min-threshold"])
def test_rescored_runs_obey_the_rules_invariants(
        sampler: str, tmp_path: Path, tiny_fear_run: Callable[..., Path]) -> None:
    out = tiny_fear_run(tmp_path / "run", sampler)
    table = rescore(out, THRESHOLDS)
    assert table, "the tiny run's later checkpoints have a warm fear network"
    for it, rescored in table.items():
        row = rescored.fractions
        assert 0.0 <= rescored.state_share <= 1.0 + 1e-6
        passes = [row[t][0] for t in THRESHOLDS]
        fallbacks = [row[t][1] for t in THRESHOLDS]
        assert passes == sorted(passes, reverse=True), it
        assert fallbacks == sorted(fallbacks), it
        assert row[0.0] == (1.0, 0.0, 0.0)     # every fear is >= 0: all pass
        for p, f, m in row.values():
            # Fallback, mixed and all-pass points partition the decision points; a point falls
            # back only when none of its candidates pass, so fallbacks never exceed failures.
            assert f + m <= 1.0 + 1e-9 and f <= 1.0 - p + 1e-9
    if sampler == "deimos-min-threshold":   # fear minus the row's minimum is 0 somewhere
        assert all(r.fractions[1.0] == (0.0, 1.0, 0.0) for r in table.values())
    assert rescore(out, THRESHOLDS, limit=1).keys() == {min(table)}


def test_checkpoints_in_a_warm_up_are_not_rescored(
        tmp_path: Path, tiny_fear_run: Callable[..., Path]) -> None:
    # The tiny run checkpoints iterations 0, 2, 4, 6, 7, after 1, 3, 5, 7, 8 updates; its
    # network is warm from iteration 4. With 6 warm-up updates, goals stay uniform through
    # iteration 4 (5 updates), so only 6 and 7 describe the run's choices.
    assert rescore(tiny_fear_run(tmp_path / "plain")).keys() == {4, 6, 7}
    assert rescore(tiny_fear_run(tmp_path / "warm-up", warmup_updates=6)).keys() == {6, 7}


def test_a_run_without_a_threshold_rule_is_refused(tmp_path: Path) -> None:
    (tmp_path / "config.json").write_text(json.dumps({"sampler": "uniform", "task": "quad"}))
    with pytest.raises(ValueError, match="ran 'uniform'"):
        rescore(tmp_path)


def test_csv_round_trip_and_a_bad_file_is_named(tmp_path: Path) -> None:
    from deimos.study.grid.rescore import Rescored
    table = {12: Rescored({0.2: (0.5, 0.25, 0.5), 0.5: (0.125, 0.75, 0.25)}, 0.875),
             24: Rescored({0.2: (1.0, 0.0, 0.0), 0.5: (0.0, 1.0, 0.0)}, 0.5)}
    path = write_threshold_csv(table, tmp_path / CSV_NAME)
    assert read_threshold_csv(path) == table
    path.write_text("iteration,threshold\n1,0.5\n")
    with pytest.raises(ValueError, match=CSV_NAME):
        read_threshold_csv(path)
    write_threshold_csv(table, path)
    path.write_text(path.read_text().replace("0.875", "high"))
    with pytest.raises(ValueError, match=f"{CSV_NAME}, line"):
        read_threshold_csv(path)


def test_collect_keeps_a_fear_runs_table(tmp_path: Path,
                                         tiny_fear_run: Callable[..., Path]) -> None:
    study = tmp_path / "study"
    run = tiny_fear_run(study / "deimos" / "seed0")
    (run / "done.json").write_text("{}")
    messages: list[str] = []
    collect_results(study, tmp_path / "results", report=messages.append)
    kept = read_threshold_csv(tmp_path / "results" / "deimos" / "seed0" / CSV_NAME)
    assert kept == rescore(run)
    assert CSV_NAME in messages[0]
