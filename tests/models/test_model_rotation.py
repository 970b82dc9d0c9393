import math

import pytest
import torch

from hypertasr.geometry import quat_canonical
from hypertasr.models.rotation import (
    discrete_euler_to_quat,
    euler_to_quat,
    matrix_to_quat,
    num_rotation_bins,
    quat_angle,
    quat_to_discrete_euler,
    quat_to_euler,
    quat_to_matrix,
    quat_to_rot6d,
    rot6d_to_matrix,
    rot6d_to_quat,
)

S = math.sqrt(0.5)


def random_quats(n: int, seed: int = 0) -> torch.Tensor:
    return quat_canonical(torch.randn(n, 4, generator=torch.Generator().manual_seed(seed)))


def test_hand_values():
    qz90 = torch.tensor([S, 0.0, 0.0, S])  # 90 deg about z
    expected = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert torch.allclose(quat_to_matrix(qz90), expected, atol=1e-6)
    assert torch.allclose(quat_to_euler(qz90), torch.tensor([0.0, 0.0, math.pi / 2]), atol=1e-6)
    qx90 = torch.tensor([S, S, 0.0, 0.0])
    assert torch.allclose(quat_to_euler(qx90), torch.tensor([math.pi / 2, 0.0, 0.0]), atol=1e-6)
    # PerAct bins: (deg + 180) / 5, so identity -> 36 and +90 deg -> 54
    ident = torch.tensor([1.0, 0.0, 0.0, 0.0])
    assert quat_to_discrete_euler(ident).tolist() == [36, 36, 36]
    assert quat_to_discrete_euler(qx90).tolist() == [54, 36, 36]
    assert num_rotation_bins(5.0) == 72
    # 6D of the identity: the first two basis vectors
    assert quat_to_rot6d(ident).tolist() == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]


def test_quat_matrix_round_trip_and_canonical_sign():
    q = random_quats(500)
    back = matrix_to_quat(quat_to_matrix(q))
    assert torch.allclose(back, q, atol=1e-5)
    assert (back[:, 0] >= 0).all()
    assert torch.allclose(matrix_to_quat(quat_to_matrix(-q)), q, atol=1e-5)


def test_euler_round_trip():
    q = random_quats(500, seed=1)
    assert torch.allclose(euler_to_quat(quat_to_euler(q)), q, atol=1e-5)


def test_discrete_round_trip_within_half_a_bin():
    q = random_quats(2000, seed=2)
    e = quat_to_euler(q)
    keep = e[:, 1].abs() < math.radians(80)  # away from gimbal lock, where a and c mix
    idx = quat_to_discrete_euler(q)
    assert idx.min() >= 0 and idx.max() < 72
    e2 = quat_to_euler(discrete_euler_to_quat(idx))
    diff = torch.remainder(torch.rad2deg(e - e2) + 180.0, 360.0) - 180.0
    assert diff[keep].abs().max() <= 2.5 + 1e-3
    # bin centres are fixed points (for pitch inside (-90, 90), where the Euler
    # triple of a rotation is unique)
    inner = (idx[:, 1] - 36).abs() < 17
    assert torch.equal(quat_to_discrete_euler(discrete_euler_to_quat(idx[inner])), idx[inner])


def test_rot6d_round_trip_and_gram_schmidt():
    q = random_quats(500, seed=3)
    assert torch.allclose(rot6d_to_quat(quat_to_rot6d(q)), q, atol=1e-5)
    m = rot6d_to_matrix(torch.randn(100, 6, generator=torch.Generator().manual_seed(4)))
    eye = torch.eye(3).expand(100, 3, 3)
    assert torch.allclose(m.transpose(1, 2) @ m, eye, atol=1e-5)
    assert torch.allclose(torch.linalg.det(m), torch.ones(100), atol=1e-5)


@pytest.mark.parametrize("angle_deg", [0.0, 10.0, 179.0])
def test_quat_angle(angle_deg: float):
    half = math.radians(angle_deg) / 2
    q = torch.tensor([math.cos(half), 0.0, math.sin(half), 0.0])
    ident = torch.tensor([1.0, 0.0, 0.0, 0.0])
    assert math.isclose(math.degrees(quat_angle(q, ident).item()), angle_deg, abs_tol=1e-2)
