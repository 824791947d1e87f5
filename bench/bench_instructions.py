"""Instructions per step of the default experiment: a figure the machine's load does not move.

The wall time of a run on a shared machine varies by a third from minute to minute (see
the README's speed notes), more than most changes to the stepping code gain. Valgrind's
callgrind counts the instructions a process executes, whatever the load. This bench runs
``orchestrator.run.run`` on an experiment of ``cooperative.ssp`` in a child process under
``valgrind --tool=callgrind``, once for one step and once for ``--stop-time`` (0.5 s: 500
steps of 1 ms), and prints the difference per step: the stepping loop's instructions,
every FMU's included, without what both runs do (the interpreter's start, imports,
loading, instantiation, initialization). It does so with the C step
(``orchestrator.native``; the child checks that it ran) and with the Python loop, and
prints their ratio; then with the C step and the FMUs' kernels in Python
(``ROBOTICS_PURE_PYTHON=1``, :mod:`robotics.compiled`; the child checks whether the
FMUs' ``robotics`` loaded the compiled module), and
that ratio; then, for the C step, where a step's instructions go: inside each
kind of FMI call (``callgrind_annotate --inclusive=yes``) and by code (the interpreter,
the FMU binaries, the compiled kernels, ctypes, numpy, the C library). Callgrind runs the
code some 50 times slower: about two minutes in all. A per-step figure depends a little on
the run's length (the first steps differ), so compare figures of the same ``--stop-time``.

Run: ``.venv/bin/python bench/bench_instructions.py [--ssd admittance_fref0_pulse.ssd]``.
Needs ``valgrind`` on the PATH (Debian: ``apt install valgrind``); without it, it says so
and measures nothing (exit status 0, so that ``make bench`` goes on). It prints figures,
nothing passes or fails; to compare two versions of the code, run it in each checkout
with the FMUs of each built from it (``make build``: the FMUs run the ``fmus/`` and
``robotics/`` code bundled in them, and the bench warns when the package is older than
those sources).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The child: one run, with the C step (checked to run) or with the Python loop; with the
#: FMUs' compiled kernels (checked to run) or, in mode "pure", with their Python code.
CHILD = """
import sys, warnings
from orchestrator import master, native
from orchestrator.errors import SspWarning
from orchestrator.run import run
warnings.simplefilter("ignore", SspWarning)
ssp, ssd, stop, mode = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
built = []
if mode == "python":
    master.Master._native_step = lambda self, ports, **options: None
else:
    if not native.available():
        sys.exit("the C step (orchestrator._jacobi) is missing or stale: pip install -e .")
    plan = master.Master._native_step
    master.Master._native_step = lambda self, ports, **o: built.append(plan(self, ports, **o)) \\
        or built[-1]
run(ssp, ssd=ssd, stop_time=stop, step_size=1e-3)
if mode != "python" and (not built or built[-1] is None):
    sys.exit("the run did not step with the C step")
kernels = getattr(sys.modules.get("robotics.irb2000"), "_C", None)
if mode == "c" and kernels is None:
    sys.exit("the FMUs did not use the compiled kernels (robotics._kernels): pip install -e .")
if mode == "pure" and kernels is not None:
    sys.exit("the FMUs used the compiled kernels although ROBOTICS_PURE_PYTHON=1")
from orchestrator.process import exit_process
exit_process(0)
"""

#: The child's environment: this checkout's code; no OpenBLAS threads (they spin a while
#: after a call, a count that varies with the load) and a fixed string hash (set and dict
#: orders), so that a run's count repeats to some 0.05 % (a per-step figure, the difference
#: of two runs, to about 0.6 %).
DETERMINISTIC = {"PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}

#: Groups of code by the file callgrind names (the last part of its path).
GROUPS = (("the Python interpreter", re.compile(r"^(python3[.\d]*|libpython.*)$")),
          ("ctypes and libffi", re.compile(r"^(_ctypes\..*|libffi\..*)$")),
          ("numpy", re.compile(r"^_multiarray_umath\..*$")),
          ("the FMUs' compiled kernels", re.compile(r"^_kernels\..*$")),
          ("the C and math libraries", re.compile(r"^(libc|libm)\.so.*$")))


def callgrind(ssp: Path, ssd: str, stop: float, mode: str, out: Path) -> int:
    """Instructions callgrind counts for one child run (its ``Collected`` line); its
    profile goes to ``out``."""
    done = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
         sys.executable, "-c", CHILD, str(ssp), ssd, repr(stop), mode],
        cwd=REPO, capture_output=True, text=True,
        env={**os.environ, **DETERMINISTIC,
             "ROBOTICS_PURE_PYTHON": "1" if mode == "pure" else ""})
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or found is None:
        raise RuntimeError(f"the {mode} run of {ssd} under callgrind failed "
                           f"({done.returncode}):\n{done.stderr[-2000:]}")
    return int(found.group(1))


def _annotate(profile: Path, inclusive: bool) -> list[tuple[int, str, str]]:
    """``(instructions, function, file)`` of every function of a callgrind profile."""
    text = subprocess.run(["callgrind_annotate", "--threshold=100",
                           f"--inclusive={'yes' if inclusive else 'no'}", str(profile)],
                          capture_output=True, text=True, check=True).stdout
    rows = []
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) \([\s\d.]+%\)\s+(?!=>)(.*?) \[(.*)\]\s*$", line)
        if m:
            rows.append((int(m.group(1).replace(",", "")), m.group(2), m.group(3)))
    return rows


def split(short: Path, long: Path, steps: int) -> list[str]:
    """Where a step's instructions go: ``long`` minus ``short`` per step, by FMI call
    (inclusive, over every FMU) and by code (exclusive, grouped by file)."""
    calls: Counter = Counter()
    code: Counter = Counter()
    for profile, sign in ((long, 1), (short, -1)):
        for n, function, _ in _annotate(profile, inclusive=True):
            name = function.rpartition(":")[2]
            if name in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetInteger",
                        "fmi2SetInteger", "fmi2GetBoolean", "fmi2SetBoolean"):
                calls[name] += sign * n
        for n, _, file in _annotate(profile, inclusive=False):
            base = Path(file).name
            group = next((label for label, pattern in GROUPS if pattern.match(base)),
                         "the FMU binaries (pythonfmu's C++)" if "/binaries/" in file
                         else "other")
            code[group] += sign * n
    total = sum(code.values()) / steps
    inside = sum(calls.values()) / steps
    lines = [f"  where a step goes (C step): {total / 1e3:.1f}k in all, of which "
             f"{inside / 1e3:.1f}k inside the FMI calls and {(total - inside) / 1e3:.1f}k "
             f"({100 * (total - inside) / total:.1f} %) the orchestrator's own"]
    lines += [f"    {name:16s} {n / steps / 1e3:8.1f}k" for name, n in calls.most_common()]
    lines.append("    by code:")
    lines += [f"    {group:36s} {n / steps / 1e3:8.1f}k  {100 * n / steps / total:5.1f} %"
              for group, n in code.most_common()]
    return lines


def _stale(ssp: Path) -> bool:
    """The package is older than a source the FMUs bundle."""
    sources = [p for folder in ("fmus", "robotics") for p in (REPO / folder).rglob("*.py")]
    return any(p.stat().st_mtime > ssp.stat().st_mtime for p in sources)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=REPO / "build/ssp/cooperative.ssp",
                        help="the package (default build/ssp/cooperative.ssp: make build)")
    parser.add_argument("--ssd", default="admittance_fref0_pulse.ssd")
    parser.add_argument("--stop-time", type=float, default=0.5,
                        help="the longer run's stop time, s (default 0.5; at least 0.002)")
    args = parser.parse_args(argv)
    steps = round(args.stop_time / 1e-3)
    if steps < 2:
        parser.error(f"--stop-time {args.stop_time}: the longer run needs 2 steps or more")
    ssp = args.ssp.resolve()
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print("valgrind is not on the PATH: no instruction counts (Debian: apt install "
              "valgrind)")
        return 0
    if not ssp.is_file():
        print(f"{ssp}: no such package (make build writes it)")
        return 1
    if _stale(ssp):
        print(f"warning: {ssp} is older than fmus/ or robotics/: its FMUs run older code "
              "(make build)")
    print(f"instructions of {args.ssd}, 1 ms steps, by callgrind ({sys.executable}); "
          f"per step: (run of {steps} steps - run of 1 step) / {steps - 1}")
    per_step = {}
    with tempfile.TemporaryDirectory(prefix="bench_instructions_") as tmp:
        for mode, label in (("c", "C step (orchestrator.native)"), ("python", "Python loop"),
                            ("pure", "C step, the FMUs' Python kernels")):
            profiles = (Path(tmp) / f"{mode}.short", Path(tmp) / f"{mode}.long")
            short = callgrind(ssp, args.ssd, 1e-3, mode, profiles[0])
            long = callgrind(ssp, args.ssd, args.stop_time, mode, profiles[1])
            per_step[mode] = (long - short) / (steps - 1)
            print(f"  {label:32s} {per_step[mode] / 1e3:9.1f}k a step   (a 1-step run: "
                  f"{short / 1e6:,.0f} M, the interpreter's start included)")
            if mode == "c":
                split_lines = split(*profiles, steps - 1)
        print(f"  C step / Python loop: {per_step['c'] / per_step['python']:.3f}; compiled "
              f"kernels / their Python code: {per_step['c'] / per_step['pure']:.3f}")
        print("\n".join(split_lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
