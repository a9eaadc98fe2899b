import math

import pytest
import torch

from deimos.tasks.config import PAPER_REWARD_SCALES
from deimos.tasks.rewards import (
    REWARD_TERMS,
    RewardInputs,
    RewardParams,
    compute_terms,
)


def inputs(**over: torch.Tensor) -> RewardInputs:
    e, j = 2, 3
    z = torch.zeros
    base = {
        "base_lin_vel": z(e, 3), "base_ang_vel": z(e, 3),
        "projected_gravity": torch.tensor([[0.0, 0.0, -1.0]] * e), "base_height": z(e),
        "commands": z(e, 3), "ee_pos": None, "dof_pos": z(e, j), "dof_vel": z(e, j),
        "last_dof_vel": z(e, j), "default_dof_pos": z(j),
        "dof_pos_soft_limits": torch.tensor([[-1.0, 1.0]] * j), "torques": z(e, j),
        "actions": z(e, j), "last_actions": z(e, j),
        "penalised_contacts": z(e, 2, dtype=torch.bool),
        "foot_contact": z(e, 4, dtype=torch.bool), "first_contact": z(e, 4, dtype=torch.bool),
        "feet_air_time": z(e, 4), "terminated": z(e, dtype=torch.bool)}
    base.update(over)
    return RewardInputs(**base)


def terms(x: RewardInputs, *names: str) -> dict[str, torch.Tensor]:
    params = RewardParams(dt=0.02, tracking_sigma=0.25, ee_tracking_sigma=0.05,
                          base_height_target=0.3)
    return compute_terms(x, params, names)


def test_tracking_terms_are_exp_of_squared_error_over_sigma() -> None:
    x = inputs(commands=torch.tensor([[1.0, 0.0, 0.5], [0.0, 0.0, 0.0]]),
               base_lin_vel=torch.tensor([[0.5, 0.5, 0.3], [0.0, 0.0, 0.0]]),
               base_ang_vel=torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    out = terms(x, "tracking_lin_vel", "tracking_ang_vel", "lin_vel_z")
    # error^2 = 0.25 + 0.25 = 0.5 -> exp(-0.5 / 0.25) = exp(-2); perfect tracking -> 1.
    torch.testing.assert_close(out["tracking_lin_vel"], torch.tensor([math.exp(-2.0), 1.0]))
    torch.testing.assert_close(out["tracking_ang_vel"], torch.tensor([math.exp(-1.0), 1.0]))
    torch.testing.assert_close(out["lin_vel_z"], torch.tensor([0.09, 0.0]))


def test_arm_tracking_uses_the_end_effector_error() -> None:
    cmd = torch.tensor([[0.0, 0.0, 0.0, 0.3, 0.0, 0.2]] * 2)
    ee = torch.tensor([[0.3, 0.0, 0.2], [0.4, 0.0, 0.2]])
    out = terms(inputs(commands=cmd, ee_pos=ee), "tracking_lin_vel_arm")
    torch.testing.assert_close(out["tracking_lin_vel_arm"],
                               torch.tensor([1.0, math.exp(-0.01 / 0.05)]))


def test_penalties_match_legged_gym_formulas() -> None:
    x = inputs(dof_vel=torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
               last_dof_vel=torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.2]]),
               torques=torch.tensor([[1.0, 2.0, 0.0], [0.0, 0.0, 3.0]]),
               actions=torch.tensor([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0]]),
               dof_pos=torch.tensor([[0.95, -1.5, 0.0], [1.2, 0.0, 0.0]]),
               base_ang_vel=torch.tensor([[1.0, 2.0, 5.0], [0.0, 0.0, 0.0]]),
               penalised_contacts=torch.tensor([[True, True], [False, True]]),
               terminated=torch.tensor([False, True]))
    out = terms(x, "dof_acc", "torques", "action_rate", "dof_pos_limits", "ang_vel_xy",
                "collision", "termination", "dof_vel")
    torch.testing.assert_close(out["dof_acc"], torch.tensor([(1 / 0.02) ** 2, (0.2 / 0.02) ** 2]))
    torch.testing.assert_close(out["torques"], torch.tensor([5.0, 9.0]))
    torch.testing.assert_close(out["action_rate"], torch.tensor([0.25, 0.0]))
    # soft limits [-1, 1]: env 0 is 0.5 below -1 on joint 1; env 1 is 0.2 above 1 on joint 0.
    torch.testing.assert_close(out["dof_pos_limits"], torch.tensor([0.5, 0.2]))
    torch.testing.assert_close(out["ang_vel_xy"], torch.tensor([5.0, 0.0]))
    torch.testing.assert_close(out["collision"], torch.tensor([2.0, 1.0]))
    torch.testing.assert_close(out["termination"], torch.tensor([0.0, 1.0]))
    torch.testing.assert_close(out["dof_vel"], torch.tensor([1.0, 0.0]))


def test_feet_air_time_rewards_touch_down_after_half_a_second_when_moving() -> None:
    x = inputs(commands=torch.tensor([[1.0, 0.0, 0.0], [0.05, 0.0, 0.0]]),
               first_contact=torch.tensor([[True, True, False, False]] * 2),
               feet_air_time=torch.tensor([[0.7, 0.4, 0.9, 0.0]] * 2))
    out = terms(x, "feet_air_time", "stand_still")
    # (0.7 - 0.5) + (0.4 - 0.5) = 0.1 while moving; no reward for |cmd_xy| <= 0.1.
    torch.testing.assert_close(out["feet_air_time"], torch.tensor([0.1, 0.0]))


def test_unknown_term_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"unknown reward terms \['jump'\].*known: action_rate"):
        terms(inputs(), "jump")


def test_the_registry_is_the_list_of_terms_the_paper_scales() -> None:
    assert set(REWARD_TERMS) == set(PAPER_REWARD_SCALES)
    out = terms(inputs(), *REWARD_TERMS)
    assert list(out) == list(REWARD_TERMS)
    assert all(v.shape == (2,) for v in out.values())

