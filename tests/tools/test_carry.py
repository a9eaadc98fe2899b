"""tools/carry.py carries a study's unfinished runs through the repository: a run restored on
another machine resumes exactly as the run it was saved from."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
import torch

from deimos.train import EvalConfig, PPOConfig, TrainConfig, train

ROOT = Path(__file__).parents[2]
PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,),
                num_learning_epochs=1, num_mini_batches=1)


@pytest.fixture(scope="module")
def carry(load_tool: Callable[[str], ModuleType]) -> ModuleType:
    return load_tool("carry")


def tiny(out: Path, iterations: int, **kw: Any) -> TrainConfig:
    return TrainConfig(task="quad", sampler="deimos", num_envs=8, out=str(out),
                       checkpoint_every=2, eval_every=2, eval_tail=0, final_eval_factor=0,
                       eval=EvalConfig(env_steps=4 * 30, num_envs=4, cells=(("easy", 0.5),)),
                       ppo=PPO, progress=False, steps=8 * 8 * iterations, **kw)


def rows(path: Path) -> list[dict[str, str]]:
    """``progress.csv`` without its wall-clock column."""
    with path.open() as f:
        return [{k: v for k, v in row.items() if k != "time"} for row in csv.DictReader(f)]


def fake_run(folder: Path, checkpoint: int, *files: str) -> None:
    """A run directory with a config, a checkpoint file of that iteration and ``files``."""
    (folder / "checkpoints").mkdir(parents=True)
    for name in ("config.json", *files):
        (folder / name).write_text(json.dumps({"file": name}))
    (folder / "checkpoints" / f"model_{checkpoint}.pt").write_bytes(b"weights")


def test_a_restored_run_resumes_as_the_run_it_was_saved_from(
        carry: ModuleType, finish: Callable[..., None], tmp_path: Path) -> None:
    runs, carried, elsewhere = tmp_path / "runs", tmp_path / "carry", tmp_path / "elsewhere"
    # Five iterations and no done.json (a study writes it): as if stopped there.
    train(tiny(runs / "deimos" / "seed0", 5))
    finish(runs, "cl/seed0")  # finished: not carried
    (runs / "cl" / "seed0" / "config.json").write_text("{}")
    (runs / "rnd" / "seed0").mkdir(parents=True)  # started, no checkpoint yet: not carried
    (runs / "rnd" / "seed0" / "config.json").write_text("{}")

    said = carry.save(runs, carried)
    size = (runs / "deimos" / "seed0" / "checkpoints" / "model_4.pt").stat().st_size
    assert said == [f"deimos/seed0: checkpoint 4 ({size / 1e6:.1f} MB)"]
    kept = sorted(p.relative_to(carried).as_posix() for p in carried.rglob("*") if p.is_file())
    assert kept == ["README.md", "deimos/seed0/checkpoints/model_4.pt",
                    "deimos/seed0/config.json", "deimos/seed0/eval.jsonl",
                    "deimos/seed0/progress.csv"]
    assert "deimos/seed0: checkpoint 4" in (carried / "README.md").read_text()

    restored = carry.restore(carried, elsewhere)
    assert restored == ["deimos/seed0: restored, resumes from checkpoint 4"]
    assert carry.restore(carried, elsewhere)[0].startswith("deimos/seed0: left, ")  # not twice
    for out in (runs / "deimos" / "seed0", elsewhere / "deimos" / "seed0"):
        train(tiny(out, 8, resume=True))
    here, there = (d / "deimos" / "seed0" for d in (runs, elsewhere))
    ours, theirs = (torch.load(d / "checkpoints" / "model_7.pt", weights_only=False)
                    for d in (here, there))
    for part in ("actor_state_dict", "critic_state_dict"):
        assert all(torch.equal(ours[part][k], theirs[part][k]) for k in ours[part])
    assert rows(here / "progress.csv") == rows(there / "progress.csv")
    assert len(rows(there / "progress.csv")) == 8
    evaluated = (there / "eval.jsonl").read_text()
    assert evaluated == (here / "eval.jsonl").read_text()
    assert [json.loads(line)["iteration"] for line in evaluated.splitlines()] == [1, 3, 5, 7]

    # Once the run has finished, a save carries nothing and says so.
    (here / "done.json").write_text("{}")
    assert carry.save(runs, carried) == []
    assert not carry.carried_runs(carried)
    assert "none: no run was unfinished" in (carried / "README.md").read_text()


def test_every_file_a_resume_reads_is_carried(carry: ModuleType, tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    files = ("progress.csv", "eval.jsonl", "final_eval.partial.jsonl", "final_eval.jsonl")
    fake_run(runs / "uniform" / "seed3", 396, *files, "done.json.tmp", "tb")
    (runs / "uniform" / "seed3" / "checkpoints" / "model_384.pt").write_bytes(b"older")
    carry.save(runs, tmp_path / "carry")
    kept = tmp_path / "carry" / "uniform" / "seed3"
    assert sorted(p.relative_to(kept).as_posix() for p in kept.rglob("*") if p.is_file()) == \
        sorted(["config.json", "checkpoints/model_396.pt", *files])
    assert (kept / "final_eval.partial.jsonl").read_text() == \
        (runs / "uniform" / "seed3" / "final_eval.partial.jsonl").read_text()


def test_a_save_keeps_carried_runs_that_runs_does_not_hold_further_on(
        carry: ModuleType, tmp_path: Path) -> None:
    runs, carried = tmp_path / "runs", tmp_path / "carry"
    for name, at in (("cl/seed1", 96), ("rnd/seed1", 84), ("cl/seed2", 12), ("rnd/seed2", 24)):
        fake_run(runs / name, at)
    carry.save(runs, carried)
    # A new machine: rnd seed 1 was not restored and started again, cl seed 1 not at all,
    # cl seed 2 went further on, rnd seed 2 finished.
    shutil.rmtree(runs)
    fake_run(runs / "rnd" / "seed1", 36)
    fake_run(runs / "cl" / "seed2", 60)
    fake_run(runs / "rnd" / "seed2", 408, "done.json")
    assert carry.save(runs, carried) == [
        f"cl/seed1: checkpoint 96, kept from before ({runs / 'cl' / 'seed1'} is not further on)",
        "cl/seed2: checkpoint 60 (0.0 MB)",
        f"rnd/seed1: checkpoint 84, kept from before ({runs / 'rnd' / 'seed1'} is not further "
        "on)"]
    assert [p.relative_to(carried).as_posix() for p in carry.carried_runs(carried)] == \
        ["cl/seed1", "cl/seed2", "rnd/seed1"]
    assert (carried / "cl" / "seed2" / "checkpoints" / "model_60.pt").is_file()
    assert not list(tmp_path.glob(".carry.*"))  # nothing left beside it


def test_a_save_refuses_to_replace_a_folder_it_did_not_write(
        carry: ModuleType, finish: Callable[..., None], tmp_path: Path) -> None:
    runs, carried = tmp_path / "runs", tmp_path / "carry"
    fake_run(runs / "cl" / "seed1", 96)
    finish(runs, "cl/seed0")
    carry.save(runs, carried)
    with pytest.raises(ValueError, match=r"runs is not a carry folder .*save RUNS CARRY"):
        carry.save(carried, runs)  # the folders swapped
    assert (runs / "cl" / "seed0" / "done.json").is_file()  # nothing removed
    with pytest.raises(ValueError, match="overlap"):
        carry.save(runs, runs / "in-flight")
    (carried / "cl" / "seed1" / "checkpoints" / "model_96.pt").unlink()  # damaged
    shutil.rmtree(runs / "cl" / "seed1")
    with pytest.raises(ValueError, match=r"cl/seed1, carried before, holds no checkpoint"):
        carry.save(runs, carried)
    assert (carried / "cl" / "seed1" / "config.json").is_file()  # left as it was


def test_an_interrupted_save_is_put_back_by_the_next(carry: ModuleType, tmp_path: Path) -> None:
    runs, carried = tmp_path / "runs", tmp_path / "carry"
    fake_run(runs / "cl" / "seed1", 96)
    carry.save(runs, carried)
    carried.rename(tmp_path / ".carry.old")  # stopped between its two moves
    shutil.rmtree(runs)
    assert carry.save(runs, carried)[0].startswith("cl/seed1: checkpoint 96, kept from before")
    assert not (tmp_path / ".carry.old").exists()


def test_the_command_names_a_missing_folder(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "carry.py"), "restore",
                           str(tmp_path / "nowhere"), str(tmp_path / "runs")],
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert f"error: {tmp_path / 'nowhere'} is not a folder" in done.stderr
    assert not (tmp_path / "runs").exists()


def test_restore_checks_every_carried_run_before_copying_any(
        carry: ModuleType, tmp_path: Path) -> None:
    fake_run(tmp_path / "carry" / "cl" / "seed1", 96)
    (tmp_path / "carry" / "uniform" / "seed1").mkdir(parents=True)
    (tmp_path / "carry" / "uniform" / "seed1" / "config.json").write_text("{}")
    with pytest.raises(ValueError, match=r"uniform/seed1 holds no checkpoint to resume from"):
        carry.restore(tmp_path / "carry", tmp_path / "runs")
    assert not (tmp_path / "runs").exists()
    (tmp_path / "carry" / "uniform" / "seed1" / "config.json").unlink()
    with pytest.raises(ValueError, match=r"holds no config.json and no checkpoint"):
        carry.restore(tmp_path / "carry", tmp_path / "runs")
