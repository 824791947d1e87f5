"""Rotations, transforms, quaternions, twist and wrench transmission (thesis 2.1.1-2.1.4)."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from robotics.errors import RoboticsError
from robotics.frames import (
    inv_transform,
    orientation_error,
    pose_error,
    quat_from_rot,
    rot_from_quat,
    rot_from_rotvec,
    rot_x,
    rot_y,
    rot_z,
    rotvec_from_rot,
    skew,
    transform,
    velocity_transmission,
    wrench_transmission,
)

S2 = math.sqrt(0.5)

pytestmark = pytest.mark.usefixtures("both_kernels")  # compiled and Python, see conftest


def random_rotation(rng):
    q = rng.normal(size=4)
    return rot_from_quat(q / np.linalg.norm(q))


def random_transform(rng):
    return transform(random_rotation(rng), rng.normal(size=3))


def thesis_rot_from_quat(q):
    """The matrix of thesis 2.1.1 written out: R = [[2u^2 - 1 + 2v1^2, ...], ...]."""
    u, v1, v2, v3 = q
    return np.array(
        [
            [2 * u * u - 1 + 2 * v1 * v1, 2 * v1 * v2 - 2 * u * v3, 2 * v1 * v3 + 2 * u * v2],
            [2 * v1 * v2 + 2 * u * v3, 2 * u * u - 1 + 2 * v2 * v2, 2 * v2 * v3 - 2 * u * v1],
            [2 * v1 * v3 - 2 * u * v2, 2 * v2 * v3 + 2 * u * v1, 2 * u * u - 1 + 2 * v3 * v3],
        ]
    )


# --- elementary rotations and transforms ---------------------------------------------


def test_elementary_rotations_turn_axes_right_handed():
    a = math.pi / 2
    np.testing.assert_allclose(rot_z(a) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rot_x(a) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rot_y(a) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rot_x(0.3), expm(skew([0.3, 0, 0])), atol=1e-14)
    np.testing.assert_allclose(rot_y(-1.2), expm(skew([0, -1.2, 0])), atol=1e-14)
    np.testing.assert_allclose(rot_z(2.5), expm(skew([0, 0, 2.5])), atol=1e-14)


@pytest.mark.parametrize("rot", [rot_x, rot_y, rot_z])
def test_elementary_rotations_compose_and_are_orthonormal(rot):
    np.testing.assert_allclose(rot(0.4) @ rot(1.1), rot(1.5), atol=1e-15)
    R = rot(0.7)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_transform_maps_points_and_inverts():
    T = transform(rot_z(math.pi / 2), [1.0, 2.0, 3.0])
    # Point [1, 0, 0] of frame b: turned to [0, 1, 0], then shifted.
    np.testing.assert_allclose(T @ [1, 0, 0, 1], [1, 3, 3, 1], atol=1e-15)
    np.testing.assert_allclose(inv_transform(T) @ [1, 3, 3, 1], [1, 0, 0, 1], atol=1e-15)
    rng = np.random.default_rng(0)
    for _ in range(20):
        T = random_transform(rng)
        np.testing.assert_allclose(T @ inv_transform(T), np.eye(4), atol=1e-14)
        np.testing.assert_allclose(inv_transform(T), np.linalg.inv(T), atol=1e-13)


def test_skew_is_cross_product():
    rng = np.random.default_rng(1)
    p, v = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(p) @ v, np.cross(p, v), atol=1e-15)
    np.testing.assert_allclose(skew(p), -skew(p).T)
    np.testing.assert_allclose(skew([1, 2, 3]), [[0, -3, 2], [3, 0, -1], [-2, 1, 0]])


# --- quaternions -----------------------------------------------------------------------


def test_quaternion_hand_values():
    np.testing.assert_allclose(quat_from_rot(np.eye(3)), [1, 0, 0, 0])
    np.testing.assert_allclose(quat_from_rot(rot_z(math.pi / 2)), [S2, 0, 0, S2], atol=1e-15)
    np.testing.assert_allclose(quat_from_rot(rot_x(-math.pi / 2)), [S2, -S2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(quat_from_rot(rot_y(math.pi / 3)), [math.cos(math.pi / 6), 0,
                                                                   0.5, 0], atol=1e-15)


@pytest.mark.parametrize(
    ("R", "axis"),
    [(rot_x(math.pi), [1, 0, 0]), (rot_y(math.pi), [0, 1, 0]), (rot_z(math.pi), [0, 0, 1])],
)
def test_quaternion_of_half_turn(R, axis):
    q = quat_from_rot(R)
    assert abs(q[0]) < 1e-15
    np.testing.assert_allclose(np.abs(q[1:]), axis, atol=1e-15)


def test_quaternion_matches_thesis_matrix_and_round_trips():
    rng = np.random.default_rng(2)
    for _ in range(200):
        R = random_rotation(rng)
        q = quat_from_rot(R)
        assert q[0] >= 0.0
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(thesis_rot_from_quat(q), R, atol=1e-14)
        np.testing.assert_allclose(rot_from_quat(q), R, atol=1e-14)


def test_quaternion_accurate_near_half_turn():
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    for angle in (math.pi - 1e-9, math.pi, math.pi - 1e-5):
        R = rot_from_rotvec(axis * angle)
        np.testing.assert_allclose(rot_from_quat(quat_from_rot(R)), R, atol=1e-14)


def test_rot_from_quat_normalizes_and_rejects_zero():
    np.testing.assert_allclose(rot_from_quat([2, 0, 0, 2]), rot_z(math.pi / 2), atol=1e-15)
    with pytest.raises(RoboticsError, match=r"quaternion \[0, 0, 0, 0\] has zero norm"):
        rot_from_quat([0, 0, 0, 0])


# --- rotation vectors and orientation errors -------------------------------------------


def test_rotvec_matches_matrix_exponential():
    rng = np.random.default_rng(3)
    for _ in range(100):
        r = rng.normal(size=3)
        r *= rng.uniform(0, math.pi) / np.linalg.norm(r)
        np.testing.assert_allclose(rot_from_rotvec(r), expm(skew(r)), atol=1e-13)
        np.testing.assert_allclose(rotvec_from_rot(rot_from_rotvec(r)), r, atol=1e-12)


def test_rotvec_small_and_half_turn_angles():
    r = np.array([1e-10, -2e-10, 3e-10])
    np.testing.assert_allclose(rotvec_from_rot(rot_from_rotvec(r)), r, atol=1e-22)
    np.testing.assert_allclose(rotvec_from_rot(np.eye(3)), 0.0)
    r = rotvec_from_rot(rot_z(math.pi))
    np.testing.assert_allclose(np.abs(r), [0, 0, math.pi], atol=1e-15)
    # Angle of a rotation by 3.5 rad comes back as 2 pi - 3.5 about the opposite axis.
    np.testing.assert_allclose(rotvec_from_rot(rot_x(3.5)), [3.5 - 2 * math.pi, 0, 0],
                               atol=1e-14)


def test_orientation_error_definition_and_small_angles():
    rng = np.random.default_rng(4)
    R_a = random_rotation(rng)
    e = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(orientation_error(R_a @ rot_from_rotvec(e), R_a), e, atol=1e-14)
    # Small rotations about the actual frame's own axes appear component-wise.
    np.testing.assert_allclose(orientation_error(R_a @ rot_y(1e-4), R_a), [0, 1e-4, 0],
                               atol=1e-16)
    np.testing.assert_allclose(orientation_error(R_a, R_a), 0.0, atol=1e-15)


def test_pose_error_hand_computed():
    T_a = transform(rot_z(math.pi / 2), [1.0, 0.0, 0.0])
    T_d = transform(rot_z(math.pi / 2) @ rot_x(0.2), [1.0, 0.5, 0.0])
    # Desired origin is 0.5 m along world y = along the actual frame's x axis.
    np.testing.assert_allclose(pose_error(T_d, T_a), [0.5, 0, 0, 0.2, 0, 0], atol=1e-15)


# --- twist and wrench transmission ------------------------------------------------------


def test_velocity_transmission_against_finite_difference():
    # A rigid body moves with twist [v, w] given at the origin of a (a coordinates). The
    # point at the origin of b and the body frame b are moved for dt and differentiated.
    rng = np.random.default_rng(5)
    T_ab = random_transform(rng)
    v, w = rng.normal(size=3), rng.normal(size=3)
    dt = 1e-7
    motion = transform(rot_from_rotvec(w * dt), v * dt)  # about a's origin, in a
    T_ab_moved = motion @ T_ab
    R = T_ab[:3, :3]
    v_b = R.T @ (T_ab_moved[:3, 3] - T_ab[:3, 3]) / dt
    w_b = rotvec_from_rot(R.T @ T_ab_moved[:3, :3]) / dt
    expected = velocity_transmission(T_ab) @ np.concatenate([v, w])
    np.testing.assert_allclose(expected, np.concatenate([v_b, w_b]), rtol=1e-5, atol=1e-6)


def test_wrench_transmission_lever_arm_hand_computed():
    # 10 N along z of b, b 0.5 m along x of a, frames parallel: M_a = [0.5,0,0] x [0,0,10].
    T_ab = transform(np.eye(3), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(wrench_transmission(T_ab) @ [0, 0, 10, 0, 0, 0],
                               [0, 0, 10, 0, -5, 0])
    # A pure moment is only turned.
    T_ab = transform(rot_z(math.pi / 2), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(wrench_transmission(T_ab) @ [0, 0, 0, 1, 0, 0],
                               [0, 0, 0, 0, 1, 0], atol=1e-15)


def test_wrench_transmission_power_balance_and_transpose():
    rng = np.random.default_rng(6)
    for _ in range(30):
        T_ab = random_transform(rng)
        wrench_b, twist_a = rng.normal(size=6), rng.normal(size=6)
        wrench_a = wrench_transmission(T_ab) @ wrench_b
        twist_b = velocity_transmission(T_ab) @ twist_a
        assert wrench_a @ twist_a == pytest.approx(wrench_b @ twist_b, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(wrench_transmission(T_ab), velocity_transmission(T_ab).T)


def test_transmissions_compose_and_invert():
    rng = np.random.default_rng(7)
    T_ab, T_bc = random_transform(rng), random_transform(rng)
    np.testing.assert_allclose(
        wrench_transmission(T_ab @ T_bc), wrench_transmission(T_ab) @ wrench_transmission(T_bc),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        velocity_transmission(inv_transform(T_ab)) @ velocity_transmission(T_ab), np.eye(6),
        atol=1e-12,
    )
