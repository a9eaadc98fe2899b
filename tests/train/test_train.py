import csv
import dataclasses
import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

import deimos
from deimos.cli import main
from deimos.train import EvalConfig, PPOConfig, TrainConfig, latest_checkpoint, load_policy, train

TINY_PPO = PPOConfig(num_steps_per_env=8, actor_hidden_dims=(32,), critic_hidden_dims=(32,),
                     num_learning_epochs=1, num_mini_batches=2)
TINY_EVAL = EvalConfig(env_steps=8 * 30, num_envs=8, goal_periods=(0.5,), terrains=("easy",))


def tiny(out: Path, iterations: int, **kw) -> TrainConfig:  # type: ignore[no-untyped-def]
    base = {"task": "quad", "sampler": "deimos", "num_envs": 16, "out": str(out),
            "checkpoint_every": 1, "eval_every": 2, "eval": TINY_EVAL, "ppo": TINY_PPO,
            "progress": False, "steps": 16 * 8 * iterations,
            "sampler_kwargs": {"min_samples": 4}}
    base.update(kw)
    return TrainConfig(**base)


def rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


def tensorboard_tags(tb_dir: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tb_dir))
    acc.Reload()
    return set(acc.Tags()["scalars"])


def test_train_writes_a_complete_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 2))
    assert json.loads((out / "config.json").read_text())["sampler"] == "deimos"
    assert [r["iteration"] for r in rows(out / "progress.csv")] == ["0", "1"]
    assert any((out / "tb").glob("events.out.tfevents.*"))
    tags = tensorboard_tags(out / "tb")
    # (no episode ends in 16 steps, so no Episode/* yet)
    assert {"director/goal_changes", "director/closed", "Loss/surrogate", "Policy/mean_std"} <= tags
    assert not [t for t in tags if t.startswith("Loss/director")]  # logged once, not twice
    assert latest_checkpoint(out) == out / "checkpoints" / "model_1.pt"
    ckpt = torch.load(out / "checkpoints" / "model_1.pt", weights_only=False)
    assert ckpt["iter"] == 1
    infos = ckpt["infos"]
    assert set(infos) >= {"director", "terrain_levels", "env_rng", "torch_rng"}
    assert infos["director"]["sampler"]["name"] == "deimos"
    evals = [json.loads(line) for line in (out / "eval.jsonl").read_text().splitlines()]
    assert [(e["iteration"], e["terrain"], e["goal_period"]) for e in evals] == [(1, "easy", 0.5)]
    assert not list((out / "checkpoints").glob("*.tmp"))  # atomic writes leave no temp files


def test_resume_continues_iterations_and_restores_the_sampler(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny(out, 2))
    saved = torch.load(latest_checkpoint(out), weights_only=False)["infos"]
    train(tiny(out, 4, resume=True))
    assert [r["iteration"] for r in rows(out / "progress.csv")] == ["0", "1", "2", "3"]
    assert latest_checkpoint(out) == out / "checkpoints" / "model_3.pt"
    # A rerun with nothing left to do is a no-op.
    train(tiny(out, 4, resume=True))
    assert len(rows(out / "progress.csv")) == 4
    # The env's load_state_dict puts the sampler's FIFO, warm flag and the curriculum back.
    env = deimos.make_env("quad", 16, sampler="deimos", sampler_kwargs={"min_samples": 4})
    env.load_state_dict(saved)
    restored = env.director.sampler.state_dict()
    saved_fifo = saved["director"]["sampler"]["buffer"]
    assert torch.equal(restored["buffer"]["labels"], saved_fifo["labels"])
    assert restored["warm"] == saved["director"]["sampler"]["warm"]
    assert torch.equal(env.curriculum.levels, saved["terrain_levels"])


def test_cli_train_and_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    main(["train", "--task", "quad", "--sampler", "uniform", "--num-envs", "8", "--steps",
          "192", "--out", str(out), "--eval-every", "0", "--eval-tail", "0",
          "--final-eval-factor", "0", "--checkpoint-every", "1"])
    assert "run written to" in capsys.readouterr().out
    ckpt = latest_checkpoint(out)
    assert ckpt is not None
    main(["eval", "--checkpoint", str(ckpt), "--cells", "medium:2,hard:0.5", "--env-steps",
          "480", "--num-envs", "4"])
    text = capsys.readouterr().out
    assert "medium" in text and "hard" in text and "crashes" in text
    with pytest.raises(SystemExit, match="does not exist"):
        main(["eval", "--checkpoint", str(tmp_path / "nope.pt")])
    with pytest.raises(SystemExit, match="terrain:T"):
        main(["eval", "--checkpoint", str(ckpt), "--cells", "medium"])
    # A cell shorter than its goal period would never change goal: refused, naming T.
    with pytest.raises(SystemExit, match=r"T=10\.0"):
        main(["eval", "--checkpoint", str(ckpt), "--cells", "medium:10", "--env-steps", "400",
              "--num-envs", "4"])


def test_cli_rejects_bad_sampler_arguments(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="not k=v"):
        main(["train", "--sampler-kwargs", "threshold", "--out", str(tmp_path / "x")])
    with pytest.raises(SystemExit, match="threshold=2"):
        main(["train", "--task", "quad", "--num-envs", "4", "--steps", "10",
              "--sampler-kwargs", "threshold=2", "--out", str(tmp_path / "y")])


def test_cli_train_applies_ppo_and_reward_overrides(tmp_path: Path) -> None:
    out = tmp_path / "over"
    main(["train", "--task", "quad", "--sampler", "uniform", "--num-envs", "8", "--steps", "192",
          "--out", str(out), "--eval-every", "0", "--eval-tail", "0", "--final-eval-factor", "0",
          "--checkpoint-every", "1",
          "--ppo.gamma", "0.995", "--ppo.actor-hidden-dims", "32", "16",
          "--ppo.num-learning-epochs", "1",
          "--reward-scales", "orientation=-2.5", "feet_air_time=0"])
    config = json.loads((out / "config.json").read_text())
    assert config["ppo"]["gamma"] == 0.995
    assert config["ppo"]["actor_hidden_dims"] == [32, 16]
    assert config["ppo"]["lam"] == PPOConfig().lam  # the others keep legged_gym's values
    assert config["reward_scales"] == {"orientation": -2.5, "feet_air_time": 0.0}
    # The saved checkpoint has the (32, 16) actor, and load_policy rebuilds it from config.json.
    ckpt = torch.load(latest_checkpoint(out), weights_only=False)
    shapes = [tuple(v.shape) for k, v in ckpt["actor_state_dict"].items() if k.endswith("weight")]
    assert [s[0] for s in shapes] == [32, 16, 12]
    obs = torch.zeros(3, shapes[0][1])
    assert load_policy(latest_checkpoint(out))(obs).shape == (3, 12)


def test_train_uses_the_reward_scale_overrides(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    import deimos.train.trainer as trainer

    built = []

    def spy(*args, **kwargs):  # type: ignore[no-untyped-def]
        built.append(env := deimos.make_env(*args, **kwargs))
        return env

    monkeypatch.setattr(trainer, "make_env", spy)
    train(tiny(tmp_path / "run", 1, reward_scales={"orientation": -2.5, "feet_air_time": 0.0}))
    env = built[0]
    dt = env.cfg.control_dt
    assert env.rewards.weights["orientation"] == pytest.approx(-2.5 * dt)
    assert "feet_air_time" not in env.rewards.weights  # a zero scale drops the term
    # the others keep their defaults
    assert env.rewards.weights["tracking_lin_vel"] == pytest.approx(1.5 * dt)


@pytest.mark.parametrize(("words", "message"), [
    (["--ppo.gamma", "1.5"], r"gamma=1\.5 \(in \(0, 1\]\)"),
    (["--ppo.num-mini-batches", "0"], r"num_mini_batches=0 \(an int >= 1\)"),
    (["--ppo.entropy-coef", "1e999"], "entropy_coef=inf is not finite"),
    (["--ppo.actor-hidden-dims", "32", "0"], "positive layer widths"),
    (["--ppo.activation", "leaky"], "activation='leaky'"),
    (["--reward-scales", "tilt=-1"], r"unknown terms \['tilt'\].*known: action_rate"),
    (["--reward-scales", "orientation=nan"], "must be finite numbers, got orientation='nan'"),
    (["--reward-scales", "orientation=True"], "must be finite numbers, got orientation=True"),
    (["--reward-scales", "orientation"], "scale 'orientation' is not k=v"),
])
def test_cli_train_rejects_bad_overrides(tmp_path: Path, words: list[str], message: str,
                                         cli_error: Callable[[], str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["train", "--task", "quad", "--num-envs", "4", "--steps", "10", *words,
              "--out", str(tmp_path / "x")])
    assert re.search(message, f"{info.value} {cli_error()}")
    assert not (tmp_path / "x").exists()  # refused before anything is written


@pytest.mark.parametrize(("words", "named"), [
    (["--ppo.gama", "0.9"], "--ppo.gama"),
    (["--ppo.learning-rate", "fast"], "fast"),
])
def test_cli_train_names_unknown_or_mistyped_flags(tmp_path: Path, words: list[str], named: str,
                                                   cli_error: Callable[[], str]) -> None:
    with pytest.raises(SystemExit):
        main(["train", "--task", "quad", *words, "--out", str(tmp_path / "x")])
    assert named in cli_error()
    assert not (tmp_path / "x").exists()


def test_env_rejects_non_finite_reward_scales() -> None:
    with pytest.raises(ValueError, match=r"reward_scales must be finite numbers, got "
                                         r"orientation=inf"):
        deimos.make_env("quad", 2, reward_scales={"orientation": float("inf")})


def test_initial_policy_is_seeded_and_samples_with_the_initial_std() -> None:
    from deimos.train import initial_policy

    env = deimos.make_env("quad", 8, terrain="flat")
    obs = env.get_observations()["policy"]
    with torch.inference_mode():
        a = initial_policy("quad", seed=3)(obs)
        assert torch.equal(a, initial_policy("quad", seed=3)(obs))
        assert not torch.equal(a, initial_policy("quad", seed=4)(obs))
        # The stochastic one draws mean + std * noise with std = init_noise_std.
        ppo = PPOConfig(init_noise_std=0.3)
        sample = initial_policy("quad", seed=3, ppo=ppo, stochastic=True)
        draws = torch.stack([sample(obs) for _ in range(8)])  # 768 draws
        mean = initial_policy("quad", seed=3, ppo=ppo)(obs)
    noise = draws - mean
    assert noise.std().item() == pytest.approx(0.3, rel=0.15)
    assert noise.mean().abs().item() < 0.05  # 4.5 standard errors
    assert not torch.equal(draws[0], draws[1])


def test_training_and_resume_start_episodes_at_random_lengths(tmp_path: Path,
                                                                monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # All envs spawn together; unless their episode clocks are spread, every time-out (and
    # every censored director window) would arrive on the same step, again after each resume.
    from deimos.tasks.env import GoalTrackingEnv
    first_clocks: list[torch.Tensor] = []
    step = GoalTrackingEnv.step

    def spy(self, actions):  # type: ignore[no-untyped-def]
        if not getattr(self, "_spied", False):
            self._spied = True
            first_clocks.append(self.episode_length_buf.clone())
        return step(self, actions)
    monkeypatch.setattr(GoalTrackingEnv, "step", spy)
    out = tmp_path / "run"
    train(tiny(out, 1, eval_every=0, eval_tail=0, final_eval_factor=0))
    train(tiny(out, 2, eval_every=0, eval_tail=0, final_eval_factor=0, resume=True))
    assert len(first_clocks) == 2
    for clocks in first_clocks:
        assert clocks.min() >= 0 and clocks.max() < 1000  # 20 s episodes at 50 Hz
        assert len(set(clocks.tolist())) > 8  # 16 envs, spread rather than all at 0


def test_a_checkpoint_from_another_observation_layout_is_named(tmp_path: Path,
                                                                monkeypatch) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    train(tiny(out, 1, eval_every=0, eval_tail=0, final_eval_factor=0))
    import deimos.train.checkpoints as checkpoints
    make_env = checkpoints.make_env
    # This version's task without its gait clock: 235 observation values instead of 237.
    monkeypatch.setattr(checkpoints, "make_env",
                        lambda *a, **kw: make_env(*a, **{**kw, "gait_clock_hz": 0.0}))
    with pytest.raises(ValueError, match=r"model_0\.pt does not fit the 'quad' task .*"
                                         r"observation values: 237 in the checkpoint, 235 here"):
        checkpoints.load_policy(latest_checkpoint(out))


def test_training_stays_in_train_mode_after_a_periodic_evaluation(tmp_path: Path,
                                                                  monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # The evaluation borrows the policy through get_inference_policy (eval mode); PPO's
    # updates after it must run in train mode again (dropout, observation normalisers).
    from rsl_rl.algorithms import PPO
    modes: list[bool] = []
    update = PPO.update

    def spy(self):  # type: ignore[no-untyped-def]
        modes.append(self.get_policy().training)
        return update(self)
    monkeypatch.setattr(PPO, "update", spy)
    train(tiny(tmp_path / "run", 3, eval_every=1))
    assert modes == [True, True, True]


def test_a_resume_refuses_a_cl_rule_changed_since_the_run_began(tmp_path: Path) -> None:
    # config.json records the sampler's effective settings, the task version's defaults
    # included; a run begun under another cl rule (here the first rule's 0.8) is not resumed
    # under the new one unless asked.
    out = tmp_path / "run"
    cfg = tiny(out, 1, sampler="cl", sampler_kwargs={}, eval_every=0, eval_tail=0,
               final_eval_factor=0)
    train(cfg)
    saved = json.loads((out / "config.json").read_text())
    assert saved["sampler_settings"] == {"initial_fraction": 0.5,
                                         "reward_threshold": {"base": 0.7}}
    saved["sampler_settings"]["reward_threshold"] = {"base": 0.8}
    (out / "config.json").write_text(json.dumps(saved))
    with pytest.raises(ValueError, match=r"sampler_settings: .*0\.8.* in config\.json"):
        train(dataclasses.replace(cfg, steps=16 * 8 * 2, resume=True))
    train(dataclasses.replace(cfg, steps=16 * 8 * 2, resume=True, override=True))
    assert len(rows(out / "progress.csv")) == 2
