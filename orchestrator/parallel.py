"""Jacobi steps in parallel: components placed in worker processes (``--jobs N``).

In a Jacobi step every component reads the outputs of ``t_k``, so the components can
step at the same time. Python (pythonfmu) FMUs run their code under the interpreter
lock of the process that loads them, so threads do not help them; processes do. With
``jobs = N`` the master keeps process 0 (itself) and starts ``N - 1`` worker processes;
each component lives, from ``fmi2Instantiate`` to ``fmi2FreeInstance``, in the process
its placement names.

How a worker is driven:

- Set-up, initialization and teardown (``fmi2SetupExperiment``, parameters,
  initialization passes, ``fmi2Terminate``, ``fmi2FreeInstance``, the FMU log): one
  request and one reply each over a socket (:class:`ProxySlave` implements the master's
  :class:`~orchestrator.master.Slave` protocol this way).
- The master's value and input buffers live in one shared memory block that every
  worker maps; a worker's gathers, ``fmi2Set*`` and ``fmi2Get*`` read and write it
  directly. There are two value buffers: step ``k`` reads the outputs step ``k - 1``
  wrote into one and writes its own into the other, so no process waits for another
  to copy values, and the master records row ``k`` (the outputs of step ``k - 1``)
  while step ``k`` runs.
- The stepping loop: the master writes ``t``, ``h`` and which buffer to read into a
  worker's control block and bumps its sequence number; the worker, spinning on that
  number, gathers its components' inputs and runs their ``fmi2Set*``, ``fmi2DoStep``,
  ``fmi2Get*`` (the order of the sequential Jacobi step) while the master does the same
  for its own, then writes its status and the number back. A worker waiting for a step
  spins (yielding the CPU to other processes after about 0.1 ms), so each process of
  the run keeps a core busy while it runs.

The results are those of the sequential Jacobi master to the bit: each component gets
the same calls with the same values; only calls of different components overlap.

Failures: an FMU's status above ``fmi2Warning`` in a worker is reported like one in the
master (component, FMI function, time, log). When components fail in one step in
several processes, each is marked failed (an fmi2Fatal one is then abandoned, not
freed) and the first in the sequential step's order (set, step, get; component order)
is reported. A worker that dies (a crash in an FMU) ends the run with a
:class:`~orchestrator.errors.SimulationError` naming its components, how it ended and
the step, with the last lines its FMUs logged (kept in memory it shares with the master,
:class:`LogTail`); the rows before are kept. Workers ignore SIGINT and SIGTERM from
their start (:func:`orchestrator.process.spawn_deaf`): the master's stop request ends
the run and then the workers;
a step still running when a second Ctrl-C cuts the loop gets :data:`_TEARDOWN_TIMEOUT`
seconds before its worker is killed. A worker whose master dies ends too: on Linux the
kernel kills it at once (``PR_SET_PDEATHSIG``), even in the middle of an FMU call;
elsewhere it frees its FMUs and exits when its stepping loop or its socket notices. (The
kernel ties this to the thread that started the worker: an idle pool serves only runs of
that thread, see :meth:`WorkerPool.take`.)

POSIX on x86-64 only: file descriptors are passed to the workers, and the control
block's handshake relies on x86-64 keeping stores in order and making them visible to
every core in that order (a worker reads, after the master's post, the outputs another
worker wrote before answering the step before; refused elsewhere).
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import gc
import mmap
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time as _time
import traceback
from collections.abc import Callable, Mapping, Sequence
from multiprocessing.connection import Connection
from multiprocessing.reduction import recv_handle, send_handle
from pathlib import Path

import numpy as np

from orchestrator.build import (
    _LIVE,
    BUFFER_DTYPES,
    FMI2_FATAL,
    FmuSlave,
    fmu_identity,
    mirror_log,
)
from orchestrator.errors import PlacementError, SimulationError, SspError
from orchestrator.native import JacobiStep
from orchestrator.process import how_ended, ignore_master_signals, spawn_deaf
from orchestrator.transfer import gather_call

__all__ = ["WorkerPool", "close_idle_pools", "ProxySlave", "RemoteCall", "WorkerError",
           "PlacementError", "place", "balance", "format_timing", "worker_main", "STEP",
           "STEP_B", "RAISED"]

# Control block of one worker: int64 slots, then float64 slots.
_SEQ, _CMD, _DONE, _STATUS, _INDEX = range(5)
_T, _H = 6, 7
_CONTROL_BYTES = 64
#: Bytes of a worker's FMU log kept, after its control block in the same shared mapping,
#: for the master to quote when the worker crashes (:class:`LogTail`).
_LOG_TAIL_BYTES = 16 * 1024
_MAPPED_BYTES = _CONTROL_BYTES + 16 + _LOG_TAIL_BYTES
#: Commands: a step reading the first value buffer (writing the second), leave the
#: stepping loop, a step reading the second buffer (see Master._run_parallel).
STEP, _LEAVE, STEP_B = 1, 2, 3
#: Status slot value of a step whose call raised (:meth:`_Worker.raised` gives it).
RAISED = -1
#: Spins before a waiting process starts yielding the CPU, and between liveness checks.
_SPINS_BEFORE_YIELD = 2000
_SPINS_PER_CHECK = 4096
#: Seconds a worker gets to exit after the master asked it to, and to finish a step still
#: running when a run is stopped (a second Ctrl-C) or ends in an error.
_EXIT_TIMEOUT = 10.0
_TEARDOWN_TIMEOUT = 5.0
#: Seconds a worker's component gets for fmi2Terminate and for fmi2FreeInstance before
#: its worker is killed and the call reported (an FMU may write its files there).
TEARDOWN_CALL_TIMEOUT = 60.0
_ALIGN = 64
#: Seconds an idle worker (its run over, kept for the next run of this process, see
#: :meth:`WorkerPool.take`) waits for that run before it exits.
IDLE_TIMEOUT = 60.0


def place(components: Sequence[str], jobs: int,
          placement: Mapping[str, int] | None = None) -> dict[str, int]:
    """Process of every component: ``placement`` where given, the others dealt out in
    order, starting with the last worker and ending with the master (process 0), which
    also does the master's own work.

    Raises
    ------
    ValueError
        ``jobs < 1``.
    PlacementError
        Every unknown component and process number outside ``0..jobs-1``, together.
    """
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    placement = dict(placement or {})
    problems = [f"--place {name}={k}: no component {name!r} (components: "
                f"{', '.join(components)})" for name, k in placement.items()
                if name not in components]
    problems += [f"--place {name}={k}: process {k} is not in 0..{jobs - 1} (--jobs {jobs})"
                 for name, k in placement.items() if not 0 <= k < jobs]
    if problems:
        raise PlacementError("; ".join(problems))
    result = {}
    turn = 0
    for name in components:
        if name in placement:
            result[name] = placement[name]
        else:
            result[name] = (jobs - 1 - turn) % jobs
            turn += 1
    return result


def balance(costs: Mapping[str, float], jobs: int, own: float = 0.0) -> dict[str, int]:
    """A placement of components with the given costs on ``jobs`` processes: the most
    costly first, each on the process with the least so far (process 0 starting at
    ``own``, the orchestrator's work); ties go to the lower process."""
    load = [own] + [0.0] * (jobs - 1)
    result = {}
    for name in sorted(costs, key=lambda n: -costs[n]):
        k = min(range(jobs), key=lambda j: load[j])
        result[name] = k
        load[k] += costs[name]
    return {name: result[name] for name in costs}


def format_timing(timing: Mapping, jobs: int) -> str:
    """The report of ``run(..., timing=...)``: microseconds per step per component and
    process, and the placement :func:`balance` suggests for ``jobs`` processes (2 when
    the run had one)."""
    seconds, steps, process = timing["seconds"], max(timing["steps"], 1), timing["process"]
    per_step = {name: 1e6 * seconds[name] / steps for name in process}
    own = 1e6 * seconds["(orchestrator)"] / steps
    lines = [f"timing: {steps} steps, stepping {seconds['(stepping)']:.3f} s = "
             f"{1e6 * seconds['(stepping)'] / steps:.1f} us per step; us per step in "
             "each component's FMI calls and input gathers:"]
    for k in sorted(set(process.values())):
        mine = [n for n in process if process[n] == k]
        total = sum(per_step[n] for n in mine) + (own if k == 0 else 0.0)
        lines.append(f"  process {k}: {total:.1f}")
        if k == 0:
            lines.append(f"    {'(orchestrator: rows, observers)':34s} {own:8.1f}")
        for name in sorted(mine, key=lambda n: -per_step[n]):
            lines.append(f"    {name:34s} {per_step[name]:8.1f}")
    target = jobs if jobs > 1 else 2
    suggestion = balance(per_step, target, own)
    lines.append(f"balanced for --jobs {target}: " + " ".join(
        f"--place {name}={k}" for name, k in suggestion.items()))
    return "\n".join(lines)


class WorkerError(Exception):
    """A Python exception inside a worker's call, for the master to report: ``type_name``
    is the exception's class name, ``str()`` its message."""

    def __init__(self, type_name: str, message: str):
        super().__init__(message)
        self.type_name = type_name


def _shared_fd(size: int, name: str) -> int:
    """A file descriptor of ``size`` zero bytes to map in several processes: anonymous
    memory where the system has it (Linux ``memfd_create``), else an unlinked temporary
    file."""
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create(name)
    else:
        handle, path = tempfile.mkstemp(prefix=f"{name}_")
        os.unlink(path)
        fd = handle
    try:
        os.ftruncate(fd, size)
    except BaseException:
        os.close(fd)
        raise
    return fd


#: The FMI function behind each slave method a request runs (for messages).
_FMI_NAMES = {"setup_experiment": "fmi2SetupExperiment",
              "enter_initialization_mode": "fmi2EnterInitializationMode",
              "exit_initialization_mode": "fmi2ExitInitializationMode",
              "terminate": "fmi2Terminate", "set_values": "fmi2Set* (parameters)"}


class LogTail:
    """The last lines of a log, in ``buffer`` (a mapping another process may share).

    Layout from ``offset``: the number of bytes ever written and where the oldest line
    the ring still holds whole starts (two int64), then a ring of the rest of the buffer
    holding the last lines, each ``\n``-terminated. A worker writes each message of its
    FMUs as it arrives (:func:`orchestrator.build.mirror_log`), so its master can read
    them after the worker crashed, the messages since its last request included. A line
    longer than a quarter of the ring is cut (on a character's boundary).
    """

    def __init__(self, buffer: mmap.mmap, offset: int):
        self.buffer = buffer
        self.start = offset + 16
        self.size = len(buffer) - self.start
        self.header = memoryview(buffer)[offset:offset + 16].cast("q")  # written, oldest
        self._starts: collections.deque[int] = collections.deque()  # the writer's

    def write(self, line: str) -> None:
        data = line.replace("\n", " ").encode("utf-8", "replace")
        if len(data) > self.size // 4:
            data = data[:self.size // 4].decode("utf-8", "ignore").encode("utf-8")
        data += b"\n"
        total = self.header[0]
        at = total % self.size
        first = min(len(data), self.size - at)
        self.buffer[self.start + at:self.start + at + first] = data[:first]
        if first < len(data):
            self.buffer[self.start:self.start + len(data) - first] = data[first:]
        self._starts.append(total)
        while self._starts[0] < total + len(data) - self.size:  # overwritten in part
            self._starts.popleft()
        self.header[1] = self._starts[0]
        self.header[0] = total + len(data)

    def lines(self, since: int = 0) -> list[str]:
        """The whole lines kept of those written after ``since`` bytes."""
        total, oldest = self.header[0], self.header[1]
        begin = max(since, oldest)
        if begin >= total:
            return []
        at, end = begin % self.size, total % self.size
        if at < end:
            data = self.buffer[self.start + at:self.start + end]
        else:
            data = (self.buffer[self.start + at:self.start + self.size]
                    + self.buffer[self.start:self.start + end])
        return data.decode("utf-8", "replace").splitlines()

    @property
    def written(self) -> int:
        """Bytes written so far (a mark for :meth:`lines`)."""
        return self.header[0]

    def release(self) -> None:
        self.header.release()


class _Worker:
    """One worker process: its socket, its control block and its components.

    Requests and their replies go in order over the socket; ``pending`` counts replies
    not read yet. A request or reply cut in the middle (an exception while sending or
    receiving) leaves the stream unusable: the worker is then killed at once. The
    stepping loop: :meth:`post` a step, :meth:`wait` for it; :meth:`leave` first waits
    for a step still outstanding, so that the worker never misses a command.
    """

    def __init__(self, index: int):
        self.index = index
        self.components: list[str] = []
        self.creating: list[str] = []  # components whose creation reply is not read yet
        self.seq = 0
        self.pending = 0
        self.hot = False
        self.outstanding = False
        self.last_command = 0
        self.broken = False
        #: Seconds a request went unanswered before the worker was killed, if it was.
        self._silent_for: float | None = None
        self.last_t = 0.0
        self.dead: str | None = None
        self.process = None
        ours, theirs = socket.socketpair()
        control = _shared_fd(_MAPPED_BYTES, "orchestrator_control")
        try:
            root = str(Path(__file__).resolve().parent.parent)
            env = dict(os.environ)
            env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
            code = ("from orchestrator.parallel import worker_main; "
                    f"worker_main({theirs.fileno()}, {control}, {os.getpid()})")
            # Deaf to a Ctrl-C or SIGTERM sent to the master's group (a terminal,
            # `timeout`) from its start: the master gets it and ends the worker.
            self.process = spawn_deaf(
                [sys.executable, "-c", code], pass_fds=(theirs.fileno(), control),
                stdin=subprocess.DEVNULL, env=env)
            self._map = mmap.mmap(control, _MAPPED_BYTES)
            self.conn = Connection(ours.detach())
        except BaseException:
            ours.close()
            if self.process is not None:
                self.process.kill()
                self.process.wait()
            raise
        finally:
            theirs.close()
            os.close(control)
        self.ints = memoryview(self._map)[:_CONTROL_BYTES].cast("q")
        self.floats = memoryview(self._map)[:_CONTROL_BYTES].cast("d")
        self.log = LogTail(self._map, _CONTROL_BYTES)
        self.log_since = 0  # where the log of the current run starts

    # -- requests -----------------------------------------------------------------------
    def send(self, *message) -> None:
        """Send a request whose reply is read later (by :meth:`collect`)."""
        if self.dead is not None or self.broken:
            raise self._died()
        self.broken = True  # until the message and its bookkeeping are complete
        try:
            self.conn.send(message)
        except OSError:
            self.broken = False
            raise self._died() from None
        self.pending += 1
        self.broken = False

    def _recv(self, timeout: float | None = None):
        if self.dead is not None or self.broken:
            raise self._died()
        try:  # an interrupt while polling consumes nothing: the stream stays usable
            ready = self.conn.poll(timeout)
        except (EOFError, OSError):
            raise self._died() from None
        if not ready:
            self.broken = True
            self._silent_for = timeout
            raise self._died()
        self.broken = True  # until the message and its bookkeeping are complete
        try:
            message = self.conn.recv()
        except (EOFError, OSError):
            self.broken = False
            raise self._died() from None
        self.pending -= 1
        self.broken = False
        return message

    @staticmethod
    def _value(message):
        kind, value = message
        if kind == "simulation":
            text, component, log = value
            raise SimulationError(text, component=component, log=log)
        if kind == "error":
            raise WorkerError(*value)
        return value

    def outcomes(self, timeout: float | None = None) -> list[BaseException | None]:
        """Read the replies of every request sent before: the error of each (None for a
        success); when the worker dies, its death for each reply not read."""
        out: list[BaseException | None] = []
        while self.pending:
            try:
                self._value(self._recv(timeout))
                out.append(None)
            except WorkerError as exc:
                out.append(exc)
            except SimulationError as exc:
                if self.dead is None:
                    out.append(exc)
                    continue
                out += [exc] * self.pending
                self.pending = 0
        return out

    def collect(self, timeout: float | None = None) -> None:
        """Read the replies of every request sent before; raise the first failure's (the
        worker's death first of all)."""
        outcomes = [o for o in self.outcomes(timeout) if o is not None]
        if outcomes:
            raise outcomes[-1] if self.dead is not None else outcomes[0]

    def request(self, *message, during: str = "", timeout: float | None = None):
        """Send one request and return its reply's value; raise what the worker raised
        (a death as a SimulationError saying ``during`` what)."""
        try:
            if self.hot:
                self.leave(_TEARDOWN_TIMEOUT)
            self.collect(timeout)
            self.send(*message)
            return self._value(self._recv(timeout))
        except SimulationError as exc:
            if self.dead is not None and during and not getattr(exc, "annotated", False):
                raise self._died(during) from None
            raise

    def what_ended(self) -> str:
        """How the process ended (after it did)."""
        try:
            code = self.process.wait(timeout=_EXIT_TIMEOUT)
        except subprocess.TimeoutExpired:
            return "stopped answering"
        return how_ended(code)

    def _died(self, during: str = "", time: float | None = None) -> SimulationError:
        if self.dead is None and self.broken and self.process.poll() is None:
            # The stream was cut by an interrupt: the worker is alive but unusable. Ended
            # before its log is read (it could be writing to it).
            self.process.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=_EXIT_TIMEOUT)
            self.dead = ("was killed: its connection was cut in the middle of a request"
                         if self._silent_for is None else
                         f"was killed after no answer within {self._silent_for:g} s")
        if self.dead is None:
            self.dead = self.what_ended()
        names = ", ".join(repr(c) for c in self.components) or "none"
        error = SimulationError(f"worker process {self.index} (components {names}) "
                                f"{self.dead}{during}", component=self.components[0]
                                if self.components else None, time=time,
                                log=self.log.lines(self.log_since))
        error.components = list(self.components)
        error.annotated = bool(during)
        return error

    # -- stepping -----------------------------------------------------------------------
    def post(self, command: int, t: float = 0.0, h: float = 0.0) -> None:
        """Start a step (or leave the stepping loop) in the worker."""
        if command in (STEP, STEP_B):
            self.last_t = t
        self.last_command = command
        self.floats[_T] = t
        self.floats[_H] = h
        self.ints[_CMD] = command
        self.seq += 1
        self.outstanding = True
        self.ints[_SEQ] = self.seq

    def wait(self, timeout: float | None = None) -> tuple[int, int]:
        """Wait for what was posted; ``(status, index of the failed call)``: status 0 is
        success, ``RAISED`` a Python exception (:meth:`raised` gives its text).

        Raises SimulationError when the worker dies, or, with ``timeout`` (s), when it
        has not answered by then (it is then killed)."""
        ints, seq = self.ints, self.seq
        spins = 0
        deadline = None if timeout is None else _time.monotonic() + timeout
        while ints[_DONE] != seq:
            spins += 1
            if spins > _SPINS_BEFORE_YIELD:
                os.sched_yield()
                if spins % _SPINS_PER_CHECK == 0:
                    if self.process.poll() is not None:
                        self.hot = False
                        raise self._died(f" in the step from t = {self.last_t:.12g} s",
                                         self.last_t)
                    if deadline is not None and _time.monotonic() > deadline:
                        self.process.kill()
                        self.hot = False
                        self.dead = (f"was killed: its step from t = {self.last_t:.12g} s "
                                     f"still ran {timeout:g} s after the run was stopped")
                        raise self._died(time=self.last_t)
        self.outstanding = False
        return ints[_STATUS], ints[_INDEX]

    def raised(self) -> tuple[str, str]:
        """``(exception type, message)`` of the last step that raised (after :meth:`leave`)."""
        return self.request("raised")

    def enter(self, plan: tuple[list[int], ...], timing: bool = False) -> None:
        """Hand the worker its step plan and start its stepping loop (``timing``: with a
        timer around each call; :meth:`spent` reads them after :meth:`leave`).

        ``plan``: the handles of its gathers from the first and from the second value
        buffer, of its setters, its steppers, and its getters into the second and into
        the first buffer (see :meth:`_WorkerState.step_loop`)."""
        self.collect()
        self.hot = True  # from the send on the worker is (or will be) in its loop
        try:
            self.send("hot", plan, self.seq, timing)
        except SimulationError:
            self.hot = False
            raise
        self.collect()

    def spent(self) -> dict[str, float]:
        """Seconds in the calls of the last plan per component (its gathers included),
        with ``timing``."""
        return self.request("timing")

    def leave(self, timeout: float | None = None) -> tuple[int, int]:
        """End the worker's stepping loop (it answers requests again): first wait for a
        step still outstanding, then post the leave command and wait for it.

        Returns the ``(status, index)`` of :meth:`wait` for the step that was still
        outstanding (an exception cut the master's loop), ``(0, 0)`` when none was."""
        outcome = (0, 0)
        if not self.hot or self.dead is not None:
            self.hot = False
            return outcome
        if self.outstanding:
            if self.last_command == _LEAVE:  # an earlier leave was cut after its post
                self.wait(timeout)
                self.hot = False
                return outcome
            outcome = self.wait(timeout)
        self.post(_LEAVE)
        self.wait(timeout)
        self.hot = False
        return outcome

    def close(self) -> None:
        """Ask the worker to exit (it frees its FMUs); kill it when it cannot be asked
        or does not exit within the timeout."""
        asked = False
        try:
            if self.process.poll() is None and self.dead is None and not self.broken:
                self.leave(_TEARDOWN_TIMEOUT)
                self.send("exit")
                self.collect(_TEARDOWN_TIMEOUT)
                asked = True
        except (SimulationError, WorkerError):
            pass
        finally:
            try:
                if not asked and self.process.poll() is None:
                    self.process.kill()
                self.process.wait(timeout=_EXIT_TIMEOUT)
            except BaseException:  # noqa: BLE001 - a worker is never left behind
                self.process.kill()
                self.process.wait()
            self.conn.close()
            self.ints.release()
            self.floats.release()
            self.log.release()
            self._map.close()


class WorkerPool:
    """The worker processes of one run and the shared memory of its buffers.

    Taken (:meth:`take`) by :func:`orchestrator.run.run` (before the package loads) or
    by :func:`orchestrator.build.instantiate` for ``jobs > 1``. When its last
    :class:`ProxySlave` is freed it is retired (:meth:`retire`): kept idle for the next
    run of this process with as many workers when every worker ended the run cleanly,
    else closed. An idle worker exits after :data:`IDLE_TIMEOUT` seconds without a run;
    :func:`close_idle_pools` ends them at once, and every pool is closed at exit.
    """

    def __init__(self, n_workers: int):
        if os.name != "posix":
            raise SspError("jobs > 1 needs a POSIX system (file descriptors passed to the "
                           "worker processes); run with jobs = 1")
        if platform.machine().lower() not in ("x86_64", "amd64"):
            # The control block's handshake relies on x86-64 keeping stores in order;
            # elsewhere a worker could read a step's inputs before they are written.
            raise SspError(f"jobs > 1 needs an x86-64 machine (this is "
                           f"{platform.machine()!r}); run with jobs = 1")
        self.workers: list[_Worker] = []
        self._live: set[int] = set()
        self._shared: mmap.mmap | None = None
        self._base = 0
        self._closed = False
        #: Who may take the pool when idle (see :meth:`take`), and the number of its run.
        self.owner = _owner()
        self.lease = 1
        self.retired_at = 0.0
        _POOLS.add(self)
        try:
            for k in range(n_workers):
                self.workers.append(_Worker(k + 1))
        except BaseException:
            self.close()
            raise

    @classmethod
    def take(cls, n_workers: int) -> WorkerPool:
        """An idle pool of ``n_workers`` workers whose workers all answer, else a new one.

        A worker that started a run of this process earlier has that run's FMU modules
        imported already (as the master has), and it saves the start of a process. Only
        pools this thread started, in the same working directory and environment, are
        taken: a worker dies with the thread that started it (``PR_SET_PDEATHSIG``), and
        it keeps the directory and environment it started with."""
        owner = _owner()
        while True:
            with _IDLE_LOCK:
                pool = next((p for p in _IDLE
                             if len(p.workers) == n_workers and p.owner == owner), None)
                if pool is not None:
                    _IDLE.remove(pool)
            if pool is None:
                return cls(n_workers)
            if _time.monotonic() - pool.retired_at > 0.9 * IDLE_TIMEOUT:
                pool.close()  # its workers are (about to be) gone by themselves
                continue
            try:
                for worker in pool.workers:
                    worker.request("claim", timeout=_EXIT_TIMEOUT)
                    worker.log_since = worker.log.written
            except (SimulationError, WorkerError):  # it died meanwhile
                pool.close()
                continue
            except BaseException:  # a Ctrl-C: no worker is left claimed and unowned
                pool.close()
                raise
            pool.lease += 1
            return pool

    def retire(self, lease: int | None = None) -> None:
        """End this pool's run (idempotent): keep it idle when every worker is alive,
        out of its stepping loop, holds no instance, saw no fmi2Fatal and abandoned no
        instance; else close it. ``lease`` (the :attr:`lease` of the run's
        :meth:`take`): a run that ended long ago does not retire the pool a later run
        took; a pool that still has components is not retired either.
        """
        with _IDLE_LOCK:
            if (self._closed or self in _IDLE or self._live
                    or (lease is not None and lease != self.lease)):
                return
        try:
            clean = all(w.process.poll() is None and w.dead is None and not w.broken
                        and not w.hot and w.pending == 0 for w in self.workers)
            clean = clean and all([w.request("reset", IDLE_TIMEOUT, timeout=_EXIT_TIMEOUT)
                                   for w in self.workers])
        except (SimulationError, WorkerError):
            clean = False
        if not clean:
            self.close()
            return
        for worker in self.workers:
            worker.components = []
        self._release_shared()
        self.retired_at = _time.monotonic()
        with _IDLE_LOCK:
            _IDLE.append(self)

    def _release_shared(self) -> None:
        if self._shared is not None:
            try:
                self._shared.close()
            except BufferError:  # arrays still look at it; the mapping goes with them
                pass
            self._shared = None
            self._base = 0

    def proxy(self, process: int, name: str, model, unzip_dir: str | Path,
              logging_on: bool, release_gil: bool) -> ProxySlave:
        """Instantiate component ``name`` in worker ``process`` (1-based), without waiting
        for it: :meth:`collect` does."""
        worker = self.workers[process - 1]
        worker.components.append(name)
        worker.send("create", name, model, str(unzip_dir), logging_on, release_gil)
        worker.creating.append(name)
        slave = ProxySlave(name, model, self, worker)
        self._live.add(id(slave))
        _LIVE.add(id(slave))  # counted like a local instance until freed
        return slave

    def collect(self) -> dict[str, BaseException]:
        """Wait until every worker created its components (they do it while the master
        creates its own); the failure of each component whose creation failed."""
        failures: dict[str, BaseException] = {}
        for worker in self.workers:
            names, worker.creating = worker.creating, []
            for name, outcome in zip(names, worker.outcomes(), strict=True):
                if outcome is not None:
                    failures[name] = outcome
        return failures

    def share(self, sizes: Sequence[tuple[int, object]]) -> list[np.ndarray]:
        """Zeroed arrays of ``(length, dtype)`` in one block every worker maps."""
        if self._shared is not None:
            raise RuntimeError("the pool's buffers are already shared")
        offsets, total = [], 0
        for n, dtype in sizes:
            offsets.append(total)
            total += -(-max(n, 1) * np.dtype(dtype).itemsize // _ALIGN) * _ALIGN
        block = _shared_fd(total, "orchestrator_buffers")
        try:
            self._shared = mmap.mmap(block, total)
            for worker in self.workers:
                worker.request("share", total)
                send_handle(worker.conn, block, worker.process.pid)
                worker.request("shared")
        finally:
            os.close(block)
        arrays = [np.frombuffer(self._shared, dtype=dtype, count=n, offset=offset)
                  for (n, dtype), offset in zip(sizes, offsets, strict=True)]
        self._base = np.frombuffer(self._shared, dtype=np.uint8).ctypes.data
        return arrays

    def offset_of(self, buffer: np.ndarray) -> int:
        """Byte offset of ``buffer`` in the shared block (it must lie in it)."""
        if self._shared is None:
            raise RuntimeError("the buffers of a worker's component must be shared first")
        offset = buffer.ctypes.data - self._base
        if not 0 <= offset <= len(self._shared) - buffer.nbytes:
            raise ValueError("buffer is not in the shared block")
        return offset

    def released(self, slave: ProxySlave) -> None:
        """A proxy was freed; the last one retires the pool (:meth:`retire`)."""
        self._live.discard(id(slave))
        if not self._live:
            self.retire()

    def close(self) -> None:
        """Stop every worker (idempotent). Their FMUs are freed by them on the way out."""
        if self._closed:
            return
        self._closed = True
        _POOLS.discard(self)
        with _IDLE_LOCK:
            if self in _IDLE:
                _IDLE.remove(self)
        first = None
        for worker in self.workers:
            try:
                worker.close()
            except BaseException as exc:  # noqa: BLE001 - close the others, then raise
                first = first or exc
        self._release_shared()
        if first is not None:
            raise first


#: Pools not closed yet: closed at exit (their workers killed when they do not answer).
_POOLS: set[WorkerPool] = set()
#: Retired pools kept for the next run, oldest first (see :meth:`WorkerPool.take`).
_IDLE: list[WorkerPool] = []
_IDLE_LOCK = threading.Lock()


def _owner() -> tuple:
    """What a pool's workers share with the thread that starts them (see :meth:`take`)."""
    try:
        cwd = os.getcwd()
    except OSError:
        cwd = None
    return os.getpid(), threading.get_ident(), cwd, hash(frozenset(os.environ.items()))


def close_idle_pools() -> None:
    """End the idle worker processes kept for a next run (see :class:`WorkerPool`)."""
    with _IDLE_LOCK:
        idle = list(_IDLE)
    for pool in idle:
        pool.close()


def _forget_pools() -> None:
    """In a child forked from this process: the pools are the parent's, not to be used
    nor closed here."""
    _IDLE.clear()
    _POOLS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pools)


@atexit.register
def _close_pools() -> None:
    for pool in list(_POOLS):
        pool.close()


class RemoteCall:
    """A transfer or step of a component in a worker: its handle there.

    Calling it runs it there through a request (initialization, fixed-point passes); the
    stepping loop runs the worker's handles without requests.
    """

    def __init__(self, worker: _Worker, handle: int):
        self.worker = worker
        self.handle = handle

    def __call__(self, *args) -> int:
        return self.worker.request("call", self.handle, args,
                                   during=" during an FMI call of initialization")


class ProxySlave:
    """A component instantiated in a worker process (the master's Slave protocol)."""

    def __init__(self, name: str, model, pool: WorkerPool, worker: _Worker):
        self.name = name
        self.model = model
        self.pool = pool
        self.worker = worker
        self._messages: list[str] = []
        self._freed = False

    @property
    def messages(self) -> list[str]:
        """The FMU's log, from the worker (the last one read once it is gone)."""
        if not self._freed and self.worker.dead is None and not self.worker.hot:
            try:
                self._messages = self.worker.request("messages", self.name)
            except SimulationError:
                pass
        return self._messages

    def _method(self, method: str, *args, timeout: float | None = None):
        return self.worker.request("method", self.name, method, args,
                                   during=f" during {_FMI_NAMES[method]} of {self.name!r}",
                                   timeout=timeout)

    def setup_experiment(self, start_time: float, stop_time: float | None) -> int:
        return self._method("setup_experiment", start_time, stop_time)

    def enter_initialization_mode(self) -> int:
        return self._method("enter_initialization_mode")

    def exit_initialization_mode(self) -> int:
        return self._method("exit_initialization_mode")

    def terminate(self) -> int:
        return self._method("terminate", timeout=TEARDOWN_CALL_TIMEOUT)

    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence) -> int:
        return self._method("set_values", kind, list(vrs), list(values))

    def _bind(self, op: str, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> RemoteCall:
        offset = self.pool.offset_of(buffer)
        handle = self.worker.request("bind", self.name, op, kind, [int(v) for v in vrs],
                                     offset, len(buffer))
        return RemoteCall(self.worker, handle)

    def setter(self, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> RemoteCall:
        return self._bind("setter", kind, vrs, buffer)

    def getter(self, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> RemoteCall:
        return self._bind("getter", kind, vrs, buffer)

    def stepper(self) -> RemoteCall:
        return RemoteCall(self.worker, self.worker.request("stepper", self.name))

    def gatherer(self, values: np.ndarray, buffer: np.ndarray, spec) -> int:
        """The handle of a gather into this component's input ``buffer`` from ``values``
        (both in the shared block) by ``spec``, run by the worker in its stepping loop."""
        return self.worker.request("gather", self.name, values.dtype.str,
                                   self.pool.offset_of(values), len(values),
                                   self.pool.offset_of(buffer), len(buffer), spec)

    def _release(self, op: str) -> None:
        if self._freed:
            return
        self._freed = True
        try:
            if self.worker.dead is None:
                self._messages = self.worker.request("messages", self.name)
                self.worker.request(op, self.name, timeout=TEARDOWN_CALL_TIMEOUT)
        except SimulationError:
            pass  # the worker is gone, and its instances with it
        finally:
            _LIVE.discard(id(self))
            self.pool.released(self)

    def abandon(self) -> None:
        """Give the instance up without any FMI call (after ``fmi2Fatal``)."""
        self._release("abandon")

    def free(self) -> None:
        """``fmi2FreeInstance`` in the worker (idempotent); the last one stops the pool."""
        self._release("free")


# -- the worker process ----------------------------------------------------------------

def worker_main(conn_fd: int, control_fd: int, master: int) -> None:
    """Body of a worker process: serve requests until ``exit`` or the master is gone."""
    from orchestrator.process import exit_process

    # The master decides when to stop: a Ctrl-C or a SIGTERM sent to the whole process
    # group reaches it too, and it ends the run and the workers in order (blocked since
    # this process started, see spawn_deaf).
    ignore_master_signals()
    _die_with_parent()
    if os.getppid() != master:  # the master died before that
        os._exit(1)
    conn = Connection(conn_fd)
    control = mmap.mmap(control_fd, _MAPPED_BYTES)
    os.close(control_fd)
    mirror_log(LogTail(control, _CONTROL_BYTES).write)
    block = memoryview(control)[:_CONTROL_BYTES]
    state = _WorkerState(conn, block.cast("q"), block.cast("d"), master)
    status = 0
    try:
        state.serve()
    except BaseException:  # noqa: BLE001 - reported, then the FMUs are freed
        traceback.print_exc()
        status = 1
    finally:
        state.free_all()
        exit_process(status)


def _die_with_parent() -> None:
    """Linux: the kernel kills this process when the master dies, even while an FMU call
    holds it (``PR_SET_PDEATHSIG``); elsewhere the stepping loop and the socket notice."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class _WorkerState:
    """A worker's instances and call handles; :meth:`serve` answers the master.

    ``fatal`` holds the GUIDs of FMUs one of whose instances returned ``fmi2Fatal``:
    their instances are abandoned, never freed (see :meth:`Master.close`)."""

    def __init__(self, conn: Connection, ints: memoryview, floats: memoryview, master: int):
        self.conn = conn
        self.ints = ints
        self.floats = floats
        self.slaves: dict = {}
        self.calls: list[Callable] = []
        self.shared: mmap.mmap | None = None
        self.spent: list[float] = []
        self.spent_handles: tuple[int, ...] = ()
        self.owners: list[str] = []
        self.fatal: set = set()
        self.raised: tuple[str, str] = ("", "")
        self.parent = master
        self.idle_timeout: float | None = None  # set between runs (retired, see serve)
        self.abandoned = False  # an instance was given up unfreed: never reused

    def _status(self, name: str, status):
        """``status`` of a call of ``name``'s instance, remembering an fmi2Fatal."""
        if status == FMI2_FATAL:
            self.fatal.add(fmu_identity(self.slaves[name]))
        return status

    def _release(self, slave) -> None:
        """Free ``slave``, or abandon it when its FMU returned fmi2Fatal (Master.close)."""
        if fmu_identity(slave) in self.fatal:
            slave.abandon()
        else:
            slave.free()

    def serve(self) -> None:

        while True:
            try:
                if self.idle_timeout is not None and not self.conn.poll(self.idle_timeout):
                    return  # retired and no run came: exit (the master sees it at claim)
                message = self.conn.recv()
            except (EOFError, OSError):
                return
            op, args = message[0], message[1:]
            reply: tuple
            try:
                if op == "exit":
                    self.conn.send(("ok", None))
                    return
                if op == "reset":  # the run is over: clean for the next one?
                    self.reset()
                    self.idle_timeout = args[0]
                    reply = ("ok", not self.slaves and not self.fatal and not self.abandoned)
                elif op == "claim":
                    self.idle_timeout = None
                    reply = ("ok", None)
                elif op == "create":
                    name, model, unzip_dir, logging_on, release_gil = args
                    self.slaves[name] = FmuSlave.create(name, model, unzip_dir,
                                                        logging_on=logging_on,
                                                        release_gil=release_gil)
                    reply = ("ok", None)
                elif op == "share":
                    self.conn.send(("ok", None))
                    fd = recv_handle(self.conn)
                    self.shared = mmap.mmap(fd, args[0])
                    os.close(fd)
                    continue
                elif op == "shared":
                    reply = ("ok", None)
                elif op == "method":
                    name, method, call_args = args
                    result = getattr(self.slaves[name], method)(*call_args)
                    self._status(name, result if isinstance(result, int) else None)
                    reply = ("ok", result)
                elif op == "bind":
                    name, kind_op, kind, vrs, offset, n = args
                    buffer = np.frombuffer(self.shared, dtype=BUFFER_DTYPES[kind], count=n,
                                           offset=offset)
                    self.calls.append(getattr(self.slaves[name], kind_op)(kind, vrs, buffer))
                    self.owners.append(name)
                    reply = ("ok", len(self.calls) - 1)
                elif op == "stepper":
                    self.calls.append(self.slaves[args[0]].stepper())
                    self.owners.append(args[0])
                    reply = ("ok", len(self.calls) - 1)
                elif op == "gather":
                    name, dtype, values_at, n_values, buffer_at, n, spec = args
                    values = np.frombuffer(self.shared, dtype=dtype, count=n_values,
                                           offset=values_at)
                    buffer = np.frombuffer(self.shared, dtype=dtype, count=n,
                                           offset=buffer_at)
                    self.calls.append(gather_call(values, buffer, spec))
                    self.owners.append(name)
                    reply = ("ok", len(self.calls) - 1)
                elif op == "call":
                    handle, call_args = args
                    reply = ("ok", self._status(self.owners[handle],
                                                self.calls[handle](*call_args)))
                elif op == "timing":
                    reply = ("ok", self.spent_by_owner())
                elif op == "raised":
                    reply = ("ok", self.raised)
                elif op == "messages":
                    slave = self.slaves.get(args[0])
                    reply = ("ok", [] if slave is None else list(slave.messages))
                elif op in ("free", "abandon"):
                    slave = self.slaves.pop(args[0], None)  # None: its creation failed
                    if slave is not None:
                        if op == "abandon":
                            slave.abandon()
                            self.abandoned = True
                        else:
                            self._release(slave)
                    reply = ("ok", None)
                elif op == "hot":
                    self.conn.send(("ok", None))
                    if not self.step_loop(*args[0], seq=args[1], timing=args[2]):
                        return  # the master is gone
                    continue
                else:
                    reply = ("error", ("ValueError", f"unknown request {op!r}"))
            except SimulationError as exc:
                reply = ("simulation", (exc.message, exc.component, exc.log))
            except Exception as exc:  # reported to the master, which names the component
                reply = ("error", (type(exc).__name__, str(exc)))
            self.conn.send(reply)

    def step_loop(self, gathers_a: list[int], gathers_b: list[int], set_handles: list[int],
                  step_handles: list[int], getters_b: list[int], getters_a: list[int],
                  seq: int, timing: bool = False) -> bool:
        """Run posted steps until told to leave (True) or the master is gone (False).

        A ``STEP`` reads the first value buffer (``gathers_a``) and writes the second
        (``getters_b``), a ``STEP_B`` the other way round; the setters and steppers are
        the same. A failed call's index counts the setters, steppers and getters only
        (the gathers, ``np.take`` and arithmetic on the buffers, do not fail).
        ``seq`` is the master's sequence number before its first post: the master may
        post before this loop starts looking. ``timing``: :attr:`spent` accumulates the
        seconds of each call."""
        handles = (*gathers_a, *gathers_b, *set_handles, *step_handles, *getters_b,
                   *getters_a)
        self.spent_handles = handles
        self.spent = [0.0] * len(handles)
        calls = [self.calls[i] for i in handles]
        if timing:
            calls = [self._timed(call, k) for k, call in enumerate(calls)]
        n_a, n_b, n_set, n_step = (len(gathers_a), len(gathers_b), len(set_handles),
                                   len(step_handles))
        at = n_a + n_b
        gathers = (calls[:n_a], calls[n_a:at])
        setters = calls[at:at + n_set]
        steppers = calls[at + n_set:at + n_set + n_step]
        n_get = len(getters_b)
        getters = (calls[at + n_set + n_step:at + n_set + n_step + n_get],
                   calls[at + n_set + n_step + n_get:])
        # The handle of each setter, stepper and getter (of a STEP; a STEP_B's getters
        # belong to the same components), by the index a failure reports.
        indexed = (*set_handles, *step_handles, *getters_b)
        # Each step in C where every call can be (orchestrator.native), as the master's.
        natives = None if timing else [JacobiStep.plan(gathers[b], setters, steppers,
                                                       getters[b]) for b in (0, 1)]
        if natives is not None and None in natives:
            natives = None
        first_of = {"set": 0, "step": n_set, "get": n_set + n_step}
        ints, floats, parent = self.ints, self.floats, self.parent
        while True:
            spins = 0
            while ints[_SEQ] == seq:
                spins += 1
                if spins > _SPINS_BEFORE_YIELD:
                    os.sched_yield()
                    if spins % _SPINS_PER_CHECK == 0 and os.getppid() != parent:
                        return False
            seq = ints[_SEQ]
            command = ints[_CMD]
            if command == _LEAVE:
                ints[_STATUS] = 0
                ints[_DONE] = seq
                return True
            t, h = floats[_T], floats[_H]
            second = command == STEP_B
            index = 0
            status = 0
            if natives is not None:
                failure = natives[second].step(t, h)
                if failure:
                    status, phase, index = failure
                    index += first_of[phase]
                    if status == FMI2_FATAL:
                        self._status(self.owners[indexed[index]], status)
                ints[_INDEX] = index
                ints[_STATUS] = status
                ints[_DONE] = seq
                continue
            try:
                for f in gathers[second]:
                    f()
                for f in setters:
                    status = f()
                    if status > 1:
                        break
                    index += 1
                else:
                    for f in steppers:
                        status = f(t, h, 1)
                        if status > 1:
                            break
                        index += 1
                    else:
                        for f in getters[second]:
                            status = f()
                            if status > 1:
                                break
                            index += 1
                        else:
                            status = 0
            except Exception as exc:  # a call raised: the master asks for it after
                status, self.raised = RAISED, (type(exc).__name__, str(exc))
            if status == FMI2_FATAL:
                self._status(self.owners[indexed[index]], status)
            ints[_INDEX] = index
            ints[_STATUS] = status if status > 1 or status == RAISED else 0
            ints[_DONE] = seq

    def spent_by_owner(self) -> dict[str, float]:
        """:attr:`spent` of the last stepping loop, summed per component."""
        out: dict[str, float] = {}
        for handle, seconds in zip(self.spent_handles, self.spent, strict=True):
            name = self.owners[handle]
            out[name] = out.get(name, 0.0) + seconds
        return out

    def _timed(self, call: Callable, k: int) -> Callable:
        spent = self.spent

        def run(*args):
            start = _time.perf_counter()
            try:
                return call(*args)
            finally:
                spent[k] += _time.perf_counter() - start
        return run

    def reset(self) -> None:
        """Forget the last run's call handles and shared block (its instances are freed
        already when the run ended cleanly)."""
        self.calls, self.owners = [], []
        self.spent, self.spent_handles = [], ()
        self.raised = ("", "")
        gc.collect()  # the last run's views of the block (idle time: nobody waits)
        if self.shared is not None:
            try:
                self.shared.close()
            except BufferError:  # views are still alive; the mapping goes with them
                pass
            self.shared = None

    def free_all(self) -> None:
        """Free what the master did not (it died, or stopped asking): abandon the
        instances of FMUs that returned fmi2Fatal."""
        for slave in self.slaves.values():
            try:
                self._release(slave)
            except Exception:  # noqa: BLE001 - the process ends in any case
                pass
        self.slaves.clear()
