"""Third round of per-step speed-ups: the same numbers, bitwise, as the code they replace.

The reference functions below are the previous implementations (kept here, condensed, as
the expectation): the IK's wrist solutions and its branch-and-bound nearest solution. The
new code shares arithmetic between them instead of repeating it; every result must be
bitwise equal on random cases, at and near the wrist singularity, and with joint angles
that need the limit fit (joints 4 and 6 span more than one turn).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotics import irb2000
from robotics.frames import rot_x, rot_z

RNG = np.random.default_rng(2024)
LOWER, UPPER = irb2000.JOINT_LIMITS
TAU = 2.0 * math.pi


# ----------------------------------------------------------------------------- references
def _ref_residual_t6(m, t4, t5):
    c4, s4, c5, s5 = math.cos(t4), math.sin(t4), math.cos(t5), math.sin(t5)
    a00 = c4 * m[0][0] + s4 * m[1][0]
    a10 = -s4 * m[0][0] + c4 * m[1][0]
    return math.atan2(a10, c5 * a00 + s5 * m[2][0])


def _ref_wrist_solutions(t1, t3, rot, near45=None):
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rot
    c1, s1, c3, s3 = math.cos(t1), math.sin(t1), math.cos(t3), math.sin(t3)
    x3, y3, z3 = (c1 * s3, s1 * s3, c3), (s1, -c1, 0.0), (c1 * c3, s1 * c3, -s3)
    b = [(a[0] * r11 + a[1] * r21 + a[2] * r31, a[0] * r12 + a[1] * r22 + a[2] * r32,
          a[0] * r13 + a[1] * r23 + a[2] * r33) for a in (x3, y3, z3)]
    ct, st = irb2000._CT, irb2000._ST
    m = [(ct * bi[0] - st * bi[1], st * bi[0] + ct * bi[1], bi[2]) for bi in b]
    m13, m23, m33 = m[0][2], m[1][2], m[2][2]
    s5a = math.hypot(m13, m23)
    t5 = math.atan2(s5a, m33)
    if s5a < irb2000.WRIST_SINGULAR_TOL:
        if m33 > 0.0:
            total, sign = math.atan2(m[1][0], m[0][0]), 1.0
        else:
            total, sign = math.atan2(-m[1][0], -m[0][0]), -1.0
        if near45 is None:
            t4 = 0.0
        else:
            n4, n6 = near45
            target = n4 + sign * n6
            total += TAU * round((target - total) / TAU)
            t4 = n4 + 0.5 * (total - target)
        return [(t4, t5, _ref_residual_t6(m, t4, t5))]
    t4 = math.atan2(-m23, -m13)
    t6 = _ref_residual_t6(m, t4, t5)
    t4f = t4 - math.pi if t4 > 0.0 else t4 + math.pi
    t6f = t6 - math.pi if t6 > 0.0 else t6 + math.pi
    return [(t4, t5, t6), (t4f, -t5, t6f)]


def _ref_gap2(values, near):
    total = 0.0
    for i, v in enumerate(values):
        d = v + TAU * round((near[i] - v) / TAU) - near[i]
        total += d * d
    return total


def _ref_nearest(pose, near, limits):
    r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz = pose
    rot = (r11, r12, r13, r21, r22, r23, r31, r32, r33)
    lower, upper = (None, None) if limits is None else irb2000._limit_lists(limits)
    arms = irb2000._arm_solutions(px, py, pz, r13, r23, r33)
    order = sorted((_ref_gap2(arm, near), a) for a, arm in enumerate(arms))
    best, best_key, best_gap = None, None, math.inf
    for gap2, a in order:
        if math.sqrt(gap2) - 1e-6 > best_gap:
            break
        t1, t2, t3 = arms[a]
        for w, (t4, t5, t6) in enumerate(_ref_wrist_solutions(t1, t3, rot,
                                                              (near[3], near[5]))):
            sol = (t1, t2, t3, t4, t5, t6)
            if math.sqrt(_ref_gap2(sol, near)) - 1e-6 > best_gap:
                continue
            if lower is None:
                fitted = [v + TAU * round((near[i] - v) / TAU) for i, v in enumerate(sol)]
            else:
                fitted = [irb2000._fit(v, near[i], lower[i], upper[i])
                          for i, v in enumerate(sol)]
                if None in fitted:
                    continue
            d = sum((x - y) * (x - y) for x, y in zip(fitted, near, strict=True))
            if best_key is None or (d, a, w) < best_key:
                best, best_key, best_gap = fitted, (d, a, w), math.sqrt(d)
    return best if best is not None else irb2000._nearest_exhaustive(pose, near, limits)


# ----------------------------------------------------------------------------- cases
def _random_rot():
    a, b, c = RNG.uniform(-math.pi, math.pi, size=3)
    return (rot_z(a) @ rot_x(b) @ rot_z(c))[:3, :3]


def _poses(n):
    """Random reachable poses: in the limits, at the wrist singularity, beyond one turn."""
    for k in range(n):
        q = RNG.uniform(LOWER, UPPER)
        if k % 5 == 1:
            q[4] = RNG.choice([0.0, 1e-12, -3e-11])
        if k % 5 == 2:  # joints 4 and 6 beyond +-pi: the shifted angle may miss the limits
            q[3] = RNG.choice([-1, 1]) * RNG.uniform(math.pi, UPPER[3])
            q[5] = RNG.choice([-1, 1]) * RNG.uniform(math.pi, UPPER[5])
        spread = (1e-4, 0.01, 0.5, 2.0, 4.0)[k % 5]
        near = q + RNG.normal(size=6) * spread
        yield irb2000.fk(q), near.tolist()


def test_wrist_solutions_are_bitwise_the_previous_ones():
    for _ in range(300):
        rot = tuple(_random_rot().ravel().tolist())
        t1, t3 = RNG.uniform(-math.pi, math.pi, size=2).tolist()
        near45 = tuple(RNG.uniform(-6.0, 6.0, size=2).tolist())
        for n45 in (None, near45):
            assert irb2000._wrist_solutions(t1, t3, rot, n45) == \
                _ref_wrist_solutions(t1, t3, rot, n45)


def test_wrist_solutions_at_the_singularity_are_bitwise_the_previous_ones():
    for q5 in (0.0, 1e-12, -2e-11, math.pi, math.pi - 1e-12):
        q = np.array([0.2, 0.1, -0.3, 0.7, q5, -1.1])
        rot = tuple(irb2000.fk(q)[:3, :3].ravel().tolist())
        sols = irb2000._wrist_solutions(q[0], q[2], rot, (0.5, -0.9))
        assert len(sols) == 1
        assert sols == _ref_wrist_solutions(q[0], q[2], rot, (0.5, -0.9))


def test_nearest_is_bitwise_the_previous_branch_and_bound_and_the_full_search():
    for T, near in _poses(500):
        pose = irb2000._pose_floats(T)
        for limits in (irb2000.JOINT_LIMITS, None):
            got = irb2000._nearest(pose, near, limits)
            assert got == _ref_nearest(pose, near, limits)
            assert got == irb2000._nearest_exhaustive(pose, near, limits)


def test_nearest_recovers_the_joints_it_was_given():
    # Independent of the references: near = the generating joints within the limits.
    q = np.radians([20.0, 10.0, -15.0, 190.0, 40.0, -195.0])
    assert np.all((q >= LOWER) & (q <= UPPER))
    got = irb2000.ik_rows(irb2000.fk(q)[:3, :].ravel().tolist(), q + 1e-5)
    np.testing.assert_allclose(got, q, atol=1e-9)


def test_nearest_names_the_limit_violation_when_no_solution_fits():
    q = np.radians([20.0, 10.0, -15.0, 30.0, 40.0, 50.0])
    tight = (np.full(6, -1e-3), np.full(6, 1e-3))
    with pytest.raises(irb2000.UnreachablePoseError, match="violate the joint limits"):
        irb2000.ik_rows(irb2000.fk(q)[:3, :].ravel().tolist(), q, limits=tight)


# ----------------------------------------------------------------------------- joint rates
def _ref_cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _ref_solve3(c1, c2, c3, b):
    r1, r2, r3 = _ref_cross3(c2, c3), _ref_cross3(c3, c1), _ref_cross3(c1, c2)
    det = c1[0] * r1[0] + c1[1] * r1[1] + c1[2] * r1[2]
    if det == 0.0 or not math.isfinite(det):
        return (math.nan, math.nan, math.nan), math.inf
    x = tuple((r[0] * b[0] + r[1] * b[1] + r[2] * b[2]) / det for r in (r1, r2, r3))
    norm2 = sum(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] for r in (r1, r2, r3))
    return x, math.sqrt(norm2) / abs(det)


def test_solve3_is_bitwise_the_previous_cramer_rule_and_solves():
    for _ in range(500):
        c1, c2, c3, b = (tuple(v) for v in RNG.normal(size=(4, 3)).tolist())
        got = irb2000._solve3(c1, c2, c3, b)
        assert got == _ref_solve3(c1, c2, c3, b)
        A = np.column_stack([c1, c2, c3])
        np.testing.assert_allclose(got[0], np.linalg.solve(A, b), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got[1], np.linalg.norm(np.linalg.inv(A)), rtol=1e-9)
    x, norm = irb2000._solve3((1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 1.0))
    assert norm == math.inf and all(math.isnan(v) for v in x)


def test_joint_rates_accept_lists_of_ints_and_float_arrays_alike():
    q = [0, 1, 0, 1, 1, 0]
    twist = [0.1, 0.0, -0.2, 0.0, 0.3, 0.0]
    assert irb2000.joint_rates(q, twist) == irb2000.joint_rates(np.array(q, dtype=float),
                                                                np.array(twist))
    with pytest.raises(irb2000.RoboticsError, match="q must hold 6 joint values, got 5"):
        irb2000.joint_rates(q[:5], twist)


# ----------------------------------------------------------------------------- plants
def test_first_order_factors_give_the_same_step_and_the_exact_solution():
    from robotics import plant

    q, q_ref, qd_ref = RNG.normal(size=(3, 6)).tolist()
    T = RNG.uniform(0.01, 0.1, size=6).tolist()
    h = 1e-3
    factors = plant.first_order_factors(T, h)
    assert plant.first_order_step_floats(q, q_ref, qd_ref, T, h, factors) == \
        plant.first_order_step_floats(q, q_ref, qd_ref, T, h)
    # Exact solution of dq/dt = qd_ref + (q_ref - q)/T with the inputs held.
    x_ss = np.add(q_ref, np.multiply(T, qd_ref))
    expected = x_ss + (np.array(q) - x_ss) * np.exp(-h / np.array(T))
    np.testing.assert_allclose(plant.first_order_step_floats(q, q_ref, qd_ref, T, h, factors)[0],
                               expected, rtol=1e-13, atol=1e-15)


def _plant(cls, T):
    s = cls(instance_name="p")
    vr = {v.name: k for k, v in s.vars.items()}
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.set_real([vr[f"T[{k + 1}]"] for k in range(len(T))], T)
    s.exit_initialization_mode()
    return s, vr


def test_plants_follow_a_change_of_step_size_and_of_time_constants():
    from fmus.irb2000.coop_irb2000 import IRB2000

    s, vr = _plant(IRB2000, [0.05] * 6)
    q0 = np.array(s.x)
    q_ref = q0 + 0.1
    s.set_real([vr[f"q_ref[{k + 1}]"] for k in range(6)], q_ref.tolist())
    s.set_real([vr[f"qd_ref[{k + 1}]"] for k in range(6)], [0.0] * 6)
    assert s.do_step(0.0, 1e-3)
    np.testing.assert_allclose(s.x, q_ref - 0.1 * math.exp(-1e-3 / 0.05), rtol=0, atol=1e-15)
    x1 = np.array(s.x)
    assert s.do_step(1e-3, 2e-3)  # a new step size: new factors
    np.testing.assert_allclose(s.x, q_ref - (q_ref - x1) * math.exp(-2e-3 / 0.05), atol=1e-15)
    x2 = np.array(s.x)
    s.T[:] = [0.02] * 6  # new time constants (as a restored FMU state may bring): new factors
    assert s.do_step(3e-3, 2e-3)
    np.testing.assert_allclose(s.x, q_ref - (q_ref - x2) * math.exp(-2e-3 / 0.02), atol=1e-15)


# ----------------------------------------------------------------------------- controller
def _controller(values):
    from fmus.forcectl.coop_admittance import Admittance

    s = Admittance(instance_name="c")
    vr = {v.name: k for k, v in s.vars.items()}
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    for name, value in values.items():
        s.set_real([vr[name]], [float(value)])
    s.exit_initialization_mode()
    return s, vr


def _vec(s, vr, base):
    return s.get_real([vr[f"{base}[{k + 1}]"] for k in range(6)])


def test_controller_with_held_and_moving_q_nom_equals_the_chain_called_afresh():
    from robotics import forcectl

    q = np.radians([10.0, 20.0, 10.0, 30.0, 60.0, 40.0])
    values = {f"q[{k + 1}]": q[k] for k in range(6)}
    values |= {f"q_nom[{k + 1}]": q[k] for k in range(6)}
    values["F_sensor[3]"] = 50.0  # a force error: X_mod grows, the IK runs every step
    s, vr = _controller(values)
    qnom_vrs = [vr[f"q_nom[{k + 1}]"] for k in range(6)]
    for k in range(30):
        if k % 3 == 0:  # q_nom moves every third step, else it is held
            s.set_real(qnom_vrs, (q + 1e-3 * k).tolist())
        assert s.do_step(k * 1e-3, 1e-3)
        x_mod = _vec(s, vr, "X_mod")
        rate = [r / d for r, d in zip(forcectl.law_input_floats(
            s._gains, _vec(s, vr, "F_est"), [0.0] * 6), s._gains.d.tolist(), strict=True)]
        expected = forcectl.joint_references_floats(
            s.q_nom, s.qd_nom, s.q, x_mod,
            [s.rate_gain * r for r in rate])
        assert any(x_mod)
        assert (_vec(s, vr, "q_ref"), _vec(s, vr, "qd_ref")) == expected


def test_controller_refuses_a_nan_input_once_checked_per_step():
    q = np.radians([10.0, 20.0, 10.0, 30.0, 60.0, 40.0])
    values = {f"q[{k + 1}]": q[k] for k in range(6)}
    values |= {f"q_nom[{k + 1}]": q[k] for k in range(6)}
    s, vr = _controller(values)
    assert s.do_step(0.0, 1e-3)
    s.set_real([vr["F_sensor[2]"]], [math.nan])
    assert s.chain_error == ""
    s.get_real([vr["q_ref[1]"]])  # an output read outside do_step checks the inputs
    assert "F_sensor[2] = nan" in s.chain_error
    assert not s.do_step(1e-3, 1e-3)
    assert "F_sensor[2] = nan is not finite" in s.log_queue[-1].msg


# ----------------------------------------------------------------------------- arm solutions
def _ref_arm_solutions(px, py, pz, r13, r23, r33):
    m = irb2000
    wx, wy, wz = px - m.WCP_TO_TCP * r13, py - m.WCP_TO_TCP * r23, pz - m.WCP_TO_TCP * r33
    r = math.hypot(wx, wy)
    t1 = 0.0 if r < m.ARM_SINGULAR_TOL else math.atan2(wy, wx)
    c1, s1 = math.cos(t1), math.sin(t1)
    u_front = c1 * wx + s1 * wy
    v = m._D1 - wz
    out = []
    for t1_s, u in ((t1, u_front), (t1 + math.pi if t1 <= 0.0 else t1 - math.pi, -u_front)):
        dist2 = u * u + v * v
        cg = (dist2 - m._A2 * m._A2 - m._L3 * m._L3) / (2.0 * m._A2 * m._L3)
        if cg > 1.0 + 1e-12 or cg < -1.0 - 1e-12:
            raise m.UnreachablePoseError(m.ROBOT, (px, py, pz), "out of reach")
        cg = min(1.0, max(-1.0, cg))
        g0 = math.acos(cg)
        base = math.atan2(v, u)
        for g in (g0, -g0) if g0 > 0.0 else (g0,):
            phi2 = base - math.atan2(m._L3 * math.sin(g), m._A2 + m._L3 * cg)
            out.append((t1_s, phi2 + math.pi / 2, phi2 + g - m._BETA3 + math.pi / 2))
    return out


def test_arm_solutions_are_bitwise_the_previous_ones():
    for k, (T, _) in enumerate(_poses(400)):
        rows = T[:3, :].ravel().tolist()
        if k % 7 == 0:  # the WCP on the joint 1 axis (the arm singularity), 1.2 m high
            rows[3] = irb2000.WCP_TO_TCP * rows[2]
            rows[7] = irb2000.WCP_TO_TCP * rows[6]
            rows[11] = 1.2 + irb2000.WCP_TO_TCP * rows[10]
        args = (rows[3], rows[7], rows[11], rows[2], rows[6], rows[10])
        assert irb2000._arm_solutions(*args) == _ref_arm_solutions(*args)
    # Elbow stretched (acos(1) = 0): one elbow solution per shoulder.
    q = np.array([0.3, 0.2, irb2000._BETA3 - math.pi / 2 + 0.2, 0.1, 0.5, 0.0])
    rows = irb2000.fk(q)[:3, :].ravel().tolist()
    args = (rows[3], rows[7], rows[11], rows[2], rows[6], rows[10])
    assert irb2000._arm_solutions(*args) == _ref_arm_solutions(*args)
    with pytest.raises(irb2000.UnreachablePoseError, match="beyond the arm's reach"):
        irb2000._arm_solutions(5.0, 0.0, 1.0, 0.0, 0.0, 1.0)


def test_ik_rows_unchecked_is_the_checked_ik_and_the_chain_still_names_a_short_q():
    from robotics import forcectl

    for T, near in _poses(100):
        rows = T[:3, :].ravel().tolist()
        assert irb2000.ik_rows(rows, near, check=False) == irb2000.ik_rows(rows, near)
    q = [0.1, 0.2, 0.1, 0.3, 0.6, 0.4]
    with pytest.raises(irb2000.RoboticsError, match="q_near must hold 6 joint values, got 5"):
        forcectl.joint_references_floats(q, q, q[:5], [1e-3] * 6, [0.0] * 6)
