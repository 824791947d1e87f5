"""``orchestrator.run.run`` end to end on SSP packages of the pythonfmu test FMUs."""

from __future__ import annotations

import math
import re
import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import sspwriter as w

from orchestrator import build, parallel
from orchestrator.errors import SimulationError, SspError, SspWarning, SystemStructureError
from orchestrator.record import read_csv
from orchestrator.run import ExperimentError, run


def package(tmp_path: Path, fmus: dict[str, Path], components: list[tuple],
            links: list, stop: float | None = 1.0, unit_defs: str = "",
            name: str = "p.ssp") -> Path:
    """An .ssp of ``(name, fmu, connectors, parameters)`` components and connections.

    ``connectors`` is a list of ``(name, kind[, type, unit])``; ``parameters`` a list of
    ``(name, type, value)``; a link is ``(start, end)`` or ``(start, end, transformation)``.
    """
    elements, files = [], {}
    for comp, fmu, conns, params in components:
        files[f"resources/{fmu}.fmu"] = fmus[fmu]
        connector_xml = [w.connector(c[0], c[1], *(c[2:] or ("Real",))) for c in conns]
        param_xml = ""
        if params:
            param_xml = w.bindings(w.binding(values=w.parameter_set(
                *(w.parameter(*p) for p in params))))
        elements.append(w.component(comp, f"resources/{fmu}.fmu", *connector_xml,
                                    params=param_xml))
    conns = [w.connection(*link) for link in links]
    files["SystemStructure.ssd"] = w.ssd(w.system("top", elements, conns), stop=stop,
                                         unit_defs=unit_defs)
    return w.write_ssp(tmp_path / name, files)


OUT = ("y", "output")
IN = ("u", "input")


def integrator_chain(tmp_path, test_fmus, reverse=False):
    comps = [("src", "Source", [OUT], [("b", "Real", 1.0)]),
             ("i1", "Integrator", [IN, ("x", "output")], []),
             ("i2", "Integrator", [IN, ("x", "output")], [])]
    if reverse:
        comps = comps[::-1]
    return package(tmp_path, test_fmus, comps, [("src.y", "i1.u"), ("i1.x", "i2.u")])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_integrator_chain_closed_form(tmp_path, test_fmus, algorithm):
    # x1(k) = k*h; x2(k) = h^2 k(k-1)/2 (Jacobi: one step of delay) or h^2 k(k+1)/2
    # (Gauss-Seidel: i2 reads x1 of the same instant).
    ssp = integrator_chain(tmp_path, test_fmus, reverse=(algorithm == "gauss-seidel"))
    result = run(ssp, step_size=0.1, algorithm=algorithm)
    k = np.arange(11)
    assert result.dtype.names == (("time", "i2.x", "i1.x", "src.y")
                                  if algorithm == "gauss-seidel" else
                                  ("time", "src.y", "i1.x", "i2.x"))
    np.testing.assert_allclose(result["time"], 0.1 * k, rtol=0, atol=1e-15)
    np.testing.assert_allclose(result["i1.x"], 0.1 * k, atol=1e-14)
    expected = 0.01 * k * (k - 1) / 2 if algorithm == "jacobi" else 0.01 * k * (k + 1) / 2
    np.testing.assert_allclose(result["i2.x"], expected, atol=1e-14)
    assert build.live_instance_count() == 0


def test_initialization_through_feedthrough_chain_and_ssd_parameters(tmp_path, test_fmus):
    comps = [("g2", "Gain", [IN, OUT], [("k", "Real", 5.0)]),
             ("g1", "Gain", [IN, OUT], [("k", "Real", 3.0)]),
             ("src", "Source", [OUT], [("b", "Real", 2.0)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "g1.u"), ("g1.y", "g2.u")])
    for algorithm in ("jacobi", "gauss-seidel"):
        result = run(ssp, step_size=0.25, algorithm=algorithm)
        assert result["g1.y"].tolist() == [6.0] * 5
        assert result["g2.y"].tolist() == [30.0] * 5


def test_linear_transformation_and_unit_conversion(tmp_path, test_fmus):
    # src.y = 2 (mm) -> g1.u in m: 0.002; src.y -> g2.u with factor 10, offset 1: 21.
    mm_m = w.units(("mm", {"m": "1", "factor": "0.001"}), ("m", {"m": "1"}))
    comps = [("src", "Source", [("y", "output", "Real", "mm")], [("b", "Real", 2.0)]),
             ("g1", "Gain", [("u", "input", "Real", "m"), OUT], []),
             ("g2", "Gain", [IN, OUT], [])]
    ssp = package(tmp_path, test_fmus, comps,
                  [("src.y", "g1.u"), ("src.y", "g2.u", w.linear(factor=10.0, offset=1.0))],
                  unit_defs=mm_m)
    result = run(ssp, step_size=0.5)
    np.testing.assert_allclose(result["g1.y"], 0.002, rtol=1e-15)
    np.testing.assert_allclose(result["g2.y"], 21.0, rtol=1e-15)


@pytest.mark.parametrize("mode", [0, 1])
def test_fmu_failure_at_half_a_second(tmp_path, test_fmus, monkeypatch, mode):
    freed = []
    original = build.FmuSlave.free

    def counting_free(self):
        freed.append(self.name)
        original(self)
    monkeypatch.setattr(build.FmuSlave, "free", counting_free)
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", mode)]),
             ("i", "Integrator", [IN, ("x", "output")], [])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("f.y", "i.u")])
    out = tmp_path / "out.csv"
    message = (r"component 'f': fmi2DoStep returned fmi2(Discard|Fatal) in the step from "
               r"t = 0\.5 s\n"
               r"FMU log:\n(.|\n)*(deliberate failure at t = 0\.5 s|RuntimeError)")
    with pytest.raises(SimulationError, match=message) as err:
        run(ssp, step_size=0.1, output=out, algorithm="gauss-seidel")
    assert err.value.component == "f"
    assert err.value.time == pytest.approx(0.5)
    rows = read_csv(out)
    np.testing.assert_allclose(rows["time"], [0.1 * k for k in range(6)], atol=1e-15)
    np.testing.assert_allclose(rows["src.y"], [0.1 * k for k in range(6)], atol=1e-15)
    if mode == 0:  # fmi2Discard: every instance is terminated and freed
        assert sorted(freed) == ["f", "i", "src"]
        assert build.live_instance_count() == 0
    else:  # fmi2Fatal: FMI 2.0 forbids any further call of that FMU, fmi2FreeInstance too
        assert sorted(freed) == ["i", "src"]
        assert build.live_instance_count() == 0  # f is abandoned, not counted as leaked


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_fmus_warnings_of_a_run_that_ends_normally_are_returned(tmp_path, test_fmus, jobs):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.25), ("mode", "Integer", 3)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    log: list[str] = []
    result = run(ssp, step_size=0.1, log=log, jobs=jobs, placement={"f": jobs - 1})
    assert result["time"][-1] == pytest.approx(1.0)
    # The steps starting at 0.3 ... 0.9 s warn; 0.3 s is the first at or after 0.25 s.
    assert log == [f"[fmi2Warning] f: Fail: warning at t = {t:g} s (logStatusWarning)"
                   for t in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)]


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failed_terminate_is_reported_in_the_log_and_the_rows_kept(tmp_path, test_fmus, jobs):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("mode", "Integer", 4)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    log: list[str] = []
    result = run(ssp, step_size=0.1, log=log, jobs=jobs, placement={"f": jobs - 1})
    assert result["time"][-1] == pytest.approx(1.0)
    assert log[-1].startswith("[teardown] component 'f': fmi2Terminate returned fmi2Fatal; "
                              "FMU log: [fmi2Fatal] f: ")
    assert "deliberate failure of fmi2Terminate" in log[-1]


def teardown_calls(monkeypatch, *methods: str) -> list[tuple[str, str]]:
    """``(method, component)`` of every call of ``methods`` of this process's FmuSlaves."""
    calls = []
    for method in methods:
        original = getattr(build.FmuSlave, method)

        def spy(self, original=original, method=method):
            calls.append((method, self.name))
            return original(self)
        monkeypatch.setattr(build.FmuSlave, method, spy)
    return calls


def test_an_fmu_whose_terminate_was_fatal_is_abandoned_not_freed(tmp_path, test_fmus,
                                                                  monkeypatch):
    # FMI 2.0, 2.1.3: after fmi2Fatal no function of the FMU may be called, fmi2FreeInstance
    # included (for pythonfmu, freeing then crashed the interpreter at a later garbage
    # collection). Every instance of it in the process is left alone.
    import gc

    calls = teardown_calls(monkeypatch, "free", "abandon", "terminate")
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("mode", "Integer", 4)]),
             ("g", "Fail", [IN, OUT], [("fail_time", "Real", 9.0)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("src.y", "g.u")])
    run(ssp, step_size=0.1)
    # g is not terminated: it is of the FMU that returned fmi2Fatal.
    assert [c for c in calls if c[0] == "terminate"] == [("terminate", "src"),
                                                         ("terminate", "f")]
    assert sorted(c for c in calls if c[0] != "terminate") == [
        ("abandon", "f"), ("abandon", "g"), ("free", "src")]
    gc.collect()


def test_fatal_in_a_worker_leaves_the_same_fmu_in_the_master_to_be_freed(tmp_path, test_fmus,
                                                                        monkeypatch):
    # FMI 2.0, 2.1.3: fmi2Fatal corrupts every instance of the FMU in its process; the
    # master's own instance of the same FMU is another process's copy of it.
    calls = teardown_calls(monkeypatch, "free", "abandon")
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 1)]),
             ("g", "Fail", [IN, OUT], [("fail_time", "Real", 9.0)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("src.y", "g.u")])
    with pytest.raises(SimulationError, match="component 'f': fmi2DoStep returned fmi2Fatal"):
        run(ssp, step_size=0.1, jobs=2, placement={"f": 1, "src": 0, "g": 0})
    assert sorted(calls) == [("free", "g"), ("free", "src")]  # f's are the worker's


def test_a_result_too_large_for_memory_is_refused_before_any_fmu_runs(tmp_path, test_fmus):
    ssp = integrator_chain(tmp_path, test_fmus)
    with pytest.raises(ExperimentError, match=r"rows of 4 values kept in memory would take "
                                              r"[0-9.]+ GiB, more than the [0-9.]+ GiB of "
                                              r"this machine: stream them to a file"):
        run(ssp, step_size=1e-3, stop_time=1e7)  # 1e10 rows, 320 GB
    assert build.live_instance_count() == 0
    run(ssp, step_size=0.1, stop_time=0.2, in_memory=False, output=tmp_path / "x.csv")


@pytest.mark.parametrize("algorithm, jobs", [("jacobi", 1), ("gauss-seidel", 1), ("jacobi", 2)])
def test_a_stop_time_between_two_steps_ends_with_a_shorter_step(tmp_path, test_fmus,
                                                                 algorithm, jobs):
    ssp = integrator_chain(tmp_path, test_fmus)  # src.y = 1, i1.x = t
    with warnings.catch_warnings():
        warnings.simplefilter("error", SspWarning)
        result = run(ssp, step_size=0.3, stop_time=0.7, algorithm=algorithm, jobs=jobs)
        assert len(run(ssp, step_size=0.1, stop_time=0.7)) == 8  # 7 steps, to rounding
    np.testing.assert_array_equal(result["time"], [0.0, 0.3, 0.6, 0.7])
    np.testing.assert_allclose(result["i1.x"], [0.0, 0.3, 0.6, 0.7], rtol=1e-15)


@pytest.mark.parametrize("t0, stop, h, n", [
    (0.0, 0.7, 0.1, 7),  # 7*0.1 > 0.7 by an ulp: still 7 steps
    (0.0, 1.0, 0.1, 10), (0.0, 8.0, 0.001, 8000), (0.5, 10.0, 0.25, 38),
    (0.0, 0.05, 0.1, 0), (-0.1, 0.2, 0.1, 3),
    (0.0, 1.0 - 2e-9, 0.1, 9),  # 2e-8 h short of 10 steps: the slack is absolute
    (0.0, 999_999.9999, 0.01, 99_999_999),  # a relative slack would reach 1e6 s
])
def test_step_count_never_ends_after_the_stop_time_by_more_than_1e_9_h(t0, stop, h, n):
    from orchestrator.run import step_count

    assert step_count(t0, stop, h) == n
    assert t0 + n * h <= stop + 1e-9 * h < t0 + (n + 1) * h


def test_a_last_grid_point_just_after_the_stop_time_is_the_stop_time(tmp_path, test_fmus):
    ssp = integrator_chain(tmp_path, test_fmus)
    result = run(ssp, step_size=0.1, stop_time=1.0 - 1e-11)
    assert len(result) == 11 and result["time"][-1] == 1.0 - 1e-11


def test_a_stop_time_between_two_steps_is_a_warning_for_a_fixed_step_fmu(tmp_path, test_fmus,
                                                                       patch_md):
    fixed = tmp_path / "Fixed.fmu"
    shutil.copy(test_fmus["Integrator"], fixed)
    patch_md(fixed, cosimulation={"canHandleVariableCommunicationStepSize": "false"})
    ssp = integrator_chain(tmp_path, dict(test_fmus, Integrator=fixed))
    with pytest.warns(SspWarning, match=r"the stop time 0\.7 s is not a whole number of "
                                        r"steps of 0\.3 s from 0 s, and i1, i2 cannot take a "
                                        r"shorter last step \(canHandleVariableCommunication"
                                        r"StepSize is false\): the run ends at 0\.6 s"):
        result = run(ssp, step_size=0.3, stop_time=0.7)
    assert result["time"][-1] == pytest.approx(0.6)


@pytest.mark.parametrize("stop, h, rows, message", [
    (0.0, 0.1, 1, r"the stop time is the start time \(0 s\): no step, the results are the "
                  r"initial row only"),
    (0.25, 1.0, 2, r"the step size 1 s is longer than the run from 0 to 0\.25 s: at most "
                   r"one step"),
])
def test_a_run_of_no_step_or_of_one_long_step_is_a_warning(tmp_path, test_fmus, stop, h,
                                                          rows, message):
    ssp = integrator_chain(tmp_path, test_fmus)  # src.y = 1, i1.x = t
    with pytest.warns(SspWarning, match=message):
        result = run(ssp, step_size=h, stop_time=stop)
    assert len(result) == rows and result["time"][-1] == stop
    np.testing.assert_allclose(result["i1.x"][-1], stop, rtol=1e-15)


def test_a_step_that_fits_the_run_to_rounding_is_no_warning():
    from orchestrator.run import step_count, thin_run

    for t0, stop in ((0.2, 0.3), (1.1, 1.2)):  # 0.3 - 0.2 < 0.1 in floating point
        assert step_count(t0, stop, 0.1) == 1 and thin_run(t0, stop, 0.1) is None
    assert "longer than the run" in thin_run(0.0, 0.05, 0.1)


def test_algebraic_loop_of_two_gains_is_named(tmp_path, test_fmus):
    comps = [("a", "Gain", [IN, OUT], []), ("b", "Gain", [IN, OUT], [])]
    ssp = package(tmp_path, test_fmus, comps, [("a.y", "b.u"), ("b.y", "a.u")])
    with pytest.raises(SystemStructureError,
                       match=r"algebraic loop .*: a\.u -> a\.y -> b\.u -> b\.y -> a\.u"):
        run(ssp, step_size=0.1)
    assert build.live_instance_count() == 0


def test_loop_with_one_delay_runs(tmp_path, test_fmus):
    # g.y = 0.5*g.u (feedthrough), d.y := d.u at each step, y0 = 1 (no feedthrough).
    # Gauss-Seidel steps g first (its source d has no feedthrough; d reads g's
    # feedthrough output): g.y(k+1) = 0.5*d.y(k), then d.y(k+1) = g.y(k+1), so
    # d.y(k) = 0.5^k and the recorded g.y(k) = 0.5*d.y(k-1) = 0.5^k, g.y(0) = 0.5.
    comps = [("d", "Delay", [IN, OUT], [("y0", "Real", 1.0)]),
             ("g", "Gain", [IN, OUT], [("k", "Real", 0.5)])]
    ssp = package(tmp_path, test_fmus, comps, [("g.y", "d.u"), ("d.y", "g.u")])
    result = run(ssp, step_size=0.1, stop_time=0.5, algorithm="gauss-seidel")
    np.testing.assert_allclose(result["d.y"], [0.5**k for k in range(6)], rtol=1e-15)
    np.testing.assert_allclose(result["g.y"], [0.5] + [0.5**k for k in range(1, 6)],
                               rtol=1e-15)


def test_record_patterns_and_csv_equal_to_result(tmp_path, test_fmus):
    ssp = integrator_chain(tmp_path, test_fmus)
    out = tmp_path / "r.csv"
    result = run(ssp, step_size=0.1, stop_time=0.3, record=["i?.x", "i1.u"], output=out)
    assert result.dtype.names == ("time", "i1.u", "i1.x", "i2.x")
    np.testing.assert_allclose(result["i1.u"], 1.0)
    from_csv = read_csv(out)
    assert from_csv.dtype.names == result.dtype.names
    for name in result.dtype.names:
        assert from_csv[name].tolist() == result[name].tolist()  # repr round-trips exactly
    with pytest.raises(SystemStructureError, match=r"record pattern 'nothing\*' matches no"):
        run(ssp, step_size=0.1, record=["nothing*"])


def test_integer_and_boolean_connections(tmp_path, test_fmus):
    typed = [("r_in", "input", "Real"), ("i_in", "input", "Integer"),
             ("b_in", "input", "Boolean"), ("r_out", "output", "Real"),
             ("i_out", "output", "Integer"), ("b_out", "output", "Boolean")]
    comps = [("a", "Typed", typed, [("offset", "Integer", 2), ("invert", "Boolean", True),
                                    ("gain", "Real", 3.0), ("label", "String", "x")]),
             ("b", "Typed", typed, [("offset", "Integer", 5)])]
    ssp = package(tmp_path, test_fmus, comps,
                  [("a.r_out", "b.r_in"), ("a.i_out", "b.i_in"), ("a.b_out", "b.b_in")])
    result = run(ssp, step_size=0.5, algorithm="gauss-seidel")
    # a: i_out = 0 + 2, b_out = False xor True; b: i_out = 2 + 5, b_out = True
    assert result["b.i_out"].tolist() == [7.0, 7.0, 7.0]
    assert result["b.b_out"].tolist() == [1.0, 1.0, 1.0]
    assert result["a.r_out"].tolist() == [0.0, 0.0, 0.0]


def test_missing_stop_time_is_an_experiment_error(tmp_path, test_fmus):
    ssp = package(tmp_path, test_fmus, [("src", "Source", [OUT], [])], [], stop=None)
    with pytest.raises(ExperimentError, match=r"no stop time.*--stop-time"):
        run(ssp, step_size=0.1)
    result = run(ssp, step_size=0.1, stop_time=0.2)
    assert len(result) == 3 and math.isclose(result["time"][-1], 0.2)


def test_nested_system_runs_like_the_flat_one(tmp_path, test_fmus):
    src = w.component("src", "resources/Source.fmu", w.connector("y", "output"),
                      params=w.bindings(w.binding(values=w.parameter_set(
                          w.parameter("a", "Real", 1.0)))))

    def gain(name, k):
        return w.component(name, "resources/Gain.fmu", w.connector("u", "input"),
                           w.connector("y", "output"), params=w.bindings(w.binding(
                               values=w.parameter_set(w.parameter("k", "Real", k)))))
    files = {"resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"]}
    flat = w.system("top", [src, gain("g1", 2.0), gain("g2", 3.0)],
                    [w.connection("src.y", "g1.u"), w.connection("g1.y", "g2.u")])
    sub = w.system("sub", [gain("g1", 2.0), gain("g2", 3.0)],
                   [w.connection("u", "g1.u"), w.connection("g1.y", "g2.u"),
                    w.connection("g2.y", "y")],
                   system_connectors=[w.connector("u", "input"), w.connector("y", "output")])
    nested = w.system("top", [src, sub], [w.connection("src.y", "sub.u")])
    flat_ssp = w.write_ssp(tmp_path / "flat.ssp", {**files, "SystemStructure.ssd":
                                                   w.ssd(flat, stop=0.5)})
    nested_ssp = w.write_ssp(tmp_path / "nested.ssp", {**files, "SystemStructure.ssd":
                                                       w.ssd(nested, stop=0.5)})
    for algorithm in ("jacobi", "gauss-seidel"):
        a = run(flat_ssp, step_size=0.1, algorithm=algorithm)
        b = run(nested_ssp, step_size=0.1, algorithm=algorithm)
        assert b.dtype.names == ("time", "src.y", "sub.g1.y", "sub.g2.y")
        for column in ("g1.y", "g2.y"):
            assert b[f"sub.{column}"].tolist() == a[column].tolist()
    np.testing.assert_allclose(b["sub.g2.y"], 6.0 * 0.1 * np.arange(6), atol=1e-14)


def test_connections_written_from_their_target_run_like_the_others(tmp_path, test_fmus):
    # SSP 1.0, ssd:Connection: start and end do not give the direction of the data flow,
    # the connector kinds do. Every connection of the nested system above, reversed.
    src = w.component("src", "resources/Source.fmu", w.connector("y", "output"),
                      params=w.bindings(w.binding(values=w.parameter_set(
                          w.parameter("a", "Real", 1.0)))))
    gain = w.component("g", "resources/Gain.fmu", w.connector("u", "input"),
                       w.connector("y", "output"), params=w.bindings(w.binding(
                           values=w.parameter_set(w.parameter("k", "Real", 3.0)))))
    files = {"resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"]}
    results = []
    for reverse in (False, True):
        def link(a, b):
            return w.connection(b, a) if reverse else w.connection(a, b)  # noqa: B023
        sub = w.system("sub", [gain], [link("u", "g.u"), link("g.y", "y")],
                       system_connectors=[w.connector("u", "input"),
                                          w.connector("y", "output")])
        after = w.component("h", "resources/Gain.fmu", w.connector("u", "input"),
                            w.connector("y", "output"))
        top = w.system("top", [src, sub, after], [link("src.y", "sub.u"), link("sub.y", "h.u")])
        ssp = w.write_ssp(tmp_path / f"r{reverse}.ssp", {**files, "SystemStructure.ssd":
                                                       w.ssd(top, stop=0.3)})
        results.append(run(ssp, step_size=0.1, algorithm="gauss-seidel"))
    forward, backward = results
    assert backward.dtype.names == forward.dtype.names
    for name in forward.dtype.names:
        assert backward[name].tolist() == forward[name].tolist(), name
    np.testing.assert_allclose(backward["sub.g.y"], 3.0 * 0.1 * np.arange(4), atol=1e-14)


def test_release_gil_path_gives_the_same_result(tmp_path, test_fmus):
    ssp = integrator_chain(tmp_path, test_fmus)
    kept = run(ssp, step_size=0.1, algorithm="gauss-seidel")
    released = run(ssp, step_size=0.1, algorithm="gauss-seidel", release_gil=True)
    assert released.tolist() == kept.tolist()


def test_a_python_fmu_whose_module_another_fmu_brought_is_refused(tmp_path, test_fmus):
    # Gain100 is Gain with y = 100 k u under the same slave module name, orch_gain:
    # pythonfmu imports each FMU's modules into the host's interpreter, so in one process
    # Gain100 silently ran Gain's code (y = 2, not 200). It is refused before it is
    # loaded, naming both FMUs; in another process it runs its own code.
    source = b"self.k * self.u"
    gain100 = w.copy_zip(test_fmus["Gain"], tmp_path / "Gain100.fmu", lambda name, data:
                         data.replace(source, b"100.0 * " + source)
                         if name == "resources/orch_gain.py" else data)
    with zipfile.ZipFile(gain100) as changed:
        assert b"100.0 * " in changed.read("resources/orch_gain.py")
    comps = [("src", "Source", [OUT], [("b", "Real", 2.0)]),
             ("g1", "Gain", [IN, OUT], []), ("g100", "Gain100", [IN, OUT], [])]
    ssp = package(tmp_path, {**test_fmus, "Gain100": gain100}, comps,
                  [("src.y", "g1.u"), ("src.y", "g100.u")])
    with pytest.raises(SimulationError) as err:
        run(ssp, step_size=0.1)
    text = str(err.value)
    # (the first component this process loaded Gain.fmu as: g1 here, or an earlier test's)
    assert re.match(r"component 'g100' \(Gain100\.fmu\): its Python module orch_gain "
                    r"\(resources/orch_gain\.py\) differs from the module of that name that "
                    r"component '\w+' \(Gain\.fmu\) brought into this process before: ",
                    text), text
    assert "--place" in text and build.live_instance_count() == 0
    try:
        result = run(ssp, step_size=0.1, jobs=2, placement={"g100": 1})
    finally:
        parallel.close_idle_pools()  # its worker holds Gain100's module now
    assert result["g1.y"][-1] == 2.0 and result["g100.y"][-1] == 200.0


def test_a_python_fmu_module_named_like_one_of_the_hosts_is_left_to_the_host(tmp_path,
                                                                            test_fmus):
    # A file resources/types.py (unused; the standard library's types is in every
    # process) or one named like a module of the host is no clash: only modules another
    # FMU brought in are compared.
    extra = w.copy_zip(test_fmus["Gain"], tmp_path / "GainTypes.fmu", lambda name, data: data)
    with zipfile.ZipFile(extra, "a") as archive:
        archive.writestr("resources/types.py", "raise ImportError('never imported')\n")
        archive.writestr("resources/sspwriter.py", "raise ImportError('never imported')\n")
    comps = [("src", "Source", [OUT], [("b", "Real", 2.0)]), ("g", "GainTypes", [IN, OUT], [])]
    ssp = package(tmp_path, {**test_fmus, "GainTypes": extra}, comps, [("src.y", "g.u")])
    assert run(ssp, step_size=0.1)["g.y"][-1] == 2.0


def test_fmus_of_two_pythonfmu_versions_share_one_process(tmp_path, test_fmus):
    # Each pythonfmu FMU bundles pythonfmu itself; FMUs built with different versions
    # share the first one's in a process, as pythonfmu intends: no clash. (A fresh
    # command line, so that the FMUs' bundled pythonfmu is the one imported.)
    import subprocess
    import sys

    other = w.copy_zip(test_fmus["Gain"], tmp_path / "GainOther.fmu", lambda name, data:
                       data + b"\n# another pythonfmu build\n"
                       if name == "resources/pythonfmu/__init__.py" else data)
    comps = [("src", "Source", [OUT], [("b", "Real", 2.0)]), ("g1", "Gain", [IN, OUT], []),
             ("g2", "GainOther", [IN, OUT], [])]
    ssp = package(tmp_path, {**test_fmus, "GainOther": other}, comps,
                  [("src.y", "g1.u"), ("src.y", "g2.u")])
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ssp),
                           "--step-size", "0.1", "-o", str(tmp_path / "r.csv"), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert read_csv(tmp_path / "r.csv")["g2.y"][-1] == 2.0


PHASES = ("load", "instantiate", "initialize", "step", "finish")


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_phases_of_a_run_are_timed_without_timers_in_the_steps(tmp_path, test_fmus, jobs,
                                                                     plans):
    from time import perf_counter

    ssp = integrator_chain(tmp_path, test_fmus)
    phases: dict = {}
    began = perf_counter()
    run(ssp, step_size=0.1, stop_time=1.0, output=tmp_path / "r.csv", jobs=jobs,
        phases=phases)
    wall = perf_counter() - began
    assert set(phases) == {*PHASES, "simulated"}
    assert all(phases[p] >= 0.0 for p in PHASES) and sum(phases[p] for p in PHASES) <= wall
    assert phases["simulated"] == pytest.approx(1.0, abs=1e-12)
    assert plans and plans[-1] is not None  # the steps ran as without phases: the C step


def test_the_phases_of_a_failed_run_end_where_it_failed(tmp_path, test_fmus):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 0)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    phases: dict = {}
    with pytest.raises(SimulationError):
        run(ssp, step_size=0.1, stop_time=1.0, phases=phases)
    assert set(phases) == {*PHASES, "simulated"}
    assert phases["simulated"] == pytest.approx(0.5, abs=1e-12)  # the step from 0.5 failed
    # A run that fails before its steps has the phases it entered, the failed one included.
    phases = {}
    with pytest.raises(SspError):
        run(tmp_path / "nothing.ssp", phases=phases)
    assert set(phases) == {"load"}
