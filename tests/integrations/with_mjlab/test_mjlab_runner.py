"""mjlab's PPO runner with a DEIMOS command: a few real iterations on the CPU, logs, checkpoints,
and the command line's errors."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import asdict

import pytest

# mjlab.envs, not mjlab: with tests/integrations on sys.path this directory itself imports as an
# (empty) namespace package "mjlab"
pytest.importorskip("mjlab")

import torch
from mjlab.envs import ManagerBasedRlEnv
from mjlab.rl import RslRlVecEnvWrapper
from mjlab.tasks.registry import load_env_cfg, load_rl_cfg
from mjlab_helpers import FLAT, SMALL_DEIMOS, flip, make_env

from deimos.integrations.mjlab import DeimosOnPolicyRunner, train
from deimos.integrations.mjlab.__main__ import main


def scalars(log_dir) -> dict[str, list[float]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(log_dir))
    acc.Reload()
    return {tag: [e.value for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def test_train_runs_ppo_iterations_with_the_director(tmp_path):
    iterations = 3
    runner = train(FLAT, num_envs=4, max_iterations=iterations, num_steps_per_env=16, seed=1,
                   sampler="deimos", sampler_args=SMALL_DEIMOS, goal_period=0.1,
                   log_root=tmp_path, device="cpu")
    assert runner.current_learning_iteration == iterations - 1
    assert type(runner).__name__ == "DeimosVelocityOnPolicyRunner"  # the task's runner, mixed
    (term,) = runner.deimos_terms.values()
    stats = runner.director_stats
    assert "sampler/buffer" in stats
    (log_dir,) = (tmp_path / "go1_velocity").iterdir()
    logged = scalars(log_dir)
    # 16 steps an iteration and T = 5 steps: every env draws a goal at least every 5 steps
    assert min(logged["director/goal_changes"]) >= 3 * 4
    # one director update per PPO iteration, each in mjlab's logger (TensorBoard here)
    for key in ("director/closed", "director/goal_changes", "sampler/observed"):
        assert len(logged[key]) == iterations, key
    assert logged["director/closed"][-1] == stats["director/closed"]
    assert len(logged["Loss/learning_rate"]) == iterations
    # the final checkpoint carries the director's state, and a new runner loads it back
    ckpt = log_dir / f"model_{iterations - 1}.pt"
    saved = torch.load(ckpt, weights_only=False)["infos"]["deimos"]["twist"]
    torch.testing.assert_close(saved["command"], term.command)
    env, fresh = make_env(goal_period=0.1, sampler="deimos", sampler_args=SMALL_DEIMOS)
    assert len(fresh.director.sampler.buffer) == 0
    again = DeimosOnPolicyRunner(RslRlVecEnvWrapper(env), asdict(load_rl_cfg(FLAT)), None, "cpu")
    again.load(str(ckpt))
    torch.testing.assert_close(fresh.director.sampler.buffer.labels,
                               term.director.sampler.buffer.labels)
    torch.testing.assert_close(fresh.command, term.command)


def test_runner_refuses_an_env_without_a_deimos_term():
    cfg = load_env_cfg(FLAT)
    cfg.scene.num_envs = 2
    env = RslRlVecEnvWrapper(ManagerBasedRlEnv(cfg, device="cpu"))
    with pytest.raises(ValueError, match="no DeimosVelocityCommand"):
        DeimosOnPolicyRunner(env, asdict(load_rl_cfg(FLAT)), None, "cpu")


def test_update_directors_without_a_log_writer_keeps_no_extras():
    env, _ = make_env(goal_period=0.1)
    runner = DeimosOnPolicyRunner(RslRlVecEnvWrapper(env), asdict(load_rl_cfg(FLAT)), None, "cpu")
    flip(env, [0])
    for _ in range(6):
        env.step(torch.zeros(env.num_envs, env.action_manager.total_action_dim))
    stats = runner.update_directors()
    assert stats["director/crash_fraction"] > 0 and runner.logger.ep_extras == []


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "No-Such-Task"], "is not a registered mjlab task"),
    (["train", "Mjlab-Cartpole-Balance"], "has no velocity command"),
    (["train", FLAT, "--sampler", "nope"], "unknown sampler 'nope'"),
    (["train", FLAT, "--sampler-args", "threshhold=0.5"], "threshhold"),
    (["train", FLAT, "--goal-period", "0.03"], "whole number of control steps"),
    (["train", FLAT, "--ranges", "vx=(-1, 1)"], "lin_vel_x"),
])
def test_command_line_errors_are_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1]
    if "registered" in message:
        assert "Mjlab-Velocity-Rough-Unitree-Go1" in err[-1]


def test_module_entry_point():
    out = subprocess.run([sys.executable, "-m", "deimos.integrations.mjlab", "tasks"],
                         capture_output=True, text=True, check=True).stdout.split()
    assert "Mjlab-Velocity-Rough-Unitree-Go1" in out and "Mjlab-Cartpole-Balance" not in out
