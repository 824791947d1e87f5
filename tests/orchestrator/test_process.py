"""exit_process: Python's exit work runs, the native teardown of loaded libraries does not
(where pythonfmu 0.7 uses freed memory, :mod:`orchestrator.process`)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import pytest

DESTRUCTOR = r"""
#include <stdio.h>
__attribute__((destructor)) static void teardown(void) { fputs("native teardown\n", stderr); }
int answer(void) { return 42; }
"""

SCRIPT = """
import atexit, ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
assert lib.answer() == 42
atexit.register(lambda: print("atexit ran", flush=True))
print("no newline yet", end="")
if sys.argv[2] == "exit_process":
    from orchestrator.process import exit_process
    exit_process(3)
sys.exit(3)
"""


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None or sys.platform != "linux":
        pytest.skip("no C compiler here")
    folder = tmp_path_factory.mktemp("lib")
    (folder / "d.c").write_text(DESTRUCTOR)
    subprocess.run([cc, "-shared", "-fPIC", "-o", str(folder / "libd.so"), str(folder / "d.c")],
                   check=True)
    return folder / "libd.so"


@pytest.mark.parametrize("how", ["sys.exit", "exit_process"])
def test_exit_process_skips_only_the_native_teardown(library, how):
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(SCRIPT), str(library), how],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3
    assert proc.stdout == "no newline yetatexit ran\n"  # flushed, atexit handlers run
    # The library's destructor: run by a normal exit, skipped by exit_process.
    assert ("native teardown" in proc.stderr) == (how == "sys.exit"), proc.stderr


def test_exit_process_joins_threads_and_flushes_c_stdio(tmp_path):
    script = textwrap.dedent("""
        import ctypes, threading, time
        from orchestrator.process import exit_process
        def late():
            time.sleep(0.2)
            print("thread done", flush=True)
        threading.Thread(target=late).start()
        ctypes.CDLL(None).printf(b"from C\\n")
        exit_process(0)
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr
    assert sorted(proc.stdout.splitlines()) == ["from C", "thread done"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_exit_process_reports_output_it_could_not_write():
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-c", "from orchestrator.process import "
                               "exit_process; print('x' * 100); exit_process(0)"],
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=60,
                              env=env)
    assert proc.returncode == 120  # as Python's own exit
    assert "No space left on device" in proc.stderr
