"""Instructions per step of the default experiment: a figure the machine's load does not move.

The wall time of a run on a shared machine varies by a third from minute to minute (see
the README's speed notes), more than most changes to the stepping code gain. Valgrind's
callgrind counts the instructions a process executes, whatever the load. This bench runs
``orchestrator.run.run`` on an experiment of ``cooperative.ssp`` in a child process under
``valgrind --tool=callgrind``, once for one step and once for ``--stop-time`` (0.5 s: 500
steps of 1 ms), and prints the difference per step: the stepping loop's instructions,
every FMU's included, without the set-up (loading, instantiation, initialization), which
it prints apart. It does so with the C step (``orchestrator.native``) and with the Python
loop, and prints their ratio. Callgrind runs the code some 50 times slower: about a
minute in all.

Run: ``.venv/bin/python bench/bench_instructions.py [--ssd admittance_fref0_pulse.ssd]``.
Needs ``valgrind`` on the PATH (Debian: ``apt install valgrind``); it says so when it is
missing. It prints figures, nothing passes or fails; to compare two versions of the code,
run it in each checkout (the FMUs of each built from it: ``make build``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The child: one run, with the C step or with the Python loop.
CHILD = """
import sys, warnings
from orchestrator import master
from orchestrator.errors import SspWarning
from orchestrator.run import run
warnings.simplefilter("ignore", SspWarning)
ssp, ssd, stop, mode = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
if mode == "python":
    master.Master._native_step = lambda self, ports, **options: None
run(ssp, ssd=ssd, stop_time=stop, step_size=1e-3)
from orchestrator.process import exit_process
exit_process(0)
"""


#: The child's environment: this checkout's code; no OpenBLAS threads (they spin a while
#: after a call, a count that varies with the load) and a fixed string hash (set and dict
#: orders), so that repeated counts agree to some 0.05 %.
DETERMINISTIC = {"PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}


def instructions(ssp: Path, ssd: str, stop: float, mode: str) -> int:
    """Instructions callgrind counts for one child run (its ``Collected`` line)."""
    with tempfile.TemporaryDirectory(prefix="bench_instructions_") as tmp:
        done = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/out",
             sys.executable, "-c", CHILD, str(ssp), ssd, repr(stop), mode],
            cwd=REPO, capture_output=True, text=True, env={**os.environ, **DETERMINISTIC})
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or found is None:
        raise RuntimeError(f"the {mode} run of {ssd} under callgrind failed "
                           f"({done.returncode}):\n{done.stderr[-2000:]}")
    return int(found.group(1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=REPO / "build/ssp/cooperative.ssp",
                        help="the package (default build/ssp/cooperative.ssp: make build)")
    parser.add_argument("--ssd", default="admittance_fref0_pulse.ssd")
    parser.add_argument("--stop-time", type=float, default=0.5,
                        help="the longer run's stop time, s (default 0.5)")
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind is not on the PATH: no instruction counts (Debian: apt install "
              "valgrind)")
        return 0
    if not args.ssp.is_file():
        print(f"{args.ssp}: no such package (make build writes it)")
        return 1
    steps = round(args.stop_time / 1e-3)
    print(f"instructions of {args.ssd}, 1 ms steps, by callgrind ({sys.executable}); "
          f"per step: (run of {steps} steps - run of 1 step) / {steps - 1}")
    per_step = {}
    for mode, label in (("c", "C step (orchestrator.native)"), ("python", "Python loop")):
        short = instructions(args.ssp, args.ssd, 1e-3, mode)
        long = instructions(args.ssp, args.ssd, args.stop_time, mode)
        per_step[mode] = (long - short) / (steps - 1)
        print(f"  {label:30s} {per_step[mode] / 1e3:9.1f} k a step   "
              f"(a 1-step run: {short / 1e6:,.0f} M, the interpreter's start included)")
    print(f"  C step / Python loop: {per_step['c'] / per_step['python']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
