"""Microseconds per communication step of each FMU: through fmpy, and coupled in Python.

Two tables.

``fmpy`` (skipped with ``--no-fmpy``): builds the FMUs (``fmus.build``) into a temporary
folder unless ``--fmus DIR`` points at built ones, instantiates each through fmpy's
``FMU2Slave`` and times, per communication step at the FMU's default step size:
``setReal`` of every input, ``doStep``, ``getReal`` of every output, with the inputs at
their start values. Prints one line per FMU: median and best of several repetitions.

``coupled``: the slave classes of ``fmus/`` instantiated directly in this interpreter (no
FMI layer, no C wrapper), parameterized and wired like one run of ``cooperative.ssp``
(:mod:`scenarios.wiring`, :mod:`scenarios.parameters`; default the default experiment,
``--experiment NAME``) and stepped by a plain Jacobi loop at 1 ms, with the values
changing as in the real run. Per component it prints the microseconds per step spent in
``set_real`` (all connected inputs at once), ``do_step`` and ``get_real`` (all connected
outputs at once), the best of ``--repeats`` runs of ``--steps`` steps. This is the
Python work the FMUs do per macro step; the FMI C wrapper adds a few microseconds per
call on top (``bench/bench_orchestrator.py`` measures that floor).

Run: ``.venv/bin/python bench/bench_fmus.py [--fmus build/fmus] [--steps 2000]
[--no-fmpy] [--experiment admittance_fref0_pulse]``
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from pythonfmu.variables import Boolean, Integer, String

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fmus.build import FMU_ROOT, build_all, class_name, discover  # noqa: E402
from robotics.trajectory import load_table  # noqa: E402
from scenarios import monolithic, wiring  # noqa: E402
from scenarios.experiments import DEFAULT_EXPERIMENT, experiment  # noqa: E402


def bench_one(path: Path, unzip: str, steps: int,
              repeats: int) -> tuple[float, float, int, int, float]:
    """Return (median us/step, best us/step, n inputs, n outputs, step size) for one FMU.

    ``unzip`` must outlive the process's use of the FMU: pythonfmu FMUs share modules
    through ``sys.modules``, so a later FMU may run code loaded from this folder.
    """
    md = read_model_description(str(path))
    h = float(md.defaultExperiment.stepSize) if md.defaultExperiment else 0.01
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outputs = [v.valueReference for v in md.modelVariables
               if v.causality == "output" and v.type == "Real"]
    in_vrs = [v.valueReference for v in inputs]
    # Controllers at the trajectory's first sample (their default q = 0 is the IRB 2000
    # wrist singularity, where they refuse the step); every other input at its start value.
    _, _, q_nom, _ = load_table()
    operating_point = {f"{name}[{i + 1}]": float(q_nom[0][i])
                       for name in ("q", "q_nom") for i in range(6)}
    is_controller = any(v.name == "q_nom[1]" for v in inputs)
    in_vals = [operating_point.get(v.name, float(v.start)) if is_controller else float(v.start)
               for v in inputs]
    extract(str(path), unzip)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    per_step = []
    k = 0
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            if in_vrs:
                fmu.setReal(in_vrs, in_vals)
            fmu.doStep(k * h, h)
            fmu.getReal(outputs)
            k += 1
        per_step.append((time.perf_counter() - start) / steps * 1e6)
    fmu.terminate()
    fmu.freeInstance()
    return statistics.median(per_step), min(per_step), len(in_vrs), len(outputs), h


def slave_classes() -> dict[str, type]:
    """Model name -> slave class of every ``fmus/**/coop_*.py``, imported in-process."""
    out = {}
    for script in discover():
        rel = script.relative_to(FMU_ROOT.parent).with_suffix("")
        module = importlib.import_module(".".join(rel.parts))
        name = class_name(script)
        out[name] = getattr(module, name)
    return out


def _set_parameter(slave, var, value) -> None:
    vr = [var.value_reference]
    if isinstance(var, String):
        slave.set_string(vr, [str(value)])
    elif isinstance(var, Integer):
        slave.set_integer(vr, [int(value)])
    elif isinstance(var, Boolean):
        slave.set_boolean(vr, [bool(value)])
    else:
        slave.set_real(vr, [float(value)])


def coupled(exp_name: str, steps: int, h: float = 1e-3) -> dict[str, list[float]]:
    """Jacobi run of the slave classes of one experiment; seconds per phase per component.

    Returns ``{component: [set s, do_step s, get s]}`` summed over ``steps`` steps.
    """
    exp = experiment(exp_name)
    classes = slave_classes()
    comps = wiring.components(exp)
    params = monolithic.component_parameters(exp)
    slaves, names = {}, {}
    for comp, model in comps.items():
        s = classes[model](instance_name=comp)
        names[comp] = {v.name: v for v in s.vars.values()}
        for pname, value in params.get(comp, {}).items():
            _set_parameter(s, names[comp][pname], value)
        s.setup_experiment(0.0)
        s.enter_initialization_mode()
        slaves[comp] = s
    # Per destination: source vrs (in the source's output list) and destination vrs.
    out_vrs = {c: [] for c in comps}
    wires = {c: ([], []) for c in comps}
    for (sc, sv), (dc, dv) in wiring.connections(exp):
        vr = names[sc][sv].value_reference
        if vr not in out_vrs[sc]:
            out_vrs[sc].append(vr)
        wires[dc][0].append((sc, out_vrs[sc].index(vr)))
        wires[dc][1].append(names[dc][dv].value_reference)
    values = {}

    def gather(comp):
        return [values[sc][i] for sc, i in wires[comp][0]]

    for _ in range(len(comps)):  # initialization mode: propagate along the feedthrough
        for comp, s in slaves.items():
            sources = {sc for sc, _ in wires[comp][0]}
            if wires[comp][1] and sources <= values.keys():
                s.set_real(wires[comp][1], gather(comp))
            values[comp] = s.get_real(out_vrs[comp])
    for s in slaves.values():
        s.exit_initialization_mode()
    for comp, s in slaves.items():
        values[comp] = s.get_real(out_vrs[comp])
    spent = {c: [0.0, 0.0, 0.0] for c in comps}
    clock = time.perf_counter
    for k in range(steps):
        t = k * h
        inputs = {c: gather(c) for c in comps if wires[c][1]}
        for comp, s in slaves.items():
            acc = spent[comp]
            t0 = clock()
            if comp in inputs:
                s.set_real(wires[comp][1], inputs[comp])
            t1 = clock()
            if not s.do_step(t, h):
                raise RuntimeError(f"{comp}: do_step refused at t = {t} s: "
                                   f"{[m.msg for m in s.log_queue][-1:]}")
            t2 = clock()
            values[comp] = s.get_real(out_vrs[comp])
            t3 = clock()
            acc[0] += t1 - t0
            acc[1] += t2 - t1
            acc[2] += t3 - t2
            s.log_queue.clear()
    return spent


def print_coupled(exp_name: str, steps: int, repeats: int) -> None:
    """Print the ``coupled`` table (best of ``repeats`` per cell)."""
    runs = [coupled(exp_name, steps) for _ in range(repeats)]
    print(f"\ncoupled in Python, {exp_name}, 1 ms, {steps} steps, best of {repeats} "
          "(us per step)")
    print(f"{'component':<12} {'set_real':>9} {'do_step':>9} {'get_real':>9} {'total':>9}")
    total = [0.0, 0.0, 0.0]
    for comp in runs[0]:
        cells = [min(r[comp][i] for r in runs) / steps * 1e6 for i in range(3)]
        total = [a + b for a, b in zip(total, cells, strict=True)]
        print(f"{comp:<12} {cells[0]:>9.1f} {cells[1]:>9.1f} {cells[2]:>9.1f} "
              f"{sum(cells):>9.1f}")
    print(f"{'all':<12} {total[0]:>9.1f} {total[1]:>9.1f} {total[2]:>9.1f} "
          f"{sum(total):>9.1f}", flush=True)


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fmus", type=Path, default=None, help="folder of built FMUs")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-fmpy", action="store_true", help="only the coupled table")
    parser.add_argument("--experiment", default=DEFAULT_EXPERIMENT,
                        help="run of cooperative.ssp for the coupled table")
    args = parser.parse_args()
    if not args.no_fmpy:
        with tempfile.TemporaryDirectory() as tmp:
            paths = (sorted(args.fmus.glob("*.fmu")) if args.fmus
                     else sorted(build_all(Path(tmp))))
            print(f"{'FMU':<14} {'inputs':>6} {'outputs':>7} {'step s':>7} "
                  f"{'median us/step':>15} {'best us/step':>13}", flush=True)
            for path in paths:
                try:
                    unzip = Path(tmp) / f"x_{path.stem}"
                    med, best, n_in, n_out, h = bench_one(path, str(unzip), args.steps,
                                                          args.repeats)
                except FMICallException as exc:
                    print(f"{path.stem:<14} failed: {exc}",
                          flush=True)
                    continue
                print(f"{path.stem:<14} {n_in:>6} {n_out:>7} {h:>7g} {med:>15.1f} "
                      f"{best:>13.1f}", flush=True)
    print_coupled(args.experiment, args.steps, args.repeats)


if __name__ == "__main__":
    from orchestrator.process import exit_process

    main()
    exit_process(0)  # pythonfmu's exit-time bug (orchestrator.process)
