"""Tests of the IRB 2000 kinematics (thesis 2.1, Table 2.1) against hand-computed values,
finite differences and round trips."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from robotics import irb2000 as k
from robotics.errors import JointLimitError, RoboticsError, UnreachablePoseError
from robotics.frames import rot_x, rot_y, rot_z, rotvec_from_rot, transform

LOWER, UPPER = k.JOINT_LIMITS
C230, S230 = math.cos(math.radians(230.0)), math.sin(math.radians(230.0))

pytestmark = pytest.mark.usefixtures("both_kernels")  # compiled and Python, see conftest


def random_configs(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(LOWER, UPPER, size=(n, 6))


def pose_errors(T_a, T_b):
    """(position error m, orientation error rad) between two poses."""
    dp = np.max(np.abs(T_a[:3, 3] - T_b[:3, 3]))
    dr = np.linalg.norm(rotvec_from_rot(T_a[:3, :3].T @ T_b[:3, :3]))
    return dp, dr


# ---------------------------------------------------------------------------------------------
# Forward kinematics by hand
# ---------------------------------------------------------------------------------------------
#
# Home q = 0: phi = (0, -pi/2, 0, 0, 0, pi), T_{i-1,i} = Rz(phi) Tz(d) Tx(a) Rx(alpha).
# Rx(-pi/2) maps (y, z) -> (-z, y), Rx(+pi/2) maps (y, z) -> (z, -y).
#  frame 1: o1 = (0, 0, 0.75); x1 = X, y1 = -Z, z1 = Y            (X, Y, Z: base axes)
#  frame 2: Rz(-pi/2) then a = 0.71 along x2: x2 = -y1 = Z, y2 = x1 = X, z2 = Y,
#           o2 = o1 + 0.71 Z = (0, 0, 1.46)
#  frame 3: a = 0.125 along x3 = x2 = Z: o3 = (0, 0, 1.585); y3 = -z2 = -Y, z3 = y2 = X
#  frame 4: d = 0.85 along z3: o4 = (0.85, 0, 1.585); x4 = Z, y4 = z3 = X, z4 = -y3 = Y
#  frame 5: o5 = o4 (the WCP); x5 = Z, y5 = -z4 = -Y, z5 = y4 = X
#  frame 6: Rz(pi): x6 = -Z, y6 = Y, z6 = X; d = 0.1: o6 = (0.95, 0, 1.585)
#  frame S: Rz(230 deg): xS = c x6 + s y6 = (0, s, -c), yS = -s x6 + c y6 = (0, c, s), zS = X,
#           with c = cos 230 = -0.642788, s = sin 230 = -0.766044; d = 0.11: oS = (1.06, 0, 1.585)
#  TCP:     d = 0.281: o = (1.341, 0, 1.585), same axes as S.
HOME_ORIGINS = [
    (0.0, 0.0, 0.75),
    (0.0, 0.0, 1.46),
    (0.0, 0.0, 1.585),
    (0.85, 0.0, 1.585),
    (0.85, 0.0, 1.585),
    (0.95, 0.0, 1.585),
    (1.06, 0.0, 1.585),
    (1.341, 0.0, 1.585),
]
HOME_Z = [(0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0), (1, 0, 0), (1, 0, 0), (1, 0, 0)]
HOME_R_TCP = np.array([[0.0, 0.0, 1.0], [S230, C230, 0.0], [-C230, S230, 0.0]])


def test_fk_home_matches_hand_derivation():
    T = k.fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [1.341, 0.0, 1.585], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], HOME_R_TCP, atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], [[0, 0, 1], [-0.766044, -0.642788, 0],
                                           [0.642788, -0.766044, 0]], atol=1e-6)  # fmt: skip
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])


def test_fk_frames_home_origins_and_axes():
    frames = k.fk_frames(np.zeros(6))
    assert len(frames) == 8
    for i, (T, o, z) in enumerate(zip(frames, HOME_ORIGINS, HOME_Z, strict=True)):
        np.testing.assert_allclose(T[:3, 3], o, atol=1e-12, err_msg=f"origin of frame {i + 1}")
        np.testing.assert_allclose(T[:3, 2], z, atol=1e-12, err_msg=f"z axis of frame {i + 1}")
    np.testing.assert_allclose(k.fk_sensor(np.zeros(6)), frames[6], atol=1e-12)
    np.testing.assert_allclose(k.wrist_centre(np.zeros(6)), [0.85, 0.0, 1.585], atol=1e-12)


def test_fk_joint1_turns_the_home_pose_about_base_z():
    T = k.fk([math.pi / 2, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [0.0, 1.341, 1.585], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], rot_z(math.pi / 2) @ HOME_R_TCP, atol=1e-12)


def test_fk_absolute_theta2_translates_without_turning():
    # Parallelogram: theta2 = 90 deg tilts the lower arm forward (horizontal), the upper arm
    # keeps its absolute angle theta3 = 0: WCP = (0.71 + 0.85, 0, 0.75 + 0.125).
    T = k.fk([0, math.pi / 2, 0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [1.56 + 0.491, 0.0, 0.875], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], HOME_R_TCP, atol=1e-12)


def test_fk_theta5_bends_the_tool_down():
    # theta5 = 90 deg: z5 = R03 (-c4 s5, -s4 s5, c5) = -x3 = -Z, TCP 0.491 m below the WCP.
    T = k.fk([0, 0, 0, 0, math.pi / 2, 0])
    np.testing.assert_allclose(T[:3, 3], [0.85, 0.0, 1.585 - 0.491], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)


def test_fast_fk_agrees_with_generic_dh_chain():
    for q in random_configs(200, 1):
        np.testing.assert_allclose(k.fk(q), k.fk_numpy(q), atol=1e-12)
        np.testing.assert_allclose(k.fk_sensor(q), k.fk_frames_numpy(q)[6], atol=1e-12)
        for T_fast, T_ref in zip(k.fk_frames(q), k.fk_frames_numpy(q), strict=True):
            np.testing.assert_allclose(T_fast, T_ref, atol=1e-12)


def test_relative_absolute_angles_round_trip():
    q = np.array([0.1, 0.2, -0.3, 0.4, 0.5, 0.6])
    phi = k.relative_angles(q)
    np.testing.assert_allclose(phi, [0.1, 0.2 - math.pi / 2, -0.5, 0.4, 0.5, 0.6 + math.pi])
    np.testing.assert_allclose(k.absolute_angles(phi), q, atol=1e-15)


def test_fk_rejects_wrong_length():
    with pytest.raises(RoboticsError, match="IRB2000: q must hold 6 joint values, got 5"):
        k.fk([0.0] * 5)


# ---------------------------------------------------------------------------------------------
# Joint limits
# ---------------------------------------------------------------------------------------------


def test_check_joint_limits_names_the_joint():
    k.check_joint_limits(np.zeros(6))
    q = np.zeros(6)
    q[2] = math.radians(70.0)
    with pytest.raises(
        JointLimitError,
        match=r"IRB2000: joint 3 = 70\.0000 deg is outside its limits \[-60\.0, 65\.0\] deg",
    ) as info:
        k.check_joint_limits(q)
    assert info.value.joint == "joint 3"


def test_check_joint_limits_custom_limits():
    limits = (np.full(6, -0.1), np.full(6, 0.1))
    with pytest.raises(JointLimitError, match="joint 6"):
        k.check_joint_limits([0, 0, 0, 0, 0, 0.2], limits)


# ---------------------------------------------------------------------------------------------
# Inverse kinematics
# ---------------------------------------------------------------------------------------------


def test_ik_round_trip_on_random_configurations():
    for q in random_configs(1000, 2):
        T = k.fk(q)
        sol = k.ik(T, q)
        dp, dr = pose_errors(T, k.fk(sol))
        assert dp < 1e-9 and dr < 1e-9, (q, sol)
        # The original configuration is itself a solution and the nearest one to itself.
        np.testing.assert_allclose(sol, q, atol=1e-8)


def test_ik_all_solutions_reach_the_pose():
    q = np.array([0.3, 0.2, 0.1, 0.5, 0.7, -0.4])
    T = k.fk(q)
    sols = k.ik_all(T, limits=None)
    assert len(sols) == 8  # shoulder x elbow x wrist flip
    distinct = {tuple(np.round(np.mod(s, 2 * math.pi), 6)) for s in sols}
    assert len(distinct) == 8
    for s in sols:
        dp, dr = pose_errors(T, k.fk(s))
        assert dp < 1e-9 and dr < 1e-9
    assert any(np.allclose(s, q, atol=1e-9) for s in sols)
    for s in k.ik_all(T):
        assert np.all(s >= LOWER) and np.all(s <= UPPER)


def _shifted_candidates(sol):
    """Every 2 pi shift of every joint of ``sol`` that lies within the limits."""
    per_joint = []
    for i, v in enumerate(sol):
        shifted = [v + 2 * math.pi * j for j in (-2, -1, 0, 1, 2)]
        per_joint.append([s for s in shifted if LOWER[i] - 1e-9 <= s <= UPPER[i] + 1e-9])
    return [np.array(c) for c in itertools.product(*per_joint)]


def test_ik_returns_the_nearest_solution():
    rng = np.random.default_rng(3)
    for q in random_configs(200, 4):
        T = k.fk(q)
        q_near = q + rng.normal(scale=1.5, size=6)
        sol = k.ik(T, q_near)
        candidates = [c for s in k.ik_all(T, limits=None) for c in _shifted_candidates(s)]
        best = min(np.linalg.norm(c - q_near) for c in candidates)
        assert np.linalg.norm(sol - q_near) <= best + 1e-9
        dp, dr = pose_errors(T, k.fk(sol))
        assert dp < 1e-9 and dr < 1e-9


def test_ik_wraps_joints_4_and_6_toward_q_near():
    q = np.array([0.2, 0.1, 0.2, math.radians(190.0), 0.6, math.radians(-195.0)])
    T = k.fk(q)
    canonical = k.ik_all(T)
    assert all(-math.pi <= s[3] <= math.pi and -math.pi <= s[5] <= math.pi for s in canonical)
    np.testing.assert_allclose(k.ik(T, q), q, atol=1e-9)


def test_ik_wrist_singularity_keeps_the_sum_of_joints_4_and_6():
    # theta5 = 0: only theta4 + theta6 = 0.8 is fixed. The thesis sets both to 0 (which would
    # miss this pose); ik_all puts joint 4 at 0, ik splits the rest evenly around q_near.
    q = np.array([0.3, 0.2, 0.1, 0.3, 0.0, 0.5])
    T = k.fk(q)
    singular = [s for s in k.ik_all(T) if abs(s[4]) < 1e-9]
    assert singular, "the theta5 = 0 solution must be listed"
    for s in singular:
        assert s[3] == 0.0
        assert s[5] == pytest.approx(0.8, abs=1e-12)
    q_near = np.array([0.3, 0.2, 0.1, 0.1, 0.0, 0.2])
    sol = k.ik(T, q_near)
    # Nearest point of the line theta4 + theta6 = 0.8 to (0.1, 0.2): shift both by 0.25.
    np.testing.assert_allclose(sol, [0.3, 0.2, 0.1, 0.35, 0.0, 0.45], atol=1e-12)
    dp, dr = pose_errors(T, k.fk(sol))
    assert dp < 1e-12 and dr < 1e-12


@pytest.mark.parametrize("theta5", [1e-6, 1e-9, 1e-11, -1e-8])
def test_ik_near_wrist_singularity_stays_exact(theta5):
    q = np.array([0.3, 0.2, 0.1, 1.0, theta5, -0.4])
    T = k.fk(q)
    for q_near in (q, np.zeros(6)):
        dp, dr = pose_errors(T, k.fk(k.ik(T, q_near)))
        assert dp < 1e-9 and dr < 1e-9


def test_ik_tracks_a_path_through_the_wrist_singularity():
    # theta5 sweeps through 0 in 1 mrad steps; feeding back the previous solution as q_near
    # must follow the path without jumps (no flip, joints 4 and 6 continuous).
    q_prev = None
    for t5 in np.linspace(-0.05, 0.05, 101):
        q = np.array([0.3, 0.2, 0.1, 0.4 + 2 * t5, t5, -0.2 + 3 * t5])
        T = k.fk(q)
        sol = k.ik(T, q if q_prev is None else q_prev)
        dp, dr = pose_errors(T, k.fk(sol))
        assert dp < 1e-9 and dr < 1e-9
        if q_prev is not None:
            assert np.max(np.abs(sol - q_prev)) < 0.01, (t5, sol, q_prev)
        q_prev = sol


def test_ik_arm_singularity_sets_joint1_to_zero():
    # WCP on the joint 1 axis: u = a2 s2 + a3 s3 + d4 c3 = 0 with theta3 = 60 deg.
    t3 = math.radians(60.0)
    t2 = math.asin(-(0.125 * math.sin(t3) + 0.85 * math.cos(t3)) / 0.71)
    q = np.array([0.7, t2, t3, 0.2, 0.5, 0.3])
    assert np.hypot(*k.wrist_centre(q)[:2]) < 1e-12
    T = k.fk(q)
    sol = k.ik(T, q)
    assert sol[0] == 0.0  # thesis 2.1.2: joint 1 free, set to zero
    dp, dr = pose_errors(T, k.fk(sol))
    assert dp < 1e-9 and dr < 1e-9


def test_ik_unreachable_far_pose_names_position():
    T = transform(np.eye(3), [5.0, 0.0, 0.0])
    with pytest.raises(
        UnreachablePoseError,
        match=r"IRB2000: pose with position \[5, 0, 0\] m is unreachable: the wrist centre .*"
        r"beyond the arm's reach",
    ) as info:
        k.ik(T, np.zeros(6))
    np.testing.assert_allclose(info.value.position, [5.0, 0.0, 0.0])
    with pytest.raises(UnreachablePoseError, match="beyond the arm's reach"):
        k.ik_all(T)


def test_ik_unreachable_too_close_pose():
    # WCP 0.05 m from the joint 2 axis, inside |a2 - sqrt(a3^2 + d4^2)| = 0.149 m.
    T = transform(np.eye(3), [0.05, 0.0, 0.75 + 0.491])
    with pytest.raises(UnreachablePoseError, match=r"\[0\.05, 0, 1\.241\].*minimum reach"):
        k.ik(T, np.zeros(6))


def test_ik_pose_outside_joint_limits():
    # theta5 = 150 deg is beyond +-120 deg and every other solution breaks another limit.
    T = k.fk([0, 0, 0, 0, math.radians(150.0), 0])
    assert len(k.ik_all(T, limits=None)) == 8
    assert k.ik_all(T) == []
    with pytest.raises(UnreachablePoseError, match="all 8 solutions violate the joint limits"):
        k.ik(T, np.zeros(6))
    sol = k.ik(T, np.zeros(6), limits=None)
    dp, dr = pose_errors(T, k.fk(sol))
    assert dp < 1e-9 and dr < 1e-9


@pytest.mark.parametrize(
    ("T", "message"),
    [
        (np.eye(3), r"T must be a 4x4 homogeneous transform, got shape \(3, 3\)"),
        (np.full((4, 4), np.nan), "T must be finite"),
        (transform(2.0 * np.eye(3), [1.0, 0, 1.0]), "not orthonormal"),
    ],
)
def test_ik_rejects_malformed_transform(T, message):
    with pytest.raises(RoboticsError, match=message):
        k.ik(T, np.zeros(6))


def test_ik_rejects_malformed_q_near():
    with pytest.raises(RoboticsError, match="q_near must hold 6 joint values, got 3"):
        k.ik(k.fk(np.zeros(6)), [0.0, 0.0, 0.0])


def test_ik_numpy_reference_finds_the_same_solutions():
    for q in random_configs(50, 5):
        T = k.fk(q)
        fast = k.ik_all(T, limits=None)
        ref = k.ik_all_numpy(T)
        assert len(fast) == len(ref) == 8
        for s in fast:
            assert min(np.max(np.abs(np.angle(np.exp(1j * (s - r))))) for r in ref) < 1e-8


def test_ik_accepts_a_rotated_grasp_pose():
    # A pose built from elementary rotations, not from fk: ik must reproduce it exactly.
    R = rot_z(0.4) @ rot_y(2.0) @ rot_x(-0.3)
    T = transform(R, [1.2, 0.3, 0.9])
    sol = k.ik(T, np.zeros(6))
    dp, dr = pose_errors(T, k.fk(sol))
    assert dp < 1e-9 and dr < 1e-9
    k.check_joint_limits(sol)


# ---------------------------------------------------------------------------------------------
# Jacobian
# ---------------------------------------------------------------------------------------------


def _pose_of(q, point):
    if point == "TCP":
        return k.fk(q)
    if point == "S":
        return k.fk_sensor(q)
    return k.fk_frames(q)[5]


def fd_jacobian(q, point="TCP", absolute=True, h=1e-6):
    """Central finite differences of FK: [dp/dq; w] with w from R(q+h) R(q-h)^T."""
    J = np.empty((6, 6))
    for i in range(6):
        if absolute:
            dq = np.zeros(6)
            dq[i] = h
            qp, qm = q + dq, q - dq
        else:
            phi = k.relative_angles(q)
            dphi = np.zeros(6)
            dphi[i] = h
            qp, qm = k.absolute_angles(phi + dphi), k.absolute_angles(phi - dphi)
        Tp, Tm = _pose_of(qp, point), _pose_of(qm, point)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, i] = rotvec_from_rot(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    return J


@pytest.mark.parametrize("point", ["TCP", "S", "6"])
@pytest.mark.parametrize("absolute", [True, False])
def test_jacobian_matches_finite_differences(point, absolute):
    for q in random_configs(20, 6):
        J = k.jacobian(q, absolute=absolute, point=point)
        np.testing.assert_allclose(J, fd_jacobian(q, point, absolute), atol=1e-6)
        np.testing.assert_allclose(J, k.jacobian_numpy(q, absolute, point), atol=1e-12)


def test_absolute_jacobian_is_thesis_column_rule():
    # Thesis 2.1.3: abs J = [J1, J2 - J3, J3, J4, J5, J6] of the relative-angle Jacobian.
    q = np.array([0.2, -0.4, 0.3, 1.0, -0.8, 0.5])
    J_rel = fd_jacobian(q, absolute=False)
    expected = J_rel.copy()
    expected[:, 1] = J_rel[:, 1] - J_rel[:, 2]
    np.testing.assert_allclose(k.jacobian(q), expected, atol=1e-6)
    # Column 2 moves the upper arm parallel to itself: no angular velocity.
    np.testing.assert_allclose(k.jacobian(q)[3:, 1], 0.0, atol=1e-15)


def test_jacobian_rejects_unknown_point():
    with pytest.raises(RoboticsError, match=r"point must be one of \['6', 'S', 'TCP'\], got 'X'"):
        k.jacobian(np.zeros(6), point="X")


def test_joint_torques_at_home_by_hand():
    # Home: z0 = Z, z1 = z2 = Y, z3 = X, z4 = Y, z5 = X; o1 = (0,0,.75), o2 = (0,0,1.46),
    # o3 = (0,0,1.585), WCP = (.85,0,1.585), TCP p = (1.341,0,1.585).
    # Fx = 1 N: tau2 = (Y x (o2 - o1)).X = 0.71, tau3 = (Y x (p - o2)).X = 0.125.
    np.testing.assert_allclose(
        k.joint_torques(np.zeros(6), [1, 0, 0, 0, 0, 0]), [0, 0.71, 0.125, 0, 0, 0], atol=1e-12
    )
    # Fz = 1 N: tau3 = (Y x (p - o2)).Z = -1.341, tau5 = (Y x (p - WCP)).Z = -0.491.
    np.testing.assert_allclose(
        k.joint_torques(np.zeros(6), [0, 0, 1, 0, 0, 0]), [0, 0, -1.341, 0, -0.491, 0],
        atol=1e-12,
    )  # fmt: skip
    # Mx = 1 N.m: joints 4 and 6 turn about X (tau = 1); joint 5 and 2 feel nothing.
    np.testing.assert_allclose(
        k.joint_torques(np.zeros(6), [0, 0, 0, 1, 0, 0]), [0, 0, 0, 1, 0, 1], atol=1e-12
    )


def test_power_balance_force_velocity_equals_torque_joint_rate():
    rng = np.random.default_rng(7)
    for q in random_configs(20, 8):
        qd = rng.normal(size=6)
        wrench = rng.normal(size=6) * np.array([100, 100, 100, 10, 10, 10])
        h = 1e-6
        Tp, Tm = k.fk(q + h * qd), k.fk(q - h * qd)
        v_lin = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        v_ang = rotvec_from_rot(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
        v = np.concatenate([v_lin, v_ang])
        tau = k.joint_torques(q, wrench)
        assert wrench @ v == pytest.approx(tau @ qd, rel=1e-6, abs=1e-6)


def test_joint_torques_rejects_wrong_wrench():
    with pytest.raises(RoboticsError, match=r"wrench must hold 6 values, got shape \(3,\)"):
        k.joint_torques(np.zeros(6), [1.0, 2.0, 3.0])
