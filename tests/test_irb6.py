"""IRB 6 kinematics (thesis 2.2, Appendix A forward6.m / invkin6.m)."""

import math

import numpy as np
import pytest

from robotics import irb6
from robotics.errors import JointLimitError, RoboticsError, UnreachablePoseError
from robotics.frames import rot_x, rot_y, rot_z, transform

DEG = math.pi / 180

pytestmark = pytest.mark.usefixtures("both_kernels")  # compiled and Python, see conftest


def random_configs(n, seed=6):
    """Joint vectors uniformly inside the limits, |q2 - q3| <= 40 deg, q5 in (-pi, pi)."""
    rng = np.random.default_rng(seed)
    lo = np.array([-170, -40, -25, -90, -179.999]) * DEG
    hi = np.array([170, 40, 40, 90, 179.999]) * DEG
    out = []
    while len(out) < n:
        q = rng.uniform(lo, hi)
        if abs(q[1] - q[2]) <= 40 * DEG:
            out.append(q)
    return np.array(out)


def test_fk_home_hand_computed():
    # p = [L4 + flange, 0, base + L1 + L3] = [0.670 + 0.095, 0, 0.157 + 0.700 + 0.450]
    T = irb6.fk(np.zeros(5))
    np.testing.assert_allclose(T[:3, 3], [0.765, 0.0, 1.307], atol=1e-15)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])


def test_fk_home_with_tool():
    T = irb6.fk(np.zeros(5), tool_length=0.2)
    np.testing.assert_allclose(T[:3, 3], [0.965, 0.0, 1.307], atol=1e-15)


def test_fk_joint1_quarter_turn():
    T = irb6.fk([math.pi / 2, 0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.765, 1.307], atol=1e-15)
    np.testing.assert_allclose(T[:3, 0], [0, 1, 0], atol=1e-15)


def test_fk_joint2_tilts_upper_arm_forward():
    # Upper arm 30 deg from vertical toward +x: +0.45 sin 30 in x, 0.45 cos 30 in z.
    T = irb6.fk([0, 30 * DEG, 0, 0, 0])
    np.testing.assert_allclose(
        T[:3, 3], [0.225 + 0.765, 0.0, 0.857 + 0.45 * math.sqrt(3) / 2], atol=1e-15
    )


def test_fk_joint3_tilts_forearm_down():
    # Forearm 30 deg below horizontal: x = 0.67 cos 30 + 0.095, z = 1.307 - 0.67 sin 30.
    T = irb6.fk([0, 0, 30 * DEG, 0, 0])
    np.testing.assert_allclose(
        T[:3, 3], [0.67 * math.sqrt(3) / 2 + 0.095, 0.0, 1.307 - 0.335], atol=1e-15
    )


def test_fk_joint4_points_tool_down():
    T = irb6.fk([0, 0, 0, 90 * DEG, 0])
    np.testing.assert_allclose(T[:3, 3], [0.670, 0.0, 1.307 - 0.095], atol=1e-15)
    np.testing.assert_allclose(T[:3, 0], [0, 0, -1], atol=1e-15)


def test_orientation_is_dz_dy_dx():
    j1, j4, j5 = 0.3, -0.7, 2.1
    expected = rot_z(j1) @ rot_y(j4) @ rot_x(j5)
    np.testing.assert_allclose(irb6.orientation_from_j45(j1, j4, j5), expected, atol=1e-15)
    np.testing.assert_allclose(
        irb6.fk([j1, 0.1, 0.2, j4, j5])[:3, :3], expected, atol=1e-15
    )


def test_wrist_to_shoulder_distance_is_law_of_cosines():
    # Independent check of the arm geometry: shoulder (joint 2) at z = 0.857, elbow angle
    # between upper arm and forearm is pi/2 + q2 - q3.
    q = np.array([0.4, 0.3, -0.1, 0.0, 0.0])
    T = irb6.fk(q)
    wrist = T[:3, 3] - T[:3, 0] * irb6.FLANGE
    d = np.linalg.norm(wrist - [0, 0, 0.857])
    elbow = math.pi / 2 + q[1] - q[2]
    assert d == pytest.approx(math.sqrt(0.45**2 + 0.67**2 - 2 * 0.45 * 0.67 * math.cos(elbow)))


@pytest.mark.parametrize("tool_length", [0.0, 0.25])
def test_ik_inverts_fk_on_random_configs(tool_length):
    qs = random_configs(1000)
    worst = 0.0
    for q in qs:
        q_back = irb6.ik(irb6.fk(q, tool_length), tool_length, strict=True)
        worst = max(worst, float(np.max(np.abs(q_back - q))))
    assert worst < 1e-9


def test_fk_of_ik_reaches_position_of_unreachable_orientation():
    T = irb6.fk([0.2, 0.1, 0.1, 0.3, 0.4])
    T_bad = T.copy()
    T_bad[:3, :3] = T[:3, :3] @ rot_z(0.2)  # tool x axis leaves the vertical arm plane
    q = irb6.ik(T_bad)
    np.testing.assert_allclose(irb6.fk(q)[:3, 3], T[:3, 3], atol=1e-12)
    with pytest.raises(UnreachablePoseError, match=r"IRB6: .*orientation is 0\.1\d* rad away"):
        irb6.ik(T_bad, strict=True)


def test_ik_strict_accepts_reachable_orientation():
    q = np.array([-1.0, -0.2, 0.3, -0.5, -2.5])
    np.testing.assert_allclose(irb6.ik(irb6.fk(q), strict=True), q, atol=1e-12)


def test_ik_out_of_reach_raises_not_nan():
    T = transform(np.eye(3), [3.0, 0.0, 1.0])
    with pytest.raises(UnreachablePoseError, match=r"IRB6: pose with position \[3, 0, 1\].*acos"):
        irb6.ik(T)


def test_ik_check_false_returns_out_of_limit_solution():
    q = np.array([175 * DEG, 0.0, 0.0, 0.0, 0.0])
    T = irb6.fk(q, check=False)
    with pytest.raises(JointLimitError, match="IRB6: joint 1 = 175.0000 deg"):
        irb6.ik(T)
    np.testing.assert_allclose(irb6.ik(T, check=False), q, atol=1e-12)


@pytest.mark.parametrize(
    ("q", "message"),
    [
        ([171 * DEG, 0, 0, 0, 0], r"IRB6: joint 1 = 171.0000 deg .*\[-170.0, 170.0\]"),
        ([-171 * DEG, 0, 0, 0, 0], r"IRB6: joint 1 = -171.0000 deg"),
        ([0, 41 * DEG, 20 * DEG, 0, 0], r"IRB6: joint 2 = 41.0000 deg .*\[-40.0, 40.0\]"),
        ([0, -41 * DEG, -20 * DEG, 0, 0], r"IRB6: joint 2 = -41.0000 deg"),
        ([0, 0, 41 * DEG, 0, 0], r"IRB6: joint 3 = 41.0000 deg .*\[-25.0, 40.0\]"),
        ([0, 0, -26 * DEG, 0, 0], r"IRB6: joint 3 = -26.0000 deg"),
        ([0, 0, 0, 91 * DEG, 0], r"IRB6: joint 4 = 91.0000 deg .*\[-90.0, 90.0\]"),
        ([0, 0, 0, -91 * DEG, 0], r"IRB6: joint 4 = -91.0000 deg"),
        ([0, 30 * DEG, -15 * DEG, 0, 0], r"IRB6: joint 2 - joint 3 = 45.0000 deg"),
        ([0, -30 * DEG, 15 * DEG, 0, 0], r"IRB6: joint 2 - joint 3 = -45.0000 deg"),
    ],
)
def test_every_limit_error_names_the_joint(q, message):
    with pytest.raises(JointLimitError, match=message):
        irb6.check_joint_limits(q)
    with pytest.raises(JointLimitError, match=message):
        irb6.fk(q)


def test_joint5_is_unlimited():
    irb6.check_joint_limits([0, 0, 0, 0, 10.0])
    assert irb6.JOINT_LIMITS.shape == (2, 5)
    assert np.isinf(irb6.JOINT_LIMITS[:, 4]).all()
    assert irb6.J23_LIMIT == pytest.approx(40 * DEG)


def test_limits_are_inclusive():
    irb6.check_joint_limits([170 * DEG, 40 * DEG, 40 * DEG, 90 * DEG, 0])


def test_bad_joint_vector_shape():
    with pytest.raises(RoboticsError, match=r"IRB6: joint vector q must have shape \(5,\)"):
        irb6.fk(np.zeros(6))
    with pytest.raises(RoboticsError, match="IRB6: joint vector q must be finite"):
        irb6.fk([0, 0, math.nan, 0, 0])


def test_bad_pose_shape():
    with pytest.raises(RoboticsError, match="IRB6: pose T must be a finite 4x4 matrix"):
        irb6.ik(np.eye(3))


def test_ik_at_full_stretch_does_not_fail_on_rounding():
    # Upper arm and forearm aligned (elbow angle pi/2 + q2 - q3 = pi): acos(+-1) with
    # rounding; outside the j23 limit, so limits are off.
    q = np.array([0.3, 0.8, 0.8 - math.pi / 2, 0.2, 0.1])
    q_back = irb6.ik(irb6.fk(q, check=False), check=False)
    assert not np.any(np.isnan(q_back))
    np.testing.assert_allclose(irb6.fk(q_back, check=False), irb6.fk(q, check=False), atol=1e-7)
