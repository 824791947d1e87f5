"""First-order joint plant: exact step response, saturation, bad time constants."""

import math

import numpy as np
import pytest

from robotics.errors import RoboticsError
from robotics.plant import check_time_constants, first_order_step, saturate

pytestmark = pytest.mark.usefixtures("both_kernels")  # compiled and Python, see conftest


@pytest.mark.parametrize("h", [0.001, 0.004, 0.01, 0.05, 0.3])
def test_step_response_is_the_analytic_exponential(h):
    T = np.array([0.03, 0.05, 0.2])
    q0 = np.array([0.1, -0.2, 0.0])
    q_ref = np.array([0.5, 0.3, -1.0])
    qd_ref = np.array([0.0, 0.2, 0.1])
    q = q0.copy()
    n = round(1.5 / h)
    for k in range(1, n + 1):
        q, qd = first_order_step(q, q_ref, qd_ref, T, h)
        t = k * h
        q_ss = q_ref + T * qd_ref
        expected = q_ss + (q0 - q_ss) * np.exp(-t / T)
        assert np.max(np.abs(q - expected)) < 1e-12
        # dq/dt of the analytic solution: -(q0 - q_ss)/T e^{-t/T}
        assert np.max(np.abs(qd - (-(q0 - q_ss) / T * np.exp(-t / T)))) < 1e-9


def test_one_time_constant_reaches_63_percent():
    q, _ = first_order_step([0.0], [1.0], [0.0], [0.05], 0.05)
    assert q[0] == pytest.approx(1.0 - math.exp(-1.0), abs=1e-15)


def test_held_ramp_reference_settles_at_the_sample_and_hold_lag():
    # q_ref = c k h held over step k, qd_ref = c. With a = e^{-h/T}, the error
    # e_k = q_k - c k h obeys e_{k+1} = c T + (e_k - c T) a - c h, so from e_0 = 0:
    # e_k = e* (1 - a^k) with e* = c T - c h / (1 - a).
    c, h, T = 0.7, 0.01, 0.03
    a = math.exp(-h / T)
    e_star = c * T - c * h / (1.0 - a)
    q = np.array([0.0])
    for k in range(100):
        q, qd = first_order_step(q, [c * k * h], [c], [T], h)
    assert q[0] == pytest.approx(c * 100 * h + e_star * (1.0 - a**100), abs=1e-12)


def test_saturate_clips_and_stops_outward_velocity():
    q, qd, hit = saturate([1.2, -0.5, 0.3, 2.0], [3.0, -1.0, 1.0, -0.5],
                          [-1.0, -0.4, -1.0, -math.inf], [1.0, 1.0, 1.0, 1.5])
    assert list(q) == [1.0, -0.4, 0.3, 1.5]
    assert list(qd) == [0.0, 0.0, 1.0, -0.5]
    assert list(hit) == [True, True, False, True]


def test_saturated_step_equals_stop_reached_exactly():
    # Exponential towards 2.0 from 0, stop at 1.0: reached at t* = T ln 2; afterwards held.
    T, h = 0.05, 0.01
    q = np.array([0.0])
    for k in range(1, 30):
        q, qd = first_order_step(q, [2.0], [0.0], [T], h)
        q, qd, hit = saturate(q, qd, [-5.0], [1.0])
        t = k * h
        expected = min(2.0 - 2.0 * math.exp(-t / T), 1.0)
        assert q[0] == pytest.approx(expected, abs=1e-12)
        assert hit[0] == (t > T * math.log(2.0))


@pytest.mark.parametrize(("T", "match"), [([0.03, 0.0], r"T\[2\] = 0.0 s"),
                                          ([-0.1], r"T\[1\] = -0.1 s"),
                                          ([0.1, 0.1, math.nan], r"T\[3\] = nan s")])
def test_bad_time_constants_name_the_element(T, match):
    with pytest.raises(RoboticsError, match=match):
        check_time_constants(T)


def test_negative_step_is_rejected():
    with pytest.raises(RoboticsError, match="step length h = -0.01 s"):
        first_order_step([0.0], [1.0], [0.0], [0.1], -0.01)
