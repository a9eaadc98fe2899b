import math

import pytest
import torch

from deimos.tasks import rewards
from deimos.tasks.quaternion import quat_rotate_inverse, quat_yaw


def _about_z(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def test_quat_rotate_inverse_matches_a_yaw_rotation() -> None:
    q = torch.tensor([_about_z(math.pi / 2)])  # base rotated +90 degrees about z
    v = torch.tensor([[1.0, 0.0, 0.0]])  # world +x is base -y
    torch.testing.assert_close(quat_rotate_inverse(q, v), torch.tensor([[0.0, -1.0, 0.0]]),
                               atol=1e-6, rtol=0)


def test_quat_rotate_inverse_keeps_lengths_and_undoes_nothing_for_the_identity() -> None:
    gen = torch.Generator().manual_seed(0)
    q = torch.nn.functional.normalize(torch.randn(8, 4, generator=gen), dim=1)
    v = torch.randn(8, 3, generator=gen)
    torch.testing.assert_close(quat_rotate_inverse(q, v).norm(dim=1), v.norm(dim=1))
    identity = torch.tensor([[1.0, 0.0, 0.0, 0.0]]).expand(8, 4)
    torch.testing.assert_close(quat_rotate_inverse(identity, v), v)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi / 2])
def test_quat_yaw_reads_back_a_rotation_about_z(yaw: float) -> None:
    assert quat_yaw(_about_z(yaw)) == pytest.approx(yaw)


def test_quat_yaw_ignores_a_pure_tilt() -> None:
    tilt = [math.cos(0.2), math.sin(0.2), 0.0, 0.0]  # 0.4 rad about world x
    assert quat_yaw(tilt) == pytest.approx(0.0)


def test_rewards_still_exports_the_helper_it_used_to_define() -> None:
    assert rewards.quat_rotate_inverse is quat_rotate_inverse
