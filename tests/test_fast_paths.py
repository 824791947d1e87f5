"""The plain-float hot paths equal their numpy references and independent expectations.

Each ``*_floats`` / ``*_rows`` function of ``robotics/`` is checked against the numpy
function it replaces in the FMUs (same numbers, to rounding or bitwise where the
arithmetic is the same), and against an independent expectation where one exists
(scipy's rotations, ``np.linalg.solve`` and the SVD, hand values).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pythonfmu import Fmi2Slave
from scipy.spatial.transform import Rotation

from fmus.common import CoopSlave
from fmus.irb2000.coop_irb2000 import IRB2000
from fmus.signals.coop_signals import Signals
from robotics import forcectl, frames, irb6, irb2000, plant, signals
from robotics.errors import RoboticsError

RNG = np.random.default_rng(2005)
LOWER, UPPER = irb2000.JOINT_LIMITS


def _random_q(n):
    return RNG.uniform(LOWER, UPPER, size=(n, 6))


# ----------------------------------------------------------------------------- frames
def test_rotation_rows_match_scipy():
    for rotvec in RNG.normal(size=(200, 3)):
        R = Rotation.from_rotvec(rotvec)
        rows = frames.rows_from_rotvec(rotvec)
        np.testing.assert_allclose(np.reshape(rows, (3, 3)), R.as_matrix(), atol=1e-14)
        x, y, z, w = R.as_quat()
        expected = np.array([w, x, y, z]) * (1.0 if w >= 0.0 else -1.0)
        np.testing.assert_allclose(frames.quat_from_rows(rows), expected, atol=1e-14)
        np.testing.assert_allclose(frames.rows_from_quat(expected), rows, atol=1e-14)
        angle = np.linalg.norm(rotvec)
        if angle < math.pi:  # rotvec_from_rows returns the angle in [0, pi]
            np.testing.assert_allclose(frames.rotvec_from_rows(rows), rotvec, atol=1e-12)


def test_rotation_rows_hand_values():
    # 90 deg about z: x -> y.
    rows = frames.rows_from_rotvec((0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(rows, [0, -1, 0, 1, 0, 0, 0, 0, 1], atol=1e-15)
    h = math.sqrt(0.5)
    np.testing.assert_allclose(frames.quat_from_rows(rows), [h, 0.0, 0.0, h], atol=1e-15)
    with pytest.raises(RoboticsError, match="zero norm"):
        frames.rows_from_quat((0.0, 0.0, 0.0, 0.0))


# ----------------------------------------------------------------------------- IRB 2000
def test_fk_rows_are_fk():
    for q in _random_q(50):
        assert list(irb2000.fk_rows(q)) == irb2000.fk(q)[:3, :].ravel().tolist()
        assert list(irb2000.fk_rows(q, "S")) == irb2000.fk_sensor(q)[:3, :].ravel().tolist()
    with pytest.raises(RoboticsError, match="point must be one of"):
        irb2000.fk_rows(np.zeros(6), "elbow")


def test_joint_rates_solve_the_jacobian_and_bound_its_smallest_singular_value():
    for k, q in enumerate(_random_q(400)):
        if k % 4 == 0:
            q[4] = RNG.normal() * 1e-3  # near the wrist singularity
        twist = RNG.normal(size=6)
        J = irb2000.jacobian(q)
        sigma = np.linalg.svd(J, compute_uv=False)[-1]
        rates, bound = irb2000.joint_rates(q, twist)
        assert 0.0 <= bound <= sigma
        if sigma > 1e-3:
            expected = np.linalg.solve(J, twist)
            np.testing.assert_allclose(rates, expected, rtol=0,
                                       atol=1e-12 * max(1.0, np.abs(expected).max()))


def test_joint_rates_bound_vanishes_at_the_wrist_singularity():
    q = np.radians([10.0, 20.0, 10.0, 30.0, 0.0, 40.0])
    _, bound = irb2000.joint_rates(q, [0.0] * 6)
    assert bound < 1e-12
    with pytest.raises(RoboticsError, match="twist must hold 6 joint values"):
        irb2000.joint_rates(q, [0.0] * 5)


def test_ik_rows_is_ik_and_branch_and_bound_is_the_exhaustive_search():
    for k, q in enumerate(_random_q(300)):
        near = q + RNG.normal(size=6) * (0.01 if k % 2 else 1.5)
        T = irb2000.fk(q)
        rows = T[:3, :].ravel().tolist()
        assert irb2000.ik_rows(rows, near) == irb2000.ik(T, near).tolist()
        pose = irb2000._pose_floats(T)
        for limits in (irb2000.JOINT_LIMITS, None):
            assert (irb2000._nearest(pose, near.tolist(), limits)
                    == irb2000._nearest_exhaustive(pose, near.tolist(), limits))
    with pytest.raises(RoboticsError, match="rows must hold the 12 values"):
        irb2000.ik_rows([0.0] * 11, np.zeros(6))


# ----------------------------------------------------------------------------- IRB 6, plant
def test_irb6_fk_rows_are_fk():
    for q in RNG.uniform(-1.5, 1.5, size=(50, 5)):
        assert list(irb6.fk_rows(q, 0.1, check=False)) == \
            irb6.fk(q, 0.1, check=False)[:3, :].ravel().tolist()


def test_plant_floats_equal_numpy():
    q, q_ref, qd_ref = RNG.normal(size=(3, 6))
    T = RNG.uniform(0.01, 0.1, size=6)
    x, xd = plant.first_order_step_floats(q, q_ref, qd_ref, T, 1e-3)
    xn, xdn = plant.first_order_step(q, q_ref, qd_ref, T, 1e-3)
    assert x == xn.tolist() and xd == xdn.tolist()
    lo, hi = -0.5 * np.ones(6), 0.5 * np.ones(6)
    assert [list(v) for v in plant.saturate_floats(q, qd_ref, lo, hi)] == \
        [v.tolist() for v in plant.saturate(q, qd_ref, lo, hi)]
    # Hand value: T = h: q(h) = q_ref + (q - q_ref) e^-1.
    x, _ = plant.first_order_step_floats([1.0], [0.0], [0.0], [0.01], 0.01)
    assert x[0] == pytest.approx(math.exp(-1.0), rel=1e-15)


# ----------------------------------------------------------------------------- signals
def test_waveform_value_equals_waveform():
    times, values = np.array([0.0, 0.5, 1.0]), np.array([0.0, 3.0, -1.0])
    kw = dict(offset=0.5, amplitude=2.0, start=0.25, duration=0.5, slope=3.0, freq=1.5,
              phase=0.3)
    for t in np.concatenate([np.linspace(-1.0, 2.0, 301), [0.25, 0.75, 0.5, 1.0]]):
        for kind in signals.KINDS:
            assert signals.waveform_value(kind, float(t), times=times.tolist(),
                                          values=values.tolist(), **kw) == \
                float(signals.waveform(kind, t, times=times, values=values, **kw))
    # Pulse edges: on at start, off at start + duration.
    assert signals.waveform_value("pulse", 2.5, start=2.5, duration=0.05, amplitude=10.0) == 10.0
    assert signals.waveform_value("pulse", 2.55, start=2.5, duration=0.05, amplitude=10.0) == 0.0
    with pytest.raises(RoboticsError, match="unknown waveform kind 'saw'"):
        signals.waveform_value("saw", 0.0)


# ----------------------------------------------------------------------------- forcectl
GAINS = [forcectl.DirectForceGains.create(), forcectl.ImpedanceGains.create(),
         forcectl.AdmittanceGains.create()]


@pytest.mark.parametrize("gains", GAINS, ids=lambda g: type(g).__name__)
def test_law_floats_equal_numpy(gains):
    active = np.array([True, False, True, True, True, False])
    for _ in range(20):
        f_est, f_ref, state = RNG.normal(size=(3, 6)) * [[20.0], [5.0], [0.01]]
        u = forcectl.law_input_floats(gains, f_est.tolist(), f_ref.tolist())
        np.testing.assert_array_equal(u, forcectl.law_input(gains, f_est, f_ref))
        for sel in (None, active):
            x_mod, rate = forcectl.law_output_rate_floats(
                gains, u, state.tolist(), None if sel is None else sel.tolist())
            np.testing.assert_array_equal(x_mod, forcectl.law_output(gains, u, state, sel))
            np.testing.assert_array_equal(rate, forcectl.law_rate(gains, u, state, sel))
            new = forcectl.law_state_step_floats(gains, u, state.tolist(), 1e-3,
                                                 None if sel is None else sel.tolist())
            np.testing.assert_array_equal(new, forcectl.law_step(gains, u, state, 1e-3, sel)[0])


def test_dead_zone_in_law_input_floats():
    gains = forcectl.AdmittanceGains.create()
    f_est = [3.0, -3.0, 0.5, -0.5, 0.0, 10.0]
    u = forcectl.law_input_floats(gains, f_est, [0.0] * 6, [1.0] * 6)
    assert u == [-2.0, 2.0, 0.0, 0.0, 0.0, -9.0]


def test_estimate_and_joint_references_floats_equal_numpy():
    q = forcectl.HARNESS_Q0
    reading = RNG.normal(size=6) * 10.0
    est = forcectl.estimate_contact_wrench_floats(reading.tolist(), q.tolist(), 5.564,
                                                  [0.0108151, 0.0, 0.1363124],
                                                  forcectl.SENSOR_OFFSETS.tolist())
    np.testing.assert_allclose(est, forcectl.estimate_contact_wrench(reading, q), atol=1e-12)
    x_mod = [0.002, -0.001, 0.003, 0.01, -0.02, 0.005]
    rate = [0.01, 0.0, -0.02, 0.0, 0.05, 0.0]
    q_ref, qd_ref = forcectl.joint_references_floats(q.tolist(), [0.1] * 6, q.tolist(), x_mod,
                                                     rate)
    # Independent: the pose of q_ref is the modified pose; qd_ref solves J by numpy.
    np.testing.assert_allclose(irb2000.fk(q_ref),
                               forcectl.modified_pose(irb2000.fk(q), x_mod), atol=1e-12)
    R = irb2000.fk(q)[:3, :3]
    twist = -np.concatenate([R @ rate[:3], R @ rate[3:]])
    np.testing.assert_allclose(qd_ref, 0.1 + np.linalg.solve(irb2000.jacobian(q_ref), twist),
                               atol=1e-12)


# ----------------------------------------------------------------------------- CoopSlave
def _slave(cls):
    s = cls(instance_name="fast")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s, {v.name: vr for vr, v in s.vars.items()}


def test_get_real_plan_equals_the_per_scalar_getters():
    s, vr = _slave(IRB2000)
    s.set_real([vr[f"q_ref[{k}]"] for k in (1, 2, 3)], [0.1, 0.2, 0.3])
    assert s.do_step(0.0, 0.01)
    picks = [vr["quat[4]"], vr["q[2]"], vr["T[1]"], vr["q[2]"], vr["p[1]"], vr["q_ref[3]"]]
    assert s.get_real(picks) == Fmi2Slave.get_real(s, picks)
    whole = [vr[f"q[{k}]"] for k in range(1, 7)]
    assert s.get_real(whole) == Fmi2Slave.get_real(s, whole)
    assert s.get_real([vr["q_ref[3]"]]) == [0.3]


class _OddNames(CoopSlave):
    """Variables whose names are no Python identifiers (or a keyword): the generated
    reads and writes fall back to getattr."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameter("lambda", 2.0, None, "a keyword")
        self.add_input("u-in", 0.0, None, "not an identifier", size=3)
        self.add_output("y out", None, "not an identifier", size=3, depends_on=("u-in",))
        self.add_output("y", None, "an identifier", size=2, depends_on=("u-in",))

    def evaluate(self):
        u = getattr(self, "u-in")
        getattr(self, "y out")[:] = [getattr(self, "lambda") * v for v in u]
        self.y[:] = u[:2]

    def advance(self, current_time, step_size):
        pass


@pytest.mark.parametrize("cls", [_OddNames, IRB2000, Signals])
def test_generated_reads_and_writes_equal_the_per_scalar_path(cls):
    s, vr = _slave(cls)
    reals = [v for v, var in s.vars.items() if type(var).__name__ == "UnitReal"]
    writable = [v for v in reals if s.vars[v].causality.name in ("input", "parameter")
                and s.vars[v].variability.name != "fixed"]
    rng = np.random.default_rng(3)
    for _ in range(20):
        picks = rng.choice(reals, size=rng.integers(0, len(reals) + 1)).tolist()
        got = s.get_real(picks)
        assert got == Fmi2Slave.get_real(s, picks)
        assert all(type(v) is float for v in got)
        if writable:
            chosen = rng.permutation(writable)[:rng.integers(0, len(writable) + 1)].tolist()
            values = rng.normal(size=len(chosen)).tolist()
            s.set_real(chosen, values)
            assert Fmi2Slave.get_real(s, chosen) == values
            assert all(type(v) is float for v in s.get_real(chosen))
            with pytest.raises(ValueError, match="values for"):
                s.set_real(chosen, values + [0.0])


def test_a_table_channel_gives_python_floats():
    s = Signals(instance_name="t")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    vr = {v.name: k for k, v in s.vars.items()}
    s.set_string([vr["kind[1]"], vr["table[1]"]], ["table", "0:0;1:10"])
    s.exit_initialization_mode()
    assert s.do_step(0.0, 0.25)
    value = s.get_real([vr["y[1]"]])
    assert value == [2.5] and type(value[0]) is float


def test_set_real_runs_and_refusals():
    s, vr = _slave(IRB2000)
    names = ["q_ref[6]", "q_ref[1]", "q_ref[2]", "qd_ref[1]", "T[3]"]
    T3 = float(s.T[2])
    s.set_real([vr[n] for n in names], [6.0, 1.0, 2.0, -1.0, 0.5])
    assert s.q_ref == [1.0, 2.0, 0.0, 0.0, 0.0, 6.0]
    # T is a fixed parameter: after initialization its write is dropped with a warning.
    assert s.qd_ref[0] == -1.0 and s.T[2] == T3
    assert any("parameter T[3] is fixed" in m.msg for m in s.log_queue)
    with pytest.raises(TypeError, match=r"IRB2000: variable q\[1\] .* is an output"):
        s.set_real([vr["q_ref[1]"], vr["q[1]"]], [0.0, 0.0])


def test_non_real_variables_keep_pythonfmu_errors():
    s, vr = _slave(Signals)
    with pytest.raises(TypeError, match="is not of type Real"):
        s.get_real([vr["kind[1]"]])
    with pytest.raises(TypeError, match="is not of type Real"):
        s.set_real([vr["kind[1]"]], [1.0])


def test_nonfinite_input_names_the_element():
    s, vr = _slave(IRB2000)
    assert s.nonfinite_input() is None
    s.set_real([vr["qd_ref[4]"]], [math.inf])
    assert s.nonfinite_input() == "qd_ref[4] = inf"
    assert not s.do_step(0.0, 0.01)


def test_every_way_an_input_turns_nonfinite_is_caught_at_the_step():
    """The input search runs only after a write that may have brought a NaN in (the
    fast check of set_real sums the values); each such write is caught at do_step."""
    s, vr = _slave(IRB2000)
    q_ref = [vr[f"q_ref[{k}]"] for k in range(1, 7)]
    assert s.do_step(0.0, 0.01)
    # Finite values whose sum overflows: searched, nothing found, the step runs.
    s.set_real(q_ref[:2], [1e308, 1e308])
    assert math.isinf(sum([1e308, 1e308]))
    assert s.check_inputs() is None
    s.set_real(q_ref[:2], [0.1, 0.2])
    assert s.do_step(0.01, 0.01)
    # A NaN through the compiled write, then overwritten: the second step runs.
    s.set_real(q_ref[2:4], [0.3, math.nan])
    assert not s.do_step(0.02, 0.01)
    s.set_real(q_ref[3:4], [0.4])
    assert s.do_step(0.02, 0.01)
    # Through pythonfmu's per-scalar setter (the path of a variable without a plan).
    s.vars[vr["qd_ref[2]"]].setter(math.inf)
    assert not s.do_step(0.03, 0.01)
    s.set_real([vr["qd_ref[2]"]], [0.0])
    assert s.do_step(0.03, 0.01)
    # Through a state restore: a state saved while an input was NaN.
    state = s._get_fmu_state()
    s.set_real(q_ref[:1], [math.nan])
    saved_nan = s._get_fmu_state()
    s.set_real(q_ref[:1], [0.1])
    assert s.do_step(0.04, 0.01)
    s._set_fmu_state(saved_nan)
    assert s.check_inputs() == "q_ref[1] = nan"
    assert not s.do_step(0.05, 0.01)
    s._set_fmu_state(state)
    assert s.do_step(0.05, 0.01)


def test_the_last_vr_list_is_remembered_and_every_check_still_holds():
    s, vr = _slave(IRB2000)
    q_ref = [vr[f"q_ref[{k}]"] for k in range(1, 7)]
    q = [vr[f"q[{k}]"] for k in range(1, 7)]
    for values in ([0.1] * 6, [0.2] * 6):  # the second call takes the remembered plan
        s.set_real(list(q_ref), values)
        assert s.q_ref == values
    with pytest.raises(ValueError, match="fmi2SetReal got 5 values for 6 value references"):
        s.set_real(list(q_ref), [0.3] * 5)
    s.set_real(np.array(q_ref), np.full(6, 0.4))  # not a list: no memory, same result
    assert s.q_ref == [0.4] * 6
    # A list with a fixed parameter is never remembered: each write is dropped, each warned.
    with_t = q_ref[:1] + [vr["T[3]"]]
    for _ in range(2):
        s.set_real(list(with_t), [0.5, 9.0])
    assert sum("parameter T[3] is fixed" in m.msg for m in s.log_queue) == 2
    assert s.q_ref[0] == 0.5 and s.T[2] != 9.0
    assert s.do_step(0.0, 0.01)
    first = s.get_real(list(q))
    assert s.get_real(list(q)) == first == Fmi2Slave.get_real(s, q)
    assert s.get_real(np.array(q)) == first
    assert s.get_real(list(q_ref[:2])) == [0.5, 0.4]  # another list, another plan
    assert s.get_real(list(q)) == first
    s.set_real(list(q_ref), [0.1] * 5 + [math.nan])  # the remembered list: still checked
    assert not s.do_step(0.01, 0.01)
