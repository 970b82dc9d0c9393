"""Quaternion (wxyz) and pose conversions, and depth back-projection."""

import numpy as np
import pytest

from hypertasr.geometry import (
    depth_to_world,
    matrix_to_pose,
    matrix_to_quat,
    pose_to_matrix,
    project,
    quat_angle,
    quat_canonical,
    quat_multiply,
    quat_to_matrix,
)


def test_quat_to_matrix_hand_values():
    # 90 degrees about z: x -> y
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    m = quat_to_matrix(q)
    np.testing.assert_allclose(m @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix([1, 0, 0, 0]), np.eye(3))


@pytest.mark.parametrize("seed", range(5))
def test_quat_matrix_round_trip(seed):
    q = quat_canonical(np.random.default_rng(seed).normal(size=(16, 4)))
    np.testing.assert_allclose(matrix_to_quat(quat_to_matrix(q)), q, atol=1e-10)


def test_canonical_sign():
    q = np.array([-0.5, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(quat_canonical(q), [0.5, -0.5, -0.5, -0.5])
    assert quat_angle(q, -q) == pytest.approx(0.0, abs=1e-6)


def test_quat_multiply_matches_matrices():
    rng = np.random.default_rng(0)
    a, b = quat_canonical(rng.normal(size=4)), quat_canonical(rng.normal(size=4))
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)


def test_pose_round_trip():
    pose = np.array([0.1, -0.2, 0.3, *quat_canonical([0.3, 0.1, -0.7, 0.2])])
    np.testing.assert_allclose(matrix_to_pose(pose_to_matrix(pose)), pose, atol=1e-12)


def test_depth_to_world_and_back():
    k = np.array([[50.0, 0, 32], [0, 50.0, 32], [0, 0, 1]])
    # camera at (1, 0, 0.5) looking along -x (OpenCV: z forward, x right, y down)
    cam2world = np.eye(4)
    # columns: camera x (right) = world -y, camera y (down) = world -z, camera z (forward) = world -x
    cam2world[:3, :3] = np.array([[0, 0, -1], [-1, 0, 0], [0, -1, 0]])
    cam2world[:3, 3] = [1.0, 0.0, 0.5]
    ext = np.linalg.inv(cam2world)
    depth = np.full((64, 64), 2.0)
    depth[0, 0] = 0.0
    pts = depth_to_world(depth, k, ext)
    # the principal point (32, 32) is the corner between pixels 31 and 32 (centres at +0.5)
    centre = (pts[31, 31] + pts[32, 32]) / 2
    np.testing.assert_allclose(centre, cam2world[:3, 3] + 2.0 * cam2world[:3, 2], atol=1e-5)
    assert np.all(pts[0, 0] == 0)
    uv = project(pts[10:12, 20:23].reshape(-1, 3).astype(np.float64), k, ext)
    np.testing.assert_allclose(uv, [[u + 0.5, v + 0.5] for v in (10, 11) for u in (20, 21, 22)], atol=1e-3)
