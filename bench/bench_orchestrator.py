"""Orchestrator speed and memory on a chain of 10 pass-through pythonfmu FMUs.

Builds, in a temporary folder, one PassThrough FMU (``y = u``, its own slave source
below) and an SSP whose system input ``u`` feeds ``p1.u``, ``p_i.y -> p_(i+1).u`` and
``p10.y`` goes to the system output ``y``. Then, in the same process, it measures
the wall time per macro step of

- the orchestrator (``orchestrator.run.run``, Jacobi and Gauss-Seidel, in memory);
- ``fmpy.ssp.simulation.simulate_ssp`` on the same file;
- the floor: a bare loop of the FMI calls the system needs, ``fmi2SetReal`` (p2..p10:
  ``p1.u`` is fed by the unconnected system input, so it keeps its start value and is
  never set), ``fmi2DoStep`` and ``fmi2GetReal`` (p1..p10), on the FMUs' own library
  functions with preallocated ctypes arrays, FMU i's output array being FMU i+1's
  input array, no checks; once through the library's ctypes functions (which release
  the GIL around each call) and once through prototypes that keep it (the way the
  orchestrator calls them), each in Jacobi and in Gauss-Seidel call order. The
  orchestrator's Jacobi run makes its calls from C (``orchestrator.native``), so it can
  take less time than this Python floor.

A run's time per step is its marginal cost: ``(T(n) - T(1)) / (n - 1)``, each T the
best of ``--repeat`` runs, so the one-off costs (unpacking, loading, instantiating) cancel;
the runners take turns in each round. Wall time first, then CPU time of the process
(``time.process_time``), which a busy machine disturbs less.
Finally, in subprocesses, the peak resident memory (``ru_maxrss``) of a
``--memory-steps`` run recording 20 signals (every ``p*.u`` and ``p*.y``), streamed
to CSV only, and kept in memory. Last, the load (parse + validate) time of chains of
1000, 4000 and 16000 components, which should grow in proportion.

Run: ``.venv/bin/python bench/bench_orchestrator.py`` (about 3 minutes; ``--quick``
for a 2000-step check without the memory runs). It prints figures, nothing passes
or fails.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
import zipfile
from ctypes import PYFUNCTYPE, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

N_FMUS = 10

SLAVE_SOURCE = textwrap.dedent('''
    """PassThrough for the orchestrator benchmark: y = u."""
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real


    class BenchPassThrough(Fmi2Slave):
        description = "y = u (direct feedthrough)"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.u = 0.0
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output,
                                        getter=lambda: self.u))

        def do_step(self, current_time, step_size):
            return True
''')

SSD_HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<ssd:SystemStructureDescription '
            'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
            'version="1.0" name="chain">\n')


def build_fmu(folder: Path) -> Path:
    """Build the PassThrough FMU with pythonfmu, in a subprocess."""
    script = folder / "bench_orch_passthrough.py"
    script.write_text(SLAVE_SOURCE, encoding="utf-8")
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                    "-d", str(folder)], check=True, capture_output=True, cwd=folder)
    return folder / "BenchPassThrough.fmu"


def chain_ssd(n: int) -> str:
    """The SSD of a chain of ``n`` PassThrough components between the system's u and y."""
    def connector(name, kind):
        return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:Real/></ssd:Connector>'

    elements = "".join(
        f'<ssd:Component name="p{i}" source="resources/BenchPassThrough.fmu">'
        f'<ssd:Connectors>{connector("u", "input")}{connector("y", "output")}'
        f'</ssd:Connectors></ssd:Component>\n' for i in range(1, n + 1))
    links = ['<ssd:Connection startConnector="u" endElement="p1" endConnector="u"/>']
    links += [f'<ssd:Connection startElement="p{i}" startConnector="y" '
              f'endElement="p{i + 1}" endConnector="u"/>' for i in range(1, n)]
    links.append(f'<ssd:Connection startElement="p{n}" startConnector="y" '
                 'endConnector="y"/>')
    return (SSD_HEAD + '<ssd:System name="chain">\n<ssd:Connectors>'
            f'{connector("u", "input")}{connector("y", "output")}</ssd:Connectors>\n'
            f'<ssd:Elements>\n{elements}</ssd:Elements>\n<ssd:Connections>\n'
            + "\n".join(links) + '\n</ssd:Connections>\n</ssd:System>\n'
            '<ssd:DefaultExperiment startTime="0" stopTime="1"/>\n'
            '</ssd:SystemStructureDescription>\n')


def build_package(folder: Path) -> Path:
    """Build the FMU and pack ``chain.ssp`` (:data:`N_FMUS` components)."""
    fmu = build_fmu(folder)
    package = folder / "chain.ssp"
    with zipfile.ZipFile(package, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", chain_ssd(N_FMUS))
        archive.write(fmu, "resources/BenchPassThrough.fmu")
    return package


def load_scaling(fmu: Path, folder: Path, sizes=(1000, 4000, 16000)) -> None:
    """Parse + validate time of ever longer chains (no FMU instantiated): a hostile or
    just large SSD should cost time in proportion to its size."""
    from orchestrator.loader import load

    print("\nload (parse + validate) of a chain of n components, one package folder each:")
    last, prev_n = None, 0
    for n in sizes:
        package = folder / f"chain{n}"
        (package / "resources").mkdir(parents=True)
        shutil.copy(fmu, package / "resources" / fmu.name)
        (package / "SystemStructure.ssd").write_text(chain_ssd(n), encoding="utf-8")
        began = time.perf_counter()
        load(package).close()
        seconds = time.perf_counter() - began
        ratio = (f", {seconds / last:.1f}x the previous (in proportion: {n // prev_n}x)"
                 if last else "")
        print(f"  n = {n:6d}: {seconds:6.2f} s, {seconds / n * 1e6:5.0f} us per component"
              f"{ratio}")
        last, prev_n = seconds, n


def marginal(runners: dict, n_steps: int, repeat: int, clock) -> dict:
    """``(min T(n) - min T(1)) / (n - 1)`` over ``repeat`` rounds, s per step, per runner.

    The runners take turns within each round, so a burst of load on the machine hits
    them all alike (fmpy.ssp needs at least one step, hence T(1) as the base).
    ``clock`` is ``time.perf_counter`` (wall) or ``time.process_time`` (CPU).
    """
    best_one = dict.fromkeys(runners, float("inf"))
    best_n = dict.fromkeys(runners, float("inf"))
    for _ in range(repeat):
        for name, function in runners.items():
            t0 = clock()
            function(1)
            best_one[name] = min(best_one[name], clock() - t0)
            t0 = clock()
            function(n_steps)
            best_n[name] = min(best_n[name], clock() - t0)
    return {name: (best_n[name] - best_one[name]) / (n_steps - 1) for name in runners}


H = 1e-3


def orchestrator_runner(package: Path, algorithm: str):
    from orchestrator.run import run

    def go(n: int) -> None:
        run(package, stop_time=n * H, step_size=H, algorithm=algorithm)
    return go


def fmpy_runner(package: Path):
    from fmpy.ssp.simulation import simulate_ssp

    def go(n: int) -> None:
        # fmpy loops "while time < stop_time" with time += step: stop a half step early
        simulate_ssp(str(package), stop_time=max(n - 0.5, 0.0) * H, step_size=H)
    return go


def floor_runner(fmu: Path, keep_gil: bool, by_call: bool):
    """Bare loop over raw FMI calls on 10 instances (instantiated once, outside timing).

    ``by_call`` False: per FMU set, step, get (Gauss-Seidel order); True: every set,
    then every step, then every get (Jacobi order).
    """
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu))
    unzip = fmpy.extract(str(fmu))
    instances = []
    for i in range(N_FMUS):
        slave = FMU2Slave(guid=md.guid, modelIdentifier=md.coSimulation.modelIdentifier,
                          unzipDirectory=unzip, instanceName=f"floor{i}")
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        instances.append(slave)
    vr_u, vr_y = (c_uint * 1)(0), (c_uint * 1)(1)
    buffers = [(c_double * 1)() for _ in range(N_FMUS + 1)]
    calls = []
    for i, slave in enumerate(instances):
        if keep_gil:
            def raw(name, *argtypes, dll=slave.dll):
                address = ctypes.cast(getattr(dll, name), c_void_p).value
                return PYFUNCTYPE(*argtypes)(address)
            set_get = (c_int, c_void_p, c_void_p, c_size_t, c_void_p)
            calls.append((raw("fmi2SetReal", *set_get),
                          raw("fmi2DoStep", c_int, c_void_p, c_double, c_double, c_int),
                          raw("fmi2GetReal", *set_get), slave.component,
                          ctypes.addressof(vr_u), ctypes.addressof(vr_y),
                          ctypes.addressof(buffers[i]), ctypes.addressof(buffers[i + 1])))
        else:
            calls.append((slave.dll.fmi2SetReal, slave.dll.fmi2DoStep, slave.dll.fmi2GetReal,
                          slave.component, vr_u, vr_y, buffers[i], buffers[i + 1]))

    first, rest = calls[0], calls[1:]

    def go(n: int) -> None:
        for k in range(n):
            t = k * H
            _, do_step, get_real, c, _, vy, _, b_out = first
            do_step(c, t, H, 1)
            get_real(c, vy, 1, b_out)
            for set_real, do_step, get_real, c, vu, vy, b_in, b_out in rest:
                set_real(c, vu, 1, b_in)
                do_step(c, t, H, 1)
                get_real(c, vy, 1, b_out)

    def go_by_call(n: int) -> None:
        for k in range(n):
            t = k * H
            for set_real, _, _, c, vu, _, b_in, _ in rest:
                set_real(c, vu, 1, b_in)
            for _, do_step, _, c, _, _, _, _ in calls:
                do_step(c, t, H, 1)
            for _, _, get_real, c, _, vy, _, b_out in calls:
                get_real(c, vy, 1, b_out)

    def close() -> None:
        for slave in instances:
            slave.terminate()
            slave.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)

    # the GIL-keeping calls hold raw addresses: keep the arrays alive with the closures
    go.arrays = go_by_call.arrays = (vr_u, vr_y, buffers)
    return (go_by_call if by_call else go), close


MEMORY_CHILD = """
import json, resource, sys
from orchestrator.run import run
package, n, mode, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
result = run(package, stop_time=n * 1e-3, step_size=1e-3, record=["p*.u", "p*.y"],
             output=out if mode == "csv" else None, in_memory=(mode == "memory"))
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
with open("/proc/self/status") as status:
    rss = next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))
print(json.dumps({"before_kib": before, "peak_kib": after, "end_kib": rss,
                  "columns": None if result is None else len(result.dtype.names)}))
"""


def peak_memory(package: Path, n_steps: int, mode: str, folder: Path) -> dict:
    out = folder / f"memory_{mode}.csv"
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", MEMORY_CHILD, str(package), str(n_steps),
                           mode, str(out)], check=True, capture_output=True, text=True)
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    figures["wall_s"] = time.perf_counter() - t0
    if out.exists():
        with open(out, encoding="utf-8") as handle:
            figures["csv_rows"] = sum(1 for _ in handle) - 1
            handle.seek(0)
            figures["csv_columns"] = len(handle.readline().split(","))
        figures["csv_mb"] = out.stat().st_size / 1e6
    return figures


def report(best: dict, what: str) -> None:
    """Print one table of :func:`marginal` figures (``what``: wall or CPU time)."""
    floors = {k: v for k, v in best.items() if isinstance(k, tuple)}
    fmpy_s = best["fmpy"]
    figures = {k: v for k, v in best.items() if isinstance(k, str) and k != "fmpy"}
    print(f"\n{what} time per macro step, us")
    print("  floor (bare raw FMI calls, no data handling, no checks):")
    print(f"    {'':34s} {'GIL released':>12s} {'GIL kept':>9s}")
    for by_call, label in ((True, "Jacobi order (set*, step*, get*)"),
                           (False, "Gauss-Seidel order (per FMU)")):
        print(f"    {label:34s} {floors[(False, by_call)] * 1e6:12.1f} "
              f"{floors[(True, by_call)] * 1e6:9.1f}")
    print(f"  fmpy.ssp simulate_ssp: {fmpy_s * 1e6:.1f}")
    print(f"    {'':34s} {'us/step':>8s} {'/floor':>7s} {'/floor GIL kept':>16s} "
          f"{'/fmpy.ssp':>10s}")
    for name, seconds in figures.items():
        by_call = "jacobi" in name
        print(f"    {name:34s} {seconds * 1e6:8.1f} {seconds / floors[(False, by_call)]:7.2f} "
              f"{seconds / floors[(True, by_call)]:16.2f} {seconds / fmpy_s:10.2f}")
    print("  (each orchestrator run is compared with the floor of the same call order)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000, help="macro steps per timed run")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs, best kept")
    parser.add_argument("--memory-steps", type=int, default=1_000_000,
                        help="steps of the peak-memory runs (0: skip them)")
    parser.add_argument("--quick", action="store_true", help="2000 steps, no memory runs")
    args = parser.parse_args()
    if args.quick:
        args.steps, args.repeat, args.memory_steps = 2000, 2, 0

    folder = Path(tempfile.mkdtemp(prefix="bench_orchestrator_"))
    try:
        package = build_package(folder)
        fmu = folder / "BenchPassThrough.fmu"
        print(f"chain of {N_FMUS} pass-through pythonfmu FMUs, {args.steps} steps of {H} s, "
              f"best of {args.repeat}; python {sys.version.split()[0]}")
        runners, closers = {}, []
        for keep_gil in (False, True):
            for by_call in (True, False):
                go, close = floor_runner(fmu, keep_gil=keep_gil, by_call=by_call)
                runners[(keep_gil, by_call)] = go
                closers.append(close)
        runners["orchestrator run(), jacobi"] = orchestrator_runner(package, "jacobi")
        runners["orchestrator run(), gauss-seidel"] = orchestrator_runner(package,
                                                                          "gauss-seidel")
        runners["fmpy"] = fmpy_runner(package)
        try:
            for clock, what in ((time.perf_counter, "wall"), (time.process_time, "CPU")):
                report(marginal(runners, args.steps, args.repeat, clock), what)
        finally:
            for close in closers:
                close()
        if args.memory_steps:
            print(f"\npeak memory of a {args.memory_steps}-step run recording 20 signals "
                  "(p*.u, p*.y), subprocess ru_maxrss:")
            for mode in ("csv", "memory"):
                m = peak_memory(package, args.memory_steps, mode, folder)
                extra = (f", CSV {m['csv_rows']} rows x {m['csv_columns']} columns, "
                         f"{m['csv_mb']:.0f} MB" if "csv_rows" in m else "")
                label = "streamed to CSV only" if mode == "csv" else "kept in memory (API)"
                print(f"  {label:22s}: peak {m['peak_kib'] / 1024:7.1f} MiB (peak after "
                      f"imports {m['before_kib'] / 1024:.1f} MiB, resident at the end "
                      f"{m['end_kib'] / 1024:.1f} MiB), {m['wall_s']:.1f} s wall{extra}")
            rows = (args.memory_steps + 1) * 21 * 8 / 2**20
            print(f"  (the in-memory result array itself: {rows:.1f} MiB)")
        load_scaling(fmu, folder)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"\nthis process: peak {peak:.0f} MiB")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    from orchestrator.process import exit_process

    main()
    exit_process(0)  # pythonfmu's exit-time bug (orchestrator.process)
