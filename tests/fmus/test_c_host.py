"""Every FMU of the project in a plain C FMI 2.0 host, as the FMU Compliance Checker runs it.

``c_host/fmi2host.c`` is a minimal C99 co-simulation master (dlopen, dlsym, instantiate,
initialize, fixed steps, fmi2GetReal of the outputs, terminate, free, dlclose). It runs
each FMU's DefaultExperiment in a subprocess with the environment a C host needs
(:func:`c_host_env`), and its CSV must equal fmpy's ``simulate_fmu`` of the same FMU with
the same step and start values (both give the same doubles), and the process must exit with
status 0 after the host's last line: no abort at exit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmu_testing import SCRIPTS

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc to compile the C host")

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi2host.c"
#: pythonfmu 0.7 on Linux writes to freed memory at process exit (its static
#: ``std::shared_ptr<PyState>`` is destroyed by the C++ exit handlers, then assigned again by
#: the library's destructor; pythonfmu issue #229). Whether the process then aborts depends
#: on the heap layout; with every chunk of that size kept in glibc's per-thread cache the
#: stray write only hits the cache's key and is harmless. fmus/README.md: "A C host".
EXIT_WORKAROUND = {"GLIBC_TUNABLES": "glibc.malloc.tcache_count=65535"}


def libpython() -> Path:
    """The shared libpython of this interpreter: LIBDIR/INSTSONAME, as the READMEs give it
    (the soname, which the runtime package has without the development files), else
    LIBDIR/LDLIBRARY."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and ".so" in name and (Path(libdir) / name).is_file():  # not a static .a
            return Path(libdir) / name
    pytest.fail(f"this Python ({sys.executable}) has no shared libpython in {libdir!r}: "
                "a C host cannot load a pythonfmu FMU with it (build Python with --enable-shared)")


def c_host_env(preload: bool = True) -> dict[str, str]:
    """The environment of a C host running our FMUs (fmus/README.md, "A C host"):

    * ``LD_PRELOAD``: the shared libpython (the FMU binaries do not link it);
    * ``PYTHONHOME``: this Python's base installation, so that the interpreter pythonfmu
      starts uses the standard library of that libpython (without it, it takes the one of
      whichever ``python3`` comes first on ``PATH``);
    * ``PYTHONPATH``: this environment's site-packages (numpy), which an interpreter started
      from its base installation does not see;
    * :data:`EXIT_WORKAROUND`.
    """
    env = dict(os.environ)
    home = dict.fromkeys([sys.base_prefix, sys.base_exec_prefix])
    env["PYTHONHOME"] = os.pathsep.join(home)
    site = dict.fromkeys([sysconfig.get_path("purelib"), sysconfig.get_path("platlib")])
    env["PYTHONPATH"] = os.pathsep.join(site)
    env.update(EXIT_WORKAROUND)
    if preload:
        env["LD_PRELOAD"] = " ".join(filter(None, [str(libpython()), env.get("LD_PRELOAD")]))
    else:
        env.pop("LD_PRELOAD", None)
    return env


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """fmi2host compiled against fmpy's FMI 2.0 headers."""
    exe = tmp_path_factory.mktemp("c_host") / "fmi2host"
    headers = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run(["gcc", "-std=c99", "-O1", "-Wall", "-Wextra", "-pedantic",
                           f"-I{headers}", str(HOST_SOURCE), "-o", str(exe), "-ldl", "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, f"cannot compile {HOST_SOURCE.name}:\n{proc.stderr}"
    assert proc.stderr == "", f"warnings compiling {HOST_SOURCE.name}:\n{proc.stderr}"
    return exe


def run_host(host: Path, unzip_dir: Path, md, stop: float, step: float, vrs, env):
    return subprocess.run([str(host), str(unzip_dir), md.coSimulation.modelIdentifier, md.guid,
                           repr(stop), repr(step), *map(str, vrs)],
                          capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.parametrize("model", sorted(SCRIPTS))
def test_c_host_equals_fmpy(model, host, unzipped):
    unzip_dir = unzipped(model)
    md = read_model_description(str(unzip_dir))
    stop, step = float(md.defaultExperiment.stopTime), float(md.defaultExperiment.stepSize)
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs and {v.type for v in outputs} == {"Real"}, f"{model}: fmi2host reads Reals"

    proc = run_host(host, unzip_dir, md, stop, step, [v.valueReference for v in outputs],
                    c_host_env())
    assert proc.returncode == 0, (f"{model}: fmi2host exited with {proc.returncode}\n"
                                  f"{proc.stderr[-3000:]}")
    log = proc.stderr.splitlines()
    assert log and log[-1] == "fmi2host: done", f"{model}: output after the end:\n{log[-5:]}"
    assert not [line for line in log if line.startswith(("[fmi2Error]", "[fmi2Fatal]"))], log

    lines = proc.stdout.splitlines()
    assert lines[0].split(",") == ["time", *[f"vr{v.valueReference}" for v in outputs]]
    c_rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])

    # fmpy: the same folder (extracted once per session), grid, step and start values.
    ref = simulate_fmu(str(unzip_dir), model_description=md, stop_time=stop,
                       output_interval=step, output=[v.name for v in outputs])
    expected = np.column_stack([ref["time"], *[ref[v.name] for v in outputs]])
    assert c_rows.shape == expected.shape == (round(stop / step) + 1, len(outputs) + 1)
    np.testing.assert_array_equal(c_rows[:, 0], expected[:, 0])
    diff = np.abs(c_rows[:, 1:] - expected[:, 1:])
    worst = np.unravel_index(np.argmax(diff), diff.shape)
    assert diff.max() <= 1e-12, (f"{model}: {outputs[worst[1]].name} at t = "
                                 f"{expected[worst[0], 0]}: C {c_rows[worst[0], worst[1] + 1]!r}"
                                 f" fmpy {expected[worst[0], worst[1] + 1]!r}")


def test_without_libpython_the_fmu_does_not_load(host, unzipped):
    """No libpython in the process: dlopen fails at once and names the missing symbol (the
    FMU binaries do not link libpython; fmuCheck reports the same dlopen error)."""
    unzip_dir = unzipped("Signals")
    md = read_model_description(str(unzip_dir))
    proc = run_host(host, unzip_dir, md, 0.1, 0.01, [], c_host_env(preload=False))
    assert proc.returncode == 1, proc
    assert "cannot load" in proc.stderr and "undefined symbol: _Py" in proc.stderr, proc.stderr


def test_no_fmu_imports_scipy(unzipped):
    """No FMU brings scipy into its host: IRB6 and Trajectory read the trajectory table
    through robotics.trajectory, which must not import the LP solvers' scipy. (scipy's
    _uarray module frees an object still in use when a C host's embedded interpreter is
    finalized at exit: a crash after the last step, seen with Trajectory and IRB6.)"""
    folders = [str(unzipped(model)) for model in sorted(SCRIPTS)]
    code = ("import sys\nfrom fmpy import simulate_fmu\n"
            "for folder in sys.argv[1:]:\n"
            "    simulate_fmu(folder, stop_time=0.02, output_interval=0.01)\n"
            "print(*sorted(m for m in sys.modules if m.partition('.')[0] == 'scipy'))\n"
            # Past pythonfmu 0.7's write to freed memory at exit, which can abort a process
            # that ran its FMUs ('corrupted double-linked list', README "Known limits").
            "from orchestrator.process import exit_process\nexit_process(0)\n")
    proc = subprocess.run([sys.executable, "-c", code, *folders], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    scipy_modules = proc.stdout.split()
    assert not scipy_modules, (f"{len(scipy_modules)} scipy modules in the FMUs' process: "
                               f"{' '.join(scipy_modules[:5])} ...")
