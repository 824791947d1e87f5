"""DirectForce, Impedance and Admittance: slave classes in Python, then the built FMUs.

Analytic expectations (constant inputs, the thesis gains of 5.5, step 1 ms):
direct force ``X_mod(t) = Kc (e + e t / Ti)``; impedance
``X_mod(t) = -F / K (1 - exp(-t K / D))`` (the law acts on the gripper's wrench on the
beam, ``-F_est``); admittance ``X_mod(t) = e t / D``; ``e = F_ref - F_est``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmus.common import InvalidParameterError
from fmus.forcectl.coop_admittance import Admittance
from fmus.forcectl.coop_directforce import DirectForce
from fmus.forcectl.coop_impedance import Impedance
from robotics.irb2000 import fk_sensor

MODELS = ["DirectForce", "Impedance", "Admittance"]
CLASSES = {"DirectForce": DirectForce, "Impedance": Impedance, "Admittance": Admittance}
H = 1e-3
Q = np.radians([10.0, 20.0, 10.0, 30.0, 60.0, 40.0])
OFFSETS = np.array([39.3229, -39.6195, 0.0, 6.31882, 4.38885, -0.44342])
MASS, COG = 5.564, np.array([0.0108151, 0.0, 0.1363124])
CONTACT = np.array([1.0, -2.0, 3.0, 0.1, -0.05, 0.02])  # at the TCP, TCP frame
F_REF = np.array([0.5, 0.5, 0.5, 0.0, 0.0, 0.0])


def jr3_reading(q, contact):
    """Hand-written sensor model: contact moved 0.281 m back along z, weight, offsets."""
    R = fk_sensor(q)[:3, :3]
    weight = R.T @ np.array([0.0, 0.0, -MASS * 9.81])
    r = np.array([0.0, 0.0, 0.281])
    at_sensor = np.concatenate([contact[:3], contact[3:] + np.cross(r, contact[:3])])
    return at_sensor + np.concatenate([weight, np.cross(COG, weight)]) + OFFSETS


def start_values(q=Q, contact=CONTACT, f_ref=F_REF, **extra):
    reading = jr3_reading(q, contact)
    values = {}
    for k in range(6):
        values[f"q[{k + 1}]"] = q[k]
        values[f"q_nom[{k + 1}]"] = q[k]
        values[f"F_sensor[{k + 1}]"] = reading[k]
        values[f"F_ref[{k + 1}]"] = f_ref[k]
    values.update(extra)
    return values


def expected_x_mod(model, t):
    e = F_REF - CONTACT
    if model == "DirectForce":
        kc = np.array([5e-4] * 3 + [1e-2] * 3)
        ti = np.array([0.3] * 3 + [0.5] * 3)
        return kc * (e + e * t / ti)
    if model == "Impedance":
        k = np.array([700.0] * 3 + [100.0] * 3)
        d = np.array([10.0] * 3 + [0.5] * 3)
        return -CONTACT / k * (1.0 - np.exp(-t * k / d))
    return e * t / np.array([700.0] * 3 + [50.0] * 3)


def py_controller(model, values):
    s = CLASSES[model](instance_name="py")
    vr = {v.name: k for k, v in s.vars.items()}
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    for name, value in values.items():
        if isinstance(value, bool):
            s.set_boolean([vr[name]], [value])
        else:
            s.set_real([vr[name]], [float(value)])
    s.exit_initialization_mode()
    return s, vr


def py_vector(s, vr, base):
    return np.array(s.get_real([vr[f"{base}[{k + 1}]"] for k in range(6)]))


# --------------------------------------------------------------------- slave classes
@pytest.mark.parametrize("model", MODELS)
def test_x_mod_follows_the_analytic_law(model):
    s, vr = py_controller(model, start_values())
    np.testing.assert_allclose(py_vector(s, vr, "F_est"), CONTACT, atol=1e-9)
    for k in range(200):
        assert s.do_step(k * H, H)
    np.testing.assert_allclose(py_vector(s, vr, "X_mod"), expected_x_mod(model, 200 * H),
                               rtol=1e-9, atol=1e-15)
    q_ref = py_vector(s, vr, "q_ref")
    assert np.all(np.isfinite(q_ref)) and np.any(q_ref != Q)


@pytest.mark.parametrize("model, rate_gain", [("DirectForce", 1.0), ("Impedance", 0.0),
                                              ("Admittance", 1.0)])
def test_qd_ref_feeds_forward_the_rate_of_q_ref(fmu_path, model, rate_gain):
    """``qd_ref - qd_nom`` is the rate of ``q_ref`` (rate_gain 1, the default of direct
    force and admittance), against a central difference of ``q_ref`` over the steps; the
    impedance (rate_gain 0) feeds nothing forward. With a constant force error X_mod is
    linear in time for both, so the difference is exact but for the IK's curvature."""
    md = read_model_description(str(fmu_path(model)))
    assert {v.name: v.start for v in md.modelVariables}["rate_gain"] == repr(rate_gain)
    s, vr = py_controller(model, start_values())
    assert s.rate_gain == rate_gain
    q_refs, qd_refs = [], []
    for k in range(40):
        assert s.do_step(k * H, H)
        q_refs.append(py_vector(s, vr, "q_ref"))
        qd_refs.append(py_vector(s, vr, "qd_ref") - py_vector(s, vr, "qd_nom"))
    q_refs, qd_refs = np.array(q_refs), np.array(qd_refs)
    if rate_gain == 0.0:
        assert np.all(qd_refs == 0.0) and np.any(q_refs[-1] != q_refs[0])
        return
    central = (q_refs[2:] - q_refs[:-2]) / (2 * H)
    assert np.max(np.abs(central)) > 1e-4  # the references do move
    np.testing.assert_allclose(qd_refs[1:-1], central, rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("model", MODELS)
def test_no_force_error_passes_the_nominal_references(model):
    qd = np.array([0.1, -0.1, 0.05, 0.2, 0.0, -0.3])
    contact = F_REF if model != "Impedance" else np.zeros(6)
    values = start_values(contact=contact)
    values.update({f"qd_nom[{k + 1}]": qd[k] for k in range(6)})
    s, vr = py_controller(model, values)
    for k in range(20):
        assert s.do_step(k * H, H)
    np.testing.assert_allclose(py_vector(s, vr, "X_mod"), 0.0, atol=1e-12)
    np.testing.assert_allclose(py_vector(s, vr, "q_ref"), Q, atol=1e-9)
    np.testing.assert_allclose(py_vector(s, vr, "qd_ref"), qd, atol=1e-9)


@pytest.mark.parametrize("model", MODELS)
def test_inactive_dof_and_reset(model):
    s, vr = py_controller(model, start_values(**{"active[2]": False}))
    for k in range(50):
        assert s.do_step(k * H, H)
    x = py_vector(s, vr, "X_mod")
    assert x[1] == 0.0 and x[0] != 0.0
    s.set_boolean([vr["reset"]], [True])
    for k in range(50, 60):
        assert s.do_step(k * H, H)
    np.testing.assert_array_equal(s.law_state, np.zeros(6))
    s.set_boolean([vr["reset"]], [False])
    assert s.do_step(60 * H, H)
    x = py_vector(s, vr, "X_mod")
    # one step after the reset the law restarts from zero
    np.testing.assert_allclose(x, expected_x_mod(model, H) * (np.arange(6) != 1),
                               rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize(
    ("model", "values", "match"),
    [
        ("DirectForce", {"Ti[4]": 0.0}, r"DirectForce: parameter Ti\[4\] = 0\.0 must be"),
        ("DirectForce", {"Kc[1]": -1.0}, r"parameter Kc\[1\] = -1\.0 must be"),
        ("Impedance", {"K[2]": 0.0}, r"Impedance: parameter K\[2\] = 0\.0 must be"),
        ("Impedance", {"D[6]": -0.5}, r"parameter D\[6\] = -0\.5 must be"),
        ("Admittance", {"D[3]": 0.0}, r"Admittance: parameter D\[3\] = 0\.0 must be"),
        ("Admittance", {"T_filter": -1.0}, r"parameter T_filter = -1\.0 s must be >= 0"),
        ("Admittance", {"dead_zone[5]": -0.1}, r"parameter dead_zone\[5\] = -0\.1 must be"),
    ],
)
def test_bad_parameters_fail_initialization_naming_them(model, values, match):
    with pytest.raises(InvalidParameterError, match=match):
        py_controller(model, start_values(**values))


def test_filter_and_dead_zone_of_the_experiment_variant():
    # dead-zone of 0.5 N / 0.05 N.m on the measurement, low-pass T = 20 ms
    dz = {f"dead_zone[{k + 1}]": (0.5 if k < 3 else 0.05) for k in range(6)}
    s, vr = py_controller("Admittance", start_values(T_filter=0.02, **dz))
    # the filter starts at the first measurement: no start-up transient
    np.testing.assert_allclose(py_vector(s, vr, "F_est"), CONTACT, atol=1e-9)
    new_contact = CONTACT + 1.0
    reading = jr3_reading(Q, new_contact)
    s.set_real([vr[f"F_sensor[{k + 1}]"] for k in range(6)], list(reading))
    for k in range(10):
        assert s.do_step(k * H, H)
    f_expected = new_contact - 1.0 * math.exp(-10 * H / 0.02)
    np.testing.assert_allclose(py_vector(s, vr, "F_est"), f_expected, rtol=1e-9)


# --------------------------------------------------------------------- built FMUs
@pytest.mark.parametrize("model", MODELS)
def test_built_fmu_validates(fmu_path, model):
    assert validate_fmu(str(fmu_path(model))) == []


@pytest.mark.parametrize("model", MODELS)
def test_fmu_through_fmpy_matches_the_law_and_restores_its_state(open_fmu, model):
    fmu = open_fmu(model).init(start_values(T_filter=0.01))
    fmu.step(H, 100)
    np.testing.assert_allclose(fmu.vector("X_mod", 6), expected_x_mod(model, 100 * H),
                               rtol=1e-9, atol=1e-15)
    state = fmu.fmu.getFMUstate()
    reading = jr3_reading(Q, CONTACT * 0.5)
    fmu.set({f"F_sensor[{k + 1}]": reading[k] for k in range(6)})
    fmu.step(H, 50)
    first = fmu.vector("X_mod", 6) + fmu.vector("q_ref", 6) + fmu.vector("F_est", 6)
    fmu.fmu.setFMUstate(state)
    fmu.time = 100 * H
    np.testing.assert_allclose(fmu.vector("X_mod", 6), expected_x_mod(model, 100 * H),
                               rtol=1e-9, atol=1e-15)
    fmu.set({f"F_sensor[{k + 1}]": reading[k] for k in range(6)})
    fmu.step(H, 50)
    again = fmu.vector("X_mod", 6) + fmu.vector("q_ref", 6) + fmu.vector("F_est", 6)
    assert again == first
    fmu.fmu.freeFMUstate(state)


@pytest.mark.parametrize(
    ("q", "values", "text"),
    [
        (Q, {"F_ref[3]": 1e5, "X_limit[3]": 1e3}, "is unreachable"),
        (np.concatenate([Q[:4], [0.0], Q[5:]]), {}, "is singular"),
    ],
    ids=["outside_workspace", "wrist_singularity"],
)
def test_bad_modified_pose_discards_the_step_naming_the_pose(open_fmu, q, values, text):
    fmu = open_fmu("DirectForce").init(start_values(q=q, **values))
    with pytest.raises(FMICallException) as info:
        fmu.step(H)
    assert info.value.status == 2  # fmi2Discard
    assert any("pose with position [" in m and text in m for _, m in fmu.messages)
    assert np.all(np.isfinite(fmu.vector("q_ref", 6)))
    assert np.all(np.isfinite(fmu.vector("qd_ref", 6)))


@pytest.mark.parametrize("model", MODELS)
def test_nan_input_keeps_the_last_valid_references_and_discards_the_step(open_fmu, model):
    """fmus/forcectl/README.md, Errors: read before the refused step, the outputs are the
    last valid ones (the ones of the step before), never NaN."""
    fmu = open_fmu(model).init(start_values())
    fmu.step(H, 5)
    before = fmu.vector("q_ref", 6) + fmu.vector("qd_ref", 6)
    assert np.all(np.isfinite(before))
    fmu.set({"F_sensor[2]": math.nan})
    assert fmu.vector("q_ref", 6) + fmu.vector("qd_ref", 6) == before
    with pytest.raises(FMICallException) as info:
        fmu.step(H)
    assert info.value.status == 2  # fmi2Discard
    assert any("input F_sensor[2] = nan is not finite" in m for _, m in fmu.messages)
    assert fmu.vector("q_ref", 6) + fmu.vector("qd_ref", 6) == before


def test_bad_parameter_through_fmpy_is_fatal_and_named(open_fmu):
    fmu = open_fmu("Impedance")
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set({"D[4]": 0.0})
    with pytest.raises(FMICallException) as info:
        fmu.fmu.exitInitializationMode()
    assert info.value.status == 4
    assert any("D[4] = 0.0" in m for _, m in fmu.messages)


@pytest.mark.interop
@pytest.mark.parametrize("model", MODELS)
def test_libcosimpy_runs_the_controller(fmu_path, open_fmu, model):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    start = start_values()
    reference = open_fmu(model, "fmpy_ref").init(start)
    reference.step(H, 20)
    names = [f"X_mod[{k + 1}]" for k in range(6)] + [f"q_ref[{k + 1}]" for k in range(6)]
    expected = reference.get(*names)
    vrs = [reference.vr(n) for n in names]
    execution = CosimExecution.from_step_size(int(round(H * 1e9)))
    index = execution.add_local_slave(
        local_slave=CosimLocalSlave(fmu_path=str(fmu_path(model)), instance_name=f"c_{model}"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    for name, value in start.items():
        assert execution.real_initial_value(index, reference.vr(name), float(value))
    assert execution.step(20)
    got = observer.last_real_values(index, vrs)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[:6], expected_x_mod(model, 20 * H), rtol=1e-9, atol=1e-15)
