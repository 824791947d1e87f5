"""exit_process: Python's exit work runs, the native teardown of loaded libraries does not
(where pythonfmu 0.7 uses freed memory, :mod:`orchestrator.process`)."""

from __future__ import annotations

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
