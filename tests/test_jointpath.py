"""Tests of the joint-space conversion with variable steps (thesis 3.2)."""

import math

import numpy as np
import pytest

from robotics import irb6
from robotics.frames import rot_x, rot_z
from robotics.jointpath import (
    JointPathError,
    JointSpline,
    cart2jsp,
    cart2jsp6,
    fixed_orientation,
    irb6_pose_function,
    path_deviation,
    pose_function,
    slerp_orientation,
)
from robotics.path import make_path


def polar_ik(T, q_near):
    """A cylindrical robot q = (r, theta, z): an independent, analytic test robot."""
    x, y, z = T[:3, 3]
    return np.array([math.hypot(x, y), math.atan2(y, x), z])


def polar_fk(q):
    T = np.eye(4)
    T[:3, 3] = [q[0] * math.cos(q[1]), q[0] * math.sin(q[1]), q[2]]
    return T


POLAR_PATH = make_path([[0.3, -0.4, 0.0], [0.5, 0.4, 0.2], [-0.2, 0.6, 0.1]], zones=0.1)
#: A path inside the IRB 6 workspace (tool about 0.9 m from the base axis, 1.2 m high).
IRB6_PATH = make_path([[0.45, -0.70, 1.20], [0.40, -0.85, 1.25], [0.55, -0.80, 1.15]],
                      zones=0.05)


def test_hermite_spline_reproduces_a_cubic():
    # phi(l) = 1 + 2 l - l^2 + 0.5 l^3 on [0, 2], knots at 0, 0.5, 2.
    def phi(x):
        return 1 + 2 * x - x**2 + 0.5 * x**3

    def dphi(x):
        return 2 - 2 * x + 1.5 * x**2

    k = np.array([0.0, 0.5, 2.0])
    sp = JointSpline(k, phi(k[:-1])[:, None], phi(k[1:])[:, None], dphi(k[:-1])[:, None],
                     dphi(k[1:])[:, None])
    x = np.linspace(0, 2, 17)
    np.testing.assert_allclose(sp.evaluate(x)[:, 0], phi(x), atol=1e-12)
    np.testing.assert_allclose(sp.evaluate(x, 1)[:, 0], dphi(x), atol=1e-12)
    np.testing.assert_allclose(sp.evaluate(x, 2)[:, 0], -2 + 3 * x, atol=1e-12)
    np.testing.assert_allclose(sp.evaluate(x, 3)[:, 0], 3.0, atol=1e-12)


@pytest.mark.parametrize("gamma", [1e-3, 1e-4, 1e-5])
def test_dense_deviation_below_gamma_polar_robot(gamma):
    pose_at = pose_function(POLAR_PATH, fixed_orientation(np.eye(3)))
    sp = cart2jsp(pose_at, polar_ik, polar_fk, POLAR_PATH.length, gamma, 0.01,
                  breakpoints=POLAR_PATH.breakpoints)
    pos, _ = path_deviation(sp, pose_at, polar_fk, n=5001)
    assert pos < gamma
    # Tighter tolerance needs more knots (the variable step adapts).
    assert len(sp.knots) >= 4
    # Knots forced at the zone entry and exit.
    for b in POLAR_PATH.breakpoints:
        assert np.min(np.abs(sp.knots - b)) < 1e-12


def test_smaller_gamma_gives_more_knots():
    pose_at = pose_function(POLAR_PATH, fixed_orientation(np.eye(3)))
    counts = [len(cart2jsp(pose_at, polar_ik, polar_fk, POLAR_PATH.length, g, 0.01).knots)
              for g in (1e-3, 1e-5, 1e-7)]
    assert counts[0] < counts[1] < counts[2]


@pytest.mark.parametrize("gamma", [1e-3, 1e-4])
def test_irb6_dense_deviation_below_gamma(gamma):
    sp = cart2jsp6(IRB6_PATH, gamma=gamma, j4=0.1)
    pose_at = irb6_pose_function(IRB6_PATH, 0.1)
    pos, rot = path_deviation(sp, pose_at, lambda q: irb6.fk(q, check=False), n=5001)
    assert pos < gamma
    assert rot < 1e-3
    # Ends at the first and last waypoints exactly (the inverse kinematics is exact).
    np.testing.assert_allclose(irb6.fk(sp.evaluate(0.0))[:3, 3], IRB6_PATH.waypoints[0],
                               atol=1e-12)
    np.testing.assert_allclose(irb6.fk(sp.evaluate(IRB6_PATH.length))[:3, 3],
                               IRB6_PATH.waypoints[-1], atol=1e-12)
    # Joints 4 and 5 fixed along the path as in the thesis.
    q = sp.evaluate(np.linspace(0.0, IRB6_PATH.length, 50))
    np.testing.assert_allclose(q[:, 3], 0.1, atol=1e-9)
    np.testing.assert_allclose(q[:, 4], 0.0, atol=1e-9)


def test_irb6_interpolated_wrist_joints():
    j4 = [0.0, 0.2, -0.1]
    sp = cart2jsp6(IRB6_PATH, gamma=1e-4, j4=j4, j5=[0.0, 0.3, 0.3], gamma_rot=1e-3)
    lw = IRB6_PATH.waypoint_parameters
    np.testing.assert_allclose(sp.evaluate(lw)[:, 3], j4, atol=1e-9)
    mid = 0.5 * (lw[0] + lw[1])
    assert sp.evaluate(mid)[3] == pytest.approx(0.1, abs=1e-6)
    pose_at = irb6_pose_function(IRB6_PATH, j4, [0.0, 0.3, 0.3])
    pos, rot = path_deviation(sp, pose_at, lambda q: irb6.fk(q, check=False), n=5001)
    assert pos < 1e-4
    assert rot < 1e-3


def test_slerp_orientation_hits_waypoints_and_halfway():
    Rs = [np.eye(3), rot_z(0.6), rot_z(0.6) @ rot_x(0.4)]
    f = slerp_orientation(POLAR_PATH, Rs)
    lw = POLAR_PATH.waypoint_parameters
    got = f(lw)
    for R, G in zip(Rs, got, strict=True):
        np.testing.assert_allclose(G, R, atol=1e-12)
    np.testing.assert_allclose(f(0.5 * (lw[0] + lw[1]))[0], rot_z(0.3), atol=1e-12)


def test_orientation_deviation_tested_when_asked():
    # The polar robot keeps a fixed orientation; ask for a turning one with gamma_rot: the
    # error never meets the tolerance and the step shrinks to nothing.
    Rs = [np.eye(3), rot_z(0.6), rot_z(1.2)]
    pose_at = pose_function(POLAR_PATH, slerp_orientation(POLAR_PATH, Rs))
    with pytest.raises(JointPathError, match=r"cannot meet gamma_rot = 0.001 rad at l = "):
        cart2jsp(pose_at, polar_ik, polar_fk, POLAR_PATH.length, 1e-3, 0.01, gamma_rot=1e-3)


def test_bad_arguments():
    pose_at = pose_function(POLAR_PATH, fixed_orientation(np.eye(3)))
    with pytest.raises(JointPathError, match="gamma = 0.0 must be finite and > 0"):
        cart2jsp(pose_at, polar_ik, polar_fk, POLAR_PATH.length, 0.0, 0.01)
    with pytest.raises(JointPathError, match="not a 3x3 rotation"):
        fixed_orientation(2 * np.eye(3))
    with pytest.raises(JointPathError, match=r"rotations must have shape \(3, 3, 3\)"):
        slerp_orientation(POLAR_PATH, [np.eye(3)])
    with pytest.raises(JointPathError, match="j4 has 2 values"):
        irb6_pose_function(IRB6_PATH, j4=[0.0, 0.1])


def test_unreachable_path_names_the_joint():
    far = make_path([[0.45, -0.70, 1.20], [0.45, -0.70, 0.30]])
    with pytest.raises(irb6.JointLimitError, match=r"IRB6: joint 2 = .* deg is outside its "
                       r"limits .* deg, at l = 0\.\d{4} m of the 0\.9000 m path \(position "
                       r"\[0\.4500, -0\.7000, \d\.\d{4}\] m\)"):
        cart2jsp6(far)
