"""The final evaluation kept cell by cell: a stopped one resumes at its first missing cell and
writes what an uninterrupted one writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import deimos.train.trainer as trainer
from deimos.train import EvalConfig, PPOConfig, TrainConfig, train
from deimos.train.final_eval import FINAL, PARTIAL, kept_cells, kept_count, run_final_evaluation

PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,),
                num_learning_epochs=1, num_mini_batches=1)
CELLS = (("easy", 0.5), ("medium", 0.5), ("hard", 0.5))
EVAL = EvalConfig(env_steps=4 * 30, num_envs=4, cells=CELLS)


def tiny(out: Path, iterations: int, **kw: Any) -> TrainConfig:
    base = {"task": "quad", "sampler": "uniform", "num_envs": 8, "out": str(out),
            "checkpoint_every": 1, "eval_every": 0, "eval_tail": 0, "final_eval_factor": 2,
            "eval": EVAL, "ppo": PPO, "progress": False, "steps": 8 * 8 * iterations}
    return TrainConfig(**{**base, **kw})


IDENTITY = {"iteration": 4, "eval": {"seed": 0, "cells": CELLS}, "threads": 1}


def record(iteration: int, terrain: str, period: float, crashes: float = 3.0) -> dict[str, Any]:
    return {"iteration": iteration, "terrain": terrain, "goal_period": period,
            "crashes": crashes, "env_steps": 240.0}


def write(path: Path, records: list[dict[str, Any]],
          identity: dict[str, Any] | None = IDENTITY) -> None:
    head = [json.dumps({"evaluation": identity}, default=list)] if identity else []
    path.write_text("".join(x + "\n" for x in head + [json.dumps(r) for r in records]))


def test_kept_cells_are_the_leading_records_of_the_same_evaluation(tmp_path: Path) -> None:
    path = tmp_path / PARTIAL
    assert kept_cells(path, IDENTITY, CELLS) == [] and kept_count(path) is None  # no file
    write(path, [record(4, "easy", 0.5), record(4, "medium", 0.5)])
    assert [r["terrain"] for r in kept_cells(path, IDENTITY, CELLS)] == ["easy", "medium"]
    assert kept_count(path) == 2
    # Another evaluation's header (another iteration, thread count, ...) keeps nothing.
    assert kept_cells(path, {**IDENTITY, "iteration": 5}, CELLS) == []
    assert kept_cells(path, {**IDENTITY, "threads": 2}, CELLS) == []
    write(path, [record(4, "easy", 0.5)], identity=None)  # no header
    assert kept_cells(path, IDENTITY, CELLS) == []
    # A record out of order ends what is kept, even if a later one matches.
    write(path, [record(4, "easy", 0.5), record(4, "hard", 0.5), record(4, "medium", 0.5)])
    assert [r["terrain"] for r in kept_cells(path, IDENTITY, CELLS)] == ["easy"]
    write(path, [record(4, "easy", 2.0)])  # another period
    assert kept_cells(path, IDENTITY, CELLS) == []
    write(path, [record(4, t, p) for t, p in CELLS] + [record(4, "easy", 0.5)])
    assert len(kept_cells(path, IDENTITY, CELLS)) == 3  # no more than the evaluation's cells


def test_a_damaged_line_keeps_the_cells_before_it_and_is_named(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / PARTIAL
    write(path, [record(4, "easy", 0.5)])
    path.write_text(path.read_text() + "{cut off\n" + json.dumps(record(4, "hard", 0.5)) + "\n")
    assert [r["terrain"] for r in kept_cells(path, IDENTITY, CELLS)] == ["easy"]
    assert "final_eval.partial.jsonl, line 3, is not JSON" in capsys.readouterr().err


def test_only_missing_cells_are_evaluated_and_reported_by_their_place(tmp_path: Path) -> None:
    write(tmp_path / PARTIAL, [record(4, "easy", 0.5, crashes=7.0)])
    asked: list[list[tuple[str, float]]] = []
    reported: list[tuple[int, int, str]] = []

    def cells(grid: Any, on_cell: Any) -> None:
        asked.append(list(grid))
        for i, (t, p) in enumerate(grid):
            on_cell(i, len(grid), {k: v for k, v in record(0, t, p).items() if k != "iteration"})

    run_final_evaluation(tmp_path, IDENTITY, EVAL, cells,
                         lambda i, n, rec: reported.append((i, n, str(rec["terrain"]))))
    assert asked == [[("medium", 0.5), ("hard", 0.5)]]
    assert reported == [(1, 3, "medium"), (2, 3, "hard")]
    lines = [json.loads(x) for x in (tmp_path / FINAL).read_text().splitlines()]
    assert [(r["iteration"], r["terrain"], r["crashes"]) for r in lines] == [
        (4, "easy", 7.0), (4, "medium", 3.0), (4, "hard", 3.0)]
    assert not (tmp_path / PARTIAL).exists()
    asked.clear()
    write(tmp_path / PARTIAL, [record(4, t, p) for t, p in CELLS])  # every cell kept
    run_final_evaluation(tmp_path, IDENTITY, EVAL, cells)
    assert asked == []


def test_a_final_evaluation_stopped_after_a_cell_resumes_to_the_same_records(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    train(tiny(whole, 2))
    real = trainer.evaluate
    asked: list[int] = []

    def stop_after_first_cell(*args: Any, cells: Any = None, on_cell: Any = None,
                              **kw: Any) -> Any:
        asked.append(len(cells))

        def then_stop(i: int, n: int, rec: Any) -> None:
            on_cell(i, n, rec)
            raise KeyboardInterrupt

        return real(*args, cells=cells, on_cell=then_stop, **kw)

    monkeypatch.setattr(trainer, "evaluate", stop_after_first_cell)
    with pytest.raises(KeyboardInterrupt):
        train(tiny(cut, 2))
    assert not (cut / FINAL).exists()
    assert kept_count(cut / PARTIAL) == 1

    def counted(*args: Any, cells: Any = None, **kw: Any) -> Any:
        asked.append(len(cells))
        return real(*args, cells=cells, **kw)

    monkeypatch.setattr(trainer, "evaluate", counted)
    train(tiny(cut, 2, resume=True))
    assert asked == [3, 2]  # the resume evaluated the two missing cells only
    assert (cut / FINAL).read_text() == (whole / FINAL).read_text()
    assert not (cut / PARTIAL).exists()
    # A partial file left beside a written final_eval.jsonl (a stop between the two) goes.
    write(cut / PARTIAL, [record(1, "easy", 0.5)])
    train(tiny(cut, 2, resume=True))
    assert asked == [3, 2] and not (cut / PARTIAL).exists()
    assert (cut / FINAL).read_text() == (whole / FINAL).read_text()


def test_a_resume_that_trains_on_drops_the_earlier_final_evaluation(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The identity a 2-iteration run's final evaluation heads its partial file with.
    identities: list[dict[str, Any]] = []
    real = trainer.run_final_evaluation

    def seen(out: Path, identity: dict[str, Any], *args: Any) -> None:
        identities.append(identity)
        real(out, identity, *args)

    monkeypatch.setattr(trainer, "run_final_evaluation", seen)
    train(tiny(tmp_path / "reference", 2))
    out = tmp_path / "run"
    train(tiny(out, 1))
    assert {json.loads(x)["iteration"] for x in (out / FINAL).read_text().splitlines()} == {0}
    # A cell under the extended run's own header, but of a policy this resume trains further:
    # it would be kept were it not dropped.
    write(out / PARTIAL, [record(1, "easy", 0.5, crashes=-1.0)], identity=identities[0])
    assert len(kept_cells(out / PARTIAL, identities[0], CELLS)) == 1
    capsys.readouterr()
    train(tiny(out, 2, resume=True))  # a larger budget: the run is extended by an iteration
    err = capsys.readouterr().err
    assert f"{out / FINAL} evaluated an earlier last iteration" in err
    assert f"{out / PARTIAL} evaluated an earlier last iteration" in err
    lines = [json.loads(x) for x in (out / FINAL).read_text().splitlines()]
    assert [(r["iteration"], r["terrain"]) for r in lines] == [
        (1, "easy"), (1, "medium"), (1, "hard")]
    assert all(r["crashes"] >= 0 for r in lines)
