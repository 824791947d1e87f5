"""The Jacobi step in C (orchestrator.native) against the Python loop it replaces.

Where every call of a step is a plain FMI call or gather the master steps with the C
step; the results, the failure messages and the rows written before a failure must be
those of the Python loop, bit for bit. Where a call is not (a Python slave, a value map,
the timers of ``timing``, workers) the Python loop runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sspwriter as w
from test_run import IN, OUT, package

from orchestrator import master as master_module
from orchestrator import native
from orchestrator.errors import SimulationError
from orchestrator.record import read_csv
from orchestrator.run import run
from orchestrator.transfer import GatherSpec, gather_call


def python_loop(monkeypatch):
    monkeypatch.setattr(master_module.Master, "_native_step", lambda self, ports, **options: None)


def test_the_compiled_step_is_installed():
    # pyproject.toml builds it (optional: an install without a C compiler runs the Python
    # loop); this machine has one, so a missing module is a broken install.
    assert native.available(), ("orchestrator._jacobi is missing or was compiled from an "
                                "older _jacobi.c: pip install -e . (make) builds it")


def typed_system(tmp_path, test_fmus):
    """Real connections with a unit conversion and an inexact linear transformation,
    an Integer and a Boolean one, and an integrator, so values change every step."""
    mm_m = w.units(("mm", {"m": "1", "factor": "0.001"}), ("m", {"m": "1"}))
    typed = [("r_in", "input", "Real"), ("i_in", "input", "Integer"),
             ("b_in", "input", "Boolean"), ("r_out", "output", "Real"),
             ("i_out", "output", "Integer"), ("b_out", "output", "Boolean")]
    comps = [("src", "Source", [("y", "output", "Real", "mm")],
              [("a", "Real", 0.7), ("c", "Real", 3.1), ("w", "Real", 7.0)]),
             ("g", "Gain", [("u", "input", "Real", "m"), OUT], [("k", "Real", 1.1)]),
             ("i", "Integrator", [IN, ("x", "output")], []),
             ("a", "Typed", typed, [("offset", "Integer", 2), ("invert", "Boolean", True),
                                    ("gain", "Real", 3.0)]),
             ("b", "Typed", typed, [("offset", "Integer", 5)])]
    links = [("src.y", "g.u"), ("g.y", "i.u", w.linear(factor=0.1, offset=1.0 / 3.0)),
             ("i.x", "a.r_in"), ("a.r_out", "b.r_in"), ("a.i_out", "b.i_in"),
             ("a.b_out", "b.b_in")]
    return package(tmp_path, test_fmus, comps, links, unit_defs=mm_m)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_c_step_gives_the_python_loops_bits(tmp_path, test_fmus, plans, monkeypatch,
                                            algorithm):
    ssp = typed_system(tmp_path, test_fmus)
    fast = run(ssp, step_size=0.01, algorithm=algorithm)
    # Jacobi: one C step of all; Gauss-Seidel: one of each of the 5 components.
    built = plans[-1:] if algorithm == "jacobi" else plans[-5:]
    assert None not in built, "the C step was not used"
    python_loop(monkeypatch)
    slow = run(ssp, step_size=0.01, algorithm=algorithm)
    assert fast.dtype.names == slow.dtype.names
    for name in fast.dtype.names:
        np.testing.assert_array_equal(fast[name], slow[name], err_msg=name)
    # Independent expectations: the gathers did convert and transform.
    t = fast["time"]
    src = 0.7 * t + 3.1 * np.sin(7.0 * t)  # mm; g reads it in m (Jacobi: a step late)
    late = 1 if algorithm == "jacobi" else 0
    np.testing.assert_allclose(fast["g.y"][late:], 1.1e-3 * src[:len(t) - late], rtol=1e-13,
                               atol=1e-18)
    # i integrates 0.1 * g.y + 1/3, and b.r_in = 3 i.x (Jacobi: each a step later).
    np.testing.assert_allclose(fast["i.x"][-1], 1.0 / 3.0, rtol=2e-2)
    np.testing.assert_allclose(fast["b.r_out"][2 * late:], 3.0 * fast["i.x"][:len(t) - 2 * late],
                               rtol=1e-15)
    assert fast["b.i_out"].tolist() == [7.0] * len(t)  # (0 + 2) + 5
    assert fast["b.b_out"].tolist() == [1.0] * len(t)  # (False xor True) xor False


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("mode", [0, 1])
def test_a_failed_step_reads_the_same_in_c(tmp_path, test_fmus, monkeypatch, plans, mode,
                                           algorithm):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", mode)]),
             ("i", "Integrator", [IN, ("x", "output")], [])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("f.y", "i.u")])
    outcomes = []
    for loop in ("c", "python"):
        if loop == "python":
            python_loop(monkeypatch)
        out = tmp_path / f"{loop}.csv"
        with pytest.raises(SimulationError) as err:
            run(ssp, step_size=0.1, output=out, algorithm=algorithm)
        if loop == "c":  # Jacobi: one C step of all; Gauss-Seidel: one per component
            assert None not in plans[-(1 if algorithm == "jacobi" else 3):]
        outcomes.append((str(err.value).split("\nFMU log:")[0], err.value.component,
                         err.value.time, read_csv(out)))
    (c_text, c_comp, c_time, c_rows), (p_text, p_comp, p_time, p_rows) = outcomes
    assert c_text == p_text
    assert c_text.startswith("component 'f': fmi2DoStep returned fmi2")
    assert "in the step from t = 0.5 s" in c_text
    assert (c_comp, c_time) == (p_comp, p_time) == ("f", pytest.approx(0.5))
    for name in c_rows.dtype.names:
        assert c_rows[name].tolist() == p_rows[name].tolist()
    assert math.isclose(c_rows["time"][-1], 0.5)


def test_where_a_call_is_no_plain_fmi_call_the_python_loop_runs(tmp_path, test_fmus, plans):
    typed = [("i_in", "input", "Integer"), ("i_out", "output", "Integer")]
    comps = [("a", "Typed", typed, [("offset", "Integer", 1)]),
             ("b", "Typed", typed, [])]
    mapped = package(tmp_path, test_fmus, comps,
                     [("a.i_out", "b.i_in", w.value_map("Integer", [(1, 10)]))])
    result = run(mapped, step_size=0.5)
    assert plans[-1] is None  # a value map: a Python dict lookup
    assert result["b.i_out"].tolist() == [10.0] * 3
    plain = package(tmp_path, test_fmus, comps, [("a.i_out", "b.i_in")], name="plain.ssp")
    timing: dict = {}
    run(plain, step_size=0.5, timing=timing)
    assert plans[-1] is None and timing["steps"] == 2  # timers around every call
    run(plain, step_size=0.5)
    assert plans[-1] is not None


def test_a_gather_in_c_equals_the_python_gather_whatever_the_factors_type():
    # A configuration built in code may give ints or float32 factors (an SSP file gives
    # floats): both gathers take them as float64.
    values = np.array([1.5, 2.5, -0.1])
    for factor, offset in (((2, 3), (1, 0)), ((np.float32(0.1), 2.0), (1, np.float32(0.3)))):
        spec = GatherSpec((0, 2), factor, offset, None)
        python_out, c_out = np.zeros(2), np.zeros(2)
        gather_call(values, python_out, spec)()
        step = native.JacobiStep.plan([gather_call(values, c_out, spec)], [], [], [])
        assert step.step(0.0, 1.0) == 0
        assert c_out.tobytes() == python_out.tobytes()
        np.testing.assert_allclose(python_out, np.array(values[[0, 2]]) * np.array(
            factor, dtype=float) + np.array(offset, dtype=float))


def test_a_gather_of_another_dtype_is_left_to_the_python_loop():
    values = np.zeros(4, dtype=np.float32)
    with pytest.raises(KeyError):
        native.NativeGather(values, np.array([0, 1]), np.zeros(2, dtype=np.float32))
    with pytest.raises(TypeError, match="linear transformation only of float64"):
        native.NativeGather(np.zeros(3, np.int32), np.array([0]), np.zeros(1, np.int32),
                            np.ones(1), np.zeros(1))
    with pytest.raises(TypeError, match="factors and offsets are float64"):
        native.NativeGather(np.zeros(3), np.array([0]), np.zeros(1), np.ones(1, np.int64),
                            np.zeros(1))
    with pytest.raises(TypeError, match="both given"):  # C would read the missing one
        native.NativeGather(np.zeros(3), np.array([0]), np.zeros(1), np.ones(1))


@pytest.mark.parametrize("placement", [{"src": 0, "g": 1, "i": 0, "a": 1, "b": 0},
                                       {"src": 1, "g": 1, "i": 1, "a": 0, "b": 0}])
def test_with_a_worker_each_side_steps_in_c_with_the_same_bits(tmp_path, test_fmus, plans,
                                                               monkeypatch, placement):
    ssp = typed_system(tmp_path, test_fmus)
    fast = run(ssp, step_size=0.01, jobs=2, placement=placement)
    # The master's side, for either value buffer (a description of the system, before
    # the FMUs are instantiated, builds a master of no FMUs first).
    assert len(plans) >= 2 and None not in plans[-2:]
    python_loop(monkeypatch)
    slow = run(ssp, step_size=0.01)
    for name in fast.dtype.names:
        np.testing.assert_array_equal(fast[name], slow[name], err_msg=name)


@pytest.mark.parametrize("f_in", [0, 1])
def test_with_a_worker_a_failed_step_reads_the_same_in_c(tmp_path, test_fmus, monkeypatch,
                                                         plans, f_in):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 0)]),
             ("i", "Integrator", [IN, ("x", "output")], [])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("f.y", "i.u")])
    placement = {"src": 1 - f_in, "f": f_in, "i": 1 - f_in}
    outcomes = []
    for loop in ("c", "python"):
        if loop == "python":
            python_loop(monkeypatch)  # and one process
        out = tmp_path / f"{loop}.csv"
        with pytest.raises(SimulationError) as err:
            run(ssp, step_size=0.1, output=out, jobs=2 if loop == "c" else 1,
                placement=placement if loop == "c" else None)
        if loop == "c":  # the master's side, for either value buffer
            assert None not in plans[-2:]
        outcomes.append((str(err.value).split("\nFMU log:")[0], err.value.time,
                         read_csv(out)["f.y"].tolist()))
    assert outcomes[0] == outcomes[1]
    assert outcomes[0][0] == ("component 'f': fmi2DoStep returned fmi2Discard in the step "
                              "from t = 0.5 s")
