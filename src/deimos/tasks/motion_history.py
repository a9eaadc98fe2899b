"""The motion history: what the reward terms need from earlier control steps.

Last actions and joint velocities, foot contacts and air times (legged_gym's ``last_*`` and
``feet_air_time`` buffers).
"""

from __future__ import annotations

import torch
from torch import Tensor

from deimos.tasks.rewards import RewardInputs

__all__ = ["MotionHistory"]


class MotionHistory:
    """Per-env buffers carried from one control step to the next, and the reward inputs.

    Args:
        num_envs: Number of envs.
        num_joints: Actuated joints.
        default_dof_pos: ``(J,)`` the joints' standing pose.
        dof_pos_soft_limits: ``(J, 2)`` the joints' soft position limits.
        dt: The control step (s), by which the feet's air time grows.

    """

    def __init__(self, num_envs: int, num_joints: int, default_dof_pos: Tensor,
                 dof_pos_soft_limits: Tensor, dt: float) -> None:
        dev = default_dof_pos.device
        self.default_dof_pos, self.dof_pos_soft_limits, self.dt = (
            default_dof_pos, dof_pos_soft_limits, dt)
        self.last_actions = torch.zeros((num_envs, num_joints), device=dev)
        self.last_dof_vel = torch.zeros((num_envs, num_joints), device=dev)
        self.feet_air_time = torch.zeros((num_envs, 4), device=dev)
        self.last_contacts = torch.zeros((num_envs, 4), dtype=torch.bool, device=dev)
        self._contact_filt: Tensor | None = None

    def reward_inputs(self, state: dict[str, Tensor], commands: Tensor, actions: Tensor,
                      crashed: Tensor) -> RewardInputs:
        """The reward terms' inputs for this step; call :meth:`advance` after the rewards.

        The inputs hold the live buffers (``feet_air_time``, ``last_*``): use them before
        :meth:`advance` changes them.
        """
        if self._contact_filt is not None:
            raise RuntimeError("MotionHistory.reward_inputs called twice without advance")
        self._contact_filt = contact_filt = state["foot_contact"] | self.last_contacts
        first_contact = (self.feet_air_time > 0) & contact_filt
        self.feet_air_time += self.dt
        st = state
        return RewardInputs(
            base_lin_vel=st["base_lin_vel"], base_ang_vel=st["base_ang_vel"],
            projected_gravity=st["projected_gravity"], base_height=st["base_height"],
            commands=commands, ee_pos=st["ee_pos"], dof_pos=st["dof_pos"],
            dof_vel=st["dof_vel"], last_dof_vel=self.last_dof_vel,
            default_dof_pos=self.default_dof_pos, dof_pos_soft_limits=self.dof_pos_soft_limits,
            torques=st["torques"], actions=actions, last_actions=self.last_actions,
            penalised_contacts=st["penalised_contacts"], foot_contact=st["foot_contact"],
            first_contact=first_contact, feet_air_time=self.feet_air_time, terminated=crashed)

    def advance(self, state: dict[str, Tensor], actions: Tensor) -> None:
        """Carry this step's contacts, actions and joint velocities over to the next."""
        if self._contact_filt is None:
            raise RuntimeError("MotionHistory.advance called before reward_inputs")
        self.feet_air_time *= (~self._contact_filt).float()
        self._contact_filt = None
        self.last_contacts = state["foot_contact"].clone()
        self.last_actions = actions.clone()
        self.last_dof_vel = state["dof_vel"].clone()

    def reset(self, ids: Tensor) -> None:
        """Clear the history of envs ``ids`` (a new episode)."""
        self.last_actions[ids] = 0.0
        self.last_dof_vel[ids] = 0.0
        self.feet_air_time[ids] = 0.0
        self.last_contacts[ids] = False
