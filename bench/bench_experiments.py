"""Speed of the experiments of 5.6: orchestrator, monolithic loop, libcosim, fmpy.ssp; a profile.

Usage::

    .venv/bin/python bench/bench_experiments.py [--ssp build/ssp/cooperative.ssp] [--repeats N]
        [--schemes position,direct_force,impedance,admittance] [--stop-time T]
        [--no-profile | --profile-only | --whole-run-only]

Without ``--ssp`` (and without ``build/ssp/cooperative.ssp``) the FMUs are built and the
package packed into a temporary folder first. For each scheme, the run
``<scheme>_fref0_pulse`` (every scheme has it; ``admittance_fref0_pulse`` is the default
experiment) at the default step (:data:`scenarios.experiments.STEP_SIZE`) over the whole
experiment (:data:`scenarios.experiments.STOP_TIME`):

* orchestrator (Jacobi): wall time of ``orchestrator.run.run`` (load, validate,
  instantiate, initialize, step, free) and its real-time factor (simulated / wall); the
  setup time (the same call with stop time 0) and the stepping-only real-time factor;
* the monolithic loop (:func:`scenarios.monolithic.simulate`), libcosim
  (:func:`scenarios.cosim_libcosim.run`, its own load included) and
  ``fmpy.ssp.simulation.simulate_ssp`` on the same file, each as wall time and as the
  ratio to the orchestrator's; where fmpy.ssp cannot run the file the reason is printed;
* a cProfile of one orchestrator run of ``admittance_fref0_pulse``, split into the FMUs'
  Python code (every call the FMUs' pythonfmu entry points make: ``fmus/``, ``robotics/``,
  numpy, pythonfmu), the FMI transport plus the master loop (ctypes calls into the FMU
  binaries are C code without a profiler event: their cost lands in the master's own
  time), the rest of the orchestrator (load, validation, recording) and other code.

* the whole default run (``admittance_fref0_pulse``, what ``orchestrator run
  build/ssp/cooperative.ssp --output x.csv`` does): wall time, real-time factor and
  microseconds per step, in memory (also with the Python stepping loop in place of the
  C step of :mod:`orchestrator.native`), with the CSV by the writer process (the
  default) and with the CSV formatted in-process, best of ``--repeats``; and the command line
  itself (interpreter start and imports included). In memory, with the CSV and on the
  command line also in two processes (``jobs=2``, the placement
  :data:`scenarios.experiments.PLACEMENT_TWO_PROCESSES`, which the SSDs carry; in memory
  also the placement the orchestrator deals out in SSD order for an SSD without one). A
  run in two processes takes the worker process
  the run before left idle (:meth:`orchestrator.parallel.WorkerPool.take`), as a
  second run of a session does; "worker started by the run" closes it first. The first
  run() of a fresh interpreter (imports done before the clock starts, nothing extracted
  or imported for the FMUs yet) is timed in a child process. The repeats are the outer
  loop, so that every mode meets the same machine load. ``--whole-run-only`` prints
  just that.

* where a step goes (``--floor-only`` prints just that): the default run with the real
  FMUs and with their no-op twins (:func:`noop_twin`: the same FMUs, modelDescriptions
  and SSD, but slaves whose FMI calls return at once), each in a fresh process. The
  twins' time inside their FMI calls is the cost of the calls themselves (ctypes,
  pythonfmu's C wrapper, its Python entry); the real FMUs' time inside the calls minus
  that is the FMUs' computation; the rest of the run is the orchestrator's own work.
  The timers around every call make these runs step with the Python loop (the C step of
  :mod:`orchestrator.native` has no timers): the orchestrator's share is the Python
  loop's, which the C step cuts (``bench/bench_instructions.py`` counts both).
  Then the plain-float ``robotics`` kernels one step needs (:func:`kernel_floor`; compiled
  unless ``ROBOTICS_PURE_PYTHON=1``, :mod:`robotics.compiled`, and the FMUs' the same), and
  the best real-time factor that FMI calls + orchestrator + kernels leave, against the
  10x target.

It prints figures; it does not pass or fail.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import textwrap
import time
import warnings
from pathlib import Path
from xml.etree import ElementTree

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from scenarios import cosim_libcosim, monolithic  # noqa: E402
from scenarios.experiments import (  # noqa: E402
    PLACEMENT_TWO_PROCESSES as PLACEMENT,
)
from scenarios.experiments import STEP_SIZE, STOP_TIME, experiment  # noqa: E402

SCHEMES = ("position", "direct_force", "impedance", "admittance")
PROFILED = "admittance_fref0_pulse"
#: pythonfmu's Python entry points, called from its C wrapper on every FMI call.
_ENTRY_POINTS = {"do_step", "get_real", "set_real", "get_integer", "set_integer",
                 "get_boolean", "set_boolean", "get_string", "set_string",
                 "setup_experiment", "enter_initialization_mode",
                 "exit_initialization_mode", "terminate", "__init__"}


def build_package(out: Path) -> Path:
    """Build the FMUs and pack ``cooperative.ssp`` into ``out``; return the package path."""
    fmus = out / "fmus"
    subprocess.run([sys.executable, "-m", "fmus.build", "--out", str(fmus)], cwd=REPO,
                   check=True, capture_output=True)
    from scenarios import sspfiles

    return sspfiles.pack(fmus, out / "ssp")


def timed(function, *args, **kwargs):
    """``(seconds, result or exception)`` of one call."""
    t0 = time.perf_counter()
    try:
        result = function(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - a benchmark reports why a tool failed
        result = exc
    return time.perf_counter() - t0, result


def run_orchestrator(ssp: Path, name: str, stop: float):
    from orchestrator.errors import SspWarning
    from orchestrator.run import run

    with warnings.catch_warnings():  # stop 0, the set-up alone, is no mistake here
        warnings.simplefilter("ignore", SspWarning)
        return run(ssp, ssd=experiment(name).ssd, stop_time=stop, step_size=STEP_SIZE,
                   algorithm="jacobi")


class FmpySspError(RuntimeError):
    """fmpy.ssp failed; the message carries the FMU's own error messages."""


def run_fmpy_ssp(ssp: Path, name: str, stop: float):
    """fmpy's SSP simulator on the same package (it reads ``SystemStructure.ssd`` only).

    The FMUs are instantiated with logging on (fmpy's default is off) so that a refused
    step says why; the FMUs' error lines go into the raised :class:`FmpySspError`.
    """
    import contextlib

    import fmpy.fmi2 as fmi2
    from fmpy.ssp.simulation import simulate_ssp

    if name != PROFILED:
        raise FmpySspError("fmpy.ssp.simulate_ssp has no SSD argument and reads only "
                           f"SystemStructure.ssd (the default experiment, {PROFILED})")
    original = fmi2.FMU2Slave.instantiate

    def instantiate(self, visible=False, callbacks=None, loggingOn=False):
        return original(self, visible=visible, callbacks=callbacks, loggingOn=True)

    log = io.StringIO()
    fmi2.FMU2Slave.instantiate = instantiate
    try:
        with contextlib.redirect_stdout(log):
            return simulate_ssp(str(ssp), stop_time=stop, step_size=STEP_SIZE)
    except Exception as exc:  # noqa: BLE001 - fmpy raises its own exception types
        errors = [line.strip() for line in log.getvalue().splitlines() if "ERROR" in line]
        raise FmpySspError(f"{type(exc).__name__}: {exc} FMU log: "
                           f"{' | '.join(errors[:2]) or '(none)'}") from exc
    finally:
        fmi2.FMU2Slave.instantiate = original


def _category(filename: str, function: str) -> str:
    path = filename.replace("\\", "/")
    if "/orchestrator/" in path:
        return "orchestrator"
    if "/pythonfmu/" in path:
        return "pythonfmu"
    if "/robotics/" in path or "/fmus/" in path or Path(path).name.startswith("coop_"):
        return "fmus+robotics"
    if "/numpy/" in path or filename == "~":
        return "numpy/builtins"
    if "/fmpy/" in path or "/ctypes/" in path:
        return "fmpy/ctypes"
    return "other"


def per_fmu_data(ssp: Path, name: str, stop: float) -> dict:
    """Wall time inside each component's FMI calls (set, step, get) and their number,
    without a profiler; also the set-up time (load, validate, instantiate) and the run's.

    The FMUs share their Python modules through ``sys.modules`` (DESIGN.md, traps), so a
    profile cannot tell which FMU ran a function; timing each component's calls can.
    Each figure includes the ctypes transport of that component's calls.
    """

    from orchestrator.build import instantiate, read_model_info
    from orchestrator.loader import load
    from orchestrator.run import simulate_system

    t_setup = time.perf_counter()
    config = load(ssp, experiment(name).ssd)
    spent: dict[str, list] = {}
    try:
        models = {n: read_model_info(c.fmu) for n, c in config.components.items()}
        slaves = instantiate(config, models)
        t_setup = time.perf_counter() - t_setup
        for comp, slave in slaves.items():
            spent[comp] = [0.0, {}]
            for method in ("setter", "getter", "stepper"):
                setattr(slave, method, _timing(getattr(slave, method), comp, spent))
        t0 = time.perf_counter()
        simulate_system(config, slaves, stop_time=stop, step_size=STEP_SIZE,
                        algorithm="jacobi")
        wall = time.perf_counter() - t0
    finally:
        config.close()
    return {"name": name, "stop": stop, "steps": round(stop / STEP_SIZE), "wall": wall,
            "setup": t_setup, "inside": {c: v[0] for c, v in spent.items()},
            "calls": {c: v[1] for c, v in spent.items()},
            "models": {c: m.model_name for c, m in models.items()}}


def per_fmu_times(ssp: Path, name: str, stop: float) -> str:
    """:func:`per_fmu_data` as text."""
    data = per_fmu_data(ssp, name, stop)
    n, wall = data["steps"], data["wall"]
    inside = sum(data["inside"].values())
    lines = [f"time inside each component's FMI calls, {name}, {stop:g} s at "
             f"{STEP_SIZE * 1e3:g} ms (no profiler): {wall:.2f} s wall of initialize+step, "
             f"{inside:.2f} s inside FMI calls, {wall - inside:.2f} s in the master and "
             "recording"]
    for comp, t in sorted(data["inside"].items(), key=lambda kv: -kv[1]):
        lines.append(f"    {comp:12s} {data['models'][comp]:12s} {t:7.2f} s "
                     f"{1e3 * t / max(n, 1):7.3f} ms/step")
    return "\n".join(lines)


def _timing(factory, comp: str, spent: dict[str, list]):
    """Wrap a slave's call factory so that every call it returns adds its time to
    ``spent[comp][0]`` and counts itself in ``spent[comp][1]`` (by the call's name)."""
    clock = time.perf_counter

    def make(*args):
        call = factory(*args)

        counts = spent[comp][1]
        kind = {"setter": f"fmi2Set{args[0] if args else ''}",
                "getter": f"fmi2Get{args[0] if args else ''}"}.get(factory.__name__,
                                                                    "fmi2DoStep")
        counts.setdefault(kind, 0)

        def timed_call(*call_args):
            t0 = clock()
            status = call(*call_args)
            spent[comp][0] += clock() - t0
            counts[kind] += 1
            return status

        return timed_call

    return make


def profile_split(ssp: Path, stop: float) -> str:
    """cProfile one orchestrator run; the time split described in the module docstring."""
    profiler = cProfile.Profile()
    t0 = time.perf_counter()
    profiler.runcall(run_orchestrator, ssp, PROFILED, stop)
    wall = time.perf_counter() - t0
    stats = pstats.Stats(profiler, stream=io.StringIO())
    raw = stats.stats  # (file, line, function) -> (cc, nc, tottime, cumtime, callers)
    total = stats.total_tt
    # Time inside the FMUs' Python code: cumulative time of pythonfmu's entry points when
    # called from outside pythonfmu (from the master through ctypes).
    fmu_cum = 0.0
    fmu_side = ("pythonfmu", "fmus+robotics")
    for (file, _, func), (_, _, _, _, callers) in raw.items():
        if func in _ENTRY_POINTS and _category(file, func) in fmu_side:
            cum = sum(c[3] for caller, c in callers.items()
                      if _category(caller[0], caller[2]) not in fmu_side)
            fmu_cum += cum
    by_category: dict[str, float] = {}
    for (file, _, func), (_, _, tot, _, _) in raw.items():
        cat = _category(file, func)
        by_category[cat] = by_category.get(cat, 0.0) + tot
    master = sum(tot for (file, _, func), (_, _, tot, _, _) in raw.items()
                 if file.endswith("orchestrator/master.py"))
    lines = [f"profile of one orchestrator run of {PROFILED} ({stop:g} s at {STEP_SIZE * 1e3:g} "
             f"ms): {wall:.2f} s wall under cProfile, {total:.2f} s profiled",
             f"  FMUs' Python code (pythonfmu entry points and below) {fmu_cum:7.2f} s "
             f"{100 * fmu_cum / total:5.1f} %",
             f"  master loop + FMI transport (ctypes, pythonfmu C)  {master:7.2f} s "
             f"{100 * master / total:5.1f} %",
             f"  rest (load, validation, recording, other)          "
             f"{total - fmu_cum - master:7.2f} s {100 * (total - fmu_cum - master) / total:5.1f} %",
             "  own time by module (tottime):"]
    for cat, tot in sorted(by_category.items(), key=lambda kv: -kv[1]):
        lines.append(f"    {cat:16s} {tot:7.2f} s {100 * tot / total:5.1f} %")
    top = sorted(raw.items(), key=lambda kv: -kv[1][2])[:12]
    lines.append("  top functions by own time:")
    for (file, line, func), (_, calls, tot, _, _) in top:
        short = "/".join(Path(file).parts[-2:]) if file != "~" else "~"
        lines.append(f"    {tot:6.2f} s {calls:9d} calls  {short}:{line} {func}")
    return "\n".join(lines)


def whole_run(ssp: Path, stop: float, repeats: int) -> str:
    """Wall time of the whole default run with and without the CSV (see the docstring)."""
    import contextlib
    import os

    import orchestrator.record as record
    from orchestrator.run import run

    @contextlib.contextmanager
    def fresh_workers():
        from orchestrator.parallel import close_idle_pools

        close_idle_pools()  # the run starts its worker processes itself
        yield

    @contextlib.contextmanager
    def python_loop():
        from orchestrator.master import Master

        saved = Master._native_step
        Master._native_step = lambda self, ports, **options: None  # no C step (orchestrator.native)
        try:
            yield
        finally:
            Master._native_step = saved

    @contextlib.contextmanager
    def inline_csv():
        saved = record.PROCESS_MIN_VALUES
        record.PROCESS_MIN_VALUES = 1 << 62  # never reached: the in-process writer
        try:
            yield
        finally:
            record.PROCESS_MIN_VALUES = saved

    n = round(stop / STEP_SIZE)
    lines = [f"whole run of {PROFILED} ({stop:g} s at {STEP_SIZE * 1e3:g} ms, {n} steps, "
             f"Jacobi), best of {repeats}:",
             f"  {'mode':50s} {'wall s':>7s} {'cpu s':>7s} {'RTF':>6s} {'us/step':>8s}"]
    with tempfile.TemporaryDirectory(prefix="bench_whole_run_") as tmp:
        csv = Path(tmp) / "results.csv"
        from orchestrator.parallel import place

        # The SSD's own placement is PLACEMENT: "dealt" passes the SSD-order deal (what a
        # package without a placement annotation gets) explicitly.
        two = dict(jobs=2, placement=PLACEMENT)
        modes = (("in memory (no CSV)", contextlib.nullcontext, dict(in_memory=True)),
                 ("in memory, the Python loop (no C step)", python_loop,
                  dict(in_memory=True)),
                 ("in memory, 2 processes", contextlib.nullcontext,
                  dict(in_memory=True, **two)),
                 ("in memory, 2 processes, worker started by the run", fresh_workers,
                  dict(in_memory=True, **two)),
                 ("in memory, 2 processes, placement dealt", contextlib.nullcontext,
                  dict(in_memory=True, jobs=2, placement=place(list(PLACEMENT), 2))),
                 ("CSV, writer process (default)", contextlib.nullcontext,
                  dict(output=csv, in_memory=False)),
                 ("CSV, writer process, 2 processes", contextlib.nullcontext,
                  dict(output=csv, in_memory=False, **two)),
                 ("CSV, formatted in-process", inline_csv, dict(output=csv, in_memory=False)))
        command = [sys.executable, "-m", "orchestrator", "run", str(ssp), "--ssd",
                   experiment(PROFILED).ssd, "--stop-time", repr(stop), "--output", str(csv),
                   "--no-progress", "--quiet"]
        places = [a for name, k in PLACEMENT.items() for a in ("--place", f"{name}={k}")]
        commands = (("command line (python -m orchestrator)", command),
                    ("command line, --jobs 2", command + ["--jobs", "2", *places]))
        # The first run() of a fresh interpreter (imports done before the clock starts):
        # nothing extracted, no FMU module imported, no worker started yet.
        first_run = [sys.executable, "-c", (
            "import sys, time; from orchestrator.run import run; "
            "from orchestrator.process import exit_process; "
            "t = time.perf_counter(); "
            f"run({str(ssp)!r}, ssd={experiment(PROFILED).ssd!r}, stop_time={stop!r}, "
            f"step_size={STEP_SIZE!r}, jobs=int(sys.argv[1]), placement={PLACEMENT!r} "
            "if sys.argv[1] == '2' else None); "
            "print(time.perf_counter() - t); exit_process(0)")]
        firsts = (("first run() of a fresh interpreter, in memory", first_run + ["1"]),
                  ("first run() of a fresh interpreter, 2 processes", first_run + ["2"]))
        best = {label: (float("inf"), float("inf"))
                for label, *_ in modes + commands + firsts}
        # Repeats outermost: every mode sees the same machine load, in turn.
        for _ in range(repeats):
            for label, context, options in modes:
                with context():
                    w0, c0 = time.perf_counter(), time.process_time()
                    run(ssp, ssd=experiment(PROFILED).ssd, stop_time=stop,
                        step_size=STEP_SIZE, algorithm="jacobi", **options)
                    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
                best[label] = (min(best[label][0], wall), min(best[label][1], cpu))
            for label, argv in commands:
                w0 = time.perf_counter()
                subprocess.run(argv, cwd=REPO, check=True, capture_output=True,
                               env={**os.environ, "PYTHONPATH": str(REPO)})
                best[label] = (min(best[label][0], time.perf_counter() - w0), float("nan"))
            for label, argv in firsts:
                out = subprocess.run(argv, cwd=REPO, check=True, capture_output=True,
                                     text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
                wall = float(out.stdout.split()[-1])
                best[label] = (min(best[label][0], wall), float("nan"))
        for label, (wall, cpu) in best.items():
            cpu_text = f"{cpu:7.2f}" if cpu == cpu else f"{'-':>7s}"
            lines.append(f"  {label:50s} {wall:7.2f} {cpu_text} {stop / wall:6.2f} "
                         f"{1e6 * wall / n:8.0f}")
        lines.append(f"  (2 processes: --place {' '.join(f'{k}={v}' for k, v in PLACEMENT.items())}"
                     "; cpu s is this process's only; a run with 2 processes takes the worker "
                     "the last one left idle, unless 'started by the run')")
    return "\n".join(lines)


#: The slave of a no-op twin: every FMI call returns at once (outputs 0, inputs dropped).
NOOP_SLAVE = textwrap.dedent('''
    """No-op twin of {model} (bench/bench_experiments.py): the FMI calls do nothing."""
    from pythonfmu import Fmi2Slave


    class {model}(Fmi2Slave):
        def do_step(self, current_time, step_size):
            return True

        def get_real(self, vrs):
            return [0.0] * len(vrs)

        def set_real(self, vrs, values):
            pass

        def get_integer(self, vrs):
            return [0] * len(vrs)

        def set_integer(self, vrs, values):
            pass

        def get_boolean(self, vrs):
            return [False] * len(vrs)

        def set_boolean(self, vrs, values):
            pass

        def get_string(self, vrs):
            return [""] * len(vrs)

        def set_string(self, vrs, values):
            pass
''')


def noop_twin(ssp: Path, out: Path) -> Path:
    """A copy of the package ``ssp`` in which every FMU's slave does nothing.

    Each FMU keeps its modelDescription.xml, its binaries and its resources; only the
    slave module named by ``resources/slavemodule.txt`` is replaced by
    :data:`NOOP_SLAVE` with the same class name. The master therefore loads, validates,
    initializes and calls the twins exactly as the real FMUs, and a run of the twins
    costs the master's work plus the FMI transport (ctypes, pythonfmu's C wrapper and
    its Python entry) of every call, without any FMU computation.
    """
    import zipfile

    def twin(fmu: bytes) -> bytes:
        src, dst = io.BytesIO(fmu), io.BytesIO()
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
            module = zin.read("resources/slavemodule.txt").decode().strip()
            model = ElementTree.fromstring(zin.read("modelDescription.xml")).get("modelName")
            for info in zin.infolist():
                data = zin.read(info)
                if info.filename == f"resources/{module}.py":
                    data = NOOP_SLAVE.format(model=model).encode()
                zout.writestr(info, data)
        return dst.getvalue()

    target = out / ssp.name
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(target, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            zout.writestr(info, twin(data) if info.filename.endswith(".fmu") else data)
    return target


def _per_fmu_subprocess(ssp: Path, stop: float) -> dict:
    """:func:`per_fmu_data` of :data:`PROFILED` in a fresh interpreter (the twins' slave
    modules have the real ones' names, so both cannot share a process)."""
    out = subprocess.run([sys.executable, __file__, "--ssp", str(ssp), "--stop-time",
                          repr(stop), "--per-fmu-json"], cwd=REPO, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def kernel_floor(repeats: int = 5) -> list[tuple[str, float]]:
    """Microseconds of the plain-float ``robotics`` functions one step of the admittance
    experiment cannot do without, per FMU, on the trajectory's first sample (no FMU
    plumbing, no FMI): the best of ``repeats`` rounds of 2000 calls each."""
    import timeit

    from robotics import forcectl, irb6, irb2000, plant, wrench
    from robotics.frames import quat_from_rows
    from robotics.trajectory import load_table

    _, q6s, q_noms, qd_noms = load_table()
    q6, q_nom, qd_nom = q6s[0].tolist(), q_noms[0].tolist(), qd_noms[0].tolist()
    q = [v + 1e-4 for v in q_nom]
    tcp = irb2000.fk_rows(q)
    quat = quat_from_rows(tcp[0:3] + tcp[4:7] + tcp[8:11])
    r6 = irb6.fk_rows(q6)
    p6, quat6 = [r6[3], r6[7], r6[11]], list(quat_from_rows(r6[0:3] + r6[4:7] + r6[8:11]))
    base_p, base_yaw = [1.15, -2.15, 0.0], math.pi / 4
    sensor_tcp = forcectl._T_SENSOR_TCP_ROWS  # the rows BeamContact uses too
    T = [0.03] * 6
    factors = plant.first_order_factors(T, STEP_SIZE)
    lower, upper = irb2000._DEFAULT_LIMIT_LISTS
    gains = forcectl.AdmittanceGains.create()
    f_sensor = [1.0, -2.0, 30.0, 0.5, -0.2, 0.1]
    mass, cog = wrench.EE_MASS, wrench.EE_COG.tolist()
    offsets = wrench.SENSOR_OFFSETS.tolist()
    zero = [0.0] * 6

    def plant6():
        x, xd = plant.first_order_step_floats(q6, q6, [0.0] * 5, T[:5], STEP_SIZE,
                                              factors[:5])
        plant.saturate_floats(x, xd, lower[:5], upper[:5])
        r = irb6.fk_rows(q6)
        quat_from_rows(r[0:3] + r[4:7] + r[8:11])

    def plant2000():
        x, xd = plant.first_order_step_floats(q, q_nom, qd_nom, T, STEP_SIZE, factors)
        plant.saturate_floats(x, xd, lower, upper)
        r = irb2000.fk_rows(q)
        quat_from_rows(r[0:3] + r[4:7] + r[8:11])

    def contact():
        d, _ = wrench.beam_displacement_floats(p6, quat6, [tcp[3], tcp[7], tcp[11]],
                                               list(quat), base_p, base_yaw, 1.0)
        wrench.to_sensor_frame_floats([4000.0 * x for x in d], sensor_tcp)
        wrench.gravity_wrench_sensor_floats(tcp[8:11], mass, cog)

    def controller():
        f = forcectl.estimate_contact_wrench_floats(f_sensor, q, mass, cog, offsets)
        u = forcectl.law_input_floats(gains, f, zero)
        x_mod, rate = forcectl.law_output_rate_floats(gains, u, [1e-3] * 6)
        forcectl.law_state_step_floats(gains, u, [1e-3] * 6, STEP_SIZE)
        forcectl.joint_references_floats(q_nom, qd_nom, q, x_mod, rate,
                                         nominal_rows=irb2000.fk_rows(q_nom))

    rows = []
    for label, fn in (("controller (Admittance)", controller), ("contact (BeamContact)", contact),
                      ("irb2000 (IRB2000)", plant2000), ("irb6 (IRB6)", plant6)):
        rows.append((label, min(timeit.repeat(fn, number=2000, repeat=repeats)) / 2000 * 1e6))
    return rows


def floor_split(ssp: Path, stop: float, repeats: int) -> str:
    """Where a step of :data:`PROFILED` goes: the FMI calls, the orchestrator's own work and
    the FMUs' computation, from the real package and its no-op twin (:func:`noop_twin`),
    each run in a fresh interpreter, best of ``repeats``; and the bound this puts on the
    real-time factor."""
    with tempfile.TemporaryDirectory(prefix="bench_twin_") as tmp:
        twin = noop_twin(ssp, Path(tmp))
        real = min((_per_fmu_subprocess(ssp, stop) for _ in range(repeats)),
                   key=lambda d: d["wall"])
        idle = min((_per_fmu_subprocess(twin, stop) for _ in range(repeats)),
                   key=lambda d: d["wall"])
    n = real["steps"]
    us = 1e6 / n
    calls: dict[str, int] = {}
    for per_comp in real["calls"].values():
        for kind, count in per_comp.items():
            calls[kind] = calls.get(kind, 0) + count
    per_step = ", ".join(f"{round(c / n)} {k}" for k, c in sorted(calls.items()))
    fmi = sum(idle["inside"].values()) * us
    inside = sum(real["inside"].values()) * us
    own = (real["wall"] - sum(real["inside"].values())) * us
    idle_own = (idle["wall"] - sum(idle["inside"].values())) * us
    budget = (stop / 10.0 - real["setup"]) * us
    lines = [f"where a step of {PROFILED} goes ({n} steps at {STEP_SIZE * 1e3:g} ms; real FMUs "
             f"and their no-op twins, each run in a fresh process, best of {repeats}):",
             f"  FMI calls per step: {per_step}",
             f"  {'':44s} {'us/step':>8s}",
             f"  {'FMI calls (the twins inside their calls)':44s} {fmi:8.1f}",
             f"  {'FMUs computation (real minus twins inside)':44s} {inside - fmi:8.1f}",
             f"  {'orchestrator own work (real run)':44s} {own:8.1f}"
             f"   (twins' run {idle_own:.1f})",
             f"  {'whole step, real FMUs':44s} {real['wall'] * us:8.1f}"
             f"   (set-up {real['setup']:.2f} s)"]
    for comp, t in sorted(real["inside"].items(), key=lambda kv: -kv[1]):
        lines.append(f"    {comp:12s} {real['models'][comp]:12s} inside {t * us:6.1f}, "
                     f"twin {idle['inside'][comp] * us:5.1f}, computation "
                     f"{(t - idle['inside'][comp]) * us:6.1f} us/step")
    kernels = kernel_floor()
    k_total = sum(t for _, t in kernels)
    from robotics import compiled  # what this process's kernels are

    how = ("with the compiled kernels where they exist" if compiled.module() is not None
           else "in Python")
    lines.append(f"  robotics kernels of one step ({how}, robotics.compiled), without FMU "
                 f"plumbing (first trajectory sample): {k_total:.1f} us")
    lines += [f"    {label:26s} {t:6.1f} us" for label, t in kernels]
    floor = fmi + idle_own + k_total
    lines += [f"  10x real time allows {budget:.0f} us/step after the set-up; FMI calls + "
              f"orchestrator + kernels alone take {floor:.0f} us/step "
              f"(at best {stop / (real['setup'] + floor * n * 1e-6):.1f}x real time with "
              f"these kernels behind pythonfmu)"]
    return "\n".join(lines)


def _ratio(t: float, result, t_orch: float, ok: bool) -> str:
    return f"{t / t_orch:9.2f}" if ok and not isinstance(result, Exception) else f"{'-':>9s}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ssp", type=Path, default=None,
                    help="cooperative.ssp (default build/ssp/cooperative.ssp, else built)")
    ap.add_argument("--schemes", default=",".join(SCHEMES))
    ap.add_argument("--stop-time", type=float, default=STOP_TIME)
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--profile-only", action="store_true",
                    help="only the cProfile split of one admittance run")
    ap.add_argument("--whole-run-only", action="store_true",
                    help="only the whole default run with and without the CSV")
    ap.add_argument("--floor-only", action="store_true",
                    help="only where a step goes (real FMUs against no-op twins)")
    ap.add_argument("--per-fmu-json", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=3,
                    help="repetitions of each whole-run figure (best kept)")
    args = ap.parse_args(argv)
    tmp = None
    ssp = args.ssp
    if ssp is None:
        default = REPO / "build" / "ssp" / "cooperative.ssp"
        if default.is_file():
            ssp = default
        else:
            tmp = tempfile.TemporaryDirectory(prefix="bench_experiments_")
            print("building FMUs and cooperative.ssp ...", flush=True)
            ssp = build_package(Path(tmp.name))
    unpacked = ssp.parent / "cooperative"
    stop = args.stop_time
    if args.per_fmu_json:
        print(json.dumps(per_fmu_data(ssp, PROFILED, stop)))
        return 0
    # The interpreter is part of the figures: a build with profile-guided optimization
    # (the distribution's) runs this Python about 1.2 times faster than a plain one.
    print(f"Python {platform.python_version()} ({sys.base_prefix}), "
          f"{platform.machine()}, {os.cpu_count()} cores", flush=True)
    if args.floor_only:
        print(floor_split(ssp, stop, args.repeats))
        return 0
    if args.whole_run_only:
        print(whole_run(ssp, stop, args.repeats))
        if tmp is not None:
            tmp.cleanup()
        return 0
    if args.profile_only:
        print(profile_split(ssp, stop))
        print(per_fmu_times(ssp, PROFILED, stop))
        if tmp is not None:
            tmp.cleanup()
        return 0
    print(f"package {ssp}; step {STEP_SIZE * 1e3:g} ms, stop {stop:g} s; Jacobi\n")
    header = (f"{'experiment':26s} {'orch s':>7s} {'RTF':>6s} {'setup s':>7s} {'step RTF':>8s} "
              f"{'mono s':>7s} {'mono/orch':>9s} "
              f"{'libcosim s':>10s} {'lc/orch':>7s} {'fmpy.ssp s':>10s} {'fmpy/orch':>9s}")
    print(header)
    notes = []
    for scheme in args.schemes.split(","):
        name = f"{scheme}_fref0_pulse"
        t_orch, r_orch = timed(run_orchestrator, ssp, name, stop)
        t_setup, _ = timed(run_orchestrator, ssp, name, 0.0)
        t_mono, r_mono = timed(monolithic.simulate, name, stop_time=stop)
        lc_timing: dict = {}
        t_lc, r_lc = (timed(cosim_libcosim.run, unpacked / experiment(name).ssd, stop_time=stop,
                            timing=lc_timing)
                      if unpacked.is_dir() else (float("nan"), RuntimeError("no unpacked dir")))
        t_lc = lc_timing.get("wall", t_lc)  # its own process: without the child's start
        t_fm, r_fm = timed(run_fmpy_ssp, ssp, name, stop)
        for tool, r in (("orchestrator", r_orch), ("monolithic", r_mono),
                        ("libcosim", r_lc), ("fmpy.ssp", r_fm)):
            if isinstance(r, Exception):
                notes.append(f"{name}: {tool} failed: {type(r).__name__}: "
                             f"{str(r).splitlines()[0] if str(r) else ''}")
        ok = not isinstance(r_orch, Exception)
        rtf = stop / t_orch if ok else float("nan")
        step_rtf = stop / (t_orch - t_setup) if ok and t_orch > t_setup else float("nan")
        fm = f"{t_fm:10.2f}" if not isinstance(r_fm, Exception) else f"{'failed':>10s}"
        print(f"{name:26s} {t_orch:7.2f} {rtf:6.2f} {t_setup:7.2f} {step_rtf:8.2f} "
              f"{t_mono:7.2f} {_ratio(t_mono, r_mono, t_orch, ok)} "
              f"{t_lc:10.2f} {_ratio(t_lc, r_lc, t_orch, ok):>7s} {fm} "
              f"{_ratio(t_fm, r_fm, t_orch, ok)}", flush=True)
        if ok and not isinstance(r_mono, Exception):
            d = monolithic.compare(r_orch, r_mono, ("contact.F_contact", "irb2000.q["))
            notes.append(f"{name}: orchestrator vs monolithic Jacobi, max |diff| "
                         f"{max(d.values()):.3g} (contact wrench, IRB 2000 joints)")
    print()
    for note in notes:
        print(note)
    target = 10.0
    print(f"\ntarget: the admittance experiment at {STEP_SIZE * 1e3:g} ms >= {target:g}x real "
          "time (RTF column)")
    print()
    print(whole_run(ssp, stop, args.repeats))
    if not args.no_profile:
        print()
        print(profile_split(ssp, stop))
        print(per_fmu_times(ssp, PROFILED, stop))
        print()
        print(floor_split(ssp, stop, args.repeats))
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    from orchestrator.process import exit_process

    exit_process(main())  # not sys.exit: pythonfmu's exit-time bug (orchestrator.process)
