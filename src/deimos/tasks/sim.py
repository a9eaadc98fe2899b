"""The MuJoCo side of a task: every env's data as one batch, its substeps and what is read back.

:class:`BatchSim` steps all envs as one :class:`mujoco.batch.Batch` on a C thread pool, records
the sensors of every substep of a control step (a contact counts if it occurred in any substep),
refuses a simulation that blew up, and turns the raw arrays into the batched torch state that
rewards, crashes and observations read.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import mujoco.batch
import numpy as np
import torch
from torch import Tensor

from deimos.tasks.models import RobotSpec
from deimos.tasks.quaternion import quat_rotate_inverse
from deimos.tasks.terrain import Terrain

__all__ = ["BatchSim", "torch_threads"]


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run a block with ``n`` torch intra-op threads, restoring the previous count after."""
    previous = torch.get_num_threads()
    if previous != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if previous != n:
            torch.set_num_threads(previous)


class BatchSim:
    """``num_envs`` copies of one MuJoCo model, stepped together.

    Attributes:
        batch: The :class:`mujoco.batch.Batch`.
        model: The compiled ``mujoco.MjModel``.
        qpos: ``(E, nq)`` live view of every env's positions (writes move the robots).
        qvel: ``(E, nv)`` live view of the velocities.
        ctrl: ``(E, nu)`` live view of the actuator targets.
        ground_friction: ``(E, ngeom, 3)`` live per-env geom friction, or None where the
            friction is not randomised.
        terrain_geom: Index of the terrain's geom.

    """

    def __init__(self, model: mujoco.MjModel, spec: RobotSpec, terrain: Terrain, num_envs: int,
                 decimation: int, control_dt: float, nthread: int, friction: bool,
                 device: torch.device) -> None:
        self.model, self.spec, self.terrain = model, spec, terrain
        self.num_envs, self.decimation, self.control_dt = num_envs, decimation, control_dt
        self.device = device
        self.batch = mujoco.batch.Batch(model, nsim=num_envs, nthread=nthread)
        self.qpos, self.qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self._time = self.batch.bind("time")
        self._sensordata = self.batch.bind("sensordata")  # current after forward() at resets
        # Per-substep records of one control step: contacts count if they occur in any
        # substep (each state is seen once, one substep behind, as MuJoCo sensors are).
        self.record: dict[str, np.ndarray] = {
            "sensordata": np.zeros((num_envs, decimation, model.nsensordata)),
            "actuator_force": np.zeros((num_envs, decimation, model.nu))}
        self.ground_friction = self.batch.expand("geom_friction") if friction else None
        self.terrain_geom = model.geom("terrain").id

        def adr(name: str) -> int:
            return int(model.sensor(name).adr[0])
        self._crash_sensors = [adr(f"{b}_contact") for b in spec.crash_bodies]
        self._penalised_sensors = [adr(f"{b}_contact") for b in spec.penalised_bodies]
        self._foot_sensors = [adr(f"{b}_contact") for b in spec.foot_bodies]
        self._ee_sensor = adr("ee_pos") if spec.has_arm else None

    def simulate(self) -> None:
        """``decimation`` physics substeps for every env, recording sensors per substep.

        Raises:
            RuntimeError: Naming the envs where MuJoCo failed, stalled on a warning, or reached
                a NaN or infinite state.

        """
        start = self._time.copy()
        try:
            self.batch.rollout(self.decimation, record=tuple(self.record), out=self.record)
        except mujoco.batch.SimulationError as exc:
            raise RuntimeError(f"MuJoCo failed in envs {list(exc.ids)[:20]}: "
                               f"{self.batch.error(int(exc.ids[0]))}") from exc
        # A simulation whose warnings rise (e.g. unstable accelerations) stops stepping.
        stalled = np.abs(self._time - start - self.control_dt) > 1e-9
        bad = stalled | ~np.isfinite(self.qpos).all(axis=1) | ~np.isfinite(self.qvel).all(axis=1)
        if bad.any():
            raise RuntimeError(f"simulation blew up (MuJoCo warning or NaN state) in envs "
                               f"{np.flatnonzero(bad).tolist()[:20]}")

    def place(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
              friction: np.ndarray | None) -> None:
        """Put envs ``idx`` in a new state at rest on their default joint targets.

        Their sensors are recomputed (``forward``) and stand in for the substep records.
        """
        self.qpos[idx] = qpos
        self.qvel[idx] = qvel
        self.ctrl[idx] = self.spec.default_pos
        if friction is not None and self.ground_friction is not None:
            self.ground_friction[idx, self.terrain_geom, 0] = friction
        self.batch.forward(ids=idx, stage=int(mujoco.mjtStage.mjSTAGE_VEL))
        self.record["sensordata"][idx] = self._sensordata[idx][:, None, :]
        self.record["actuator_force"][idx] = 0.0

    def ground_height(self, x: Tensor, y: Tensor) -> Tensor:
        """Terrain height (m) under world points ``x, y``."""
        h = self.terrain.height_at(x.cpu().numpy(), y.cpu().numpy())
        return torch.as_tensor(h, dtype=torch.float32, device=self.device)

    def read_state(self) -> dict[str, Tensor]:
        """Every env's state as float32 torch tensors (copies, not views of MuJoCo's arrays).

        Keys: ``qpos, qvel, quat, base_pos, base_lin_vel`` and ``base_ang_vel`` (base frame),
        ``projected_gravity, base_height`` (above the ground below), ``dof_pos, dof_vel,
        torques``, the contact flags ``crash_contact (E,)``, ``penalised_contacts (E, P)``,
        ``foot_contact (E, 4)`` (any substep), and ``ee_pos`` (trunk frame; None without arm).
        """
        f = {"dtype": torch.float32, "device": self.device}

        def grab(arr: np.ndarray) -> Tensor:  # a float32 copy of a live MuJoCo array
            return torch.from_numpy(arr.astype(np.float32)).to(self.device)
        qpos, qvel = grab(self.qpos), grab(self.qvel)
        sens_steps = grab(self.record["sensordata"])
        sens, touched = sens_steps[:, -1], (sens_steps > 0).any(dim=1)
        quat = qpos[:, 3:7]
        gravity = torch.tensor([[0.0, 0.0, -1.0]], **f).expand(self.num_envs, 3)
        ground = self.ground_height(qpos[:, 0], qpos[:, 1])
        ee = self._ee_sensor
        return {
            "qpos": qpos, "qvel": qvel, "quat": quat,
            "base_pos": qpos[:, :3],
            "base_lin_vel": quat_rotate_inverse(quat, qvel[:, :3]),
            "base_ang_vel": qvel[:, 3:6],  # MuJoCo's free-joint angular velocity: body frame
            "projected_gravity": quat_rotate_inverse(quat, gravity),
            "base_height": qpos[:, 2] - ground,
            "dof_pos": qpos[:, 7:], "dof_vel": qvel[:, 6:],
            "torques": grab(self.record["actuator_force"][:, -1]),
            "crash_contact": touched[:, self._crash_sensors].any(dim=1),
            "penalised_contacts": touched[:, self._penalised_sensors],
            "foot_contact": touched[:, self._foot_sensors],
            "ee_pos": sens[:, ee:ee + 3] if ee is not None else None,
        }
