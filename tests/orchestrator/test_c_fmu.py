"""The orchestrator with an FMU written in C (``testfmus_c/ccounter.c``), as third-party
FMUs are: parameters of all four types, a real ``fmi2Error`` and ``fmi2Warning`` with
their log messages, and the FMU's own record of the calls it got, which must follow the
FMI 2.0 co-simulation state machine and always end with ``fmi2FreeInstance``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sspwriter as w

from orchestrator import build, parallel
from orchestrator.errors import SimulationError
from orchestrator.record import read_csv
from orchestrator.run import run


def package(tmp_path: Path, test_fmus, c_fmu: Path, *, a: float = 0.0, b: float = 1.5,
            c_params: tuple = (), gain: bool = False, boolean: bool = False) -> Path:
    """Source ``src`` (y = a t + b) -> CCounter ``c``.u; with ``gain``, c.y -> Gain ``g``;
    with ``boolean``, Typed ``t``.b_out -> c.b_in (c's inputs are then set by two calls)."""
    trace = tmp_path / "trace.txt"
    params = [w.parameter("trace", "String", str(trace)), *c_params]
    elements = [
        w.component("src", "resources/Source.fmu", w.connector("y", "output"),
                    params=w.bindings(w.binding(values=w.parameter_set(
                        w.parameter("a", "Real", a), w.parameter("b", "Real", b))))),
        w.component("c", "resources/CCounter.fmu", w.connector("u", "input", "Real", "m"),
                    w.connector("y", "output", "Real", "m"), w.connector("x", "output"),
                    w.connector("count", "output", "Integer"),
                    *[w.connector("b_in", "input", "Boolean")] * boolean,
                    params=w.bindings(w.binding(values=w.parameter_set(*params))))]
    links = [w.connection("src.y", "c.u")]
    files = {"resources/Source.fmu": test_fmus["Source"], "resources/CCounter.fmu": c_fmu}
    if gain:
        elements.append(w.component("g", "resources/Gain.fmu", w.connector("u", "input"),
                                    w.connector("y", "output")))
        links.append(w.connection("c.y", "g.u"))
        files["resources/Gain.fmu"] = test_fmus["Gain"]
    if boolean:
        elements.append(w.component("t", "resources/Typed.fmu",
                                    w.connector("b_out", "output", "Boolean")))
        links.append(w.connection("t.b_out", "c.b_in"))
        files["resources/Typed.fmu"] = test_fmus["Typed"]
    units = w.units(("m", {"m": "1"}))
    files["SystemStructure.ssd"] = w.ssd(w.system("top", elements, links), stop=1.0,
                                         unit_defs=units)
    return w.write_ssp(tmp_path / "c.ssp", files)


def calls(tmp_path: Path) -> list[str]:
    return (tmp_path / "trace.txt").read_text().splitlines()


@pytest.mark.parametrize("algorithm, jobs", [("jacobi", 1), ("gauss-seidel", 1), ("jacobi", 2)])
def test_parameters_of_every_type_and_the_closed_form(tmp_path, test_fmus, c_fmu, algorithm,
                                                      jobs):
    # The record has no ILLEGAL line: every step starts where the last one ended (on the
    # grid of 0.1 s, 5*0.1 + 0.1 is not 6*0.1).
    ssp = package(tmp_path, test_fmus, c_fmu, gain=True,
                  c_params=(w.parameter("k", "Real", 3.0), w.parameter("n0", "Integer", 5),
                            w.parameter("hold", "Boolean", False)))
    result = run(ssp, step_size=0.1, algorithm=algorithm, jobs=jobs,
                 placement={"c": 1} if jobs > 1 else None)
    k = np.arange(11)
    np.testing.assert_array_equal(result["c.count"], 5 + k)
    np.testing.assert_allclose(result["c.y"], 4.5, rtol=1e-15)
    np.testing.assert_allclose(result["c.x"], 0.15 * k, rtol=1e-13, atol=1e-15)
    # Gain's k defaults to 1: Gauss-Seidel reads c.y of the same instant, Jacobi too here
    # since c.y is constant.
    np.testing.assert_allclose(result["g.y"], 4.5 * 1.0, rtol=1e-15)
    record = calls(tmp_path)
    assert [line for line in record if line.startswith("ILLEGAL")] == []
    assert record[0] == "fmi2Instantiate"
    assert record[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]
    assert record.count("fmi2DoStep") == 10
    assert build.live_instance_count() == 0


def test_fmi2error_from_a_c_fmu_is_reported_with_its_log_and_the_rows_kept(
        tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu,
                  c_params=(w.parameter("fail_time", "Real", 0.5),))
    out = tmp_path / "out.csv"
    with pytest.raises(SimulationError) as err:
        run(ssp, step_size=0.1, output=out, in_memory=False)
    text = str(err.value)
    assert "component 'c': fmi2DoStep returned fmi2Error in the step from t = 0.5 s" in text
    assert "CCounter: step at t = 0.5 refused (fail_time)" in text
    assert err.value.component == "c" and err.value.time == pytest.approx(0.5)
    rows = read_csv(out)
    np.testing.assert_allclose(rows["time"], 0.1 * np.arange(6), atol=1e-15)
    record = calls(tmp_path)
    assert [line for line in record if line.startswith("ILLEGAL")] == []
    # FMI 2.0, 4.2.4: after fmi2Error only fmi2FreeInstance (and the getters) may follow.
    failed = max(i for i, line in enumerate(record) if line == "fmi2DoStep")
    assert record[failed + 1].startswith("step 0.5 ")
    assert [c for c in record[failed + 2:] if not c.startswith("fmi2Get")] == [
        "fmi2FreeInstance"]
    assert build.live_instance_count() == 0


def test_integer_outputs_are_integers_in_the_csv(tmp_path, test_fmus, c_fmu):
    out = tmp_path / "typed.csv"
    run(package(tmp_path, test_fmus, c_fmu), step_size=0.1, output=out)
    header, *lines = out.read_text().splitlines()
    count = header.split(",").index("c.count")
    assert [line.split(",")[count] for line in lines] == [str(k) for k in range(11)]


@pytest.mark.parametrize("timing", [None, {}])
@pytest.mark.parametrize("boolean", [False, True])
def test_fmi2error_from_a_setter_names_the_call(tmp_path, test_fmus, c_fmu, boolean, timing):
    # With a Boolean input too, c's inputs are set by fmi2SetReal, then fmi2SetBoolean:
    # the one that failed is named, timed or not.
    ssp = package(tmp_path, test_fmus, c_fmu, a=10.0, b=0.0, boolean=boolean,
                  c_params=(w.parameter("u_max", "Real", 2.0),))
    with pytest.raises(SimulationError, match=r"component 'c': fmi2SetReal returned fmi2Error "
                                              r"at t = 0.3 s(.|\n)*CCounter: input u = 3 is "
                                              r"NaN or above u_max"):
        run(ssp, step_size=0.1, timing=timing)
    record = calls(tmp_path)
    assert record[-1] == "fmi2FreeInstance" and not any(r.startswith("ILLEGAL") for r in record)


def test_fmi2warning_lets_the_run_go_on(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu, b=-1.0)
    result = run(ssp, step_size=0.1)
    np.testing.assert_allclose(result["c.x"][-1], -1.0, rtol=1e-13)
    assert calls(tmp_path)[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]


def test_a_crash_in_a_worker_is_reported_with_the_fmus_last_messages(
        tmp_path, test_fmus, c_fmu):
    """The message logged in the very call that crashed reaches the error, and only the
    lines of this run: the first run's warnings stay out of the second run's error."""
    parallel.close_idle_pools()
    try:
        ssp = package(tmp_path, test_fmus, c_fmu, b=-1.0)  # u < 0: a warning each step
        run(ssp, step_size=0.1, jobs=2, placement={"src": 0, "c": 1})
        assert parallel._IDLE, "the first run's workers were not kept for the next run"
        ssp = package(tmp_path, test_fmus, c_fmu,
                      c_params=(w.parameter("crash_time", "Real", 0.3),))
        with pytest.raises(SimulationError) as err:
            run(ssp, step_size=0.1, jobs=2, placement={"src": 0, "c": 1})
        assert str(err.value).startswith("worker process 1 (components 'c') was killed by "
                                         "SIGABRT in the step from t = 0.3 s")
        assert err.value.log == [
            "[fmi2Error] c: CCounter: crashing in the step at t = 0.3 (crash_time) "
            "(logStatusError)"]
        assert "\nFMU log:\n  [fmi2Error] c: CCounter: crashing" in str(err.value)
    finally:
        parallel.close_idle_pools()
    assert build.live_instance_count() == 0


def test_the_c_fmu_flags_calls_the_state_machine_forbids(tmp_path, c_fmu):
    # Its record is what the tests above rely on: a fixed parameter set after
    # initialization, a calculated output set at all and a step before initialization
    # are all flagged ILLEGAL.
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(c_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(c_fmu), str(tmp_path / "x")),
                    modelIdentifier="CCounter", instanceName="self_test")
    fmu.instantiate()
    fmu.setString([vr["trace"]], [str(tmp_path / "trace.txt")])
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.1)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for call in (lambda: fmu.setReal([vr["k"]], [5.0]), lambda: fmu.setReal([vr["y"]], [1.0])):
        with pytest.raises(FMICallException):
            call()
    fmu.freeInstance()
    illegal = [line for line in calls(tmp_path) if line.startswith("ILLEGAL")]
    assert len(illegal) == 3, illegal
    assert "ILLEGAL fmi2SetReal of valueReference 0" in illegal[1]


def _only_once(c_fmu: Path, tmp_path: Path) -> Path:
    """CCounter with ``canBeInstantiatedOnlyOncePerProcess="true"``."""
    import zipfile

    out = tmp_path / "Once.fmu"
    with zipfile.ZipFile(c_fmu) as zin, zipfile.ZipFile(out, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'canHandleVariableCommunicationStepSize="true"',
                                    b'canHandleVariableCommunicationStepSize="true" '
                                    b'canBeInstantiatedOnlyOncePerProcess="true"')
            zout.writestr(info, data)
    return out


@pytest.mark.parametrize("count", [1, 2])
def test_an_fmu_instantiable_once_per_process_is_not_used_twice(tmp_path, c_fmu, count):
    from orchestrator.errors import SystemStructureError

    elements = [w.component(f"c{i}", "resources/Once.fmu", w.connector("count", "output",
                                                                       "Integer"))
                for i in range(1, count + 1)]
    text = w.ssd(w.system("top", elements), stop=0.2, step_annotation=0.1)
    ssp = w.write_ssp(tmp_path / "once.ssp", {"SystemStructure.ssd": text,
                                              "resources/Once.fmu": _only_once(c_fmu,
                                                                               tmp_path)})
    if count == 1:
        assert list(run(ssp)["c1.count"]) == [0, 1, 2]
        return
    with pytest.raises(SystemStructureError) as caught:
        run(ssp)
    line_1, line_2 = (w.line_of(text, f'name="c{i}"') for i in (1, 2))
    assert (f"SystemStructure.ssd:{line_2} <Component>: component c2: FMU "
            f"'resources/Once.fmu' can be instantiated only once per process "
            f"(canBeInstantiatedOnlyOncePerProcess), and component c1 "
            f"(SystemStructure.ssd:{line_1} <Component>) instantiates it already"
            ) in str(caught.value)
    assert build.live_instance_count() == 0


def test_a_run_that_fails_at_initialization_leaves_the_last_results_file(tmp_path, test_fmus,
                                                                         c_fmu):
    # u = b = 1.5 is above u_max = 1 already at initialization: no row is computed, so
    # the results of the run before stay as they were.
    ssp = package(tmp_path, test_fmus, c_fmu, c_params=(w.parameter("u_max", "Real", 1.0),))
    out = tmp_path / "out.csv"
    out.write_text("time,c.y\n0.0,1.0\n")
    with pytest.raises(SimulationError, match="component 'c': fmi2SetReal"):
        run(ssp, step_size=0.1, output=out, in_memory=False)
    assert out.read_text() == "time,c.y\n0.0,1.0\n"
    assert build.live_instance_count() == 0


@pytest.mark.parametrize("jobs", [1, 2])
def test_an_fmu_logging_from_its_own_thread_runs(tmp_path, test_fmus, c_fmu, jobs):
    """A C FMU whose step waits for a thread that calls the logger: with the GIL kept
    around its fmi2DoStep the thread could never take it and the run hung. The hot
    calls of an FMU that is not a pythonfmu FMU release the GIL. In a child process,
    with a timeout, so that a hang fails the test instead of stopping the suite."""
    import subprocess
    import sys

    ssp = package(tmp_path, test_fmus, c_fmu,
                  c_params=(w.parameter("log_thread", "Boolean", True),))
    out = tmp_path / "threads.csv"
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ssp),
                           "--step-size", "0.1", "-o", str(out), "--jobs", str(jobs),
                           "--no-progress"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert read_csv(out)["time"][-1] == pytest.approx(1.0)
    record = calls(tmp_path)
    assert sum(line.startswith("step ") for line in record) == 10
    assert not [line for line in record if "ILLEGAL" in line]
    assert record[-1] == "fmi2FreeInstance"


def test_a_worker_fmu_whose_terminate_never_returns_is_cut_off_and_named(
        tmp_path, test_fmus, c_fmu, monkeypatch):
    """fmi2Terminate that never returns, in a worker: after TEARDOWN_CALL_TIMEOUT the
    worker is killed, the run's rows are kept, the problem names the component and the
    call, and the components of the other process are freed (the run waited forever)."""
    monkeypatch.setattr(parallel, "TEARDOWN_CALL_TIMEOUT", 1.5)
    parallel.close_idle_pools()
    try:
        ssp = package(tmp_path, test_fmus, c_fmu,
                      c_params=(w.parameter("hang_terminate", "Boolean", True),))
        log: list[str] = []
        result = run(ssp, step_size=0.1, jobs=2, placement={"src": 0, "c": 1}, log=log)
        assert result["time"][-1] == pytest.approx(1.0)
        said = [line for line in log if line.startswith("[teardown]")]
        assert said == ["[teardown] component 'c': fmi2Terminate raised SimulationError(\"worker "
                        "process 1 (components 'c') was killed after no answer within 1.5 s "
                        "during fmi2Terminate of 'c'\")"], log
    finally:
        parallel.close_idle_pools()
    assert build.live_instance_count() == 0
