import mujoco
import mujoco.batch
import numpy as np
import pytest

from deimos.tasks.models import build_model, robot_spec
from deimos.tasks.terrain import make_terrain


def _stand(task: str, seconds: float, nsim: int = 2) -> tuple[mujoco.MjModel, np.ndarray, dict]:
    model, spec = build_model(task)
    batch = mujoco.batch.Batch(model, nsim=nsim, nthread=1)
    qpos, ctrl = batch.bind("qpos"), batch.bind("ctrl")
    sensors = batch.bind("sensordata")
    qpos[:, 7:] = spec.default_pos
    ctrl[:] = spec.default_pos  # zero action: targets at the default pose
    batch.forward()
    trunk_hits = 0.0
    for _ in range(int(seconds / 0.02)):
        batch.step(nstep=4)
        trunk_hits += float(sensors[:, model.sensor("trunk_contact").adr[0]].sum())
    return model, qpos.copy(), {"trunk_hits": trunk_hits, "sensors": sensors.copy()}


@pytest.mark.parametrize(("task", "nu", "mass"), [("quad", 12, (12.0, 13.5)),
                                                  ("quad-arm", 15, (14.0, 15.5))])
def test_models_compile_with_go1_scale(task: str, nu: int, mass: tuple[float, float]) -> None:
    model, spec = build_model(task)
    assert model.nu == nu == spec.num_joints
    assert mass[0] < model.body_subtreemass[model.body("trunk").id] < mass[1]
    assert model.opt.timestep == 0.005
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], spec.torque_limit)
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], spec.kp)


def test_arm_is_two_kilograms_with_half_a_metre_reach() -> None:
    model, _ = build_model("quad-arm")
    arm_mass = sum(model.body_mass[model.body(b).id] for b in ("arm_base", "arm_upper",
                                                                  "arm_lower"))
    assert arm_mass == pytest.approx(2.0)
    data = mujoco.MjData(model)
    data.qpos[model.joint("arm_shoulder").qposadr[0]] = 0.0
    data.qpos[model.joint("arm_elbow").qposadr[0]] = 0.0
    mujoco.mj_forward(model, data)
    reach = np.linalg.norm(data.site("ee").xpos - data.body("arm_upper").xpos)
    assert reach == pytest.approx(0.5, abs=0.01)


@pytest.mark.parametrize("task", ["quad", "quad-arm"])
def test_robot_stands_for_five_seconds_under_zero_action(task: str) -> None:
    model, qpos, info = _stand(task, 5.0)
    assert info["trunk_hits"] == 0
    assert np.all(qpos[:, 2] > 0.2)  # trunk centre stays up (standing height 0.33 m)
    # Upright: the trunk z axis is within 10 degrees of vertical.
    for q in qpos[:, 3:7]:
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        assert mat[8] > np.cos(np.radians(10))
    # All four feet touch the ground.
    feet = [model.sensor(f"{leg}_foot_contact").adr[0] for leg in ("FL", "FR", "RL", "RR")]
    assert np.all(info["sensors"][:, feet] > 0)


@pytest.mark.parametrize("task", ["quad", "quad-arm"])
def test_trunk_on_the_ground_is_reported_on_the_next_step(task: str) -> None:
    model, spec = build_model(task)
    data = mujoco.MjData(model)
    data.qpos[2] = 0.04  # trunk half-height is 0.05: the box intersects the ground
    data.qpos[7:] = spec.default_pos
    mujoco.mj_step(model, data)
    assert data.sensor("trunk_contact").data[0] > 0


def test_unknown_task_and_bad_heights_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown task 'dog'"):
        robot_spec("dog")
    with pytest.raises(ValueError, match="heights"):
        build_model("quad", np.array([[0.0, np.nan], [0.0, 0.0]]))


def test_mujoco_heightfield_matches_terrain_heights() -> None:
    terrain = make_terrain("medium", seed=3)
    model, _ = build_model("quad", terrain.heights, terrain.horizontal_scale)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    nx, ny = terrain.heights.shape
    err = []
    for _ in range(300):
        x = rng.uniform(terrain.origin[0], terrain.origin[0] + (nx - 1) * 0.1)
        y = rng.uniform(terrain.origin[1], terrain.origin[1] + (ny - 1) * 0.1)
        geom = np.zeros(1, dtype=np.int32)
        dist = mujoco.mj_ray(model, data, np.array([x, y, 10.0]), np.array([0, 0, -1.0]), None,
                             1, model.body("trunk").id, geom)
        err.append(abs(10.0 - dist - float(terrain.height_at(np.array(x), np.array(y)))))
    # MuJoCo interpolates between samples; the nearest-sample lookup agrees except at steps.
    assert np.median(err) < 1e-4
    assert np.percentile(err, 90) < 0.06
