"""Task versions: v2 is the default, v1 (the committed v1 study's task) is one flag away, and
settings reach nested configs by dotted names."""

from __future__ import annotations

import pytest
import torch

from deimos.tasks import make_env, run_settings, task_settings
from deimos.tasks.config import CPU_REWARD_SCALES, TASK_REWARD_SCALES, EnvConfig, PhysicsConfig


def test_v2_is_the_default_and_v1_restores_legged_gyms_values() -> None:
    v2 = make_env("quad", 2, terrain="flat")
    assert v2.cfg.version == "v2" and v2.cfg.physics == PhysicsConfig()
    assert v2.cfg.reward_scales == TASK_REWARD_SCALES
    assert v2.cfg.reward_scales["collision"] == 0.0
    assert v2.cfg.reward_scales["feet_air_time"] == 0.01
    v1 = make_env("quad", 2, terrain="flat", version="v1")
    assert (v1.cfg.physics.leg_kp, v1.cfg.physics.leg_kd) == (20.0, 0.5)
    assert v1.cfg.physics.noslip_iterations == 0 and v1.mj_model.opt.noslip_iterations == 0
    assert v1.spec.action_scale == 0.25
    assert v1.cfg.reward_scales == CPU_REWARD_SCALES
    assert v1.cfg.randomization.max_push_vel_xy == 1.0
    assert v1.cfg.demote_on_timeout and v1.cfg.random_level_share == 0.0
    assert v1.cfg.terrain_heights.random_rough == (0.02, 0.08)
    # The gains reach the compiled model.
    assert v2.mj_model.actuator_gainprm[0, 0] == PhysicsConfig().leg_kp
    assert v1.mj_model.actuator_gainprm[0, 0] == 20.0
    assert v2.mj_model.opt.noslip_iterations == PhysicsConfig().noslip_iterations


def test_dotted_settings_reach_nested_configs_and_unknown_ones_are_named() -> None:
    s = task_settings("v1", {"physics.leg_kp": 30.0, "only_positive_rewards": False})
    assert s["physics"] == PhysicsConfig(leg_kp=30.0, leg_kd=0.5, noslip_iterations=0,
                                         scale_by_torque=False)
    assert s["only_positive_rewards"] is False and s["version"] == "v1"
    with pytest.raises(ValueError, match=r"unknown task version 'v9'.*'v2', 'v1'"):
        task_settings("v9")
    with pytest.raises(ValueError, match=r"PhysicsConfig has no field 'kp'.*leg_kp"):
        task_settings("v2", {"physics.kp": 1.0})
    with pytest.raises(ValueError, match="EnvConfig has no field 'gravity'"):
        task_settings("v2", {"gravity": 1.0})
    with pytest.raises(ValueError, match=r"physics\.cone='conic'"):
        make_env("quad", 1, terrain="flat", **task_settings("v2", {"physics.cone": "conic"}))


def test_a_runs_settings_come_from_its_config_and_an_old_config_means_v1() -> None:
    assert run_settings({})["version"] == "v1"
    s = run_settings({"task_version": "v2", "task_settings": {"physics.leg_kd": 1.0},
                      "reward_scales": {"orientation": -2.5}})
    assert s["physics"].leg_kd == 1.0 and s["physics"].leg_kp == PhysicsConfig().leg_kp
    assert s["reward_scales"] == {**TASK_REWARD_SCALES, "orientation": -2.5}


def test_an_env_refuses_the_state_of_another_task_version() -> None:
    v1 = make_env("quad", 2, terrain="flat", version="v1")
    v2 = make_env("quad", 2, terrain="flat")
    with pytest.raises(ValueError, match="checkpoint is of task v1, this env is task v2"):
        v2.load_state_dict(v1.state_dict())
    legacy = v1.state_dict()
    del legacy["task_version"]  # checkpoints written before versions: v1
    v1.load_state_dict(legacy)
    with pytest.raises(ValueError, match="task v1"):
        v2.load_state_dict(legacy)
    levels = v2.curriculum.levels.clone()
    v2.load_state_dict(v2.state_dict())
    assert torch.equal(v2.curriculum.levels, levels)


def test_the_version_field_is_checked() -> None:
    from deimos.tasks.env import GoalTrackingEnv

    with pytest.raises(ValueError, match="version='v0'"):
        GoalTrackingEnv(EnvConfig(num_envs=1, terrain="flat", version="v0"))


def test_torque_scaled_actions_ask_every_leg_joint_for_the_same_share_of_its_torque() -> None:
    env = make_env("quad-arm", 1, terrain="flat")  # v2 scales by torque
    scale = env.spec.action_scale
    kp = PhysicsConfig().leg_kp
    # mjlab's rule, 0.25 * tau_max / Kp: hips and thighs 23.7 N m, knees 35.55; the arm keeps 0.25.
    assert list(scale[:3]) == pytest.approx([0.25 * 23.7 / kp, 0.25 * 23.7 / kp, 0.25 * 35.55 / kp])
    assert list(scale[12:]) == [0.25] * 3
    action = torch.zeros(1, env.num_actions)
    action[0, 2] = 1.0  # one unit on the front-left knee
    env.step(action)
    target = float(env.sim.ctrl[0, 2])
    assert target == pytest.approx(env.spec.default_pos[2] + 0.25 * 35.55 / kp, rel=1e-6)


def test_a_version_sets_its_samplers_defaults_and_a_runs_own_setting_wins() -> None:
    # v1's cl judged every interaction (fresh_only=False); v2's judges only fresh goals.
    def fresh(version: str, **kwargs: object) -> bool:
        env = make_env("quad", 2, terrain="flat", sampler="cl", version=version,
                       sampler_kwargs=kwargs or None)
        return env.director.sampler.fresh_only

    assert fresh("v2") is True and fresh("v1") is False
    assert fresh("v1", fresh_only=True) is True
    # A sampler without the hyper-parameter is made without it (no unknown-name error).
    assert make_env("quad", 2, terrain="flat", sampler="uniform", version="v1").director


def test_v2s_cl_starts_at_half_the_box_with_per_group_thresholds_and_v1_keeps_its_own() -> None:
    def cl(task: str, version: str, **kwargs: object) -> object:
        return make_env(task, 2, terrain="flat", sampler="cl", version=version,
                        sampler_kwargs=kwargs or None).director.sampler

    arm = cl("quad-arm", "v2")
    assert arm.fractions.tolist() == pytest.approx([0.5, 0.5])
    assert arm.reward_threshold.tolist() == pytest.approx([0.7, 0.6])  # base, arm
    assert cl("quad", "v2").reward_threshold.tolist() == pytest.approx([0.7])  # no arm group
    old = cl("quad-arm", "v1")
    assert old.fractions.tolist() == pytest.approx([0.2, 0.2])
    assert old.reward_threshold.tolist() == pytest.approx([0.8, 0.8])
    # A run's own threshold, one for every group, wins over the version's per-group default.
    assert cl("quad-arm", "v2", reward_threshold=0.8).reward_threshold.tolist() == \
        pytest.approx([0.8, 0.8])


def test_sampler_settings_are_the_runs_over_the_versions_defaults_for_the_tasks_groups() -> None:
    from deimos.tasks.config import sampler_settings

    arm, quad = EnvConfig(task="quad-arm"), EnvConfig(task="quad")
    assert sampler_settings(arm, "cl") == {"initial_fraction": 0.5,
                                           "reward_threshold": {"base": 0.7, "arm": 0.6}}
    assert sampler_settings(quad, "cl", {"step": 0.2}) == {
        "initial_fraction": 0.5, "reward_threshold": {"base": 0.7}, "step": 0.2}
    assert sampler_settings(arm, "uniform") == {}  # it takes none of cl's hyper-parameters
    # Each EnvConfig has its own copy of the nested default: changing one changes no other.
    arm.sampler_defaults["reward_threshold"]["base"] = 0.1
    assert EnvConfig().sampler_defaults["reward_threshold"]["base"] == 0.7


@pytest.mark.parametrize(("task", "threshold", "phrase"), [
    ("quad-arm", {"base": 0.7}, "has no value for quad-arm's group 'arm'"),
    ("quad", {"base": 0.7, "amr": 0.6}, "names unknown goal groups 'amr'"),
])
def test_a_per_group_default_that_does_not_fit_the_task_is_refused_by_name(
        task: str, threshold: dict[str, float], phrase: str) -> None:
    with pytest.raises(ValueError, match=rf"sampler_defaults\['reward_threshold'\] {phrase}"):
        make_env(task, 2, terrain="flat", sampler="cl",
                 sampler_defaults={"initial_fraction": 0.5, "reward_threshold": threshold})


def test_a_nan_goal_period_is_named_once_not_called_longer_than_an_episode() -> None:
    from deimos.tasks.config import env_config_problems, goal_period_problem

    cfg = EnvConfig(goal_period=float("nan"))
    assert goal_period_problem(cfg) is None
    assert [p for p in env_config_problems(cfg) if "goal_period" in p] == \
        ["goal_period=nan (> 0)"]
    assert goal_period_problem(EnvConfig(goal_period=30.0)).startswith("goal_period=30 s is longer")
