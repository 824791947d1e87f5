"""Every FMU of this folder, built: validation, simulation, state, instances, libcosimpy."""

import importlib.util
import math
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_testing import OWN_MODELS, SCRIPTS, FmuRunner

from fmus.build import build_one

HAVE_TRAJECTORY = importlib.util.find_spec("robotics.trajectory") is not None
H = 0.01


@pytest.fixture(scope="session")
def traj_table(tmp_path_factory):
    """A small trajectory table, written by hand: ramps in every column."""
    path = tmp_path_factory.mktemp("traj") / "small.csv"
    header = (["time"] + [f"q6_ref[{i}]" for i in range(1, 6)]
              + [f"q_nom[{i}]" for i in range(1, 7)] + [f"qd_nom[{i}]" for i in range(1, 7)])
    rows = [",".join(header)]
    for k in range(6):
        t = 0.1 * k
        q6 = [0.01 * k * (i + 1) for i in range(5)]
        qn = [0.02 * k * (i + 1) for i in range(6)]
        qd = [0.2 * (i + 1) for i in range(6)]
        rows.append(",".join(f"{v:.17g}" for v in [t, *q6, *qn, *qd]))
    path.write_text("\n".join(rows) + "\n")
    return path


def _start(model, traj_table):
    if model == "Trajectory":
        if not HAVE_TRAJECTORY:
            pytest.skip("robotics.trajectory (load_table) is not available yet")
        return {"table_file": str(traj_table)}
    if model == "Signals":
        return {"kind[1]": "sine", "amplitude[1]": 1.0, "freq[1]": 2.0,
                "kind[2]": "ramp", "slope[2]": 0.5}
    return {}


def _input_values(runner, k):
    """Deterministic input values for step k: each input's start plus a small wiggle."""
    values = {}
    for j, name in enumerate(runner.inputs()):
        start = runner.vars[name].start
        values[name] = float(start) + 1e-3 * math.sin(0.7 * k + j)
    return values


def _run(runner, k0, n):
    rows = []
    outs = runner.outputs()
    for k in range(k0, k0 + n):
        runner.set(_input_values(runner, k))
        rows.append(runner.get(*outs))
        runner.fmu.doStep(k * H, H)
    rows.append(runner.get(*outs))
    return np.array(rows)


@pytest.mark.parametrize("model", OWN_MODELS)
def test_validate_fmu_finds_no_problem(fmu_path, model):
    assert validate_fmu(str(fmu_path(model))) == []


@pytest.mark.parametrize("model", OWN_MODELS)
def test_model_description_units_descriptions_dependencies(fmu_path, model):
    md = read_model_description(str(fmu_path(model)))
    assert all(v.description for v in md.modelVariables)
    index = {v: i + 1 for i, v in enumerate(md.modelVariables)}
    inputs = {index[v] for v in md.modelVariables if v.causality == "input"}
    for out in md.outputs:
        deps = {index[d] for d in out.dependencies}
        if model in ("IRB6", "IRB2000", "Signals", "Trajectory"):
            assert deps == set(), out.variable.name  # outputs are states: no feedthrough
        elif out.variable.name.startswith("F_"):
            assert deps == inputs
    assert {u.variable.name for u in md.initialUnknowns} == {
        v.name for v in md.modelVariables if v.causality == "output"}
    if model in ("IRB6", "IRB2000"):
        units = {v.name: v.unit for v in md.modelVariables}
        assert units["T[1]"] == "s" and units["q[1]"] == "rad" and units["qd[1]"] == "rad/s"
        assert units["p[1]"] == "m"


#: Real variables that are unit-less on purpose: unit quaternions, and the generic
#: channels of Signals (whatever quantity the SSD connects them to).
UNITLESS = {"quat", "quat6", "quat2000", "Signals.y", "Signals.offset", "Signals.amplitude"}


@pytest.mark.parametrize("model", OWN_MODELS)
def test_every_real_has_a_unit_and_mixed_vectors_one_per_element(fmu_path, model):
    md = read_model_description(str(fmu_path(model)))
    for v in md.modelVariables:
        if v.type != "Real":
            continue
        base = v.name.split("[")[0]
        if base in UNITLESS or f"{model}.{base}" in UNITLESS:
            assert v.unit is None, v.name
            continue
        assert v.unit, f"{model}.{v.name} has no unit"
        # A 6-vector described as "N and N.m" or "m and rad" is a wrench or a pose change:
        # elements 1-3 are forces/translations, 4-6 torques/rotations.
        k = int(v.name[len(base) + 1:-1]) if "[" in v.name else None
        for pair in (("N", "N.m"), ("m", "rad")):
            if f"{pair[0]} and {pair[1]}" in v.description and k is not None:
                assert v.unit == pair[0 if k <= 3 else 1], (v.name, v.unit, v.description)


@pytest.mark.parametrize("model", OWN_MODELS)
def test_simulate_fmu_runs(fmu_path, model, traj_table):
    start = _start(model, traj_table)
    result = simulate_fmu(str(fmu_path(model)), stop_time=0.2, output_interval=H,
                          start_values=start)
    assert len(result) == 21
    for name in result.dtype.names:
        assert np.all(np.isfinite(result[name])), name


@pytest.mark.parametrize("model", OWN_MODELS)
def test_state_restore_repeats_the_steps_exactly(open_fmu, model, traj_table):
    fmu = open_fmu(model).init(_start(model, traj_table))
    _run(fmu, 0, 5)
    state = fmu.fmu.getFMUstate()
    first = _run(fmu, 5, 7)
    fmu.fmu.setFMUstate(state)
    second = _run(fmu, 5, 7)
    fmu.fmu.freeFMUstate(state)
    assert np.array_equal(first, second)


@pytest.mark.parametrize("model", OWN_MODELS)
def test_two_instances_are_independent(open_fmu, model, traj_table):
    start = _start(model, traj_table)
    solo = _run(open_fmu(model, "solo").init(start), 0, 8)
    a = open_fmu(model, "a").init(start)
    b = open_fmu(model, "b").init(start)
    rows_a = []
    outs = a.outputs()
    for k in range(8):
        a.set(_input_values(a, k))
        b.set({n: 2.0 * v for n, v in _input_values(b, k).items()})  # different inputs
        rows_a.append(a.get(*outs))
        b.fmu.doStep(k * H, H)
        a.fmu.doStep(k * H, H)
    rows_a.append(a.get(*outs))
    assert np.array_equal(np.array(rows_a), solo)


def test_all_fmus_together_in_one_process(open_fmu, traj_table):
    models = [m for m in OWN_MODELS if m != "Trajectory" or HAVE_TRAJECTORY]
    solo = {m: _run(open_fmu(m, f"solo_{m}").init(_start(m, traj_table)), 0, 6)
            for m in models}
    runners = {m: open_fmu(m, f"together_{m}").init(_start(m, traj_table)) for m in models}
    rows = {m: [] for m in models}
    for k in range(6):
        for m, r in runners.items():
            r.set(_input_values(r, k))
            rows[m].append(r.get(*r.outputs()))
        for r in runners.values():
            r.fmu.doStep(k * H, H)
    for m, r in runners.items():
        rows[m].append(r.get(*r.outputs()))
        assert np.array_equal(np.array(rows[m]), solo[m]), m


def test_direct_feedthrough_through_fmpy(open_fmu):
    fmu = open_fmu("BeamContact").init({f"noise_std[{i}]": 0.0 for i in range(1, 7)})
    before = fmu.get("F_sensor[3]", "F_contact[3]")
    fmu.set({"F_dist[3]": 10.0})
    after = fmu.get("F_sensor[3]", "F_contact[3]")
    assert after[0] == pytest.approx(before[0] + 10.0, abs=1e-9)
    assert after[1] == pytest.approx(before[1] + 10.0, abs=1e-9)


def test_plant_output_does_not_feed_through(open_fmu):
    fmu = open_fmu("IRB2000").init({"q0[1]": 0.0})
    fmu.set({"q_ref[1]": 1.0})
    assert fmu.get("q[1]") == [0.0]
    fmu.step(H)
    assert fmu.get("q[1]")[0] == pytest.approx(1.0 - math.exp(-H / 0.03), abs=1e-14)


def test_build_is_byte_identical(fmu_path, tmp_path):
    first = fmu_path("BeamContact")
    again = build_one(SCRIPTS["BeamContact"], tmp_path)
    assert first.read_bytes() == again.read_bytes()
    with zipfile.ZipFile(again) as zf:
        names = zf.namelist()
        assert names == sorted(names)
        # Bytecode: exactly one hash-checked .pyc (PEP 552) per .py of resources/, of this
        # interpreter, matching its source (pythonfmu's own .pyc files are dropped).
        sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")]
        tag = sys.implementation.cache_tag
        expected = {n.rpartition("/")[0] + "/__pycache__/" + n.rpartition("/")[2][:-3]
                    + f".{tag}.pyc": n for n in sources}
        assert sorted(n for n in names if n.endswith(".pyc")) == sorted(expected)
        for pyc, source in expected.items():
            data = zf.read(pyc)
            assert data[:4] == importlib.util.MAGIC_NUMBER
            assert int.from_bytes(data[4:8], "little") == 0b11  # hash-based, checked
            assert data[8:16] == importlib.util.source_hash(zf.read(source))
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert "resources/robotics/wrench.py" in names
        assert "resources/fmus/common.py" in names
        assert "documentation/README.md" in names
        # FMI 2.0, 2.3: documentation/index.html is the entry point; it shows the README.
        from html.parser import HTMLParser

        page = zf.read("documentation/index.html").decode("utf-8")
        readme = zf.read("documentation/README.md").decode("utf-8")
        texts = []
        parser = HTMLParser(convert_charrefs=True)
        parser.handle_data = texts.append
        parser.feed(page)
        assert readme in "".join(texts)
        assert f"<title>{readme.splitlines()[0].lstrip('# ')}</title>" in page


def test_nan_input_is_discard_naming_the_input(open_fmu):
    fmu = open_fmu("IRB6").init()
    fmu.set({"q_ref[4]": math.nan})
    with pytest.raises(FMICallException) as info:
        fmu.fmu.doStep(0.0, H)
    assert info.value.status == 2  # fmi2Discard
    assert any("q_ref[4] = nan is not finite" in m for _, m in fmu.messages)


def test_infinite_input_is_discard_naming_the_input(open_fmu):
    fmu = open_fmu("BeamContact").init()
    fmu.set({"F_dist[2]": math.inf})
    with pytest.raises(FMICallException) as info:
        fmu.fmu.doStep(0.0, H)
    assert info.value.status == 2
    assert any("F_dist[2] = inf is not finite" in m for _, m in fmu.messages)


#: The parameters that declare min = 0 (the FMI range importers check values against).
DECLARED_MIN = {
    "DirectForce": ("mass_est", "T_filter", "dead_zone", "Kc", "Ti", "Tt", "X_limit"),
    "Impedance": ("mass_est", "T_filter", "dead_zone", "K", "D"),
    "Admittance": ("mass_est", "T_filter", "dead_zone", "D"),
    "BeamContact": ("beam_length", "K", "D", "K_rot", "mass", "noise_std", "force_range",
                    "torque_range"),
    "IRB6": ("T",), "IRB2000": ("T",), "Signals": ("duration",), "Trajectory": ()}


@pytest.mark.parametrize("model", list(DECLARED_MIN))
def test_a_declared_min_is_the_fmus_own_bound(open_fmu, model):
    """Each parameter declaring min (and only those of DECLARED_MIN) has its default in
    range, and a value below the min fails fmi2ExitInitializationMode naming it: the
    range importers read is the one the FMU enforces."""
    fmu = open_fmu(model)
    md = fmu.md
    with_min = {v.name: v for v in md.modelVariables if v.min is not None}
    assert sorted({n.split("[")[0] for n in with_min}) == sorted(DECLARED_MIN[model])
    for name, v in with_min.items():
        assert float(v.start) >= float(v.min), name
        fresh = open_fmu(model)
        fresh.fmu.setupExperiment(startTime=0.0)
        fresh.fmu.enterInitializationMode()
        fresh.set({name: float(v.min) - 1.0})
        with pytest.raises(FMICallException):
            fresh.fmu.exitInitializationMode()
        assert any(f"{name} = {float(v.min) - 1.0}" in m for _, m in fresh.messages), \
            (name, fresh.messages)


@pytest.mark.parametrize(("model", "values", "text"),
                         [("IRB2000", {"T[2]": 0.0}, "T[2] = 0.0 s must be positive"),
                          ("IRB6", {"T[5]": -1.0}, "T[5] = -1.0 s must be positive")])
def test_bad_time_constant_fails_initialization_naming_it(open_fmu, model, values, text):
    fmu = open_fmu(model)
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set(values)
    with pytest.raises(FMICallException) as info:
        fmu.fmu.exitInitializationMode()
    assert info.value.status == 4  # pythonfmu: every Python exception is fmi2Fatal
    assert any(text in m for _, m in fmu.messages)


@pytest.mark.parametrize(("model", "values", "text"), [
    ("DirectForce", {"Ti[4]": 0.0}, "DirectForce: parameter Ti[4] = 0.0 must be a positive"),
    ("Admittance", {"D[1]": -5.0}, "Admittance: parameter D[1] = -5.0 must be"),
    ("Signals", {"kind[3]": "pulsee"}, "Signals: parameter kind[3] = 'pulsee' is not one of"),
    ("Trajectory", {"table_file": "no_such_table.csv"},
     "Trajectory: parameter table_file: file 'no_such_table.csv' does not exist (a relative "
     "path is taken from the working directory"),
    ("IRB6", {"T[5]": -1.0}, "T[5] = -1.0 s must be positive"),
])
def test_outputs_read_in_initialization_mode_leave_a_bad_parameter_to_exit(open_fmu, model,
                                                                          values, text):
    # A master reads the outputs in initialization mode (initial values, the
    # feedthrough's propagation): an invalid parameter must not make that read fail,
    # unnamed, but fmi2ExitInitializationMode, naming it (as without the read, above).
    fmu = open_fmu(model)
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set(values)
    fmu.get(*fmu.outputs())
    with pytest.raises(FMICallException) as info:
        fmu.fmu.exitInitializationMode()
    assert info.value.status == 4
    assert any(text in m for _, m in fmu.messages), fmu.messages


def test_unknown_trajectory_file_fails_initialization_naming_it(open_fmu, tmp_path):
    missing = tmp_path / "no_such_table.csv"
    fmu = open_fmu("Trajectory")
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set({"table_file": str(missing)})
    with pytest.raises(FMICallException):
        fmu.fmu.exitInitializationMode()
    assert any("no_such_table.csv" in m and "does not exist" in m for _, m in fmu.messages)


@pytest.mark.interop
@pytest.mark.parametrize("model", OWN_MODELS)
def test_libcosimpy_steps_like_fmpy(fmu_path, unzipped, model, traj_table):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    start = _start(model, traj_table)
    path = fmu_path(model)
    reference = FmuRunner(path, unzipped(model), "fmpy_ref").init(start)
    try:
        inputs = {n: reference.vars[n].start for n in reference.inputs()}
        for k in range(10):
            reference.set(inputs)
            reference.fmu.doStep(k * H, H)
        names = reference.outputs()
        expected = reference.get(*names)
        vrs = [reference.vr(n) for n in names]
        md_vars = reference.vars
    finally:
        reference.free()
    execution = CosimExecution.from_step_size(int(round(H * 1e9)))
    slave = CosimLocalSlave(fmu_path=str(path), instance_name=f"cosim_{model}")
    index = execution.add_local_slave(local_slave=slave)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    for name, value in start.items():
        if md_vars[name].type == "String":
            assert execution.string_initial_value(index, md_vars[name].valueReference, value)
        else:
            assert execution.real_initial_value(index, md_vars[name].valueReference,
                                                float(value))
    assert execution.step(10)
    got = observer.last_real_values(index, vrs)
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", [*OWN_MODELS, "DirectForce", "Impedance", "Admittance"])
def test_default_experiment_runs_on_its_own(unzipped, model):
    """What an FMI tool does first with an FMU: simulate its DefaultExperiment with the
    start values of the modelDescription and nothing connected. Every FMU runs it to the
    end; a controller then sits at the start pose without contact: ``F_est = 0`` and
    ``q_ref = q_nom`` (the starts of its inputs are a consistent pose, not the wrist
    singularity q = 0)."""
    folder = str(unzipped(model))
    md = read_model_description(folder)
    experiment = md.defaultExperiment
    result = simulate_fmu(folder, output_interval=float(experiment.stepSize))
    assert result["time"][-1] == pytest.approx(float(experiment.stopTime))
    for name in result.dtype.names:
        assert np.all(np.isfinite(result[name])), name
    if model in ("DirectForce", "Impedance", "Admittance"):
        start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None
                 and v.type == "Real"}
        for k in range(1, 7):
            assert np.max(np.abs(result[f"F_est[{k}]"])) < 1e-9, k
            assert np.max(np.abs(result[f"q_ref[{k}]"] - start[f"q_nom[{k}]"])) < 1e-12, k
            assert start[f"q[{k}]"] == start[f"q_nom[{k}]"]
        assert abs(start["q[5]"]) > 0.1  # away from the wrist singularity


ALL_MODELS = [*OWN_MODELS, "DirectForce", "Impedance", "Admittance"]


@pytest.mark.parametrize("model", ALL_MODELS)
def test_output_dependencies_are_ordered_and_unique(fmu_path, model):
    # FMI 2.0, 2.2.8: "dependencies" lists indices ordered by magnitude.
    md = read_model_description(str(fmu_path(model)))
    for unknown in md.outputs:
        indices = [md.modelVariables.index(v) + 1 for v in unknown.dependencies or []]
        assert indices == sorted(set(indices)), unknown.variable.name


def test_a_fixed_parameter_keeps_its_value_after_initialization(open_fmu):
    fmu = open_fmu("IRB6").init()
    before = fmu.get("T[1]")[0]
    fmu.set({"T[1]": 0.5 * before})
    assert fmu.get("T[1]")[0] == before
    assert any(status == 1 and "parameter T[1] is fixed: setting it to" in text
               for status, text in fmu.messages)
    fmu.step(0.01)  # and the FMU goes on stepping


def test_a_tunable_parameter_takes_effect_between_steps(open_fmu):
    fmu = open_fmu("Signals").init()
    fmu.step(0.01)
    fmu.set({"offset[1]": 2.5})
    assert fmu.get("y[1]") == [2.5]
    assert fmu.vars["offset[1]"].variability == "tunable"
    fmu.set({"offset[1]": float("nan")})  # refused: it stays finite, as at initialization
    assert fmu.get("y[1]", "offset[1]") == [2.5, 2.5]
    assert any(status == 3 and "parameter offset[1] = nan is not finite" in text
               for status, text in fmu.messages)


@pytest.mark.parametrize("model", ["IRB6", "Signals", "Admittance"])
def test_do_step_outside_step_complete_is_refused(open_fmu, model):
    early = open_fmu(model, "early")
    early.fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException) as err:
        early.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    assert err.value.status == 2  # fmi2Discard: pythonfmu cannot return fmi2Error
    assert any("before fmi2ExitInitializationMode refused" in text
               for _, text in early.messages)
    late = open_fmu(model, "late").init()
    late.fmu.terminate()
    with pytest.raises(FMICallException):
        late.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    assert any("after fmi2Terminate refused" in text for _, text in late.messages)


@pytest.mark.parametrize("model", ["IRB6", "BeamContact", "Signals", "Trajectory", "Admittance"])
@pytest.mark.parametrize("h", [0.0, -0.01, math.inf, math.nan])
def test_a_step_size_that_is_not_positive_and_finite_is_refused(open_fmu, model, h):
    # FMI 2.0, 4.2.2: fmi2DoStep needs communicationStepSize > 0; an infinite one has no
    # end time. Refused like every bad step (fmi2Discard, pythonfmu has no fmi2Error),
    # before the state moves: the next proper step is the one a fresh instance takes.
    fmu = open_fmu(model, "bad")
    reference = open_fmu(model, "reference")
    for runner in (fmu, reference):
        runner.init(_start(model, None) if model != "Trajectory" else {})
    with pytest.raises(FMICallException) as err:
        fmu.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
    assert err.value.status == 2
    assert any(f"by {h} s refused: the step size must be positive" in text
               for _, text in fmu.messages), (fmu.messages, reference.messages)
    fmu.step(0.001)
    reference.step(0.001)
    outputs = fmu.outputs()
    assert fmu.get(*outputs) == reference.get(*outputs)


_SEQUENCE = """
import shutil, sys, tempfile
from fmpy import extract, simulate_fmu
whole = sys.argv[1] == "whole"
for fmu in sys.argv[2:]:
    if whole:  # fmpy extracts into a folder of its own and deletes it after the run
        result = simulate_fmu(fmu, stop_time=0.05)
    else:
        folder = extract(fmu, tempfile.mkdtemp())
        result = simulate_fmu(folder, stop_time=0.05)
        shutil.rmtree(folder)  # as simulate_fmu(fmu) does with its own extraction
    print(fmu, len(result), repr(result[-1].tolist()), flush=True)
from orchestrator.process import exit_process
exit_process(0)
"""


def _run_in_sequence(fmu_path, order, how="extract"):
    """Run the FMUs of ``order`` one after the other in one fresh process, each folder
    deleted after its run; ``{model: [last row of each of its runs]}``."""
    import subprocess

    paths = [str(fmu_path(model)) for model in order]
    done = subprocess.run([sys.executable, "-c", _SEQUENCE, how, *paths],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr[-3000:]
    lines = [line.split(" ", 2) for line in done.stdout.splitlines()]
    assert [line[0] for line in lines] == paths, done.stdout
    rows: dict[str, list[str]] = {}
    for model, (_, _, last) in zip(order, lines, strict=True):
        rows.setdefault(model, []).append(last)
    return rows


ALL_MODELS = ["Signals", "IRB6", "IRB2000", "BeamContact", "DirectForce", "Impedance",
              "Admittance", "Trajectory"]


@pytest.mark.parametrize("order", [
    ["Signals", "IRB6", "IRB2000", "BeamContact", "DirectForce", "Admittance", "Trajectory"],
    ["Trajectory", "IRB2000", "Impedance", "IRB6", "BeamContact"],
    # The same FMU again: pythonfmu runs its slave file again, in the module of the first
    # instantiation, which names the deleted folder; what it reads at module level comes
    # from the first run (fmus.once), the rest from the new folder.
    ["Trajectory", "Signals", "Trajectory"],
    ALL_MODELS + ALL_MODELS[::-1],
])
def test_each_fmu_reads_its_own_bundle_when_an_earlier_ones_folder_is_gone(fmu_path, order):
    # Every FMU bundles robotics/ and fmus/, shared in the host through sys.modules by
    # the first FMU that imports them; an FMU instantiated after that FMU's folder was
    # deleted still finds the modules it imports first and its default trajectory table.
    for model, rows in _run_in_sequence(fmu_path, order).items():
        assert len(set(rows)) == 1, f"{model}: its runs differ: {rows}"


def test_fmpys_simulate_fmu_runs_every_fmu_twice_in_one_process(fmu_path):
    # fmpy's plain idiom, simulate_fmu("X.fmu") again and again: each call extracts the
    # FMU into a new folder and deletes it after the run. The second run of IRB6,
    # IRB2000 and BeamContact used to crash the process in fmi2Instantiate (their slave
    # files read the trajectory table at module level, from the deleted first folder).
    for model, rows in _run_in_sequence(fmu_path, ALL_MODELS * 2, "whole").items():
        assert len(rows) == 2 and rows[0] == rows[1], f"{model}: {rows}"


@pytest.mark.parametrize("t", [math.inf, -math.inf, math.nan])
def test_a_step_from_a_time_that_is_not_finite_is_refused(open_fmu, t):
    fmu = open_fmu("IRB6").init()
    with pytest.raises(FMICallException) as err:
        fmu.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=0.001)
    assert err.value.status == 2
    assert any(f"step from t = {t} s by 0.001 s refused" in text for _, text in fmu.messages)


@pytest.mark.parametrize("model", ["Signals", "IRB6"])
def test_calls_out_of_their_fmi_state_are_ignored_and_logged(open_fmu, model, traj_table):
    # FMI 2.0, 4.2.4: an exit without an enter, a setup or a second exit after
    # initialization (which used to start the run over: Signals' outputs jumped to the
    # new start time), a terminate before initialization (which used to refuse every
    # later step) are errors; pythonfmu cannot return fmi2Error, so each is logged and
    # ignored, and the run goes on as if it had not been made.
    start = _start(model, traj_table)
    reference = open_fmu(model, "reference").init(start)
    reference.step(H, 5)
    fmu = open_fmu(model)
    fmu.fmu.terminate()
    fmu.fmu.exitInitializationMode()
    fmu.init(start)
    fmu.step(H, 2)
    fmu.fmu.setupExperiment(startTime=100.0)
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    fmu.step(H, 3)
    outputs = fmu.outputs()
    assert fmu.get(*outputs) == reference.get(*outputs)
    fmu.fmu.terminate()
    fmu.fmu.terminate()
    errors = [text for status, text in fmu.messages if status == 3]
    assert errors == [
        f"{model}: fmi2Terminate in state instantiated ignored (FMI 2.0, 4.2.4: only in "
        "stepComplete)",
        f"{model}: fmi2ExitInitializationMode in state instantiated ignored (FMI 2.0, "
        "4.2.4: only in initializationMode)",
        f"{model}: fmi2SetupExperiment in state stepComplete ignored (FMI 2.0, 4.2.4: only "
        "in instantiated)",
        f"{model}: fmi2EnterInitializationMode in state stepComplete ignored (FMI 2.0, "
        "4.2.4: only in instantiated)",
        f"{model}: fmi2ExitInitializationMode in state stepComplete ignored (FMI 2.0, "
        "4.2.4: only in initializationMode)",
        f"{model}: fmi2Terminate in state terminated ignored (FMI 2.0, 4.2.4: only in "
        "stepComplete)"], fmu.messages


def test_own_bundle_of_a_deleted_folder_climbs_no_higher(tmp_path):
    # pythonfmu runs a slave file again with the __file__ of a deleted extraction: its
    # bundle is that folder, and nothing above it joins the packages' search paths (a
    # robotics/ beside the deleted folder's parent is someone else's).
    import fmus
    import robotics

    (tmp_path / "robotics").mkdir()
    gone = tmp_path / "extraction" / "resources"
    assert fmus.own_bundle(str(gone / "coop_x.py")) == gone
    assert str(tmp_path / "robotics") not in robotics.__path__
