"""IRB6 and IRB2000 plants as Python slave classes: exact joints, FK pose, stops, bad T."""

import math

import numpy as np
import pytest

from fmus.common import InvalidParameterError
from fmus.irb6.coop_irb6 import IRB6
from fmus.irb2000.coop_irb2000 import IRB2000
from robotics import irb6, irb2000
from robotics.frames import rot_from_quat
from robotics.trajectory import load_table

ZERO6 = {f"q0[{i}]": 0.0 for i in range(1, 6)}
ZERO2000 = {f"q0[{i}]": 0.0 for i in range(1, 7)}


@pytest.mark.parametrize("h", [0.002, 0.01, 0.04])
def test_irb2000_step_response_is_analytic_for_any_step(py_slave, h):
    T = [0.02, 0.03, 0.05, 0.03, 0.1, 0.04]
    q0 = [0.1, 0.2, -0.1, 0.0, 0.3, -0.2]
    q_ref = [0.3, -0.2, 0.2, 0.5, -0.1, 0.4]
    qd_ref = [0.0, 0.1, 0.0, -0.2, 0.0, 0.05]
    params = {f"T[{i + 1}]": T[i] for i in range(6)} | {f"q0[{i + 1}]": q0[i] for i in range(6)}
    s = py_slave(IRB2000, params)
    s.set_vector("q_ref", q_ref)
    s.set_vector("qd_ref", qd_ref)
    T, q0, q_ref, qd_ref = map(np.array, (T, q0, q_ref, qd_ref))
    q_ss = q_ref + T * qd_ref
    n = round(0.4 / h)
    for k in range(n):
        assert s.slave.do_step(k * h, h)
        t = (k + 1) * h
        expected = q_ss + (q0 - q_ss) * np.exp(-t / T)
        assert np.max(np.abs(s.vector("q", 6) - expected)) < 1e-12
    qd_expected = -(q0 - q_ss) / T * np.exp(-n * h / T)
    assert np.max(np.abs(s.vector("qd", 6) - qd_expected)) < 1e-9


def test_irb2000_follows_the_analytic_response_through_changing_step_sizes(py_slave):
    # The step factors are memoized per step size: each step must use its own.
    T = [0.02, 0.03, 0.05, 0.03, 0.1, 0.04]
    s = py_slave(IRB2000, {f"T[{i + 1}]": T[i] for i in range(6)} | ZERO2000)
    s.set_vector("q_ref", [0.3] * 6)
    t = 0.0
    for h in [0.002, 0.01, 0.002, 0.001 + 2e-19, 0.04, 0.01, 0.001, 0.002] * 3:
        assert s.slave.do_step(t, h)
        t += h
        expected = 0.3 * (1.0 - np.exp(-t / np.array(T)))
        assert np.max(np.abs(s.vector("q", 6) - expected)) < 1e-12


def test_irb6_has_no_velocity_reference_and_follows_q_ref(py_slave):
    s = py_slave(IRB6, ZERO6 | {"T[3]": 0.05})
    assert "qd_ref[1]" not in s.vr
    s.set({"q_ref[3]": 0.2})
    for k in range(10):
        s.slave.do_step(k * 0.01, 0.01)
    assert s.get("q[3]")[0] == pytest.approx(0.2 * (1 - math.exp(-0.1 / 0.05)), abs=1e-14)


def test_pose_outputs_equal_forward_kinematics(py_slave):
    q6 = [0.3, 0.1, -0.05, 0.4, -0.7]
    s6 = py_slave(IRB6, {f"q0[{i + 1}]": v for i, v in enumerate(q6)} | {"tool_length": 0.12})
    T6 = irb6.fk(q6, tool_length=0.12)
    assert np.allclose(s6.vector("p", 3), T6[:3, 3], rtol=0, atol=1e-15)
    assert np.allclose(rot_from_quat(s6.vector("quat", 4)), T6[:3, :3], atol=1e-14)
    q2 = [0.2, 0.3, -0.1, 0.5, -0.6, 1.0]
    s2 = py_slave(IRB2000, {f"q0[{i + 1}]": v for i, v in enumerate(q2)})
    T2 = irb2000.fk(q2)
    assert np.allclose(s2.vector("p", 3), T2[:3, 3], rtol=0, atol=1e-15)
    assert np.allclose(rot_from_quat(s2.vector("quat", 4)), T2[:3, :3], atol=1e-14)
    assert s2.vector("quat", 4)[0] >= 0.0


def test_default_q0_is_the_first_row_of_the_default_trajectory(py_slave):
    _, q6, q_nom, _ = load_table()
    assert np.array_equal(py_slave(IRB6).vector("q", 5), q6[0])
    assert np.array_equal(py_slave(IRB2000).vector("q", 6), q_nom[0])


def test_outputs_at_initialization_are_q0_at_rest(py_slave):
    s = py_slave(IRB2000, {"q0[4]": 0.25}, init=False)
    assert s.get("q[4]", "qd[4]") == [0.25, 0.0]


def test_joint_stop_saturates_and_warns_once(py_slave):
    s = py_slave(IRB6, ZERO6)
    s.set({"q_ref[2]": math.radians(60.0)})  # joint 2 stops at 40 deg (forward6.m)
    for k in range(50):
        s.slave.do_step(k * 0.01, 0.01)
    assert s.get("q[2]")[0] == pytest.approx(math.radians(40.0), abs=1e-15)
    assert s.get("qd[2]")[0] == 0.0
    warnings = [m for m in s.messages() if "stop" in m]
    assert len(warnings) == 1 and "joint 2 at its stop" in warnings[0]


def test_irb6_parallelogram_stop_holds_joint_3(py_slave):
    s = py_slave(IRB6, ZERO6)
    s.set({"q_ref[2]": math.radians(30.0), "q_ref[3]": math.radians(-20.0)})
    for k in range(100):
        s.slave.do_step(k * 0.01, 0.01)
    q2, q3 = s.get("q[2]", "q[3]")
    assert q2 - q3 == pytest.approx(math.radians(40.0), abs=1e-12)
    assert any("joint 3 at its stop" in m for m in s.messages())


def test_irb2000_custom_stop_parameter(py_slave):
    s = py_slave(IRB2000, ZERO2000 | {"q_max[1]": 0.1})
    s.set({"q_ref[1]": 1.0})
    for k in range(20):
        s.slave.do_step(k * 0.01, 0.01)
    assert s.get("q[1]")[0] == 0.1


@pytest.mark.parametrize(
    ("cls", "params", "match"),
    [(IRB6, {"T[2]": 0.0}, r"IRB6: parameter T\[2\] = 0.0 s must be positive"),
     (IRB2000, {"T[6]": -0.03}, r"IRB2000: parameter T\[6\] = -0.03 s must be positive"),
     (IRB6, {"q0[1]": 4.0}, r"q0\[1\] = 229.18\d* deg is outside joint 1's limits"),
     (IRB6, {"q0[2]": 0.6, "q0[3]": -0.2}, r"q0\[2\] - q0\[3\]"),
     (IRB2000, {"q_min[3]": 1.0, "q_max[3]": 0.5}, r"q_min\[3\] = 1.0 rad"),
     (IRB2000, {"q0[5]": math.inf}, r"q0\[5\] = inf is not finite")],
)
def test_bad_parameters_fail_initialization_naming_them(py_slave, cls, params, match):
    with pytest.raises(InvalidParameterError, match=match):
        py_slave(cls, params)


def test_nonfinite_input_refuses_the_step_and_keeps_the_state(py_slave):
    s = py_slave(IRB2000)
    s.set({"q_ref[1]": 0.2})
    s.slave.do_step(0.0, 0.01)
    before = s.vector("q", 6)
    s.set({"qd_ref[4]": math.nan})
    assert s.slave.do_step(0.01, 0.01) is False
    assert any("qd_ref[4] = nan is not finite" in m for m in s.messages())
    assert np.array_equal(s.vector("q", 6), before)
