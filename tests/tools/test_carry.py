"""tools/carry.py carries a study's unfinished runs through the repository: a run restored on
another machine resumes exactly as the run it was saved from."""

from __future__ import annotations

import csv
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
                       checkpoint_every=2, eval_every=0, eval_tail=0, final_eval_factor=0,
                       eval=EvalConfig(env_steps=64, num_envs=4), ppo=PPO, progress=False,
                       steps=8 * 8 * iterations, **kw)


def rows(path: Path) -> list[dict[str, str]]:
    """``progress.csv`` without its wall-clock column."""
    with path.open() as f:
        return [{k: v for k, v in row.items() if k != "time"} for row in csv.DictReader(f)]


def test_a_restored_run_resumes_as_the_run_it_was_saved_from(
        carry: ModuleType, finish: Callable[..., None], tmp_path: Path) -> None:
    runs, carried, elsewhere = tmp_path / "runs", tmp_path / "carry", tmp_path / "elsewhere"
    # Three iterations and no done.json (a study writes it): as if stopped there.
    train(tiny(runs / "deimos" / "seed0", 3))
    finish(runs, "cl/seed0")  # finished: not carried
    (runs / "cl" / "seed0" / "config.json").write_text("{}")
    (runs / "rnd" / "seed0").mkdir(parents=True)  # started, no checkpoint yet: not carried
    (runs / "rnd" / "seed0" / "config.json").write_text("{}")

    said = carry.save(runs, carried)
    assert said[0].startswith("deimos/seed0: checkpoint 2 (")
    assert len(said) == 1
    kept = sorted(p.relative_to(carried).as_posix() for p in carried.rglob("*") if p.is_file())
    assert kept == ["README.md", "deimos/seed0/checkpoints/model_2.pt",
                    "deimos/seed0/config.json", "deimos/seed0/progress.csv"]
    assert "deimos/seed0: checkpoint 2" in (carried / "README.md").read_text()

    restored = carry.restore(carried, elsewhere)
    assert restored == ["deimos/seed0: restored, resumes from checkpoint 2"]
    assert carry.restore(carried, elsewhere)[0].startswith("deimos/seed0: left, ")  # not twice
    for out in (runs / "deimos" / "seed0", elsewhere / "deimos" / "seed0"):
        train(tiny(out, 5, resume=True))
    here, there = (torch.load(d / "deimos" / "seed0" / "checkpoints" / "model_4.pt",
                              weights_only=False) for d in (runs, elsewhere))
    for part in ("actor_state_dict", "critic_state_dict"):
        assert all(torch.equal(here[part][k], there[part][k]) for k in here[part])
    assert here["infos"]["director"].keys() == there["infos"]["director"].keys()
    assert rows(runs / "deimos" / "seed0" / "progress.csv") == \
        rows(elsewhere / "deimos" / "seed0" / "progress.csv")
    assert len(rows(elsewhere / "deimos" / "seed0" / "progress.csv")) == 5

    # Once the run has finished, a save carries nothing and says so.
    (runs / "deimos" / "seed0" / "done.json").write_text("{}")
    assert carry.save(runs, carried) == []
    assert not list(carried.glob("*/seed*"))
    assert "none: no run was unfinished" in (carried / "README.md").read_text()


def test_the_command_names_a_missing_folder(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "carry.py"), "restore",
                           str(tmp_path / "nowhere"), str(tmp_path / "runs")],
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert f"error: {tmp_path / 'nowhere'} is not a folder" in done.stderr
    assert not (tmp_path / "runs").exists()


def test_restore_refuses_a_carried_run_without_its_checkpoint(
        carry: ModuleType, tmp_path: Path) -> None:
    (tmp_path / "carry" / "uniform" / "seed1").mkdir(parents=True)
    (tmp_path / "carry" / "uniform" / "seed1" / "config.json").write_text("{}")
    with pytest.raises(ValueError, match=r"seed1 holds no config.json and checkpoint"):
        carry.restore(tmp_path / "carry", tmp_path / "runs")
    assert not (tmp_path / "runs").exists()
