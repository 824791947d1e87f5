"""Run the experiments' SSD files with libcosim (libcosimpy): the second tool of issue 7.

libcosim (Open Simulation Platform) reads an SSD from the unpacked package
(``build/ssp/cooperative/<scheme>_<variant>.ssd``: it resolves ``resources/*.fmu`` and the
``.ssv`` parameter sets relative to the SSD), builds its own execution and steps it with its
fixed-step algorithm in integer nanoseconds. Every communication step it sets the inputs
from the outputs of the previous communication point, like the orchestrator's Jacobi
master. What it reads of our SSP files, measured on libcosimpy 0.0.6:

* flat systems, ``Connector`` units, ``ParameterBinding`` of external ``.ssv`` files with
  Real, Integer and String values (``kind[3] = "pulse"`` of the disturbance set is
  applied), the ``DefaultExperiment`` (its ``stepSize`` annotation is ours: libcosim gets
  the step from the caller, here :data:`scenarios.experiments.STEP_SIZE`).
* its observers sample after each step; the values at the start time are not observable
  without stepping, so :func:`run` returns the rows ``t_1 .. t_n``.

Differences to expect from the orchestrator's Jacobi run: none by design (same FMUs, same
ordering); libcosim initializes by setting every connected input from the outputs once per
initialization pass, which for this system (no algebraic loop) reaches the same fixed
point. The tests state the tolerance.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from scenarios.experiments import STEP_SIZE, STOP_TIME

__all__ = ["DEFAULT_RECORD", "LibcosimError", "run"]

#: Recorded by default: the contact wrench, both robots' joints, the JR3 reading.
DEFAULT_RECORD = ("contact.F_contact[*]", "contact.F_sensor[*]", "irb2000.q[*]", "irb6.q[*]")


class LibcosimError(RuntimeError):
    """libcosim could not load or run an SSD; the message names the file and the culprit."""


def _pattern(glob: str) -> re.Pattern:
    """``*`` any run, ``?`` one character, everything else (brackets too) literal."""
    return re.compile("".join(".*" if c == "*" else "." if c == "?" else re.escape(c)
                              for c in glob) + r"\Z")


#: Runs :func:`run` in a child process (argv: a JSON of its arguments, the .npy file to
#: write); a LibcosimError is printed and exits 3.
_CHILD = """
import json, sys
import numpy as np
from scenarios.cosim_libcosim import LibcosimError, run
from orchestrator.process import exit_process
timing = {}
try:
    result = run(isolated=False, timing=timing, **json.loads(sys.argv[1]))
except LibcosimError as exc:
    print(exc, file=sys.stderr, flush=True)
    exit_process(3)
np.save(sys.argv[2], result)
print(timing["wall"], flush=True)
exit_process(0)
"""


def run(ssd: str | Path, step_size: float = STEP_SIZE, stop_time: float = STOP_TIME,
        record: Sequence[str] = DEFAULT_RECORD,
        overrides: Mapping[str, Mapping[str, float]] | None = None,
        quiet: bool = True, isolated: bool = True,
        timing: dict | None = None) -> np.ndarray:
    """Run one SSD of the unpacked package with libcosim and record Real variables.

    By default (``isolated``) libcosim runs in a child process. When its execution ends,
    libcosim unloads the FMUs' libraries, and pythonfmu 0.7 then leaves the host
    interpreter damaged for a later instance of the same FMUs in that process (seen: a
    segmentation fault in ``fmi2Instantiate`` of IRB6 by the orchestrator or fmpy after
    a libcosim run, "type object 'JointPlant' has no attribute '__mro__'"), which is how
    the comparisons use it.

    Parameters
    ----------
    ssd : str or Path
        The SSD file in the unpacked package (``.../cooperative/admittance_fref0.ssd``).
    step_size : float
        Communication step, s (converted to whole nanoseconds for libcosim).
    stop_time : float
        End, s: ``n = round(stop_time / step_size)`` steps from 0.
    record : sequence of str
        Glob patterns on ``component.variable`` (brackets literal).
    overrides : mapping, optional
        ``{component: {Real variable: value}}`` set as initial values (after the SSD's
        parameter bindings), e.g. :data:`scenarios.monolithic.NOISE_OFF`.
    quiet : bool
        Lower libcosim's log level to errors.
    isolated : bool
        Run in a child process (default); False runs in this one.
    timing : dict, optional
        Receives ``"wall"``: the seconds of the run itself (load, steps, unload), without
        the child's start.

    Returns
    -------
    numpy.ndarray
        Structured array, ``time`` (t_1 .. t_n) then ``<component>.<variable>``.

    Raises
    ------
    LibcosimError
        The SSD cannot be loaded, a pattern or override names nothing, or a step fails.
    """
    if isolated:
        return _run_child(ssd, timing, step_size=step_size, stop_time=stop_time,
                          record=list(record), overrides=overrides, quiet=quiet)
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    t0 = time.perf_counter()
    ssd = Path(ssd)
    if not ssd.is_file():
        raise LibcosimError(f"{ssd}: no such SSD file")
    step_ns = int(round(step_size * 1e9))
    if step_ns <= 0 or abs(step_ns - step_size * 1e9) > 1e-3:
        raise LibcosimError(f"step_size {step_size} s is not a positive whole number of ns")
    n_steps = int(round(stop_time / step_size))
    if quiet:
        log_output_level(CosimLogLevel.ERROR)
    try:
        execution = CosimExecution.from_ssp_file(str(ssd), step_size=step_ns)
    except AssertionError as exc:
        raise LibcosimError(f"{ssd}: libcosim cannot load it ({exc})") from None
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    variables = {name: {v.name.decode(): (v.reference, v.type)
                        for v in execution.slave_variables(index)}
                 for name, index in slaves.items()}
    for comp, values in (overrides or {}).items():
        if comp not in slaves:
            raise LibcosimError(f"{ssd}: overrides name component {comp!r}, not in the SSD")
        for var, value in values.items():
            if var not in variables[comp]:
                raise LibcosimError(f"{ssd}: component {comp!r} has no variable {var!r}")
            execution.real_initial_value(slaves[comp], variables[comp][var][0], float(value))
    columns: list[str] = []
    reads: dict[str, list[int]] = {}
    for glob in record:
        rx = _pattern(glob)
        hits = [(comp, var) for comp in slaves for var in variables[comp]
                if rx.match(f"{comp}.{var}")]
        if not hits:
            raise LibcosimError(f"{ssd}: record pattern {glob!r} matches no variable")
        for comp, var in hits:
            if f"{comp}.{var}" in columns:
                continue
            columns.append(f"{comp}.{var}")
            reads.setdefault(comp, []).append(variables[comp][var][0])
    order = list(reads)
    data = np.empty((n_steps, len(columns) + 1))
    for k in range(n_steps):
        if not execution.step(1):
            raise LibcosimError(f"{ssd}: libcosim step {k + 1} (t = {k * step_size:.6g} s) "
                                "failed; see libcosim's log (quiet=False)")
        row = [(k + 1) * step_ns * 1e-9]
        for comp in order:
            row.extend(observer.last_real_values(slaves[comp], reads[comp]))
        data[k] = row
    # Columns grouped per component in the order they were read.
    names = ["time"] + [f"{comp}.{var}" for comp in order for var in
                        [c.split(".", 1)[1] for c in columns if c.split(".", 1)[0] == comp]]
    result = np.empty(n_steps, dtype=[(c, "f8") for c in names])
    for j, c in enumerate(names):
        result[c] = data[:, j]
    del execution, observer  # libcosim unloads the FMUs now
    if timing is not None:
        timing["wall"] = time.perf_counter() - t0
    return result


def _run_child(ssd: str | Path, timing: dict | None, **kwargs) -> np.ndarray:
    """:func:`run` in a child process; its LibcosimError, or how it ended, re-raised here."""
    ssd = Path(ssd)
    with tempfile.TemporaryDirectory(prefix="libcosim_run_") as tmp:
        out = Path(tmp) / "result.npy"
        done = subprocess.run([sys.executable, "-c", _CHILD,
                               json.dumps({"ssd": str(ssd), **kwargs}), str(out)],
                              capture_output=True, text=True)
        if done.returncode == 3:
            raise LibcosimError(done.stderr.strip())
        if done.returncode != 0 or not out.is_file():
            tail = "\n".join(done.stderr.strip().splitlines()[-12:])
            raise LibcosimError(f"{ssd}: the libcosim process ended with status "
                                f"{done.returncode}:\n{tail}")
        if timing is not None:
            timing["wall"] = float(done.stdout.split()[-1])
        return np.load(out)
