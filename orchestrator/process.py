"""Ending a process that has loaded FMU libraries, around a pythonfmu bug.

The binary of pythonfmu 0.7, inside every FMU built with it (ours included), uses freed
memory in its exit-time teardown: the C++ exit handlers free the Python state it holds in
a static ``std::shared_ptr``, then its library destructor ``finalizePythonInterpreter``
reads and resets that pointer (valgrind shows the invalid access in every process that
loaded such an FMU, Python hosts included; pythonfmu issue #229). Depending on the heap
layout the process then aborts after all its work is done, with ``corrupted
double-linked list`` or ``free(): corrupted unsorted chunks`` and exit status 134: seen
once in seven runs of ``bench/bench_experiments.py --whole-run-only``, and every time
for some FMUs in a plain C host (``fmus/README.md``, "A C host").

:func:`exit_process` ends the process without that native teardown. The command-line
tools of the project (``orchestrator``, ``python -m scenarios``, the benchmarks) and the
test session end with it. A script of your own that runs FMUs can end with it too, or
run with ``GLIBC_TUNABLES=glibc.malloc.tcache_count=65535``, which keeps the freed block
where the stray access is harmless.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
from typing import NoReturn

__all__ = ["exit_process", "spawn_deaf"]

#: The signals a helper process (a worker, the CSV writer) leaves to the master.
MASTER_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


def spawn_deaf(args, **popen_kwargs) -> subprocess.Popen:
    """``subprocess.Popen(args)`` for a helper that ignores SIGINT and SIGTERM from its
    first instruction: they are blocked in this thread around the call, the child inherits
    the mask, and the child sets them to ``SIG_IGN`` and then unblocks them
    (:func:`ignore_master_signals`; a signal that came meanwhile is discarded). A Ctrl-C
    to the terminal's process group, while the child still starts (imports numpy, say),
    would otherwise kill it; the master gets the signal and ends its helpers in order.
    The child stays in the master's process group, so Ctrl-Z stops it with the master.
    """
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, MASTER_SIGNALS)
    try:
        return subprocess.Popen(args, **popen_kwargs)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def how_ended(code: int) -> str:
    """How a child process ended, from its return code: ``was killed by SIGKILL`` or
    ``exited with status 1``."""
    if code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with status {code}"


def ignore_master_signals() -> None:
    """In a child of :func:`spawn_deaf`: ignore SIGINT and SIGTERM, then unblock them."""
    for sig in MASTER_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, MASTER_SIGNALS)


def exit_process(code: int | None = 0) -> NoReturn:
    """Do Python's own exit work, then end the process with ``code`` at once.

    As at a normal exit: the non-daemon threads are joined, the ``atexit`` handlers run
    (the orchestrator's extracted FMU folders are removed, logging is flushed, child
    processes are joined), the Python streams and the C ``stdio`` buffers (an FMU's
    ``printf``) are flushed. Then :func:`os._exit` skips the C-level exit handlers and
    library destructors where pythonfmu's teardown would run. A stream that cannot be
    flushed (disk full) is reported on stderr and the status becomes 120, as Python
    does; a closed pipe on stdout (``| head``) is not an error. Open files of your own
    are not closed for you: close them first.

    Parameters
    ----------
    code : int or None
        Exit status (None is 0, as for :func:`sys.exit`).
    """
    status = int(code or 0)
    try:
        skip = {threading.main_thread(), threading.current_thread()}
        for thread in threading.enumerate():
            if thread not in skip and not thread.daemon:
                thread.join()
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BrokenPipeError:
                pass
            except (OSError, ValueError) as exc:  # disk full; a closed stream
                if status == 0:
                    status = 120
                with contextlib.suppress(Exception):
                    name = getattr(stream, "name", "a standard stream")
                    os.write(2, f"Exception ignored flushing {name}: {exc}\n".encode())
        with contextlib.suppress(Exception):
            ctypes.CDLL(None).fflush(None)
        os._exit(status)
