"""PPOConfig: its validation, and where rsl_rl's OnPolicyRunner reads each of its fields."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import pytest
import torch

import deimos
from deimos.train.ppo import PPOConfig

# Every field away from its default, so a field mapped to nothing (or a default) shows.
CUSTOM = PPOConfig(num_steps_per_env=7, actor_hidden_dims=(24, 16), critic_hidden_dims=(20,),
                   activation="tanh", init_noise_std=0.7, learning_rate=3e-4,
                   num_learning_epochs=3, num_mini_batches=2, clip_param=0.15, gamma=0.97,
                   lam=0.9, value_loss_coef=0.5, entropy_coef=0.003, max_grad_norm=0.8,
                   desired_kl=0.02, schedule="fixed")

WHERE = {  # field -> its path in the runner config
    "num_steps_per_env": ("num_steps_per_env",),
    "actor_hidden_dims": ("actor", "hidden_dims"),
    "critic_hidden_dims": ("critic", "hidden_dims"),
    "activation": ("actor", "activation"),
    "init_noise_std": ("actor", "distribution_cfg", "init_std"),
    "learning_rate": ("algorithm", "learning_rate"),
    "num_learning_epochs": ("algorithm", "num_learning_epochs"),
    "num_mini_batches": ("algorithm", "num_mini_batches"),
    "clip_param": ("algorithm", "clip_param"),
    "gamma": ("algorithm", "gamma"),
    "lam": ("algorithm", "lam"),
    "value_loss_coef": ("algorithm", "value_loss_coef"),
    "entropy_coef": ("algorithm", "entropy_coef"),
    "max_grad_norm": ("algorithm", "max_grad_norm"),
    "desired_kl": ("algorithm", "desired_kl"),
    "schedule": ("algorithm", "schedule"),
}


def at(cfg: dict[str, Any], path: tuple[str, ...]) -> Any:
    for key in path:
        cfg = cfg[key]
    return cfg


def test_defaults_are_legged_gyms_with_the_cpu_network() -> None:
    d = PPOConfig()
    assert (d.num_steps_per_env, d.learning_rate, d.gamma, d.lam, d.clip_param) == (
        24, 1e-3, 0.99, 0.95, 0.2)
    assert (d.entropy_coef, d.num_learning_epochs, d.num_mini_batches) == (0.01, 5, 4)
    assert d.actor_hidden_dims == d.critic_hidden_dims == (256, 128, 64)


def test_runner_config_maps_every_field() -> None:
    assert set(WHERE) == {f.name for f in fields(PPOConfig)}, "a field with no mapping"
    cfg = CUSTOM.runner_config(save_interval=9, seed=42)
    for name, path in WHERE.items():
        value = getattr(CUSTOM, name)
        expected = list(value) if isinstance(value, tuple) else value
        assert at(cfg, path) == expected, name
    assert cfg["critic"]["activation"] == "tanh"
    assert cfg["save_interval"] == 9 and cfg["seed"] == 42
    assert cfg["algorithm"]["class_name"] == "PPO"
    assert cfg["actor"]["class_name"] == cfg["critic"]["class_name"] == "MLPModel"
    assert cfg["actor"]["distribution_cfg"]["class_name"] == "GaussianDistribution"
    assert cfg["obs_groups"] == {"actor": ["policy"], "critic": ["critic"]}
    # a fresh dict per call: the runner keeps (and edits) the one it is given
    assert CUSTOM.runner_config(9, 42) == cfg and CUSTOM.runner_config(9, 42) is not cfg


def linear_widths(model: torch.nn.Module) -> list[tuple[int, int]]:
    return [(m.in_features, m.out_features) for m in model.modules()
            if isinstance(m, torch.nn.Linear)]


def test_an_rsl_rl_runner_built_from_it_has_those_values() -> None:
    from rsl_rl.runners import OnPolicyRunner

    env = deimos.make_env("quad", 1, terrain="flat")
    runner = OnPolicyRunner(env, CUSTOM.runner_config(save_interval=9, seed=42), log_dir=None,
                            device="cpu")
    alg = runner.alg
    assert (alg.gamma, alg.lam, alg.clip_param) == (0.97, 0.9, 0.15)
    assert (alg.entropy_coef, alg.value_loss_coef, alg.max_grad_norm) == (0.003, 0.5, 0.8)
    assert (alg.num_learning_epochs, alg.num_mini_batches) == (3, 2)
    assert (alg.desired_kl, alg.schedule) == (0.02, "fixed")
    assert alg.learning_rate == 3e-4
    assert alg.optimizer.param_groups[0]["lr"] == pytest.approx(3e-4)
    assert alg.storage.num_transitions_per_env == 7
    assert runner.cfg["num_steps_per_env"] == 7 and runner.cfg["save_interval"] == 9
    assert runner.cfg["seed"] == 42  # recorded only: rsl_rl 5 itself never seeds from it
    # the networks: observation -> hidden widths -> 12 actions / 1 value, tanh between
    assert linear_widths(alg.actor) == [(env.num_obs, 24), (24, 16), (16, 12)]
    assert linear_widths(alg.critic) == [(env.num_obs, 20), (20, 1)]
    for net in (alg.actor, alg.critic):
        acts = [m for _, m in net.named_modules(remove_duplicate=False)  # one shared Tanh
                if isinstance(m, torch.nn.Tanh)]
        assert len(acts) == len(linear_widths(net)) - 1
        assert not [m for m in net.modules() if isinstance(m, torch.nn.ELU)]
    alg.act(env.get_observations())  # the action distribution exists after one act
    torch.testing.assert_close(alg.actor.output_std, torch.full((1, 12), 0.7))


@pytest.mark.parametrize(("kw", "message"), [
    ({"num_steps_per_env": 0}, r"num_steps_per_env=0 \(an int >= 1\)"),
    ({"num_learning_epochs": 2.5}, r"num_learning_epochs=2\.5 \(an int >= 1\)"),
    ({"num_mini_batches": -1}, r"num_mini_batches=-1 \(an int >= 1\)"),
    ({"gamma": 1.5}, r"gamma=1\.5 \(in \(0, 1\]\)"),
    ({"lam": 0.0}, r"lam=0\.0 \(in \(0, 1\]\)"),
    ({"gamma": float("nan")}, r"gamma=nan is not finite"),
    ({"learning_rate": float("inf")}, r"learning_rate=inf is not finite"),
    ({"learning_rate": 0.0}, r"learning_rate=0\.0 \(> 0\)"),
    ({"init_noise_std": -1.0}, r"init_noise_std=-1\.0 \(> 0\)"),
    ({"clip_param": 0.0}, r"clip_param=0\.0 \(> 0\)"),
    ({"max_grad_norm": 0.0}, r"max_grad_norm=0\.0 \(> 0\)"),
    ({"desired_kl": -0.01}, r"desired_kl=-0\.01 \(> 0\)"),
    ({"entropy_coef": -0.1}, r"entropy_coef=-0\.1 \(>= 0\)"),
    ({"value_loss_coef": -1.0}, r"value_loss_coef=-1\.0 \(>= 0\)"),
    ({"actor_hidden_dims": (64, 0)}, r"actor_hidden_dims=\(64, 0\) \(one or more positive"),
    ({"actor_hidden_dims": ()}, r"actor_hidden_dims=\(\) \(one or more positive layer widths\)"),
    ({"critic_hidden_dims": (True,)}, r"critic_hidden_dims=\(True,\) \(one or more positive"),
    ({"num_steps_per_env": True}, r"num_steps_per_env=True \(an int >= 1\)"),
    ({"gamma": "0.9"}, r"gamma='0\.9' \(a number\)"),
    ({"entropy_coef": None}, r"entropy_coef=None \(a number\)"),
    ({"activation": "leaky"}, r"activation='leaky' \(one of elu, selu"),
    ({"critic_hidden_dims": (32.0,)}, r"critic_hidden_dims=\(32\.0,\) \(one or more positive"),
    ({"schedule": "cosine"}, r"schedule='cosine' \('adaptive' or 'fixed'\)"),
])
def test_invalid_values_are_refused_naming_the_field(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=r"invalid PPOConfig: .*" + message):
        PPOConfig(**kw)


def test_every_problem_is_named_in_one_error() -> None:
    with pytest.raises(ValueError) as info:
        PPOConfig(num_mini_batches=0, gamma=float("nan"), lam=2.0, schedule="x")
    text = str(info.value)
    for name in ("num_mini_batches=0", "gamma=nan", "lam=2.0", "schedule='x'"):
        assert name in text


def test_boundary_values_are_accepted() -> None:
    PPOConfig(gamma=1.0, lam=1.0, entropy_coef=0.0, value_loss_coef=0.0, num_steps_per_env=1,
              num_learning_epochs=1, num_mini_batches=1, actor_hidden_dims=(1,))
