"""The quad-arm stands: still on flat ground, and under noisy actions with training randomisation.

Task v2's legs (Kp 50, Kd 2, noslip) hold the trunk; task v1's (legged_gym's A1 gains, MuJoCo's
contact defaults) let it sag and, under noise, crash most robots: the reason for v2.
"""

from __future__ import annotations

import math

import pytest
import torch

from deimos.tasks import NoiseConfig, evaluation_overrides, make_env


def stand_still(version: str) -> tuple[int, float, float, float]:
    """16 robots, zero action, 20 s: crashes, min and max height share of the last 5 s, pitch."""
    env = make_env("quad-arm", 16, terrain="flat", version=version, **evaluation_overrides())
    zero = torch.zeros(16, env.num_actions)
    crashes, heights, pitch = 0, [], 0.0
    steps = env.max_episode_length - 1  # 20 s, the episode's last step before its time-out
    for k in range(steps):
        _, _, done, extras = env.step(zero)
        crashes += int((done & ~extras["time_outs"]).sum())
        if k >= steps - 250:
            heights.append(env.state["base_height"] / env.spec.trunk_height)
            g = env.state["projected_gravity"]
            pitch = max(pitch, math.degrees(float(torch.atan2(g[:, 0], -g[:, 2]).abs().max())))
    h = torch.stack(heights)
    return crashes, float(h.min()), float(h.max()), pitch


def noisy_crash_share(version: str, seed: int = 0) -> float:
    """The share of 20 robots that crash within 20 s of Gaussian actions of std 0.5."""
    env = make_env("quad-arm", 20, terrain="flat", version=version, seed=seed,
                   noise=NoiseConfig(enabled=False))
    gen = torch.Generator().manual_seed(seed)
    ever = torch.zeros(20, dtype=torch.bool)
    for _ in range(env.max_episode_length - 1):
        _, _, done, extras = env.step(torch.randn(20, env.num_actions, generator=gen) * 0.5)
        ever |= done & ~extras["time_outs"]
    return float(ever.float().mean())


def test_the_quad_arm_stands_still_at_its_height_and_level() -> None:
    crashes, low, high, pitch = stand_still("v2")
    assert crashes == 0
    assert 0.9 <= low <= high <= 1.1, (low, high)
    assert pitch < 5.0


def test_v1_sags_nose_down() -> None:
    _, _, high, pitch = stand_still("v1")
    assert high < 0.75  # the trunk sits at about 0.7 of its standing height
    assert pitch > 8.0


@pytest.mark.parametrize("seed", [0, 1])
def test_noisy_actions_under_training_randomisation_crash_few(seed: int) -> None:
    assert noisy_crash_share("v2", seed) <= 0.10


def test_v1_crashes_most_robots_under_the_same_noise() -> None:
    assert noisy_crash_share("v1") >= 0.5
