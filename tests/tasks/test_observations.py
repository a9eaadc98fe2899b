"""ObservationBuilder: the layout table, column ranges, scaling, clipping, noise, height scan."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from deimos.tasks.config import EnvConfig, NoiseConfig
from deimos.tasks.models import RobotSpec, robot_spec
from deimos.tasks.observations import ObservationBuilder
from deimos.tasks.terrain import Terrain, make_terrain

CPU = torch.device("cpu")
NO_NOISE = NoiseConfig(enabled=False)
SCAN = 17 * 11  # the height-scan grid of EnvConfig


def plane(height: float, step_at: float | None = None, step: float = 0.0) -> Terrain:
    """A 5 m x 5 m map centred on the origin at ``height``; ``+ step`` where x >= ``step_at``."""
    heights = np.full((51, 51), height, dtype=np.float32)  # sample i at x = -2.5 + 0.1 i
    if step_at is not None:
        xs = -2.5 + 0.1 * np.arange(51)
        heights[xs >= step_at] += step
    return Terrain(heights=heights, origin=(-2.5, -2.5), horizontal_scale=0.1, levels=(0,),
                   types=("flat",), tile_centres=np.zeros((1, 1, 3)), tile_size=5.0)


def builder(task: str = "quad", terrain: Terrain | None = None,
            **overrides: object) -> tuple[ObservationBuilder, RobotSpec, EnvConfig]:
    cfg = replace(EnvConfig(), task=task, **{"noise": NO_NOISE, **overrides})
    spec = robot_spec(task)
    goal_dim = 6 if spec.has_arm else 3
    default = torch.as_tensor(spec.default_pos, dtype=torch.float32)
    obs = ObservationBuilder(cfg, spec, goal_dim, terrain or make_terrain("flat"), default, CPU)
    return obs, spec, cfg


def upright(num_envs: int, xyz: tuple[float, float, float], yaw: float = 0.0
            ) -> dict[str, torch.Tensor]:
    """Base pose rows for the height scan: position ``xyz``, turned by ``yaw``."""
    quat = torch.tensor([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    return {"quat": quat.expand(num_envs, 4).clone(),
            "base_pos": torch.tensor(xyz).expand(num_envs, 3).clone()}


def state(spec: RobotSpec, num_envs: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A hand-made read_state() batch: random physical values, bases 0.6 m over flat ground."""
    g = torch.Generator().manual_seed(seed)
    nj = spec.num_joints

    def r(*shape: int) -> torch.Tensor:
        return torch.rand(shape, generator=g) * 2 - 1
    default = torch.as_tensor(spec.default_pos, dtype=torch.float32)
    return {"base_lin_vel": r(num_envs, 3), "base_ang_vel": r(num_envs, 3) * 2,
            "projected_gravity": r(num_envs, 3) * 0.1 + torch.tensor([0.0, 0.0, -1.0]),
            "dof_pos": default + r(num_envs, nj) * 0.3, "dof_vel": r(num_envs, nj) * 10,
            "ee_pos": r(num_envs, 3) * 0.4 if spec.has_arm else None,
            **upright(num_envs, (0.0, 0.0, 0.6))}


BASE_BLOCKS = ["base_lin_vel", "base_ang_vel", "projected_gravity", "commands", "dof_pos",
               "dof_vel", "actions"]


@pytest.mark.parametrize(("task", "clock_hz", "widths", "num_obs"), [
    ("quad", 2.5, [3, 3, 3, 3, 12, 12, 12, SCAN, 2], 237),
    ("quad", 0.0, [3, 3, 3, 3, 12, 12, 12, SCAN], 235),
    ("quad-arm", 2.5, [3, 3, 3, 6, 15, 15, 15, 3, SCAN, 2], 252),
    ("quad-arm", 0.0, [3, 3, 3, 6, 15, 15, 15, 3, SCAN], 250),
])
def test_layout_orders_and_sizes_the_blocks(task: str, clock_hz: float, widths: list[int],
                                            num_obs: int) -> None:
    obs, _, _ = builder(task, gait_clock_hz=clock_hz)
    names = BASE_BLOCKS + (["ee_pos"] if task == "quad-arm" else []) + ["height_scan"]
    names += ["gait_clock"] if clock_hz > 0 else []
    assert [(b, w) for b, w, _ in obs.layout] == list(zip(names, widths, strict=True))
    assert obs.num_obs == sum(widths) == num_obs  # the widths documented in test_env.py


@pytest.mark.parametrize("task", ["quad", "quad-arm"])
def test_columns_tile_the_observation_in_layout_order(task: str) -> None:
    obs, _, _ = builder(task)
    start = 0
    for block, width, _ in obs.layout:
        assert obs.columns(block) == slice(start, start + width), block
        start += width
    assert start == obs.num_obs


def test_an_unknown_block_is_a_key_error_naming_the_known_blocks() -> None:
    quad, _, _ = builder("quad")
    with pytest.raises(KeyError, match=r"no observation block 'ee_pos'.*base_lin_vel, "
                                       r"base_ang_vel.*height_scan, gait_clock"):
        quad.columns("ee_pos")  # only the arm task has it
    arm, _, _ = builder("quad-arm")
    assert arm.columns("ee_pos") == slice(9 + 6 + 3 * 15, 9 + 6 + 3 * 15 + 3)


def test_layout_noise_is_legged_gyms_noise_scales_times_the_block_scale() -> None:
    obs, _, _ = builder("quad-arm", noise=NoiseConfig(level=0.5))  # level is applied later
    assert {b: n for b, _, n in obs.layout} == pytest.approx({
        "base_lin_vel": 0.1 * 2.0, "base_ang_vel": 0.2 * 0.25, "projected_gravity": 0.05,
        "commands": 0.0, "dof_pos": 0.01 * 1.0, "dof_vel": 1.5 * 0.05, "actions": 0.0,
        "ee_pos": 0.01, "height_scan": 0.1 * 5.0, "gait_clock": 0.0})


@pytest.mark.parametrize("task", ["quad", "quad-arm"])
def test_build_without_noise_is_the_scaled_blocks(task: str) -> None:
    obs, spec, cfg = builder(task, lin_vel_scale=2.0, ang_vel_scale=0.25, dof_pos_scale=3.0,
                             dof_vel_scale=0.05, height_scale=5.0, gait_clock_hz=2.5)
    e, nj = 3, spec.num_joints
    st = state(spec, e)
    commands = torch.arange(e * (6 if spec.has_arm else 3), dtype=torch.float32).view(e, -1)
    actions = torch.linspace(-2, 2, e * nj).view(e, nj)
    steps = torch.tensor([0, 5, 10])  # 0.1 s per 5 steps at 2.5 Hz: a quarter turn each
    out = obs.build(st, commands, actions, steps, torch.Generator().manual_seed(0))
    assert out.shape == (e, obs.num_obs)
    default = torch.as_tensor(spec.default_pos, dtype=torch.float32)
    expected = {
        "base_lin_vel": st["base_lin_vel"] * 2.0, "base_ang_vel": st["base_ang_vel"] * 0.25,
        "projected_gravity": st["projected_gravity"], "commands": commands,
        "dof_pos": (st["dof_pos"] - default) * 3.0, "dof_vel": st["dof_vel"] * 0.05,
        "actions": actions,
        "height_scan": torch.full((e, SCAN), (0.6 - 0.5 - 0.0) * 5.0),  # flat ground at 0
        "gait_clock": torch.tensor([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0]])}
    if spec.has_arm:
        expected["ee_pos"] = st["ee_pos"]
    assert set(expected) == {b for b, _, _ in obs.layout}
    for block, value in expected.items():
        torch.testing.assert_close(out[:, obs.columns(block)], value, msg=block)
    assert cfg.noise.enabled is False


def test_build_clamps_at_clip_observations() -> None:
    obs, spec, _ = builder("quad", clip_observations=1.5)
    st = state(spec, 2)
    st["base_lin_vel"] = torch.tensor([[10.0, -10.0, 0.25], [0.7, -0.7, 0.0]])  # x 2
    commands = torch.tensor([[3.0, -3.0, 1.5], [-1.5, 0.0, 1.0]])
    out = obs.build(st, commands, torch.zeros(2, 12), torch.zeros(2, dtype=torch.long),
                    torch.Generator())
    torch.testing.assert_close(out[:, obs.columns("base_lin_vel")],
                               torch.tensor([[1.5, -1.5, 0.5], [1.4, -1.4, 0.0]]))
    torch.testing.assert_close(out[:, obs.columns("commands")],
                               torch.tensor([[1.5, -1.5, 1.5], [-1.5, 0.0, 1.0]]))
    assert float(out.abs().max()) <= 1.5


def noisy_and_clean(level: float, seed: int, e: int = 256) -> tuple[ObservationBuilder,
                                                                    torch.Tensor, torch.Tensor]:
    noisy, spec, _ = builder("quad-arm", noise=NoiseConfig(enabled=True, level=level))
    clean, _, _ = builder("quad-arm")
    st = state(spec, e)
    inputs = torch.Generator().manual_seed(1)  # the same commands and actions every call
    commands, actions = torch.rand(e, 6, generator=inputs), torch.rand(e, 15, generator=inputs)
    args = (st, commands, actions, torch.arange(e))
    a = noisy.build(*args, torch.Generator().manual_seed(seed))
    b = clean.build(*args, torch.Generator().manual_seed(seed))
    return noisy, a, b


def test_noise_stays_within_each_columns_half_width_times_the_level() -> None:
    level = 0.5
    obs, noisy, clean = noisy_and_clean(level, seed=0)
    dev = (noisy - clean).abs()
    for block, _, half_width in obs.layout:
        cols = dev[:, obs.columns(block)]
        bound = half_width * level
        if block in ("commands", "actions", "gait_clock"):
            assert bound == 0.0 and float(cols.max()) == 0.0, block
        else:  # uniform in [-bound, bound]: never beyond, and 256 draws come close to it
            assert float(cols.max()) <= bound * (1 + 1e-5) + 1e-7, block
            assert float(cols.max(dim=0).values.min()) > 0.9 * bound, block


def test_the_same_seed_gives_the_same_noise() -> None:
    _, a, _ = noisy_and_clean(1.0, seed=4)
    _, b, _ = noisy_and_clean(1.0, seed=4)
    _, c, _ = noisy_and_clean(1.0, seed=5)
    assert torch.equal(a, b)
    assert not torch.equal(a, c)


@pytest.mark.parametrize("ground", [0.0, 0.3, -0.7])
def test_height_scan_is_zero_half_a_metre_above_flat_ground(ground: float) -> None:
    obs, _, _ = builder("quad", plane(ground), height_scale=5.0)
    for yaw in (0.0, 1.0, math.pi):
        st = upright(2, (0.3, -0.2, ground + 0.5), yaw)
        torch.testing.assert_close(obs.height_scan(st), torch.zeros(2, SCAN), atol=1e-5, rtol=0)
    st = upright(1, (0.0, 0.0, ground + 0.5 + 0.12))
    torch.testing.assert_close(obs.height_scan(st), torch.full((1, SCAN), 0.12 * 5.0))


def test_height_scan_is_clipped_to_one_metre_times_the_scale() -> None:
    obs, _, _ = builder("quad", plane(0.3), height_scale=5.0)
    high = obs.height_scan(upright(1, (0.0, 0.0, 0.3 + 0.5 + 2.5)))
    low = obs.height_scan(upright(1, (0.0, 0.0, 0.3 + 0.5 - 1.8)))
    assert high.tolist() == [[5.0] * SCAN] and low.tolist() == [[-5.0] * SCAN]


def test_height_scan_turns_with_the_base_yaw() -> None:
    # ground 0 for x < 0.05, 0.2 m higher from x = 0.1 on; the base at x = 0 looks along +x
    obs, _, cfg = builder("quad", plane(0.0, step_at=0.05, step=0.2), height_scale=5.0)
    px = torch.tensor(cfg.height_scan_x).repeat_interleave(len(cfg.height_scan_y))
    ahead = obs.height_scan(upright(1, (0.0, 0.0, 0.6)))[0]
    behind = obs.height_scan(upright(1, (0.0, 0.0, 0.6), yaw=math.pi))[0]
    # z - 0.5 - h: 0.1 over the low ground, -0.1 over the step, times 5
    torch.testing.assert_close(ahead, torch.where(px > 0.05, -0.5, 0.5))
    torch.testing.assert_close(behind, torch.where(px < -0.05, -0.5, 0.5))
