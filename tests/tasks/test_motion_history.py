"""The motion history: air times, first contacts and last actions across control steps."""

from __future__ import annotations

import pytest
import torch

from deimos.tasks.motion_history import MotionHistory

DT = 0.02


def _state(contacts: list[list[bool]], dof_vel: float) -> dict[str, torch.Tensor]:
    n = len(contacts)
    z3, zj = torch.zeros(n, 3), torch.zeros(n, 2)
    return {"base_lin_vel": z3, "base_ang_vel": z3, "projected_gravity": z3,
            "base_height": torch.zeros(n), "ee_pos": z3, "dof_pos": zj,
            "dof_vel": torch.full((n, 2), dof_vel), "torques": zj,
            "penalised_contacts": torch.zeros(n), "foot_contact": torch.tensor(contacts)}


def _history(n: int) -> MotionHistory:
    return MotionHistory(n, 2, torch.zeros(2), torch.tensor([[-1.0, 1.0], [-1.0, 1.0]]), DT)


def test_air_time_grows_until_touch_down_then_restarts() -> None:
    hist = _history(1)
    air, up, down = [], [[False] * 4], [[True, False, False, False]]
    for step, contacts in enumerate([up, up, up, down, down]):
        x = hist.reward_inputs(_state(contacts, 0.0), torch.zeros(1, 3), torch.zeros(1, 2),
                               torch.zeros(1, dtype=torch.bool))
        air.append(float(x.feet_air_time[0, 0]))
        first = bool(x.first_contact[0, 0])
        assert first == (step == 3), step     # only the touch-down step, after time aloft
        hist.advance(_state(contacts, 0.0), torch.zeros(1, 2))
    # Aloft for steps 0-2 (3 x dt), touch down at step 3 (air time read there: 4 x dt), then 0
    # after advance, so step 4 reads 1 x dt.
    assert air == pytest.approx([DT, 2 * DT, 3 * DT, 4 * DT, DT])
    assert float(hist.feet_air_time[0, 0]) == 0.0
    assert float(hist.feet_air_time[0, 1]) == pytest.approx(5 * DT)


def test_last_actions_and_velocities_lag_one_step_and_reset_clears_them() -> None:
    hist = _history(2)
    st = _state([[False] * 4] * 2, 3.0)
    acts = torch.tensor([[0.5, -0.5], [1.0, 2.0]])
    x = hist.reward_inputs(st, torch.zeros(2, 3), acts, torch.zeros(2, dtype=torch.bool))
    assert x.last_actions.abs().sum() == 0 and x.last_dof_vel.abs().sum() == 0
    hist.advance(st, acts)
    acts[:] = 9.0                             # the history holds a copy
    x = hist.reward_inputs(st, torch.zeros(2, 3), acts, torch.zeros(2, dtype=torch.bool))
    assert x.last_actions.tolist() == [[0.5, -0.5], [1.0, 2.0]]
    assert x.last_dof_vel.tolist() == [[3.0, 3.0], [3.0, 3.0]]
    hist.advance(st, acts)
    hist.reset(torch.tensor([1]))
    assert hist.last_actions.tolist() == [[9.0, 9.0], [0.0, 0.0]]
    assert hist.last_dof_vel[1].tolist() == [0.0, 0.0]
    assert hist.feet_air_time[1].tolist() == [0.0] * 4


def test_contact_filter_holds_the_last_steps_contact() -> None:
    # legged_gym's filter: a foot counts as in contact if it touches now or touched on the last
    # step, so the step after lift-off still clears its air time.
    hist = _history(1)
    down, up = [[True, False, False, False]], [[False] * 4]
    air = []
    for contacts in (down, up, up, up):
        st = _state(contacts, 0.0)
        hist.reward_inputs(st, torch.zeros(1, 3), torch.zeros(1, 2),
                           torch.zeros(1, dtype=torch.bool))
        hist.advance(st, torch.zeros(1, 2))
        st["foot_contact"][:] = True          # the history keeps its own copy
        air.append(float(hist.feet_air_time[0, 0]))
    assert air == pytest.approx([0.0, 0.0, DT, 2 * DT])


def test_history_copies_the_states_velocities() -> None:
    hist = _history(1)
    st = _state([[False] * 4], 2.0)
    hist.reward_inputs(st, torch.zeros(1, 3), torch.zeros(1, 2), torch.zeros(1, dtype=torch.bool))
    hist.advance(st, torch.zeros(1, 2))
    st["dof_vel"][:] = 7.0
    assert hist.last_dof_vel.tolist() == [[2.0, 2.0]]


def test_calls_out_of_order_are_refused() -> None:
    hist = _history(1)
    st = _state([[False] * 4], 0.0)
    with pytest.raises(RuntimeError, match="before reward_inputs"):
        hist.advance(st, torch.zeros(1, 2))
    args = (st, torch.zeros(1, 3), torch.zeros(1, 2), torch.zeros(1, dtype=torch.bool))
    hist.reward_inputs(*args)
    with pytest.raises(RuntimeError, match="called twice"):
        hist.reward_inputs(*args)
