"""The second fault pass: a full disk, cut checkpoints, mixed-task reports, settings that cannot
work and small bad inputs, each with a message that names it and nothing half-written."""

from __future__ import annotations

import errno
import json
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch

from deimos import GoalSpace, make_sampler
from deimos.cli_types import parse_cells, parse_names, parse_seeds, parse_setting_pairs
from deimos.train import EvalConfig, PPOConfig, TrainConfig, train

TINY_PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(16,), critic_hidden_dims=(16,))


def tiny(out: Path, **kw: object) -> TrainConfig:
    base: dict[str, object] = {
        "task": "quad", "sampler": "uniform", "num_envs": 8, "steps": 8 * 8 * 2, "out": str(out),
        "checkpoint_every": 1, "eval_every": 0, "eval_tail": 0, "final_eval_factor": 0,
        "progress": False, "ppo": TINY_PPO, "goal_period": 0.1}
    return TrainConfig(**{**base, **kw})  # type: ignore[arg-type]


# ------------------------------------------------------------------ 1. disk full
def test_a_full_disk_names_the_directory_and_the_last_good_checkpoint(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import deimos.train.runner as runner_module

    real = runner_module.write_atomic
    calls = {"n": 0}

    def fill_up(path, write):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] >= 2:  # the first checkpoint is written, the second finds the disk full
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, write)
    monkeypatch.setattr(runner_module, "write_atomic", fill_up)
    out = tmp_path / "run"
    from deimos.train.trainer import NoSpaceError
    with pytest.raises(NoSpaceError, match=r"no space left on the device of .*run: the last "
                                           r"good checkpoint is .*model_0\.pt"):
        train(tiny(out))
    assert not list((out / "checkpoints").glob("*.tmp*"))


def test_a_real_full_tmpfs_gets_the_same_message(tmp_path: Path) -> None:
    mount = tmp_path / "small"
    mount.mkdir()
    if shutil.which("mount") is None or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount)],
            capture_output=True).returncode != 0:
        pytest.skip("this machine does not let the tests mount a small tmpfs")
    try:
        from deimos.train.trainer import NoSpaceError
        with pytest.raises(NoSpaceError, match="no space left on the device of"):
            train(tiny(mount / "run", steps=8 * 8 * 40))
    finally:
        subprocess.run(["umount", str(mount)], check=False)


# ------------------------------------------------------------------ 2. cut checkpoints
@pytest.mark.parametrize("cut", ["empty", "truncated"])
def test_a_cut_checkpoint_is_named_by_load_policy(tmp_path: Path, cut: str) -> None:
    from deimos.train.checkpoints import load_policy

    out = train(tiny(tmp_path / "run", steps=8 * 8))
    ckpt = out / "checkpoints" / "model_0.pt"
    data = ckpt.read_bytes()
    ckpt.write_bytes(b"" if cut == "empty" else data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"model_0\.pt .*not a complete checkpoint"):
        load_policy(ckpt)


def test_a_cut_checkpoint_is_named_where_its_sampler_state_is_read(tmp_path: Path) -> None:
    from deimos.viz.checkpoints import load_sampler_state

    ckpt = tmp_path / "model_3.pt"
    torch.save({"iter": 3, "infos": {}}, ckpt)
    ckpt.write_bytes(ckpt.read_bytes()[:40])
    with pytest.raises(ValueError, match=r"model_3\.pt is not a complete checkpoint"):
        load_sampler_state(ckpt)


def test_a_truncated_checkpoint_is_set_aside_on_resume(tmp_path: Path) -> None:
    out = train(tiny(tmp_path / "run", steps=8 * 8 * 2))
    newest = out / "checkpoints" / "model_1.pt"
    newest.write_bytes(newest.read_bytes()[:100])
    train(tiny(out, steps=8 * 8 * 3, resume=True))
    assert (out / "checkpoints" / "model_1.pt.corrupt").exists()
    assert (out / "checkpoints" / "model_2.pt").exists()


# ------------------------------------------------------------------ 3. small crashes
def test_a_sampler_state_without_its_generator_names_what_is_missing() -> None:
    space = GoalSpace.symmetric(3)
    smp = make_sampler("uniform", space, 4)
    state = smp.state_dict()
    del state["generator"]
    with pytest.raises(ValueError, match="lacks generator"):
        make_sampler("uniform", space, 4).load_state_dict(state)


def test_env_step_takes_a_numpy_array() -> None:
    env = __import__("deimos").make_env("quad", 2, terrain="flat")
    obs, *_ = env.step(np.zeros((2, env.num_actions)))
    assert obs["policy"].shape == (2, env.num_obs)
    with pytest.raises(ValueError, match="actions must be a tensor or an array of numbers"):
        env.step("forward")


# ------------------------------------------------------------------ 4. mixed tasks
def test_a_report_of_runs_of_two_tasks_is_refused_naming_each(tmp_path: Path) -> None:
    from deimos.study.report import write_report

    for sampler, task in (("uniform", "quad"), ("deimos", "quad-arm")):
        run = tmp_path / sampler / "seed0"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps({"task": task, "sampler": sampler}))
        (run / "eval.jsonl").write_text(json.dumps(
            {"iteration": 0, "terrain": "medium", "goal_period": 2.0, "crashes": 1.0,
             "goal_reward/base": 0.5}) + "\n")
        (run / "done.json").write_text("{}")
    with pytest.raises(ValueError, match=r"runs of 2 tasks, and a report is per task: "
                                         r"quad-arm: deimos/seed0; quad: uniform/seed0"):
        write_report(tmp_path)


def test_a_report_names_an_unfinished_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from deimos.study.analysis.load import check_runs as _check_runs

    run = tmp_path / "uniform" / "seed3"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"task": "quad"}))
    notes: list[str] = []
    _check_runs(tmp_path, notes)
    assert notes == ["uniform/seed3 is unfinished (no done.json): its numbers may still change"]


# ------------------------------------------------------------------ 5. settings that cannot work
def test_an_evaluation_that_cannot_work_is_refused_before_anything_is_written(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    cfg = tiny(out, eval_every=1, eval=EvalConfig(env_steps=3200, num_envs=64,
                                                  cells=(("medium", 2.0),)))
    with pytest.raises(ValueError, match=r"1\.00 s per env, not longer than the goal period T=2"):
        train(cfg)
    assert not out.exists()


def test_a_run_that_failed_before_its_first_iteration_starts_clean(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.json").write_text("{}")
    (out / "progress.csv").write_text("iteration,time\n")  # a header and no iteration
    train(tiny(out, steps=8 * 8))
    assert len((out / "progress.csv").read_text().splitlines()) == 2
    assert json.loads((out / "config.json").read_text())["task"] == "quad"


# ------------------------------------------------------------------ 6. goal period > episode
def test_a_goal_period_longer_than_the_episode_is_refused_or_warned(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"goal_period=30 s is longer than an episode \(20 s\)"):
        train(tiny(tmp_path / "run", goal_period=30.0))
    assert not (tmp_path / "run").exists()
    from deimos.tasks import make_env
    with pytest.warns(RuntimeWarning, match="director sees no complete interaction"):
        make_env("quad", 1, terrain="flat", episode_length_s=1.0, goal_period=2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_env("quad", 1, terrain="flat", episode_length_s=2.0, goal_period=2.0)


# ------------------------------------------------------------------ 7. empty list items
@pytest.mark.parametrize(("parse", "text", "what"), [
    (parse_seeds, "1,,2", "seeds"), (lambda t: parse_names([t]), "uniform,,cl", "names"),
    (parse_cells, "medium:2,,hard:2", "cells"), (lambda t: parse_setting_pairs([t]),
                                                  "a=1,,b=2", "settings")])
def test_an_empty_list_item_is_refused_by_position(parse, text: str, what: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=rf"{what} '{text}': item 2 of 3 is empty"):
        parse(text)
    assert parse_cells("") == ()


# ------------------------------------------------------------------ 8. other bounds
def test_a_sampler_state_of_another_goal_box_is_refused_naming_both() -> None:
    small, large = GoalSpace.symmetric(3), GoalSpace([-2.0] * 3, [2.0] * 3)
    state = make_sampler("deimos", small, 4).state_dict()
    with pytest.raises(ValueError, match=r"bounds \{'low': \[-1\.0, -1\.0, -1\.0\].*"
                                         r"this sampler's are \{'low': \[-2\.0"):
        make_sampler("deimos", large, 4).load_state_dict(state)
    legacy = dict(state)
    del legacy["space"]  # states written before the bounds were stored still load
    make_sampler("deimos", small, 4).load_state_dict(legacy)


# ------------------------------------------------------------------ 9. smaller ones
def test_goal_space_bounds_must_be_one_dimensional() -> None:
    with pytest.raises(ValueError, match=r"low has shape \(2, 2\); bounds are one number"):
        GoalSpace([[0, 0], [0, 0]], [[1, 1], [1, 1]])


def test_current_goals_outside_the_space_are_refused() -> None:
    space = GoalSpace.symmetric(2)
    smp = make_sampler("uniform", space, 3)
    goals = torch.tensor([[0.0, 0.0], [0.5, 1.5]])
    with pytest.raises(ValueError, match=r"current goals lie outside the goal space .* rows \[1\]"):
        smp.sample(torch.zeros(2, 3), goals)


def test_a_reversed_seed_range_says_so() -> None:
    with pytest.raises(ValueError, match=r"the range '3-1' is reversed \(write 1-3\)"):
        parse_seeds("3-1")
    assert parse_seeds("1-3,7") == (1, 2, 3, 7)


def test_the_closing_line_names_only_files_that_exist(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture) -> None:
    from deimos.cli import main

    out = tmp_path / "run"
    main(["train", "--task", "quad", "--sampler", "uniform", "--num-envs", "8", "--steps", "64",
          "--ppo.num-steps-per-env", "8", "--ppo.actor-hidden-dims", "16",
          "--ppo.critic-hidden-dims", "16", "--eval-every", "0", "--eval-tail", "0",
          "--final-eval-factor", "0", "--goal-period", "0.1", "--no-progress", "--out", str(out)])
    line = " ".join(capsys.readouterr().out.split())
    assert "progress.csv" in line and "eval.jsonl" not in line
