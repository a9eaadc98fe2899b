"""The final evaluation kept cell by cell: a stopped one resumes at its first missing cell and
writes what an uninterrupted one writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import deimos.train.trainer as trainer
from deimos.train import EvalConfig, PPOConfig, TrainConfig, train
from deimos.train.final_eval import FINAL, PARTIAL, kept_cells, run_final_evaluation

PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,),
                num_learning_epochs=1, num_mini_batches=1)
CELLS = (("easy", 0.5), ("medium", 0.5), ("hard", 0.5))
EVAL = EvalConfig(env_steps=4 * 30, num_envs=4, cells=CELLS)


def tiny(out: Path, iterations: int, **kw: Any) -> TrainConfig:
    base = {"task": "quad", "sampler": "uniform", "num_envs": 8, "out": str(out),
            "checkpoint_every": 1, "eval_every": 0, "eval_tail": 0, "final_eval_factor": 2,
            "eval": EVAL, "ppo": PPO, "progress": False, "steps": 8 * 8 * iterations}
    return TrainConfig(**{**base, **kw})


def record(iteration: int, terrain: str, period: float, crashes: float = 3.0) -> dict[str, Any]:
    return {"iteration": iteration, "terrain": terrain, "goal_period": period,
            "crashes": crashes, "env_steps": 120.0}


def write(path: Path, records: list[dict[str, Any]]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def test_kept_cells_are_the_leading_records_of_the_same_evaluation(tmp_path: Path) -> None:
    path = tmp_path / PARTIAL
    assert kept_cells(path, 4, EVAL) == []  # no file
    write(path, [record(4, "easy", 0.5), record(4, "medium", 0.5)])
    assert [r["terrain"] for r in kept_cells(path, 4, EVAL)] == ["easy", "medium"]
    assert kept_cells(path, 5, EVAL) == []  # another iteration's
    # A record out of order ends what is kept, even if a later one matches.
    write(path, [record(4, "easy", 0.5), record(4, "hard", 0.5), record(4, "medium", 0.5)])
    assert [r["terrain"] for r in kept_cells(path, 4, EVAL)] == ["easy"]
    write(path, [record(4, "easy", 2.0)])  # another period
    assert kept_cells(path, 4, EVAL) == []
    write(path, [{**record(4, "easy", 0.5), "env_steps": 240.0}])  # another budget
    assert kept_cells(path, 4, EVAL) == []
    write(path, [record(4, t, p) for t, p in CELLS] + [record(4, "easy", 0.5)])
    assert len(kept_cells(path, 4, EVAL)) == 3  # no more than the evaluation's cells


def test_a_partial_file_that_is_not_json_is_named(tmp_path: Path) -> None:
    path = tmp_path / PARTIAL
    path.write_text(json.dumps(record(4, "easy", 0.5)) + "\n{cut off\n")
    with pytest.raises(ValueError, match=r"final_eval\.partial\.jsonl, line 2, is not JSON"):
        kept_cells(path, 4, EVAL)


def test_only_missing_cells_are_evaluated_and_reported_by_their_place(tmp_path: Path) -> None:
    write(tmp_path / PARTIAL, [record(4, "easy", 0.5, crashes=7.0)])
    asked: list[list[tuple[str, float]]] = []
    reported: list[tuple[int, int, str]] = []

    def cells(grid: Any, on_cell: Any) -> None:
        asked.append(list(grid))
        for i, (t, p) in enumerate(grid):
            on_cell(i, len(grid), {k: v for k, v in record(0, t, p).items() if k != "iteration"})

    run_final_evaluation(tmp_path, 4, EVAL, cells,
                         lambda i, n, rec: reported.append((i, n, str(rec["terrain"]))))
    assert asked == [[("medium", 0.5), ("hard", 0.5)]]
    assert reported == [(1, 3, "medium"), (2, 3, "hard")]
    lines = [json.loads(x) for x in (tmp_path / FINAL).read_text().splitlines()]
    assert [(r["iteration"], r["terrain"], r["crashes"]) for r in lines] == [
        (4, "easy", 7.0), (4, "medium", 3.0), (4, "hard", 3.0)]
    assert not (tmp_path / PARTIAL).exists()
    asked.clear()
    write(tmp_path / PARTIAL, [record(4, t, p) for t, p in CELLS])  # every cell kept
    run_final_evaluation(tmp_path, 4, EVAL, cells)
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
    assert len((cut / PARTIAL).read_text().splitlines()) == 1

    def counted(*args: Any, cells: Any = None, **kw: Any) -> Any:
        asked.append(len(cells))
        return real(*args, cells=cells, **kw)

    monkeypatch.setattr(trainer, "evaluate", counted)
    train(tiny(cut, 2, resume=True))
    assert asked == [3, 2]  # the resume evaluated the two missing cells only
    assert (cut / FINAL).read_text() == (whole / FINAL).read_text()
    assert not (cut / PARTIAL).exists()


def test_a_resume_that_trains_on_drops_the_earlier_final_evaluation(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    train(tiny(out, 1))
    assert {json.loads(x)["iteration"] for x in (out / FINAL).read_text().splitlines()} == {0}
    # Cells as if of the extended run's last policy, written before this resume trains it.
    write(out / PARTIAL, [record(1, "easy", 0.5, crashes=-1.0)])
    train(tiny(out, 2, resume=True))  # a larger budget: the run is extended by an iteration
    assert "evaluated an earlier last iteration" in capsys.readouterr().err
    lines = [json.loads(x) for x in (out / FINAL).read_text().splitlines()]
    assert [(r["iteration"], r["terrain"]) for r in lines] == [
        (1, "easy"), (1, "medium"), (1, "hard")]
    assert all(r["crashes"] >= 0 for r in lines)
    assert not (out / PARTIAL).exists()
