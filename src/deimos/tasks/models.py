"""MJCF models of the two robots: a Go1-scale quadruped, alone or with a 3-DoF arm on its trunk.

Both are written for this project from primitives only (boxes, capsules, spheres), with
Go1-like dimensions, masses and joint limits (Unitree Go1: ≈ 12 kg, 0.213 m thigh and calf,
23.7 N·m hip / 35.55 N·m knee). Joints are driven by MuJoCo ``position`` actuators with
``kp`` and ``kv``, which apply legged_gym's PD law inside the physics step,
``τ = clip(Kp (q_target − q) − Kd q̇, ±τ_max)``, with ``q_target = a · action_scale + q₀`` set
once per control step and held over the ``decimation`` physics substeps.

Collision filtering: robot geoms collide with the terrain only (no self-collision). The
terrain geom has contact priority, so its friction (randomised per env) is the contact's. Sensors
report contacts with the terrain per body (trunk, thighs, calves, feet, arm links) as MuJoCo
``contact`` sensors (``data="found"``: the number of contacts, 0 when none), and the arm's
end-effector position in the trunk frame (``framepos``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from deimos.tasks.config import PhysicsConfig
from deimos.tasks.names import TASKS

__all__ = ["LEG_NAMES", "RobotSpec", "build_model", "robot_spec"]

LEG_NAMES = ("FL", "FR", "RL", "RR")
"""Front-left, front-right, rear-left, rear-right."""

_HIP_X, _HIP_Y = 0.1881, 0.04675  # hip (abduction joint) offset from the trunk centre
_THIGH_OFFSET = 0.08  # lateral offset of the thigh from the abduction axis
_THIGH, _CALF, _FOOT_R = 0.213, 0.213, 0.022


@dataclass(frozen=True)
class RobotSpec:
    """Joint-level facts of a robot model, in actuator order."""

    joint_names: tuple[str, ...]
    default_pos: np.ndarray
    """q₀: the standing pose, (n_joints,)."""
    kp: np.ndarray
    kd: np.ndarray
    torque_limit: np.ndarray
    action_scale: float | np.ndarray
    """Joint-target offset per unit of action: one for every joint, or (n_joints,)."""
    leg_joints: int
    """The first ``leg_joints`` joints are the legs' (12); the rest are the arm's."""
    trunk_height: float
    """Height of the trunk centre above flat ground in the standing pose (m)."""
    foot_bodies: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES)
    penalised_bodies: tuple[str, ...] = field(
        default=tuple(f"{leg}_{part}" for leg in LEG_NAMES for part in ("thigh", "calf")))
    """Bodies whose terrain contacts legged_gym's ``collision`` term penalises."""
    crash_bodies: tuple[str, ...] = ("trunk",)
    """Bodies whose contact with the terrain is a crash."""
    has_arm: bool = False

    @property
    def num_joints(self) -> int:
        """Number of actuated joints (= actions)."""
        return len(self.joint_names)


def robot_spec(task: str, leg_kp: float = 20.0, leg_kd: float = 0.5, action_scale: float = 0.25,
               scale_by_torque: bool = False) -> RobotSpec:
    """The :class:`RobotSpec` of ``"quad"`` or ``"quad-arm"``, with the legs' PD gains.

    ``scale_by_torque`` makes the legs' action scale ``action_scale · τ_max / Kp`` per joint.
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; known tasks: {', '.join(map(repr, TASKS))}")
    legs = [f"{leg}_{j}" for leg in LEG_NAMES for j in ("hip", "thigh", "calf")]
    # legged_gym's Go1 defaults: hip 0 (±0.1 splay), thigh 0.8 (1.0 rear), calf -1.5.
    q0_leg = []
    for leg in LEG_NAMES:
        q0_leg += [0.1 if leg.endswith("L") else -0.1, 0.8 if leg[0] == "F" else 1.0, -1.5]
    tau_leg = [23.7, 23.7, 35.55] * 4
    leg_scale: float | np.ndarray = float(action_scale)
    if scale_by_torque:
        leg_scale = float(action_scale) * np.array(tau_leg) / float(leg_kp)
    if task == "quad":
        return RobotSpec(
            joint_names=tuple(legs), default_pos=np.array(q0_leg),
            kp=np.full(12, float(leg_kp)), kd=np.full(12, float(leg_kd)),
            torque_limit=np.array(tau_leg),
            action_scale=leg_scale, leg_joints=12, trunk_height=_standing_height(q0_leg))
    arm = ("arm_yaw", "arm_shoulder", "arm_elbow")
    return RobotSpec(
        joint_names=(*legs, *arm), default_pos=np.array([*q0_leg, 0.0, 0.6, -1.2]),
        kp=np.array([float(leg_kp)] * 12 + [40.0] * 3),
        kd=np.array([float(leg_kd)] * 12 + [1.0] * 3),
        torque_limit=np.array([*tau_leg, 15.0, 15.0, 10.0]),
        action_scale=(np.concatenate([leg_scale, np.full(3, float(action_scale))])
                      if scale_by_torque else float(action_scale)), leg_joints=12,
        trunk_height=_standing_height(q0_leg),
        crash_bodies=("trunk", "arm_base", "arm_upper", "arm_lower"), has_arm=True)


def _standing_height(q0_leg: list[float]) -> float:
    """Trunk-centre height over flat ground with the legs at ``q0`` (front legs, planar)."""
    thigh, calf = q0_leg[1], q0_leg[2]
    drop = _THIGH * np.cos(thigh) + _CALF * np.cos(thigh + calf)
    return float(drop + _FOOT_R)


def _leg_xml(leg: str) -> str:
    sx = 1.0 if leg[0] == "F" else -1.0
    sy = 1.0 if leg[1] == "L" else -1.0
    lo_hip, hi_hip = -0.863, 0.863
    lo_th, hi_th = -0.686, 4.501
    lo_ca, hi_ca = -2.818, -0.888
    robot = 'contype="2" conaffinity="1"'
    return f"""
    <body name="{leg}_hip" pos="{sx * _HIP_X} {sy * _HIP_Y} 0">
      <inertial pos="0 {sy * 0.01} 0" mass="0.68" diaginertia="4.6e-4 7.6e-4 5.6e-4"/>
      <joint name="{leg}_hip" axis="1 0 0" range="{lo_hip} {hi_hip}" armature="0.01"
             damping="0.01"/>
      <geom type="cylinder" size="0.046 0.02" euler="90 0 0" {robot} rgba=".3 .3 .3 1"/>
      <body name="{leg}_thigh" pos="0 {sy * _THIGH_OFFSET} 0">
        <inertial pos="0 0 -0.03" mass="1.01" diaginertia="5.5e-3 5.4e-3 1.0e-3"/>
        <joint name="{leg}_thigh" axis="0 1 0" range="{lo_th} {hi_th}" armature="0.01"
               damping="0.01"/>
        <geom type="capsule" fromto="0 0 0 0 0 {-_THIGH}" size="0.021" {robot}
              rgba=".6 .6 .6 1"/>
        <body name="{leg}_calf" pos="0 0 {-_THIGH}">
          <inertial pos="0 0 -0.1" mass="0.16" diaginertia="1.1e-3 1.1e-3 2.9e-5"/>
          <joint name="{leg}_calf" axis="0 1 0" range="{lo_ca} {hi_ca}" armature="0.01"
                 damping="0.01"/>
          <geom type="capsule" fromto="0 0 0 0 0 {-(_CALF - _FOOT_R)}" size="0.013" {robot}
                rgba=".6 .6 .6 1"/>
          <body name="{leg}_foot" pos="0 0 {-_CALF}">
            <inertial pos="0 0 0" mass="0.06" diaginertia="1e-5 1e-5 1e-5"/>
            <geom name="{leg}_foot" type="sphere" size="{_FOOT_R}" {robot} friction="1 0.02 0.01"
                  rgba=".1 .1 .1 1"/>
          </body>
        </body>
      </body>
    </body>"""


_ARM_XML = """
    <body name="arm_base" pos="0.08 0 0.07">
      <inertial pos="0 0 0.02" mass="0.5" diaginertia="3e-4 3e-4 3e-4"/>
      <joint name="arm_yaw" axis="0 0 1" range="-2.6 2.6" armature="0.005" damping="0.01"/>
      <geom type="cylinder" size="0.04 0.025" pos="0 0 0.02" contype="2" conaffinity="1"
            rgba=".8 .4 .1 1"/>
      <body name="arm_upper" pos="0 0 0.05">
        <inertial pos="0.12 0 0" mass="0.8" diaginertia="3e-4 4.5e-3 4.5e-3"/>
        <joint name="arm_shoulder" axis="0 -1 0" range="-0.3 2.6" armature="0.005"
               damping="0.01"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" contype="2" conaffinity="1"
              rgba=".8 .4 .1 1"/>
        <body name="arm_lower" pos="0.25 0 0">
          <inertial pos="0.12 0 0" mass="0.7" diaginertia="2e-4 3.8e-3 3.8e-3"/>
          <joint name="arm_elbow" axis="0 -1 0" range="-2.8 0.3" armature="0.005"
                 damping="0.01"/>
          <geom type="capsule" fromto="0 0 0 0.23 0 0" size="0.02" contype="2" conaffinity="1"
                rgba=".8 .4 .1 1"/>
          <site name="ee" pos="0.25 0 0" size="0.02"/>
        </body>
      </body>
    </body>"""


def _xml(spec: RobotSpec, hfield_shape: tuple[int, int], hfield_size: tuple[float, ...],
         terrain_z: float, solver: str) -> str:
    nrow, ncol = hfield_shape
    sx, sy, sz, base = hfield_size
    legs = "".join(_leg_xml(leg) for leg in LEG_NAMES)
    arm = _ARM_XML if spec.has_arm else ""
    actuators = "\n".join(
        f'    <position name="{n}" joint="{n}" kp="{kp}" kv="{kd}" '
        f'forcerange="{-t} {t}" ctrlrange="-100 100"/>'
        for n, kp, kd, t in zip(spec.joint_names, spec.kp, spec.kd, spec.torque_limit,
                                strict=True))
    contact_bodies = (*spec.crash_bodies, *spec.penalised_bodies, *spec.foot_bodies)
    sensors = "\n".join(f'    <contact name="{b}_contact" body1="{b}" geom2="terrain" num="1" '
                        'data="found"/>' for b in contact_bodies)
    if spec.has_arm:
        sensors += '\n    <framepos name="ee_pos" objtype="site" objname="ee" reftype="body" ' \
                   'refname="trunk"/>'
    return f"""<mujoco model="deimos_{'quad_arm' if spec.has_arm else 'quad'}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.005" integrator="Euler" iterations="4" ls_iterations="8"
          {solver}/>
  <size memory="2M"/>
  <asset>
    <hfield name="terrain" nrow="{nrow}" ncol="{ncol}" size="{sx} {sy} {sz} {base}"/>
  </asset>
  <worldbody>
    <geom name="terrain" type="hfield" hfield="terrain" pos="0 0 {terrain_z}"
          contype="1" conaffinity="2" priority="1"
          friction="1 0.005 0.0001" rgba=".45 .5 .45 1"/>
    <body name="trunk" pos="0 0 {spec.trunk_height + 0.02:.4f}">
      <freejoint name="root"/>
      <inertial pos="0.01 0 0" mass="5.2" diaginertia="0.017 0.056 0.064"/>
      <geom name="trunk" type="box" size="0.19 0.06 0.05" contype="2" conaffinity="1"
            rgba=".2 .3 .6 1"/>
      <site name="imu" pos="0 0 0"/>{legs}{arm}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
{sensors}
  </sensor>
</mujoco>
"""


def build_model(task: str, heights: np.ndarray | None = None, horizontal_scale: float = 0.1,
                physics: PhysicsConfig | None = None) -> tuple[mujoco.MjModel, RobotSpec]:
    """Compile the MJCF of ``task`` on a heightfield.

    Args:
        task: ``"quad"`` or ``"quad-arm"``.
        heights: ``(rows, cols)`` terrain heights in metres, row = x, col = y, centred on the
            world origin; ``None`` gives a flat 10 m × 10 m patch.
        horizontal_scale: Metres between heightfield samples.
        physics: The legs' gains and the contact solver (default: :class:`PhysicsConfig`'s).

    Returns:
        The compiled model and the robot's :class:`RobotSpec`.

    """
    physics = physics or PhysicsConfig()
    spec = robot_spec(task, physics.leg_kp, physics.leg_kd, physics.action_scale,
                      physics.scale_by_torque)
    if heights is None:
        heights = np.zeros((101, 101))
    heights = np.asarray(heights, dtype=np.float64)
    if heights.ndim != 2 or min(heights.shape) < 2 or not np.isfinite(heights).all():
        raise ValueError(f"heights must be a finite 2-D array with at least 2x2 samples, got "
                         f"shape {heights.shape}")
    rows, cols = heights.shape
    lo, hi = float(heights.min()), float(heights.max())
    span = max(hi - lo, 1e-3)
    # MuJoCo: the hfield spans [-sx, sx] x [-sy, sy]; elevation = data * sz, data in [0, 1];
    # its nrow runs along y and ncol along x. The geom sits at z = lo (static geom poses are
    # fixed at compile time, so the offset goes into the MJCF).
    size = ((rows - 1) * horizontal_scale / 2, (cols - 1) * horizontal_scale / 2, span, 0.1)
    solver = f'cone="{physics.cone}"'
    if physics.cone != "pyramidal" or physics.impratio != 1.0:
        solver += f' impratio="{physics.impratio}"'
    if physics.noslip_iterations:
        solver += f' noslip_iterations="{physics.noslip_iterations}"'
    model = mujoco.MjModel.from_xml_string(_xml(spec, (cols, rows), size, lo, solver))
    model.hfield_data[:] = ((heights - lo) / span).T.reshape(-1)
    return model, spec
