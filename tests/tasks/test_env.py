import math

import numpy as np
import pytest
import torch
from rsl_rl.env import VecEnv

import deimos
from deimos.tasks import evaluation_overrides
from deimos.tasks.config import (
    CPU_REWARD_SCALES,
    GOAL_TERMS,
    PAPER_REWARD_SCALES,
    TASK_REWARD_SCALES,
)
from deimos.tasks.events import _FOOTPRINT

EVAL = evaluation_overrides()


def env_for(task: str = "quad", num_envs: int = 4, **kw):  # type: ignore[no-untyped-def]
    opts = {"terrain": "flat", **EVAL, **kw}
    return deimos.make_env(task, num_envs, **opts)


@pytest.mark.parametrize(("task", "obs_dim", "goal_dim", "groups"),
                         [("quad", 237, 3, ["base"]), ("quad-arm", 252, 6, ["base", "arm"])])
def test_env_speaks_vecenv_with_documented_shapes(task: str, obs_dim: int, goal_dim: int,
                                                   groups: list[str]) -> None:
    env = env_for(task)
    assert isinstance(env, VecEnv)
    obs = env.get_observations()
    assert obs["policy"].shape == (4, obs_dim) and obs["critic"].shape == (4, obs_dim)
    assert env.goal_space.dim == goal_dim and list(env.goal_space.groups) == groups
    assert env.director.goals.shape == (4, goal_dim)
    assert env.mj_model.nu == env.num_actions
    obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert rew.shape == (4,) and done.dtype == torch.bool
    assert extras["time_outs"].shape == (4,)


def test_robot_stands_at_zero_action_for_five_seconds() -> None:
    env = env_for("quad-arm", goal_period=100.0)
    for _ in range(250):
        _, _, done, _ = env.step(torch.zeros(4, env.num_actions))
        assert not bool(done.any())
    assert env.crash_count == 0


def test_goal_changes_exactly_every_t_steps_and_at_resets() -> None:
    env = env_for("quad", goal_period=0.1)  # 5 control steps
    assert env.cfg.goal_period_steps == 5
    last = env.director.goals.clone()
    changes = []
    for t in range(1, 13):
        env.step(torch.zeros(4, env.num_actions))
        goals = env.director.goals
        if not torch.equal(goals[0], last[0]):
            changes.append(t)
        last = goals.clone()
    assert changes == [5, 10]
    # The command part of the observation follows the goal (vx, vy scaled by 2).
    obs = env.get_observations()["policy"]
    torch.testing.assert_close(obs[:, env.observations.columns("commands")][:, :2],
                               env.director.goals[:, :2] * 2.0)


def test_trunk_on_the_ground_is_a_crash_on_the_next_step() -> None:
    env = env_for("quad")
    env.sim.qpos[1, 2] = 0.03  # env 1: trunk box (half-height 0.05) into the ground
    observed = []
    original = env.director.sampler.observe
    env.director.sampler.observe = lambda b: (observed.append(b), original(b))
    _, _, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [False, True, False, False]
    assert not bool(extras["time_outs"].any())
    assert len(observed) == 1 and observed[0].crashed.tolist() == [True]
    # The crashed env was reset onto its spawn point and got a first goal.
    assert env.episode_length_buf[1] == 0 and float(env.sim.qpos[1, 2]) > 0.3


def test_tilt_past_the_limit_is_a_crash() -> None:
    env = env_for("quad")
    angle = math.radians(80)  # roll 80 degrees, limit 60
    env.sim.qpos[2, 3:7] = [math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0]
    env.sim.qpos[2, 2] = 1.0  # in the air, no contact: only the tilt rule can fire
    _, _, done, _ = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [False, False, True, False]


def test_time_out_is_separate_from_crashes() -> None:
    env = env_for("quad", episode_length_s=0.2, goal_period=10.0)  # 10 control steps
    for t in range(1, 11):
        _, _, done, extras = env.step(torch.zeros(4, env.num_actions))
        assert bool(done.all()) == (t == 10)
    assert extras["time_outs"].all()
    stats = env.update_director()
    assert stats["director/censored"] == 4  # windows cut by the time-out before T
    assert stats["director/crash_fraction"] == 0.0


def test_goal_reward_handed_to_the_director_is_the_tracking_terms() -> None:
    env = env_for("quad-arm", goal_period=0.04)  # windows of 2 steps
    seen = []
    original = env.director.sampler.observe
    env.director.sampler.observe = lambda b: (seen.append(b), original(b))
    for _ in range(2):
        env.step(torch.zeros(4, env.num_actions))
    batch = seen[-1]
    assert batch.goal_reward.shape == (4, 2)
    # Each step's group reward lies in [0, sum of the group's scales * dt].
    for k, group in enumerate(["base", "arm"]):
        top = sum(env.cfg.reward_scales[t] for t in GOAL_TERMS[group]) * env.cfg.control_dt
        assert bool((batch.goal_reward[:, k] >= 0).all())
        assert bool((batch.goal_reward[:, k] <= top + 1e-6).all())


def test_default_reward_scales_are_the_papers_with_base_tracking_times_one_and_a_half() -> None:
    # v1's scales: the paper's, base tracking x 1.5; v2's: v1's without the collision penalty
    # and with Isaac Lab's air-time weight.
    tracking = {"tracking_lin_vel": 1.5, "tracking_ang_vel": 0.75}
    assert {t: CPU_REWARD_SCALES[t] for t in tracking} == tracking
    assert {t: s for t, s in CPU_REWARD_SCALES.items() if t not in tracking} == {
        t: s for t, s in PAPER_REWARD_SCALES.items() if t not in tracking}
    gait = {"collision": 0.0, "feet_air_time": 0.01}
    assert TASK_REWARD_SCALES == {**CPU_REWARD_SCALES, **gait}
    env = env_for("quad-arm")
    assert env.cfg.reward_scales == TASK_REWARD_SCALES
    # the goal-reward maxima per step: base (1.5 + 0.75) x 0.02 s, arm the paper's 0.5 x 0.02 s
    torch.testing.assert_close(env.max_goal_reward.cpu(), torch.tensor([0.045, 0.01]))


def test_same_seed_gives_identical_trajectories() -> None:
    def run(seed: int) -> torch.Tensor:
        env = deimos.make_env("quad", 6, terrain="easy", seed=seed, sampler="deimos",
                              goal_period=0.2)
        gen = torch.Generator().manual_seed(0)
        for _ in range(30):
            obs, *_ = env.step(torch.randn((6, 12), generator=gen) * 0.5)
        return obs["policy"]
    a, b = run(3), run(3)
    assert torch.equal(a, b)
    assert not torch.equal(a, run(4))


def test_progress_is_the_walk_along_the_commanded_direction() -> None:
    env = env_for("quad", 3, goal_period=100.0)
    # commands (m/s): +x, -y at half speed, and the oblique (0.6, 0.8)
    env.director._goals[:, :3] = torch.tensor([[1.0, 0.0, 0.0], [0.0, -0.5, 0.0],
                                               [0.6, 0.8, 0.0]])
    direction = torch.tensor([[1.0, 0.0], [0.0, -1.0], [0.6, 0.8]])
    env.curriculum.progress[:] = 0.0
    env.curriculum.commanded_distance[:] = 0.0
    dt, steps = env.cfg.control_dt, 5
    expected = torch.zeros(3)
    for _ in range(steps):
        env.sim.qvel[:, :2] = [1.0, 0.0]  # every base is thrown forwards (world x = body x)
        env.step(torch.zeros(3, env.num_actions))
        v = env.state["base_lin_vel"][:, :2]  # the body-frame velocity after the step
        expected += (v * direction).sum(dim=1) * dt
    assert (v[:, 0] > 0.5).all(), "the thrown bases must still move forwards"
    torch.testing.assert_close(env.curriculum.progress, expected)
    torch.testing.assert_close(env.curriculum.commanded_distance,
                               torch.tensor([1.0, 0.5, 1.0]) * dt * steps)
    # forwards along +x counts fully, across -y hardly, along the oblique by about 0.6
    progress = env.curriculum.progress
    assert progress[0] > 0.5 * dt * steps
    assert progress[1].abs() < 0.2 * progress[0]
    assert 0.4 * progress[0] < progress[2] < 0.8 * progress[0]


def test_walking_off_the_map_ends_the_episode_as_a_time_out() -> None:
    env = env_for("quad")
    x_edge = env.terrain.origin[0] + 0.5  # inside the 1 m margin of the map's edge
    env.sim.qpos[0, 0] = x_edge
    _, _, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [True, False, False, False]
    assert extras["time_outs"].tolist() == [True, False, False, False]


def test_new_goals_reach_the_observation_on_the_step_they_are_drawn() -> None:
    env = env_for("quad", goal_period=0.1)
    for _ in range(12):
        obs, *_ = env.step(torch.zeros(4, env.num_actions))
        torch.testing.assert_close(obs["policy"][:, env.observations.columns("commands")],
                                   env.commands * env.command_obs_scale)


def test_first_interaction_state_shows_the_initial_goal() -> None:
    env = env_for("quad", episode_length_s=0.1)
    seen = []
    original = env.director.reset
    env.director.reset = lambda ids, s: (seen.append(s.clone()), original(ids, s))[1]
    for _ in range(5):
        env.step(torch.zeros(4, env.num_actions))
    assert seen, "the time-out must have reset the envs"
    commands = seen[-1][:, env.observations.columns("commands")]
    torch.testing.assert_close(commands, torch.zeros(4, 3))  # centre goal = stand


def test_ground_friction_randomisation_reaches_the_contacts() -> None:
    import mujoco

    env = deimos.make_env("quad", 3, terrain="flat")  # training randomisation on
    for _ in range(10):  # the robots spawn above the ground: let them land
        env.step(torch.zeros(3, env.num_actions))
    for i in range(3):
        data = env.sim.batch.get_data(i)
        mu = env.sim.ground_friction[i, env.sim.terrain_geom, 0]
        mujoco.mj_forward(env.sim.batch.get_model(i), data)
        frictions = {round(float(c.friction[0]), 6) for c in data.contact[:data.ncon]}
        assert frictions == {round(float(mu), 6)}


def test_bad_actions_and_config_are_named() -> None:
    env = env_for("quad")
    with pytest.raises(ValueError, match=r"expected \(4, 12\)"):
        env.step(torch.zeros(4, 15))
    bad = torch.zeros(4, 12)
    bad[2, 0] = float("nan")
    with pytest.raises(ValueError, match=r"env ids \[2\]"):
        env.step(bad)
    with pytest.raises(ValueError, match="terrain='steep'"):
        deimos.make_env("quad", 2, terrain="steep")
    with pytest.raises(ValueError, match="reward_scales has unknown terms"):
        deimos.make_env("quad", 2, reward_scales={"jump": 1.0})
    with pytest.raises(ValueError, match=r"gait_clock_hz=-1\.0"):
        deimos.make_env("quad", 2, gait_clock_hz=-1.0)


def test_terrain_presets_place_robots_on_tiles() -> None:
    env = deimos.make_env("quad", 18, terrain="medium", **EVAL)
    levels = {env.terrain.levels[i] for i in env.curriculum.levels.tolist()}
    assert levels == {4, 5, 6}
    assert set(env.curriculum.types.tolist()) == set(range(6))
    # Spawned 3 cm above standing height over the highest ground under the footprint.
    x, y = env.sim.qpos[:, :1], env.sim.qpos[:, 1:2]
    footprint = env.terrain.height_at(x + _FOOTPRINT[0], y + _FOOTPRINT[1]).max(axis=1)
    np.testing.assert_allclose(env.sim.qpos[:, 2] - footprint, env.spec.trunk_height + 0.03,
                               atol=1e-4)
    centre = env.terrain.height_at(env.sim.qpos[:, 0], env.sim.qpos[:, 1])
    assert np.all(env.sim.qpos[:, 2] - centre >= env.spec.trunk_height + 0.03 - 1e-4)


def test_two_iteration_rsl_rl_training_smoke() -> None:
    from rsl_rl.runners import OnPolicyRunner

    env = deimos.make_env("quad-arm", 16, terrain="curriculum", sampler="deimos")
    cfg = {
        "num_steps_per_env": 8, "save_interval": 100, "seed": 0,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2},
        "actor": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu",
                  "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 1.0}},
        "critic": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu"},
    }
    runner = OnPolicyRunner(env, cfg, log_dir=None, device="cpu")
    update = runner.alg.update

    def update_with_director():  # type: ignore[no-untyped-def]
        losses = update()
        env.update_director()
        return losses
    runner.alg.update = update_with_director
    runner.learn(num_learning_iterations=2)
    assert runner.current_learning_iteration == 1
    assert env.director.update()["director/goal_changes"] >= 0


def test_goals_map_affinely_to_physical_commands() -> None:
    env = env_for("quad-arm", lin_vel_range=1.5, yaw_rate_range=0.5)
    env.director._goals[0] = torch.tensor([1.0, -1.0, 1.0, -1.0, 1.0, 0.0])
    cmd = env.commands[0]
    lo, hi = env.cfg.ee_low, env.cfg.ee_high
    expected = [1.5, -1.5, 0.5, lo[0], hi[1], (lo[2] + hi[2]) / 2]
    torch.testing.assert_close(cmd, torch.tensor(expected))


def test_strong_push_is_a_crash_on_the_next_step() -> None:
    env = env_for("quad")
    env.sim.qvel[3, 3] = 80.0  # a violent roll kick (rad/s, body frame): > 60 deg within 20 ms
    _, _, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [False, False, False, True]
    assert not bool(extras["time_outs"].any())


def test_gait_clock_ends_the_observation_and_restarts_with_the_episode() -> None:
    env = env_for("quad", gait_clock_hz=2.5)
    assert torch.equal(env.get_observations()["policy"][:, -2:],
                       torch.tensor([[0.0, 1.0]] * 4))  # phase 0 at the spawn
    for k in range(1, 4):
        obs, *_ = env.step(torch.zeros(4, 12))
        phase = 2 * math.pi * 2.5 * 0.02 * k  # 50 Hz control
        expected = torch.tensor([[math.sin(phase), math.cos(phase)]] * 4)
        torch.testing.assert_close(obs["policy"][:, -2:], expected)
    env.reset_envs(torch.tensor([1]))
    assert torch.equal(env.obs[1, -2:], torch.tensor([0.0, 1.0]))
    assert env_for("quad", gait_clock_hz=0.0).num_obs == 235  # the paper's observation


def test_observation_noise_follows_the_layout_with_legged_gym_scales() -> None:
    from deimos.tasks import NoiseConfig

    clean = env_for("quad-arm", 64)
    noisy = env_for("quad-arm", 64, noise=NoiseConfig(enabled=True))
    assert [b for b, _, _ in clean.obs_layout] == [
        "base_lin_vel", "base_ang_vel", "projected_gravity", "commands", "dof_pos", "dof_vel",
        "actions", "ee_pos", "height_scan", "gait_clock"]
    zero = torch.zeros(64, clean.num_actions)
    for _ in range(3):  # noise changes observations only: the two envs' states stay equal
        a, *_ = clean.step(zero)
        b, *_ = noisy.step(zero)
    torch.testing.assert_close(noisy.state["qpos"], clean.state["qpos"])
    dev = (b["policy"] - a["policy"]).abs()
    # Half-widths by hand: noise_scales x observation scale (legged_gym's noise vector).
    expected = {"base_lin_vel": 0.1 * 2.0, "base_ang_vel": 0.2 * 0.25,
                "projected_gravity": 0.05, "commands": 0.0, "dof_pos": 0.01 * 1.0,
                "dof_vel": 1.5 * 0.05, "actions": 0.0, "ee_pos": 0.01, "height_scan": 0.1 * 5.0,
                "gait_clock": 0.0}
    start = 0
    for block, width, _ in clean.obs_layout:
        cols = dev[:, start:start + width]
        bound = expected[block]
        if bound == 0.0:
            assert float(cols.max()) == 0.0, block
        else:  # uniform in [-bound, bound]: never beyond it, and 64 draws come close to it
            assert float(cols.max()) <= bound * (1 + 1e-5), block
            assert float(cols.max(dim=0).values.min()) > 0.8 * bound, block
        start += width
    assert start == clean.num_obs == 252
