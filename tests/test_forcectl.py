"""Force-control laws against their analytic solutions (thesis 4.3, 5.5, 6.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotics.errors import RoboticsError
from robotics.forcectl import (
    AdmittanceGains,
    DirectForceGains,
    ImpedanceGains,
    admittance_step,
    dead_zone,
    impedance_step,
    law_input,
    law_output,
    law_rate,
    law_step,
    lowpass_step,
    pi_tracking_output,
    pi_tracking_step,
)

E = np.array([2.0, -1.0, 0.5, 0.2, -0.1, 0.05])  # N and N.m
ALL = np.ones(6, dtype=bool)

pytestmark = pytest.mark.usefixtures("both_kernels")  # compiled and Python, see conftest


def run_pi(gains, errors, h):
    """X_mod after each step of a sequence of held errors, and the final integrator."""
    integ = np.zeros(6)
    out = []
    for e in errors:
        integ = pi_tracking_step(e, integ, gains, h)
        out.append(pi_tracking_output(e, integ, gains))
    return np.array(out), integ


def euler_pi(gains, error_of_t, t_end, dt=5e-5):
    """Independent reference: forward Euler of the continuous PI with tracking, fine step."""
    n = round(t_end / dt)
    integ = np.zeros(6)
    out = np.zeros((n + 1, 6))
    out[0] = np.clip(gains.kc * error_of_t(0.0), -gains.limit, gains.limit)
    for k in range(n):
        e = error_of_t(k * dt)
        v = gains.kc * e + integ
        u = np.clip(v, -gains.limit, gains.limit)
        integ = integ + dt * (gains.kc * e / gains.ti + (u - v) / gains.tt)
        out[k + 1] = np.clip(gains.kc * error_of_t((k + 1) * dt) + integ, -gains.limit, gains.limit)
    return np.linspace(0.0, n * dt, n + 1), out


class TestThesisGains:
    def test_defaults_are_the_thesis_values_in_si(self):
        g = DirectForceGains.create()
        # 0.5 mm/N = 5e-4 m/N; 1e-5 rad/(N.mm) = 1e-2 rad/(N.m)
        np.testing.assert_allclose(g.kc, [5e-4] * 3 + [1e-2] * 3)
        np.testing.assert_allclose(g.ti, [0.3] * 3 + [0.5] * 3)
        np.testing.assert_allclose(g.tt, g.ti)
        imp = ImpedanceGains.create()
        np.testing.assert_allclose(imp.k, [700.0] * 3 + [100.0] * 3)  # 0.7 N/mm, 1e5 N.mm/rad
        np.testing.assert_allclose(imp.d, [10.0] * 3 + [0.5] * 3)  # 0.01 N.s/mm, 500 N.mm.s/rad
        adm = AdmittanceGains.create()
        np.testing.assert_allclose(adm.d, [700.0] * 3 + [50.0] * 3)  # 0.7 N.s/mm, 5e4 N.mm.s/rad

    @pytest.mark.parametrize(
        ("factory", "kwargs", "match"),
        [
            (DirectForceGains.create, {"ti": [0.3, 0.3, 0.3, 0.0, 0.5, 0.5]}, r"Ti\[4\] = 0\.0"),
            (DirectForceGains.create, {"kc": [-1e-4] + [1e-3] * 5}, r"Kc\[1\] = -0\.0001"),
            (DirectForceGains.create, {"tt": [1.0] * 5 + [float("nan")]}, r"Tt\[6\]"),
            (DirectForceGains.create, {"limit": [0.0] * 6}, r"X_limit\[1\]"),
            (ImpedanceGains.create, {"k": [700.0, 0.0, 700.0, 100.0, 100.0, 100.0]}, r"K\[2\]"),
            (ImpedanceGains.create, {"d": [10.0] * 5 + [-0.5]}, r"D\[6\] = -0\.5"),
            (AdmittanceGains.create, {"d": [700.0, 700.0, -1.0, 50.0, 50.0, 50.0]}, r"D\[3\]"),
            (AdmittanceGains.create, {"d": [700.0] * 5}, r"D must have 6 elements, got 5"),
        ],
    )
    def test_non_positive_gain_is_named(self, factory, kwargs, match):
        with pytest.raises(RoboticsError, match=match):
            factory(**kwargs)

    def test_infinite_limit_means_no_limit(self):
        g = DirectForceGains.create(limit=[math.inf] * 6)
        out, _ = run_pi(g, [E * 1e4] * 10, 0.01)
        np.testing.assert_allclose(out[-1], g.kc * E * 1e4 * (1.0 + 0.1 / g.ti))

    def test_non_positive_step_is_rejected(self):
        with pytest.raises(RoboticsError, match=r"step size h = 0\.0 s"):
            admittance_step(E, np.zeros(6), AdmittanceGains.create(), 0.0)


class TestDirectForce:
    @pytest.mark.parametrize("h", [1e-3, 4e-3, 0.05])
    def test_constant_error_below_the_limit_is_kc_e_plus_e_t_over_ti(self, h):
        g = DirectForceGains.create(limit=[1.0] * 6)
        n = round(0.6 / h)
        out, _ = run_pi(g, [E] * n, h)
        t = h * np.arange(1, n + 1)[:, None]
        kc = np.array([5e-4] * 3 + [1e-2] * 3)
        ti = np.array([0.3] * 3 + [0.5] * 3)
        np.testing.assert_allclose(out, kc * (E + E * t / ti), rtol=1e-12, atol=1e-15)

    def test_limit_stops_the_windup(self):
        kc, ti, limit, e = 5e-4, 0.3, 2e-3, 2.0
        g = DirectForceGains.create(limit=[limit] * 6)
        h = 1e-3
        out, integ = run_pi(g, [np.full(6, e)] * 3000, h)
        # Output reaches the limit at t* = Ti (limit / (Kc e) - 1) = 0.3 s (translation)
        t_star = ti * (limit / (kc * e) - 1.0)
        k_star = round(t_star / h)
        assert out[k_star - 2, 0] < limit
        np.testing.assert_allclose(out[k_star:, 0], limit, rtol=1e-12)
        # ... and the integrator relaxes as I(t) = I_inf + (I* - I_inf) exp(-(t - t*) / Tt),
        # I* = limit - Kc e, towards I_inf = limit - Kc e + Kc e Tt / Ti = limit (Tt = Ti),
        # not to the 3 s * Kc e / Ti = 1e-2 m a plain integrator would have reached.
        i_star, i_inf = limit - kc * e, limit
        for n_steps, i_end in ((450, None), (3000, integ)):
            if i_end is None:
                _, i_end = run_pi(g, [np.full(6, e)] * n_steps, h)
            expected = i_inf + (i_star - i_inf) * math.exp(-(n_steps * h - t_star) / ti)
            assert i_end[0] == pytest.approx(expected, rel=1e-12)

    @pytest.mark.parametrize("tt_factor", [1.0, 2.0, 0.5])
    @pytest.mark.parametrize("flip", [-1.0, -0.25])
    def test_output_leaves_the_limit_within_about_tt_after_the_error_changes_sign(
        self, tt_factor, flip
    ):
        ti = np.array([0.3] * 3 + [0.5] * 3)
        g = DirectForceGains.create(tt=ti * tt_factor, limit=[2e-3] * 3 + [4e-3] * 3)
        e0 = np.array([2.0, 2.0, 2.0, 0.4, 0.4, 0.4])
        t_flip, h = 2.0, 1e-3

        def error_of_t(t):
            return e0 if t < t_flip - 1e-12 else flip * e0

        n = 3000
        out, _ = run_pi(g, [error_of_t(k * h) for k in range(n)], h)
        t = h * np.arange(1, n + 1)
        assert np.all(np.abs(out[t < t_flip][-1] - g.limit) < 1e-12)
        for j in range(6):
            below = np.flatnonzero((t >= t_flip) & (out[:, j] < g.limit[j] - 1e-9))
            assert below.size, f"DOF {j + 1} never left the limit"
            assert t[below[0]] - t_flip <= g.tt[j] + h
        # the exact solution agrees with a fine Euler integration of the continuous law
        # (except at t_flip itself, where the held error is still the old one)
        t_ref, ref = euler_pi(g, error_of_t, 3.0)
        idx = np.searchsorted(t_ref, t - 1e-9)
        keep = np.abs(t - t_flip) > h / 2
        np.testing.assert_allclose(out[keep], ref[idx][keep], atol=1e-5)

    def test_one_long_step_equals_many_short_ones_across_the_limit(self):
        g = DirectForceGains.create(limit=[1e-3] * 3 + [2e-3] * 3)
        for e in (E, -E, 40.0 * E):
            for i0 in (np.zeros(6), np.array([3e-3, -3e-3, 0.0, 5e-3, -1e-3, 1e-3])):
                one = pi_tracking_step(e, i0, g, 0.8)
                many = i0
                for _ in range(800):
                    many = pi_tracking_step(e, many, g, 1e-3)
                np.testing.assert_allclose(one, many, rtol=1e-9, atol=1e-15)

    def test_inactive_dof_never_moves(self):
        g = DirectForceGains.create()
        active = np.array([True, False, True, True, True, False])
        integ = np.zeros(6)
        for _ in range(100):
            integ = pi_tracking_step(E, integ, g, 4e-3, active)
            out = pi_tracking_output(E, integ, g, active)
            assert integ[1] == 0.0 and integ[5] == 0.0
            assert out[1] == 0.0 and out[5] == 0.0
        assert out[0] != 0.0


class TestImpedanceAndAdmittance:
    @pytest.mark.parametrize("h", [1e-3, 4e-3, 0.02])
    def test_impedance_step_response_is_f_over_k_times_one_minus_exp(self, h):
        g = ImpedanceGains.create()
        f = np.array([3.0, -2.0, 1.0, 0.2, 0.1, -0.05])
        x = np.zeros(6)
        k = np.array([700.0] * 3 + [100.0] * 3)
        d = np.array([10.0] * 3 + [0.5] * 3)
        for n in range(1, round(0.1 / h) + 1):
            x = impedance_step(f, x, g, h)
            np.testing.assert_allclose(x, f / k * (1.0 - np.exp(-n * h * k / d)), rtol=1e-12)

    @pytest.mark.parametrize("h", [1e-3, 4e-3])
    def test_admittance_constant_error_is_e_t_over_d(self, h):
        g = AdmittanceGains.create()
        x = np.zeros(6)
        d = np.array([700.0] * 3 + [50.0] * 3)
        for _ in range(250):
            x = admittance_step(E, x, g, h)
        np.testing.assert_allclose(x, E * 250 * h / d, rtol=1e-12)

    def test_inactive_dof_never_moves(self):
        active = np.array([False, True, True, True, True, True])
        x = impedance_step(E, np.zeros(6), ImpedanceGains.create(), 0.01, active)
        assert x[0] == 0.0 and np.all(x[1:] != 0.0)
        x = admittance_step(E, np.zeros(6), AdmittanceGains.create(), 0.01, active)
        assert x[0] == 0.0 and np.all(x[1:] != 0.0)

    def test_active_of_wrong_length_is_named(self):
        with pytest.raises(RoboticsError, match="active must have 6 elements, got 3"):
            admittance_step(E, np.zeros(6), AdmittanceGains.create(), 0.01, [True] * 3)


class TestChainPieces:
    def test_law_inputs_have_the_stabilizing_signs(self):
        f_est = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
        f_ref = np.array([0.5, 0.5, 0.5, 0.0, 0.0, 0.0])
        np.testing.assert_array_equal(
            law_input(DirectForceGains.create(), f_est, f_ref), f_ref - f_est
        )
        np.testing.assert_array_equal(
            law_input(AdmittanceGains.create(), f_est, f_ref), f_ref - f_est
        )
        np.testing.assert_array_equal(law_input(ImpedanceGains.create(), f_est, f_ref), -f_est)

    def test_unknown_scheme_is_named(self):
        with pytest.raises(RoboticsError, match="gains of type dict"):
            law_input({}, np.zeros(6), np.zeros(6))

    @pytest.mark.parametrize(
        "gains",
        [
            DirectForceGains.create(limit=[0.05] * 6),
            ImpedanceGains.create(),
            AdmittanceGains.create(),
        ],
    )
    def test_rate_is_the_time_derivative_of_x_mod(self, gains):
        u = np.array([3.0, -2.0, 1.0, 0.2, 0.1, -0.05])
        state = np.array([1e-3, 2e-3, -1e-3, 1e-3, 0.0, 2e-3])
        dt = 1e-8
        x0 = law_output(gains, u, state)
        _, x1 = law_step(gains, u, state, dt)
        np.testing.assert_allclose(law_rate(gains, u, state), (x1 - x0) / dt, rtol=1e-5)

    def test_rate_is_zero_at_the_limit(self):
        g = DirectForceGains.create(limit=[1e-3] * 6)
        rate = law_rate(g, np.full(6, 10.0), np.full(6, 1e-3))
        np.testing.assert_array_equal(rate, np.zeros(6))

    def test_lowpass_is_the_exact_first_order_response(self):
        u = np.array([1.0, -2.0, 3.0, 0.1, 0.2, 0.3])
        y = np.zeros(6)
        for _ in range(20):
            y = lowpass_step(y, u, 0.05, 1e-3)
        np.testing.assert_allclose(y, u * (1.0 - math.exp(-0.02 / 0.05)), rtol=1e-12)
        np.testing.assert_array_equal(lowpass_step(y, u, 0.0, 1e-3), u)
        with pytest.raises(RoboticsError, match=r"T_filter = -1\.0 s must be >= 0"):
            lowpass_step(y, u, -1.0, 1e-3)

    def test_dead_zone(self):
        out = dead_zone([0.5, -0.5, 2.0, -3.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 0.0])
        np.testing.assert_array_equal(out, [0.0, 0.0, 1.0, -2.0, 0.0, 1.0])
        with pytest.raises(RoboticsError, match=r"dead_zone\[2\] = -1\.0"):
            dead_zone(np.zeros(6), [0.0, -1.0, 0.0, 0.0, 0.0, 0.0])


# ------------------------------------------------------------------------------ the chain
Q_NOM = np.radians([10.0, 20.0, 10.0, 30.0, 60.0, 40.0])
QD_NOM = np.array([0.1, -0.05, 0.02, 0.3, -0.2, 0.1])
SENSOR_TO_TCP = 0.281  # m along the sensor z axis, sensor and TCP axes parallel (Table 2.1)


def hand_gravity_reading(q, mass, cog, offsets):
    """JR3 reading of the end-effector weight, written out: F = R^T [0, 0, -m g], M = cog x F."""
    from robotics.irb2000 import fk_sensor

    R = fk_sensor(q)[:3, :3]
    f = R.T @ np.array([0.0, 0.0, -mass * 9.81])
    return np.concatenate([f, np.cross(cog, f)]) + offsets


class TestChain:
    mass = 5.564
    cog = np.array([0.0108151, 0.0, 0.1363124])
    offsets = np.array([39.3229, -39.6195, 0.0, 6.31882, 4.38885, -0.44342])

    @pytest.mark.parametrize("q", [Q_NOM, np.radians([-40.0, 5.0, -20.0, 100.0, -70.0, -150.0])])
    def test_pure_gravity_reading_gives_zero_contact_wrench(self, q):
        from robotics.forcectl import estimate_contact_wrench

        reading = hand_gravity_reading(q, self.mass, self.cog, self.offsets)
        f_est = estimate_contact_wrench(reading, q, self.mass, self.cog, self.offsets)
        np.testing.assert_allclose(f_est, np.zeros(6), atol=1e-9)

    def test_contact_wrench_is_moved_from_the_sensor_to_the_tcp(self):
        from robotics.forcectl import estimate_contact_wrench

        contact = np.array([1.0, 2.0, 3.0, 0.2, 0.1, 0.05])  # at the TCP, TCP frame
        # the same force system about the sensor origin, 0.281 m behind the TCP on z:
        # M_s = M + r x F with r = [0, 0, 0.281]
        r = np.array([0.0, 0.0, SENSOR_TO_TCP])
        at_sensor = np.concatenate([contact[:3], contact[3:] + np.cross(r, contact[:3])])
        reading = at_sensor + hand_gravity_reading(Q_NOM, self.mass, self.cog, self.offsets)
        f_est = estimate_contact_wrench(reading, Q_NOM, self.mass, self.cog, self.offsets)
        np.testing.assert_allclose(f_est, contact, atol=1e-9)

    def test_wrong_mass_estimate_leaves_its_weight_error(self):
        from robotics.forcectl import estimate_contact_wrench

        q = Q_NOM.copy()
        reading = hand_gravity_reading(q, self.mass, self.cog, self.offsets)
        f_est = estimate_contact_wrench(reading, q, self.mass * 1.12, self.cog, self.offsets)
        assert np.linalg.norm(f_est[:3]) == pytest.approx(0.12 * self.mass * 9.81, rel=1e-9)

    def test_modified_pose_is_x_nom_minus_x_mod_in_the_tcp_frame(self):
        from robotics.forcectl import modified_pose
        from robotics.frames import pose_error
        from robotics.irb2000 import fk

        T_nom = fk(Q_NOM)
        x = np.array([0.01, -0.02, 0.005, 0.02, -0.01, 0.03])
        T_ref = modified_pose(T_nom, x)
        np.testing.assert_allclose(pose_error(T_ref, T_nom), -x, atol=1e-12)
        # a pure translation along the TCP z axis moves the TCP back along that axis
        T_z = modified_pose(T_nom, [0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(T_z[:3, 3], T_nom[:3, 3] - 0.01 * T_nom[:3, 2], atol=1e-15)

    def test_zero_modification_passes_the_nominal_references(self):
        from robotics.forcectl import joint_references

        q_meas = Q_NOM + 0.01
        q_ref, qd_ref = joint_references(Q_NOM, QD_NOM, q_meas, np.zeros(6), np.zeros(6))
        np.testing.assert_array_equal(q_ref, Q_NOM)
        np.testing.assert_array_equal(qd_ref, QD_NOM)

    def test_q_ref_is_the_ik_of_the_modified_pose_nearest_to_q(self):
        from robotics.forcectl import joint_references, modified_pose
        from robotics.irb2000 import fk

        x = np.array([0.01, -0.02, 0.005, 0.02, -0.01, 0.03])
        q_meas = Q_NOM + np.array([1e-3, -2e-3, 1e-3, 5e-3, -1e-3, 2e-3])
        q_ref, _ = joint_references(Q_NOM, QD_NOM, q_meas, x, np.zeros(6))
        np.testing.assert_allclose(fk(q_ref), modified_pose(fk(Q_NOM), x), atol=1e-10)
        assert np.max(np.abs(q_ref - Q_NOM)) < 0.1

    def test_qd_ref_adds_the_joint_rate_of_the_modification(self):
        from robotics.forcectl import joint_references

        x = np.array([0.01, -0.02, 0.005, 0.002, -0.001, 0.003])
        rate = np.array([0.02, 0.01, -0.03, 0.05, 0.02, -0.04])
        q_ref, qd_ref = joint_references(Q_NOM, QD_NOM, Q_NOM, x, rate)
        # independent: difference of two IK solutions a short time apart, with the nominal
        # pose held (its own motion is qd_nom)
        dt = 1e-6
        q_ref2, _ = joint_references(Q_NOM, QD_NOM, Q_NOM, x + dt * rate, rate)
        # the rotation-vector rate differs from the angular velocity by O(|phi| |rate|)
        np.testing.assert_allclose(qd_ref - QD_NOM, (q_ref2 - q_ref) / dt, atol=5e-4)

    def test_pose_out_of_the_workspace_is_named(self):
        from robotics.errors import UnreachablePoseError
        from robotics.forcectl import joint_references

        x = np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])
        with pytest.raises(UnreachablePoseError, match=r"IRB2000: pose with position \["):
            joint_references(Q_NOM, QD_NOM, Q_NOM, x, np.zeros(6))

    def test_singular_pose_is_named(self):
        from robotics.errors import SingularityError
        from robotics.forcectl import joint_references

        q_wrist = Q_NOM.copy()
        q_wrist[4] = 0.0  # joint 4 and 6 axes aligned
        x = np.array([1e-4, 0.0, 0.0, 0.0, 0.0, 0.0])
        with pytest.raises(SingularityError, match=r"modified pose with position \[.*\] m is sing"):
            joint_references(q_wrist, QD_NOM, q_wrist, x, np.zeros(6))
