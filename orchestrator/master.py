"""The fixed-step co-simulation master: initialization, Jacobi and Gauss-Seidel.

The master drives anything that follows the :class:`Slave` protocol: the FMU adapter
:class:`orchestrator.build.FmuSlave`, or mock slaves in tests. Data moves through a
few preallocated arrays, one set per FMI type:

- ``values``: every variable the master reads with ``fmi2Get*`` (outputs that feed a
  connection or are recorded, and any other recorded variable), each component's
  block contiguous, so one call per component and type fills it;
- ``inputs``: the connected inputs that need gathering. When a component's connected
  inputs are fed, in order and untransformed, by one contiguous run of ``values``
  (a chain of vectors ``q[1..6] -> q_ref[1..6]``), its ``fmi2Set*`` reads that run
  of ``values`` directly and nothing is copied. Otherwise ``numpy.take`` gathers
  them and ``end = factor*start + offset`` is applied, vectorized, where not 1 and 0,
  and a connection's value map (SSP MappingTransformations) where it has one.

Algorithms (one communication step from ``t_k = t0 + k*h`` to ``t_k+1``, ``k`` an
integer counter, so that no rounding accumulates over the steps). ``fmi2DoStep`` gets
``t_k`` and the step size ``t_k+1 - t_k``, as fmpy and libcosim pass it: FMI 2.0 (4.2.2)
has the slave integrate up to ``t_k + h_k``, which must be the next communication point,
and ``t_k + h_k`` is ``t_k+1``: exactly wherever the difference is exact (Sterbenz's
lemma, ``t_k+1 / 2 <= t_k``, and trivially from 0: every step of a run from ``t0 = 0``).
Where it is not (the first steps from a start below ``h``, negative or not, and a last
step cut short), no double may give the sum (every sum a tie that rounds away from
it): the step then ends at the sum ``t_k + h_k``, an ulp off the grid, and the next one
starts there, so that each step starts where the last one ended as FMI 2.0 has it; no
error accumulates, as the point after is ``t0 + (k+1) h`` again. A last step that would
so end an ulp after the stop time is made an ulp shorter: FMI 2.0 (fmi2SetupExperiment)
has an FMU refuse to compute past its stop time. With ``h_k = h`` the step would end an
ulp short of the next point (``9*0.3 + 0.3`` is below ``3.0``) and an FMU's event at
exactly ``3.0 s`` fell into the step after. ``h_k`` differs from ``h`` in its last bits
only; a stop time between two grid points gets a last, shorter step (``end_time`` of
:meth:`Master.simulate`).

- Jacobi: every component sets its inputs from the outputs of ``t_k``, then every
  component steps, then every component's outputs are read. Each connection adds one
  step of delay.
- Gauss-Seidel: components in the order of :func:`orchestrator.graph.gauss_seidel_order`;
  each sets its inputs from the newest outputs, steps, and its outputs are read at
  once, so the components after it see the values of ``t_k+1``.

An algebraic loop (a cycle of direct feedthrough) is an error naming the cycle
(``loop="error"``, the default, for both algorithms: initialization has to solve it in
any case), or is solved by fixed-point iteration (``loop="iterate"``): at
initialization, and in Gauss-Seidel after the loop's components stepped, their inputs
are set and their outputs read again until the largest change of an input is below
``tolerance * (1 + |value|)``. That needs FMUs that update feedthrough outputs on
``fmi2Get*`` after ``fmi2Set*``, as FMI 2.0 allows.

Initialization (FMI 2.0 section 4.2.4): ``fmi2SetupExperiment``, parameter values,
``fmi2EnterInitializationMode``, the start values the package binds to inputs, then
every output is read and the inputs set from them pass after pass in Gauss-Seidel order
until a pass changes no output (the first pass settles any feedthrough chain in
dependency order; a loop that only initialization mode has, through the FMUs'
InitialUnknowns, is iterated the same way), ``fmi2ExitInitializationMode``, outputs
read again. An unconnected input no binding sets keeps the start value of its
modelDescription.

A status above ``fmi2Warning`` or an exception ends the run with a
:class:`~orchestrator.errors.SimulationError` naming the component, the FMI function,
the time and the FMU's log. :meth:`Master.close` terminates (when initialized and not
failed) and frees every slave whatever happens. A slave whose step returned
``fmi2Discard`` is terminated too (its stepFailed state allows it); one that failed
otherwise is not (FMI 2.0 allows only ``fmi2FreeInstance`` and ``fmi2Reset`` there); the
instances of an FMU one of whose instances returned ``fmi2Fatal`` get no further call
at all, as section 2.1.3 says (see :meth:`Master.close`).
"""

from __future__ import annotations

import math
import re
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from time import perf_counter
from typing import NamedTuple, Protocol

import numpy as np

from orchestrator.build import (
    BUFFER_DTYPES,
    FMI2_FATAL,
    ModelInfo,
    fmu_identity,
    status_name,
)
from orchestrator.config import SystemConfig, VariableRef
from orchestrator.errors import Interrupted, SimulationError, SspWarning, SystemStructureError
from orchestrator.graph import algebraic_loops, format_loop, gauss_seidel_order
from orchestrator.native import JacobiStep
from orchestrator.parallel import _TEARDOWN_TIMEOUT, RAISED, STEP, STEP_B, WorkerError
from orchestrator.transfer import GatherSpec, gather_call, sequence

ALGORITHMS = ("jacobi", "gauss-seidel")
LOOP_MODES = ("error", "iterate")
TYPES = ("Real", "Integer", "Boolean")
#: fmi2Discard and fmi2Pending.
FMI2_DISCARD, FMI2_PENDING = 2, 5


def _failed_state(function: str, status: int | None) -> str:
    """The state a failed call leaves its slave in: ``fatal`` (no call at all),
    ``stepFailed`` after an ``fmi2DoStep`` that returned fmi2Discard (FMI 2.0, 4.2.4:
    ``fmi2Terminate`` is still allowed there), else ``failed`` (only
    ``fmi2FreeInstance``)."""
    if status == FMI2_FATAL:  # (fmi2Pending, 5, is no failure of the FMU's own)
        return "fatal"
    return "stepFailed" if function == "fmi2DoStep" and status == FMI2_DISCARD else "failed"


def _phase(function: str) -> int:
    """Order of the phases of a Jacobi step (set, step, get), for reporting the first
    failure of a step: ``fmi2SetReal`` 0, ``fmi2DoStep`` 1, ``fmi2GetReal/Integer`` 2."""
    return 1 if function == "fmi2DoStep" else 0 if function.startswith("fmi2Set") else 2


def _home(slave) -> tuple:
    """The FMU and the process an instance lives in: fmi2Fatal corrupts every instance of
    an FMU in one process (FMI 2.0, 2.1.3), not those a worker process loaded apart."""
    return fmu_identity(slave), getattr(getattr(slave, "worker", None), "index", 0)


def _call_name(prefix: str, kinds) -> str:
    """``fmi2SetReal`` for one type, ``fmi2SetReal/Integer`` for the calls of several."""
    return prefix + "/".join(kinds) if kinds else prefix + "*"


class Slave(Protocol):
    """What the master needs from one instance (libcosim's slave interface, FMI-shaped).

    Every method returning ``int`` returns an FMI 2.0 status (0 OK, 1 Warning, 2 Discard,
    3 Error, 4 Fatal). ``kind`` is ``"Real"``, ``"Integer"`` or ``"Boolean"`` (and
    ``"String"`` for :meth:`set_values`). Buffers are contiguous numpy arrays of
    float64 (Real) or int32 (Integer, Boolean) that stay alive and in place; the
    callables returned by :meth:`setter` and :meth:`getter` transfer between the
    buffer and the instance each time they are called; the one of :meth:`stepper`
    takes ``(t, h, noSetFMUStatePriorToCurrentPoint)`` like ``fmi2DoStep`` (the
    master always passes 1).
    """

    name: str
    model: ModelInfo
    messages: list[str]

    def setup_experiment(self, start_time: float, stop_time: float | None) -> int: ...
    def enter_initialization_mode(self) -> int: ...
    def exit_initialization_mode(self) -> int: ...
    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence) -> int: ...
    def setter(self, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> Callable[[], int]: ...
    def getter(self, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> Callable[[], int]: ...
    def stepper(self) -> Callable[[float, float, int], int]: ...
    def terminate(self) -> int: ...
    def free(self) -> None: ...


class Observer(Protocol):
    """Receives the recorded rows; never steps (see :mod:`orchestrator.record`)."""

    def start(self, columns: Sequence[str], n_rows: int) -> None: ...
    def observe(self, row: np.ndarray) -> None: ...
    def finish(self) -> None: ...


#: An index range of ``info``'s notation, ``[1..3]``.
_RANGE = re.compile(r"\[(\d{1,18})\.\.(\d{1,18})\]")


class _Glob:
    """A record pattern: ``*`` any run of characters, ``?`` one character, ``[a..b]`` an
    index from ``a`` to ``b`` (as ``info`` lists vectors: ``X_mod[1..3]``), everything
    else literal.

    Brackets are literal, so ``irb2000.q[*]`` selects ``irb2000.q[1]`` ... ``q[6]``.
    """

    def __init__(self, pattern: str):
        parts, self.ranges, at = [], [], 0
        for found in _RANGE.finditer(pattern):
            parts.append(_glob_part(pattern[at:found.start()]))
            parts.append(r"\[(\d+)\]")
            self.ranges.append((int(found.group(1)), int(found.group(2))))
            at = found.end()
        parts.append(_glob_part(pattern[at:]))
        self.regex = re.compile("".join(parts) + r"\Z", re.DOTALL)

    def match(self, text: str) -> bool:
        found = self.regex.match(text)
        return found is not None and all(
            a <= int(index) <= b for index, (a, b) in zip(found.groups(), self.ranges,
                                                          strict=True))


def _glob_part(text: str) -> str:
    return "".join(".*" if char == "*" else "." if char == "?" else re.escape(char)
                   for char in text)


def select_variables(models: Mapping[str, ModelInfo], patterns: Sequence[str] | None
                     ) -> list[tuple[str, str]]:
    """The recorded variables, in component then declaration order.

    Parameters
    ----------
    models : mapping of str to ModelInfo
        Components in declaration order.
    patterns : sequence of str or None
        Glob patterns on ``component.variable`` (``*``, ``?``, ``[1..3]``; brackets
        literal otherwise). None:
        every output of type Real, Integer or Boolean.

    Returns
    -------
    list of (component, variable)

    Raises
    ------
    SystemStructureError
        A pattern that matches no Real, Integer or Boolean variable.
    """
    if patterns is None:
        return [(c, v.name) for c, m in models.items() for v in m.variables.values()
                if v.causality == "output" and v.type in TYPES]
    if isinstance(patterns, str):
        patterns = [patterns]
    regexes = [(p, _Glob(p)) for p in patterns]
    used = set()
    selected = []
    for component, model in models.items():
        for variable in model.variables.values():
            if variable.type not in TYPES:
                continue
            full = f"{component}.{variable.name}"
            hits = [p for p, rx in regexes if rx.match(full)]
            if hits:
                used.update(hits)
                selected.append((component, variable.name))
    unused = [p for p, _ in regexes if p not in used]
    if unused:
        raise SystemStructureError([f"record pattern {p!r} matches no variable"
                                    f"{_vector_hint(p, models)}" for p in unused])
    return selected


def _vector_hint(pattern: str, models: Mapping[str, ModelInfo]) -> str:
    """`` (a vector: 'c.q[*]'?)`` when ``pattern`` plus ``[*]`` would match."""
    vector = _Glob(pattern + "[*]")
    if any(vector.match(f"{c}.{v.name}") for c, m in models.items()
           for v in m.variables.values() if v.type in TYPES):
        return f" (a vector: {pattern + '[*]'!r}?)"
    return ""


def _chain(calls: list[Callable], names: list[str] | None = None) -> Callable | None:
    """One callable for several transfers of one component (None when there is none);
    it returns the worst status of the calls (0 for calls that return None), stopping
    at the first above fmi2Warning (FMI 2.0 allows no further call after fmi2Error or
    fmi2Fatal but a few): its ``failed`` attribute then names that call's FMI function
    (``names[k]``), as a worker reports it."""
    if not calls:
        return None
    if len(calls) == 1:
        return calls[0]

    def all_of() -> int:
        worst = 0
        for k, call in enumerate(calls):
            status = call() or 0
            if status > 1:
                all_of.failed = names[k] if names else None
                return status
            worst = max(worst, status)
        return worst

    all_of.failed = None
    return all_of


def _failed_name(call: Callable, function: str) -> str:
    """The FMI function a failed call of :func:`_chain` names (through the timer of
    ``--timing`` around it), else ``function``."""
    call = getattr(call, "__wrapped__", call)
    return getattr(call, "failed", None) or function


#: A request to end the run at the next chunk of steps (see :func:`request_stop`).
_STOP_REQUEST: list[str] = []


def request_stop(reason: str) -> None:
    """Ask every running master to stop at its next chunk of steps (at most
    :data:`MAX_CHUNK` steps later), from a signal handler for example.

    The master then raises :class:`Interrupted` from its own code, not from inside an FMU
    call, so the rows so far are written and every FMU is freed as after a failure. (A
    ``KeyboardInterrupt`` raised by Python's default handler would land inside a Python
    FMU's code and end that FMU with ``fmi2Fatal``.)
    """
    _STOP_REQUEST.append(reason)


def _stop_if_requested(t: float) -> None:
    """Raise :class:`Interrupted` at ``t`` (s) when :func:`request_stop` was called."""
    if _STOP_REQUEST:
        raise Interrupted(f"run stopped ({_STOP_REQUEST[0]}) at t = {t:.9g} s; the rows up "
                          "to that time are kept", _STOP_REQUEST[0])


def clear_stop_request() -> None:
    """Forget a stop request (before a new run)."""
    _STOP_REQUEST.clear()


#: The most steps between two progress reports and stop-request checks.
MAX_CHUNK = 1000


@dataclass
class _Port:
    """The transfers of one component: gathers, one setter, one getter, the stepper."""

    name: str
    gather: Callable[[], object] | None
    setter: Callable[[], int] | None
    stepper: Callable[[float, float, int], int]
    getter: Callable[[], int] | None
    inputs: list[np.ndarray]
    set_calls: list[Callable[[], int]]
    get_calls: list[Callable[[], int]]
    # With workers, the same transfers on the second value buffer (see _layout); for a
    # component in a worker its gathers are handles there, on the first and the second.
    gather_b: Callable[[], object] | None = None
    getter_b: Callable[[], int] | None = None
    get_calls_b: list[Callable[[], int]] = field(default_factory=list)
    remote_gathers: tuple[list[int], list[int]] = field(default_factory=lambda: ([], []))
    #: The FMI functions of ``setter`` and ``getter``, for messages (``fmi2SetReal``).
    set_name: str = "fmi2Set*"
    get_name: str = "fmi2Get*"
    #: The gathers of ``gather``, one per type (for the C step, orchestrator.native).
    gather_calls: list[Callable[[], object]] = field(default_factory=list)


class _ParallelStep(NamedTuple):
    """The master's side of a Jacobi step with workers, reading one of the two value
    buffers: its own components' calls and the row of the buffer the step reads."""

    gathers: list[Callable[[], object]]
    setters: list[Callable[[], int]]
    steppers: list[Callable[[float, float, int], int]]
    getters: list[Callable[[], int]]
    fill: Callable[[float], np.ndarray]


class Master:
    """A built execution: slaves, data layout, stepping order and recorded columns.

    Parameters
    ----------
    config : SystemConfig
        The flattened system (components, connections, parameters).
    slaves : mapping of str to Slave
        One instantiated slave per component of ``config``.
    algorithm : {"jacobi", "gauss-seidel"}
    loop : {"error", "iterate"}
        What to do with an algebraic loop (see the module docstring).
    record : sequence of str, optional
        Glob patterns of the recorded variables (default: every output).
    tolerance : float
        Relative tolerance of the fixed-point iterations.
    max_iterations : int
        Most passes of a fixed-point iteration.
    timing : bool
        Measure the time of every FMI call of the stepping loop (a timer around each
        costs some 0.2 us): :attr:`timing` then holds, after :meth:`simulate`, the
        seconds spent in each component's calls and in the gathers of its inputs, in
        the orchestrator's own work (recorded rows, observers: ``"(orchestrator)"``)
        and the whole stepping time (``"(stepping)"``).

    Raises
    ------
    SystemStructureError
        Unknown component or variable, type mismatch, a transformation on a
        non-Real connection, an algebraic loop with ``loop="error"``, or a record
        pattern matching nothing.
    ValueError
        Unknown ``algorithm`` or ``loop``.
    """

    def __init__(self, config: SystemConfig, slaves: Mapping[str, Slave], *,
                 algorithm: str = "jacobi", loop: str = "error",
                 record: Sequence[str] | None = None, tolerance: float = 1e-10,
                 max_iterations: int = 100, timing: bool = False):
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
        if loop not in LOOP_MODES:
            raise ValueError(f"loop must be one of {LOOP_MODES}, got {loop!r}")
        self.config = config
        self.slaves = dict(slaves)
        self.timing: dict[str, float] | None = {} if timing else None
        self.steps_done = 0
        self._t_end = 0.0  # where the last step ended (simulate)
        self._nan_said: set[int] = set()  # Real value slots warned of as NaN
        self._chunk_steps = 1
        self.algorithm = algorithm
        self.loop = loop
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        missing = [name for name in config.components if name not in self.slaves]
        if missing:
            raise SystemStructureError([f"no slave for component {name!r}" for name in missing],
                                       config.source)
        self.models = {name: self.slaves[name].model for name in config.components}
        pools = {id(p): p for p in (getattr(s, "pool", None) for s in self.slaves.values())
                 if p is not None}
        if len(pools) > 1:
            raise ValueError("the slaves come from more than one worker pool")
        self._pool = next(iter(pools.values()), None)
        if self._pool is not None and algorithm != "jacobi":
            raise ValueError("components in worker processes (jobs > 1) need the Jacobi "
                             "algorithm: Gauss-Seidel steps one component after the other")
        self._check_structure()
        loops = algebraic_loops(self.models, config.connections)
        if loops and loop == "error":
            raise SystemStructureError(
                [f"algebraic loop (cycle of direct feedthrough): {format_loop(c)}; break it "
                 "with a delay or ask for loop='iterate'" for c in loops], config.source)
        self.groups = gauss_seidel_order(self.models, config.connections)
        looped = {name for group in self.groups if len(group) > 1 for name in group}
        looped |= {component for cycle in loops for component, _ in cycle}
        self.recorded = select_variables(self.models, record)
        self.columns = ["time"] + [f"{c}.{v}" for c, v in self.recorded]
        #: The FMI type of each column: Real, Integer (an Enumeration too) or Boolean.
        self.column_types = ["Real"] + [self.models[c].variables[v].type
                                        for c, v in self.recorded]
        self._looped = looped
        # With workers every input is gathered: a step reads the value buffer the last
        # one wrote and writes the other (see _run_parallel), so an fmi2Set* cannot read
        # the value buffer in place.
        self._layout(no_alias=set(self.models) if self._pool is not None else looped)
        self._state = {name: "instantiated" for name in self.slaves}
        self._names: dict[int, tuple[str, str]] = {}
        self.row = np.zeros(len(self.columns))
        self._build_calls()
        self._stages()

    # -- construction -------------------------------------------------------------------

    def _variable(self, component: str, variable: str, problems: list[str]):
        model = self.models.get(component)
        if model is None:
            problems.append(f"unknown component {component!r}")
            return None
        var = model.variables.get(variable)
        if var is None:
            problems.append(f"component {component!r} ({model.source}) has no variable "
                            f"{variable!r}")
        return var

    def _check_structure(self) -> None:
        problems: list[str] = []
        for connection in self.config.connections:
            a = self._variable(connection.start.component, connection.start.variable, problems)
            b = self._variable(connection.end.component, connection.end.variable, problems)
            if a is None or b is None:
                continue
            where = f"connection {connection.start} -> {connection.end}"
            if connection.location is not None:
                where = f"{connection.location}: {where}"
            if a.type != b.type:
                problems.append(f"{where}: type mismatch {a.type} -> {b.type}")
            elif a.type not in TYPES:
                problems.append(f"{where}: {a.type} connections are not supported")
            elif a.type != "Real" and (connection.factor != 1.0 or connection.offset != 0.0):
                problems.append(f"{where}: a linear transformation needs Real connectors")
            if b.causality != "input":
                problems.append(f"{where}: {connection.end} is not an input")
        for name, component in self.config.components.items():
            for parameter in component.parameters:
                self._variable(name, parameter, problems)
        if problems:
            raise SystemStructureError(problems, self.config.source)

    def _layout(self, no_alias: set[str]) -> None:
        """Allocate the value and input buffers and decide what aliases what."""
        read = {(c.start.component, c.start.variable) for c in self.config.connections}
        read.update(self.recorded)
        self._slots: dict[tuple[str, str], tuple[str, int]] = {}
        self._reads: dict[str, dict[str, list[tuple[int, int]]]] = {}
        counts = dict.fromkeys(TYPES, 0)
        for name, model in self.models.items():
            per_type: dict[str, list[tuple[int, int]]] = {}
            for var in model.variables.values():
                if (name, var.name) in read and var.type in TYPES:
                    self._slots[(name, var.name)] = (var.type, counts[var.type])
                    per_type.setdefault(var.type, []).append(
                        (var.value_reference, counts[var.type]))
                    counts[var.type] += 1
            self._reads[name] = per_type

        feeds = {(c.end.component, c.end.variable): c for c in self.config.connections}
        self._feeds: dict[str, dict[str, list]] = {}
        n_gather = dict.fromkeys(TYPES, 0)
        for name, model in self.models.items():
            per_type: dict[str, list] = {}
            for var in model.variables.values():
                connection = feeds.get((name, var.name))
                if connection is not None:
                    _, slot = self._slots[(connection.start.component, connection.start.variable)]
                    per_type.setdefault(var.type, []).append(
                        (var.value_reference, slot, connection.factor, connection.offset,
                         connection.mapping))
            plans = {}
            for kind, entries in per_type.items():
                slots = [e[1] for e in entries]
                identity = all(e[2] == 1.0 and e[3] == 0.0 and not e[4] for e in entries)
                contiguous = slots == list(range(slots[0], slots[0] + len(slots)))
                if identity and contiguous and name not in no_alias:
                    plans[kind] = ("alias", entries, slots[0])
                else:
                    plans[kind] = ("gather", entries, n_gather[kind])
                    n_gather[kind] += len(entries)
            self._feeds[name] = plans
        sizes = [(counts[t], BUFFER_DTYPES[t]) for t in TYPES]
        sizes += [(n_gather[t], BUFFER_DTYPES[t]) for t in TYPES]
        if self._pool is not None:
            # Two value buffers: a step reads the outputs of the last one from one and
            # writes its own to the other, so that every process gathers its inputs and
            # the master records a row while the workers step (see _run_parallel).
            sizes += [(counts[t], BUFFER_DTYPES[t]) for t in TYPES]
            arrays = self._pool.share(sizes)
        else:
            arrays = [np.zeros(n, dtype=dtype) for n, dtype in sizes]
        n = len(TYPES)
        self.values = dict(zip(TYPES, arrays[:n], strict=True))
        self.inputs = dict(zip(TYPES, arrays[n:2 * n], strict=True))
        self._values_b = (dict(zip(TYPES, arrays[2 * n:], strict=True))
                          if self._pool is not None else None)

    def _build_calls(self) -> None:
        self._ports: dict[str, _Port] = {}
        self._gather_names: dict[int, str] = {}  # a gather's component, for timing
        for name, slave in self.slaves.items():
            if name not in self.models:
                continue
            remote = getattr(slave, "pool", None) is not None
            gathers, setters, getters, input_views = [], [], [], []
            gathers_b, getters_b, remote_gathers = [], [], ([], [])
            for kind, (mode, entries, start) in self._feeds[name].items():
                vrs = [e[0] for e in entries]
                n = len(entries)
                if mode == "alias":
                    buffer = self.values[kind][start:start + n]
                else:
                    buffer = self.inputs[kind][start:start + n]
                    identity = all(e[2] == 1.0 and e[3] == 0.0 for e in entries)
                    tables = tuple((i, e[4]) for i, e in enumerate(entries) if e[4])
                    spec = GatherSpec(tuple(e[1] for e in entries),
                                      None if identity else tuple(e[2] for e in entries),
                                      None if identity else tuple(e[3] for e in entries),
                                      tables or None)
                    gathers.append(gather_call(self.values[kind], buffer, spec))
                    if remote:
                        for handles, values in zip(remote_gathers, (self.values,
                                                                    self._values_b),
                                                   strict=True):
                            handles.append(slave.gatherer(values[kind], buffer, spec))
                    elif self._values_b is not None:
                        gathers_b.append(gather_call(self._values_b[kind], buffer, spec))
                    input_views.append(buffer)
                setters.append(slave.setter(kind, vrs, buffer))
            for kind, entries in self._reads[name].items():
                slots = [e[1] for e in entries]
                value_vrs = [e[0] for e in entries]
                getters.append(slave.getter(kind, value_vrs,
                                            self.values[kind][slots[0]:slots[-1] + 1]))
                if self._values_b is not None:
                    getters_b.append(slave.getter(
                        kind, value_vrs, self._values_b[kind][slots[0]:slots[-1] + 1]))
            set_names = [f"fmi2Set{kind}" for kind in self._feeds[name]]
            get_names = [f"fmi2Get{kind}" for kind in self._reads[name]]
            port = _Port(name, sequence(gathers), _chain(setters, set_names), slave.stepper(),
                         _chain(getters, get_names), input_views, setters, getters,
                         sequence(gathers_b), _chain(getters_b, get_names), getters_b,
                         remote_gathers,
                         _call_name("fmi2Set", list(self._feeds[name])),
                         _call_name("fmi2Get", list(self._reads[name])), gathers)
            self._ports[name] = port
            for gather in (port.gather, port.gather_b):
                if gather is not None:
                    self._gather_names[id(gather)] = name
            for call, function in ((port.setter, port.set_name), (port.stepper, "fmi2DoStep"),
                                   (port.getter, port.get_name),
                                   (port.getter_b, port.get_name)):
                if call is not None:
                    self._names[id(call)] = (name, function)
        self._record_plan()

    def _record_plan(self) -> None:
        positions = {t: [] for t in TYPES}
        indices = {t: [] for t in TYPES}
        for column, key in enumerate(self.recorded, start=1):
            kind, slot = self._slots[key]
            positions[kind].append(column)
            indices[kind].append(slot)
        self._rec = {t: (np.array(positions[t], dtype=np.intp), np.array(indices[t], dtype=np.intp))
                     for t in TYPES if indices[t]}
        self._fill_row = self._row_filler(self.values)
        # With workers, the row of the values each of the two buffers holds.
        self._fill_rows = (None if self._values_b is None else
                           (self._fill_row, self._row_filler(self._values_b)))

    def _row_filler(self, values: dict[str, np.ndarray]) -> Callable[[float], np.ndarray]:
        """``fill(time)``: the recorded row (time first) from the value buffers ``values``."""
        if set(self._rec) <= {"Real"}:
            return partial(_fill_real, self.row, self.row[1:], values["Real"],
                           self._rec["Real"][1] if self._rec else np.zeros(0, np.intp))
        return partial(self._fill_from, values)

    # -- helpers ------------------------------------------------------------------------

    def _when(self, component: str, function: str, time: float) -> str:
        """When a call failed: ``in the step from t = ... s`` (an FMU's own message may
        name the step's end), else ``at t = ... s``, marked during initialization."""
        if function == "fmi2DoStep":
            return f"in the step from t = {time:.12g} s"
        when = f"at t = {time:.12g} s"
        if self._state.get(component) in ("instantiated", "initialization"):
            return f"{when} (initialization)"
        return when

    def _fail(self, component: str, function: str, status: int, time: float) -> None:
        when = self._when(component, function, time)
        self._state[component] = _failed_state(function, status)
        slave = self.slaves[component]
        pending = (" (the FMU runs its steps asynchronously, which this orchestrator does "
                   "not support)") if status == FMI2_PENDING else ""
        raise SimulationError(f"component {component!r}: {function} returned "
                              f"{status_name(status)}{pending} {when}",
                              component=component, time=time, log=list(slave.messages))

    def _raised(self, component: str, function: str, exc: BaseException, time: float) -> None:
        when = self._when(component, function, time)
        self._state[component] = "failed"
        slave = self.slaves[component]
        type_name = getattr(exc, "type_name", type(exc).__name__)  # WorkerError: its own
        raise SimulationError(f"component {component!r}: {function} raised "
                              f"{type_name}: {exc} {when}",
                              component=component, time=time,
                              log=list(slave.messages)) from exc

    def _check(self, component: str, function: str, call: Callable, *args, time: float) -> None:
        try:
            status = call(*args)
        except SimulationError:
            raise
        except Exception as exc:  # a Python slave may raise anything
            self._raised(component, function, exc, time)
        if status is not None and status > 1:
            self._fail(component, _failed_name(call, function), status, time)

    def _name_of(self, call: Callable) -> tuple[str, str]:
        """Component and FMI function of a call of the stepping loops (after it failed)."""
        component, function = self._names[id(call)]
        return component, _failed_name(call, function)

    def _fail_call(self, call: Callable, status: int, time: float) -> None:
        """:meth:`_fail` for a call of the stepping loops."""
        self._fail(*self._name_of(call), status, time)

    def _fill_from(self, values: dict[str, np.ndarray], time: float) -> np.ndarray:
        row = self.row
        row[0] = time
        for kind, (positions, indices) in self._rec.items():
            row[positions] = values[kind][indices]
        return row

    def unconnected_inputs(self) -> list[VariableRef]:
        """Every input no connection feeds (it keeps its start value), in declaration order."""
        fed = {(c.end.component, c.end.variable) for c in self.config.connections}
        return [VariableRef(n, v.name) for n, m in self.models.items()
                for v in m.variables.values()
                if v.causality == "input" and (n, v.name) not in fed]

    # -- initialization -----------------------------------------------------------------

    def initialize(self, start_time: float, stop_time: float | None) -> None:
        """Set up, parameterize and initialize every slave (see the module docstring).

        Parameters
        ----------
        start_time, stop_time : float
            Experiment interval in s (``stop_time`` None: undefined).

        Raises
        ------
        SimulationError
            A slave failed; names the component, the FMI function and the time.
        """
        t = start_time
        for name, slave in self.slaves.items():
            self._check(name, "fmi2SetupExperiment", slave.setup_experiment, start_time,
                        stop_time, time=t)
        # Parameters before fmi2EnterInitializationMode, inputs' start values in
        # initialization mode: FMI 2.0 (4.2.4) allows fmi2Set* in the instantiated state
        # only for variables with initial exact or approx, which an input has not.
        self._set_bound(t, inputs=False)
        for name, slave in self.slaves.items():
            self._check(name, "fmi2EnterInitializationMode", slave.enter_initialization_mode,
                        time=t)
            self._state[name] = "initialization"
        self._set_bound(t, inputs=True)
        for port in self._ports.values():
            if port.getter is not None:
                self._check(port.name, port.get_name, port.getter, time=t)
        # Pass after pass until a pass changes no output read: then the inputs it set,
        # which come from those outputs, are the ones the next pass would set. (Not the
        # inputs: an input read in place from the value buffer has no copy to compare,
        # and the FMUs' dependencies in initialization mode, their InitialUnknowns, may
        # differ from those of the steps that ordered the passes.)
        order = [self._ports[n] for group in self.groups for n in group]
        buffers = list(self.values.values())
        for _ in range(self.max_iterations):
            before = [v.copy() for v in buffers]
            for port in order:
                self._transfer(port, t)
            change = _change(before, buffers)
            if change <= self.tolerance:
                break
        else:
            raise SimulationError(f"initialization of {self.config.name!r} reached no fixed "
                                  f"point in {self.max_iterations} passes (largest output "
                                  f"change {change:.3g}, of {self._most_changed(before)})",
                                  time=t)
        for name, slave in self.slaves.items():
            self._check(name, "fmi2ExitInitializationMode", slave.exit_initialization_mode,
                        time=t)
            self._state[name] = "initialized"
        for port in self._ports.values():
            if port.getter is not None:
                self._check(port.name, port.get_name, port.getter, time=t)

    def _most_changed(self, before: list[np.ndarray]) -> str:
        """The output whose value changed most from ``before`` (a copy of the value
        buffers) to now, as ``component.variable``."""
        best, where = -1.0, None
        for kind, old, new in zip(TYPES, before, self.values.values(), strict=True):
            for slot in range(len(old)):
                change = _change([old[slot:slot + 1]], [new[slot:slot + 1]])
                if change > best:
                    best, where = change, (kind, slot)
        names = {place: f"{c}.{v}" for (c, v), place in self._slots.items()}
        return names.get(where, "?")

    def _set_bound(self, t: float, inputs: bool) -> None:
        """Set the values the package binds (parameters, or the inputs' start values)."""
        for name, component in self.config.components.items():
            by_type: dict[str, tuple[list[int], list]] = {}
            for parameter, value in component.parameters.items():
                var = self.models[name].variables[parameter]
                if (var.causality == "input") != inputs:
                    continue
                vrs, vals = by_type.setdefault(var.type, ([], []))
                vrs.append(var.value_reference)
                vals.append(value)
            what = "inputs" if inputs else "parameters"
            for kind, (vrs, vals) in by_type.items():
                self._check(name, f"fmi2Set{kind} ({what})", self.slaves[name].set_values,
                            kind, vrs, vals, time=t)

    def _transfer(self, port: _Port, t: float) -> None:
        """Gather, set the inputs and read the outputs of one component (no step)."""
        if port.gather is not None:
            port.gather()
        if port.setter is not None:
            self._check(port.name, port.set_name, port.setter, time=t)
        if port.getter is not None:
            self._check(port.name, port.get_name, port.getter, time=t)

    # -- stepping -----------------------------------------------------------------------

    def _loop_step(self, group: tuple[str, ...], t: float, h: float, no_prior: int = 1) -> int:
        """Step an algebraic loop's components, then iterate their set/get to a fixed point."""
        ports = [self._ports[n] for n in group]
        for port in ports:
            if port.gather is not None:
                port.gather()
            if port.setter is not None:
                self._check(port.name, port.set_name, port.setter, time=t)
            self._check(port.name, "fmi2DoStep", port.stepper, t, h, 1, time=t)
            if port.getter is not None:
                self._check(port.name, port.get_name, port.getter, time=t)
        for _ in range(self.max_iterations):
            change = 0.0
            for port in ports:
                before = [v.copy() for v in port.inputs]
                self._transfer(port, t + h)
                change = max(change, _change(before, port.inputs))
            if change <= self.tolerance:
                return 0
        raise SimulationError(f"algebraic loop {' -> '.join(group)} did not converge in "
                              f"{self.max_iterations} iterations at t = {t + h:.12g} s "
                              f"(largest input change {change:.3g})", time=t + h)

    def _stages(self) -> None:
        """The per-step call lists of both algorithms."""
        ports = list(self._ports.values())
        self._jacobi = ([p.gather for p in ports if p.gather is not None],
                        [p.setter for p in ports if p.setter is not None],
                        [p.stepper for p in ports],
                        [p.getter for p in ports if p.getter is not None])
        stages = []
        # A stage of one component, not in a loop, is a Jacobi step of it alone: gather,
        # set, step, get. Each such stage in C where it can be (orchestrator.native).
        native_stages = []
        for group in self.groups:
            if len(group) > 1 or group[0] in self._looped:
                stepper = partial(self._loop_step, group)
                self._names[id(stepper)] = (group[0], "fmi2DoStep")
                stages.append((None, None, stepper, None, group[0]))
                native_stages.append(None)
            else:
                p = self._ports[group[0]]
                stages.append((p.gather, p.setter, p.stepper, p.getter, p.name))
                native_stages.append(self._native_step([p]) if self.algorithm != "jacobi"
                                     else None)
        self._gauss_seidel = stages
        self._gauss_seidel_native = native_stages
        self._native = (self._native_step(ports)
                        if self._pool is None and self.algorithm == "jacobi" else None)
        self._workers: list[tuple] = []
        self._order = {name: i for i, name in enumerate(self._ports)}
        if self._pool is None:
            self._time_calls()
            return
        # Jacobi with workers: the master's own components, for a step reading the first
        # value buffer (writing the second) and for one reading the second, each with the
        # row of the buffer it reads; per worker the handles of its calls, gathers first,
        # then in the order of the sequential step, and their names.
        remote = {n for n, s in self.slaves.items() if getattr(s, "pool", None) is not None}
        local = [p for p in ports if p.name not in remote]
        setters = [p.setter for p in local if p.setter is not None]
        steppers = [p.stepper for p in local]
        self._parallel_steps = [
            _ParallelStep([p.gather for p in local if p.gather is not None], setters,
                          steppers, [p.getter_b for p in local if p.getter_b is not None],
                          self._fill_rows[0]),
            _ParallelStep([p.gather_b for p in local if p.gather_b is not None], setters,
                          steppers, [p.getter for p in local if p.getter is not None],
                          self._fill_rows[1])]
        # The master's own calls of each, after its gathers, in C where they can be.
        natives = [self._native_step(local, gathers=False, second=second)
                   for second in (True, False)]
        self._parallel_native = None if None in natives else natives
        for worker in self._pool.workers:
            mine = [p for p in ports if p.name in worker.components]
            if not mine:
                continue
            plan = ([h for p in mine for h in p.remote_gathers[0]],
                    [h for p in mine for h in p.remote_gathers[1]],
                    [c.handle for p in mine for c in p.set_calls],
                    [p.stepper.handle for p in mine],
                    [c.handle for p in mine for c in p.get_calls_b],
                    [c.handle for p in mine for c in p.get_calls])
            names = ([(p.name, f"fmi2Set{kind}") for p in mine
                      for kind, _ in zip(self._feeds[p.name], p.set_calls, strict=True)]
                     + [(p.name, "fmi2DoStep") for p in mine]
                     + [(p.name, f"fmi2Get{kind}") for p in mine
                        for kind, _ in zip(self._reads[p.name], p.get_calls, strict=True)])
            self._workers.append((worker, plan, names))
        self._time_calls()

    def _time_calls(self) -> None:
        """With ``timing``: a timer around every call of the stepping loops."""
        if self.timing is None:
            return
        spent = self.timing
        spent.update(dict.fromkeys(self.config.components, 0.0))
        spent.update({"(orchestrator)": 0.0, "(stepping)": 0.0})

        def timed(call, key):
            if call is None:
                return None

            def run(*args):
                start = perf_counter()
                try:
                    return call(*args)
                finally:
                    spent[key] += perf_counter() - start
            run.__wrapped__ = call  # for _failed_name
            if id(call) in self._names:
                self._names[id(run)] = self._names[id(call)]
            self._keep_timers.append(run)
            return run

        self._keep_timers: list[Callable] = []
        gather_names = self._gather_names
        gathers, setters, steppers, getters = self._jacobi
        self._jacobi = ([timed(f, gather_names[id(f)]) for f in gathers],
                        *([timed(f, self._names[id(f)][0]) for f in calls]
                          for calls in (setters, steppers, getters)))
        self._gauss_seidel = [(timed(g, name), timed(a, name), timed(b, name),
                               timed(c, name), name)
                              for g, a, b, c, name in self._gauss_seidel]
        self._fill_row = timed(self._fill_row, "(orchestrator)")
        if self._workers:
            self._parallel_steps = [
                _ParallelStep([timed(f, gather_names[id(f)]) for f in step.gathers],
                              *([timed(f, self._names[id(f)][0]) for f in calls]
                                for calls in (step.setters, step.steppers, step.getters)),
                              timed(step.fill, "(orchestrator)"))
                for step in self._parallel_steps]

    def simulate(self, start_time: float, step_size: float, n_steps: int,
                 observers: Sequence[Observer] = (),
                 progress: Callable[[int, int], None] | None = None,
                 end_time: float | None = None) -> int:
        """Step ``n_steps`` communication steps of ``step_size`` s from ``start_time``.

        Observers get the row of ``start_time`` (after initialization) and one row
        after each step: ``n_steps + 1`` rows.

        Parameters
        ----------
        start_time : float
            ``t0`` in s; step ``k`` starts at ``t0 + k*step_size``.
        step_size : float
            Communication step ``h`` in s (> 0).
        n_steps : int
        observers : sequence of Observer
            Already started; they are not finished here.
        progress : callable (done, total), optional
            Called about 200 times during the run (at least every :data:`MAX_CHUNK`
            steps).
        end_time : float, optional
            No step ends after it: the last step is cut short to end there (a stop time
            between two points of the grid). None: ``t0 + n_steps*step_size``.

        Returns
        -------
        int
            Number of steps done (``n_steps``).

        Raises
        ------
        SimulationError
            A slave failed: names the component, the FMI function, the time and the log.
        Interrupted
            :func:`request_stop` was called.
        """
        if step_size <= 0.0:
            raise ValueError(f"step_size must be > 0 s, got {step_size}")
        if end_time is not None and n_steps > 0 and not (
                start_time + (n_steps - 1) * step_size < end_time
                <= start_time + n_steps * step_size):
            raise ValueError(f"end_time {end_time} s must lie in the last of the {n_steps} "
                             f"steps of {step_size} s from {start_time} s")
        observe = [o.observe for o in observers]
        if self.timing is not None:
            observe = [self._keep_observer(f) for f in observe]
        started = perf_counter()
        self.steps_done = 0
        try:
            end = start_time + n_steps * step_size if end_time is None else end_time
            self._t_end = start_time
            return self._simulate(start_time, step_size, n_steps, observe, progress, end)
        except SimulationError as exc:
            if exc.time is not None and not isinstance(exc, Interrupted):
                # The steps before the failed one (a chunk may have been under way).
                done = int((exc.time - start_time) / step_size + 1e-9)
                self.steps_done = max(self.steps_done, min(done, n_steps))
            raise
        finally:
            if self.timing is not None:
                self.timing["(stepping)"] += perf_counter() - started

    @property
    def time_reached(self) -> float:
        """Where the last step of :meth:`simulate` ended, s (its start time before one)."""
        return self._t_end

    def _keep_observer(self, call: Callable) -> Callable:
        spent = self.timing

        def observe(row):
            start = perf_counter()
            call(row)
            spent["(orchestrator)"] += perf_counter() - start
        return observe

    def _simulate(self, start_time: float, step_size: float, n_steps: int, observe: list,
                  progress, end: float) -> int:
        row = self._fill_row(start_time)
        for call in observe:
            call(row)
        chunk = max(1, min(n_steps // 200, MAX_CHUNK))
        self._chunk_steps = chunk
        if self._workers:
            self._simulate_parallel(start_time, step_size, n_steps, chunk, observe, progress,
                                    end)
            return n_steps
        for k0 in range(0, n_steps, chunk):
            _stop_if_requested(start_time + k0 * step_size)
            k1 = min(n_steps, k0 + chunk)
            if self.algorithm == "jacobi":
                self._run_jacobi(start_time, step_size, k0, k1, observe, end)
            else:
                self._run_gauss_seidel(start_time, step_size, k0, k1, observe, end)
            self.steps_done = k1
            self._watch_nan(self._t_end)
            if progress is not None:
                progress(k1, n_steps)
        return n_steps

    def _watch_nan(self, t: float) -> None:
        """An SspWarning, once per output, for each Real output read that is NaN at the
        end of a chunk of steps (``t``): FMI 2.0 allows NaN, but fed on through a
        connection it spoils every result after it, with the run ending normally."""
        buffers = [self.values["Real"]]
        if self._values_b is not None:
            buffers.append(self._values_b["Real"])
        found = [np.flatnonzero(np.isnan(b)) for b in buffers if np.isnan(b.sum())]
        new = sorted({int(slot) for slots in found for slot in slots} - self._nan_said)
        if not new:
            return
        self._nan_said.update(new)
        names = {slot: f"{c}.{v}" for (c, v), (kind, slot) in self._slots.items()
                 if kind == "Real"}
        feeds: dict[str, list[str]] = {}
        for c in self.config.connections:
            feeds.setdefault(str(c.start), []).append(str(c.end))
        for slot in new:
            name = names.get(slot, "?")
            fed = f", fed on to {', '.join(feeds[name])}" if name in feeds else ""
            warnings.warn(f"output {name} is NaN at t = {t:.12g} s (or before, within the "
                          f"last {self._chunk_steps} steps){fed}", SspWarning, stacklevel=2)

    def _native_step(self, ports: list[_Port], gathers: bool = True,
                     second: bool = False) -> tuple | None:
        """The C step (:mod:`orchestrator.native`) of the Jacobi step of ``ports``, and
        per phase of its calls the component and FMI function each names in a failure:
        None when it does not apply (a component is no FMU, a value map, timers) and the
        Python loop runs. ``gathers``: with the ports' gathers (a process of its own;
        with workers the master gathers before it records a row); ``second``: the
        getters of the second value buffer (with workers, a step reading the first)."""
        if self.timing is not None:
            return None
        calls = {"set": [], "step": [], "get": []}
        for p in ports:
            calls["set"] += [(c, p.name, f"fmi2Set{kind}")
                             for c, kind in zip(p.set_calls, self._feeds[p.name], strict=True)]
            calls["step"].append((p.stepper, p.name, "fmi2DoStep"))
            calls["get"] += [(c, p.name, f"fmi2Get{kind}")
                             for c, kind in zip(p.get_calls_b if second else p.get_calls,
                                                self._reads[p.name], strict=True)]
        step = JacobiStep.plan([g for p in ports for g in p.gather_calls] if gathers else [],
                               *([c for c, _, _ in calls[phase]]
                                 for phase in ("set", "step", "get")))
        if step is None:
            return None
        return step, {phase: [(name, function) for _, name, function in entries]
                      for phase, entries in calls.items()}

    def _run_jacobi_native(self, t0: float, h: float, k0: int, k1: int, observe: list,
                           end: float) -> None:
        """:meth:`_run_jacobi` with each step's calls made by the C step."""
        native, failed_calls = self._native
        step = native.step
        fill = self._fill_row
        t = self._t_end
        try:
            for k in range(k0, k1):
                dt, t_next = _step(t, t0 + (k + 1) * h, end)
                failure = step(t, dt)
                if failure:
                    self._fail_native(failed_calls, failure, t, t_next)
                row = fill(t_next)
                t = t_next
                for f in observe:
                    f(row)
        finally:
            self._t_end = t

    def _fail_native(self, failed_calls: dict, failure: tuple, t: float,
                     t_next: float) -> None:
        """:meth:`_fail` for the call a C step reported (``(status, phase, index)``,
        :meth:`JacobiStep.step <orchestrator.native.JacobiStep.step>`), named by
        ``failed_calls`` of :meth:`_native_step`; a getter's failure is at ``t_next``."""
        status, phase, index = failure
        component, function = failed_calls[phase][index]
        self._fail(component, function, status, t_next if phase == "get" else t)

    def _run_jacobi(self, t0: float, h: float, k0: int, k1: int, observe: list,
                    end: float) -> None:
        if self._native is not None:
            self._run_jacobi_native(t0, h, k0, k1, observe, end)
            return
        gathers, setters, steppers, getters = self._jacobi
        fill = self._fill_row
        names = self._names
        t = self._t_end  # where the last step ended: t0 + k0*h, to an ulp
        f = None
        try:
            for k in range(k0, k1):
                dt, t_next = _step(t, t0 + (k + 1) * h, end)
                for f in gathers:
                    f()
                for f in setters:
                    status = f()
                    if status > 1:
                        self._fail_call(f, status, t)
                for f in steppers:
                    status = f(t, dt, 1)
                    if status > 1:
                        self._fail_call(f, status, t)
                for f in getters:
                    status = f()
                    if status > 1:
                        self._fail_call(f, status, t_next)
                row = fill(t_next)
                t = t_next
                for f in observe:
                    f(row)
        except SimulationError:
            raise
        except Exception as exc:  # a Python slave raised inside its call
            if id(f) not in names:
                raise
            self._raised(*names[id(f)], exc, t)
        finally:
            self._t_end = t

    def _simulate_parallel(self, t0: float, h: float, n_steps: int, chunk: int,
                           observe: list, progress, end: float) -> None:
        """:meth:`simulate` with workers: their stepping loops run for the whole call;
        a failure is reported after they left it (its FMU log is read from them)."""
        failures: list[tuple] = []
        entered = []
        self._steps_run = 0  # steps done in this call (which value buffer is current)
        try:
            for worker, plan, _ in self._workers:
                entered.append(worker)
                worker.enter(plan, timing=self.timing is not None)
            for k0 in range(0, n_steps, chunk):
                _stop_if_requested(t0 + k0 * h)
                k1 = min(n_steps, k0 + chunk)
                failures = self._run_parallel(t0, h, k0, k1, observe, end)
                if failures:
                    break
                self.steps_done = k1
                self._watch_nan(self._t_end)  # the workers wait for the next chunk
                if progress is not None:
                    progress(k1, n_steps)
        finally:
            # A step still running (an exception cut the loop) gets a few seconds, half a
            # second after a KeyboardInterrupt (a second Ctrl-C: stop at once).
            cut = sys.exc_info()[0]
            timeout = 0.5 if cut is not None and issubclass(cut, KeyboardInterrupt) else \
                _TEARDOWN_TIMEOUT
            for worker, _, names in self._workers:
                if worker not in entered:
                    continue
                try:
                    # A step an exception cut (an observer raised, Ctrl-C) ran on in
                    # the worker: its failure is marked, though not reported.
                    self._worker_failure(worker, names, *worker.leave(timeout), t0, h)
                except SimulationError as exc:
                    failures.append(self._worker_died(exc))
            if self._values_b is not None and self._steps_run & 1:
                # The values of the last step done are in the second buffer: the first
                # is the one the Master's values (and a next simulate) stand for.
                for kind, values in self.values.items():
                    values[:] = self._values_b[kind]
            if self.timing is not None:
                self._add_worker_timing()
        if not failures:
            return
        # Every component that failed in this step is marked (_failure); the one
        # reported is the first in the sequential step's order.
        *_, kind, detail = min(failures, key=lambda f: (f[0], f[1]))
        if kind == "died":
            raise detail
        component, function, status_or_exc, time = detail
        if kind == "status":
            self._fail(component, function, status_or_exc, time)
        if kind == "remote-raised":
            type_name, message = status_or_exc.raised()
            status_or_exc = WorkerError(type_name, message)
        self._raised(component, function, status_or_exc, time)

    def _add_worker_timing(self) -> None:
        """The workers' call times, added per component (a dead worker's are lost)."""
        for worker, _, _ in self._workers:
            try:
                spent = worker.spent()
            except SimulationError:
                continue
            for component, seconds in spent.items():
                self.timing[component] += seconds

    def _own_step(self, setters: list, steppers: list, getters: list, t: float,
                  h: float) -> tuple | None:
        """The master's own calls of a step with workers (after its gathers): the failure
        (see :meth:`_failure`) of the first that failed, or None."""
        f = None
        try:
            for calls, phase_args in ((setters, ()), (steppers, (t, h, 1)), (getters, ())):
                for f in calls:
                    status = f(*phase_args)
                    if status > 1:
                        return self._failure("status", *self._name_of(f), status, t, h)
        except Exception as exc:  # a Python slave raised inside its call
            if id(f) not in self._names:
                raise
            return self._failure("raised", *self._names[id(f)], exc, t, h)
        return None

    def _own_step_native(self, native: tuple, t: float, h: float) -> tuple | None:
        """:meth:`_own_step` by the C step (:meth:`_native_step`)."""
        step, failed_calls = native
        failure = step.step(t, h)
        if not failure:
            return None
        status, phase, index = failure
        return self._failure("status", *failed_calls[phase][index], status, t, h)

    def _failure(self, kind: str, component: str, function: str, what, t: float,
                 h: float) -> tuple:
        """A failure sortable in the sequential step's order: phase (set, step, get),
        then component order; a get's status is at ``t + h``."""
        phase = _phase(function)
        late = phase == 2 and kind == "status"  # as _run_jacobi: a raise is reported at t
        # Marked at once (an fmi2Fatal instance is never freed), whatever ends the run.
        self._state[component] = _failed_state(function, what if kind == "status" else None)
        return (phase, self._order[component], kind,
                (component, function, what, t + h if late else t))

    def _worker_failure(self, worker, names: list[tuple[str, str]], status: int, index: int,
                        t: float, h: float) -> tuple | None:
        """The failure (see :meth:`_failure`) of a worker's step that ended with
        ``status`` at its call ``index`` (:meth:`_Worker.wait`), None when it succeeded."""
        if not status:
            return None
        component, function = names[index]
        if status == RAISED:
            return self._failure("remote-raised", component, function, worker, t, h)
        return self._failure("status", component, function, status, t, h)

    def _worker_died(self, exc: SimulationError) -> tuple:
        """The failure of a worker that died (``exc``); its components are marked."""
        for name in exc.components:
            self._state[name] = "failed"
        return (-1, -1, "died", exc)

    def _run_parallel(self, t0: float, h: float, k0: int, k1: int,
                      observe: list, end: float) -> list[tuple]:
        """Steps ``k0..k1`` of Jacobi with workers; the failures of the first step that
        had any (see :meth:`_failure`), or an empty list.

        Step ``k`` reads the value buffer step ``k - 1`` wrote and writes the other one
        (the first buffer for even ``k`` is the one initialization filled): once it is
        posted, each process gathers its own inputs, and the master records row ``k``
        (from the buffer the step reads, which nobody writes during it) while its
        components and the workers' step. Row ``k0`` was recorded before; the row of
        the last step done is recorded on the way out, whatever ends the loop.
        """
        workers = self._workers
        steps = self._parallel_steps
        natives = self._parallel_native
        pending = None  # the row of the last step done, not recorded yet
        try:
            done = self._t_end  # where the last step ended: t0 + k0*h, to an ulp
            for k in range(k0, k1):
                t = done
                dt, t_next = _step(t, t0 + (k + 1) * h, end)
                gathers, setters, steppers, getters, fill = steps[k & 1]
                command = STEP_B if k & 1 else STEP
                for worker, _, _ in workers:
                    worker.post(command, t, dt)
                for f in gathers:
                    f()
                if pending is not None:
                    row = fill(t)
                    pending = None
                    for f in observe:
                        f(row)
                failures = []
                failure = (self._own_step(setters, steppers, getters, t, dt)
                           if natives is None else self._own_step_native(natives[k & 1], t, dt))
                if failure is not None:
                    failures.append(failure)
                for worker, _, worker_names in workers:
                    try:
                        failure = self._worker_failure(worker, worker_names, *worker.wait(),
                                                       t, dt)
                    except SimulationError as exc:
                        failure = self._worker_died(exc)
                    if failure is not None:
                        failures.append(failure)
                if failures:
                    return failures
                pending = k + 1
                done = t_next
                self._steps_run += 1
        finally:
            if pending is not None:  # the buffer step pending - 1 wrote, read by no step
                self._t_end = done
                row = steps[pending & 1].fill(done)
                for f in observe:
                    f(row)
        return []

    def _run_gauss_seidel(self, t0: float, h: float, k0: int, k1: int, observe: list,
                          end: float) -> None:
        stages = list(zip(self._gauss_seidel, self._gauss_seidel_native, strict=True))
        fill = self._fill_row
        t = self._t_end  # where the last step ended: t0 + k0*h, to an ulp
        stage = None
        try:
            for k in range(k0, k1):
                dt, t_next = _step(t, t0 + (k + 1) * h, end)
                for stage, native in stages:
                    if native is not None:  # the stage's calls in C (_native_step)
                        failure = native[0].step(t, dt)
                        if failure:
                            self._fail_native(native[1], failure, t, t_next)
                        continue
                    gather, setter, stepper, getter, name = stage
                    if gather is not None:
                        gather()
                    if setter is not None:
                        status = setter()
                        if status > 1:
                            self._fail_call(setter, status, t)
                    status = stepper(t, dt, 1)
                    if status > 1:
                        self._fail(name, "fmi2DoStep", status, t)
                    if getter is not None:
                        status = getter()
                        if status > 1:
                            self._fail_call(getter, status, t_next)
                stage = None
                row = fill(t_next)
                t = t_next
                for f in observe:
                    f(row)
        except SimulationError:
            raise
        except Exception as exc:  # a Python slave raised inside its call
            if stage is None:
                raise
            self._raised(stage[4], "a call", exc, t)
        finally:
            self._t_end = t

    # -- teardown -----------------------------------------------------------------------

    def close(self, before_free: Callable[[], None] | None = None) -> list[str]:
        """Terminate and free every slave, whatever state it is in; raises nothing but a
        KeyboardInterrupt met on the way, again after every slave is done.

        First ``fmi2Terminate`` for every slave that left initialization mode and did not
        fail, or whose ``fmi2DoStep`` returned fmi2Discard (the FMI 2.0 co-simulation
        state machine allows it nowhere else: stepComplete and stepFailed), then
        ``before_free`` (the run collects the FMUs' messages, those of the terminates
        included), then ``fmi2FreeInstance`` for every one, except the instances of an
        FMU one of whose instances returned ``fmi2Fatal`` (in a step or in its terminate)
        in the same process: FMI 2.0 (2.1.3) says the computations of *all* its instances
        are then irreparably corrupted and no function of it may be called again. They
        are left to the process (for a pythonfmu FMU, freeing after Fatal releases Python
        objects twice and crashes the interpreter later, at a garbage collection).

        Returns
        -------
        list of str
            Problems met on the way (a terminate that failed or raised), for the report.
        """
        problems: list[str] = []
        fatal = {_home(self.slaves[n]) for n, st in self._state.items() if st == "fatal"}
        interrupt = self._each(self._terminate_one, fatal, problems)
        if before_free is not None:
            try:
                before_free()
            except Exception as exc:  # noqa: BLE001 - teardown goes on
                problems.append(f"collecting the FMUs' messages raised {exc!r}")
        freeing = self._each(self._free_one, fatal, problems)  # also after an interrupt
        interrupt = interrupt or freeing
        if interrupt is not None:
            raise interrupt
        return problems

    def _each(self, stage: Callable, fatal: set, problems: list[str]) -> BaseException | None:
        """``stage(name, slave, fatal, problems)`` for every slave, whatever one raises;
        returns a KeyboardInterrupt (or other BaseException) met, for :meth:`close`."""
        interrupt = None
        for name, slave in self.slaves.items():
            try:
                stage(name, slave, fatal, problems)
            except Exception as exc:  # teardown goes on whatever a slave does
                problems.append(f"component {name!r}: teardown raised {exc!r}")
            except BaseException as exc:  # noqa: BLE001 - re-raised after the others
                interrupt = interrupt or exc
        return interrupt

    def _terminate_one(self, name: str, slave, fatal: set, problems: list[str]) -> None:
        """``fmi2Terminate`` where allowed (:meth:`close`); a Fatal one marks the FMU."""
        if self._state.get(name) not in ("initialized", "stepFailed") or _home(slave) in fatal:
            return
        try:
            status = slave.terminate()
        except Exception as exc:  # teardown goes on whatever a slave does
            problems.append(f"component {name!r}: fmi2Terminate raised {exc!r}")
            self._state[name] = "failed"
            return
        if status is not None and status > 1:
            said = [m for m in slave.messages if m.startswith(("[fmi2Error]", "[fmi2Fatal]"))]
            problems.append(f"component {name!r}: fmi2Terminate returned "
                            f"{status_name(status)}" + (f"; FMU log: {said[-1]}" if said else ""))
            self._state[name] = "fatal" if status == FMI2_FATAL else "failed"
            if status == FMI2_FATAL:
                fatal.add(_home(slave))  # no further call of this FMU, terminate included
        else:
            self._state[name] = "terminated"

    def _free_one(self, name: str, slave, fatal: set, problems: list[str]) -> None:
        """``fmi2FreeInstance``, or abandon an instance of a Fatal FMU (:meth:`close`)."""
        if self._state.get(name) in ("freed", "abandoned"):
            return
        if _home(slave) in fatal:
            abandon = getattr(slave, "abandon", None)
            if abandon is not None:
                abandon()
            self._state[name] = "abandoned"
            return
        try:
            slave.free()
        except Exception as exc:  # teardown goes on whatever a slave does
            problems.append(f"component {name!r}: fmi2FreeInstance raised {exc!r}")
        self._state[name] = "freed"


def _fill_real(row: np.ndarray, tail: np.ndarray, values: np.ndarray, indices: np.ndarray,
               time: float) -> np.ndarray:
    """Fast row of Real-only recordings: ``row = [time, values[indices]...]`` (the
    ndarray method: ``np.take`` would add a Python-level dispatch to every step)."""
    row[0] = time
    values.take(indices, out=tail, mode="clip")
    return row


def _step(t: float, t_next: float, end: float) -> tuple[float, float]:
    """One step from ``t`` toward ``t_next`` (cut short to ``end``): ``(h, where it
    ends)``, the end as the FMU computes it, ``t + h`` (module docstring), and an ulp
    shorter where that rounding would pass ``end``."""
    if t_next > end:  # a last step cut short
        t_next = end
    dt = t_next - t
    t_next = t + dt
    if t_next > end:  # a rounded last step: not past the stop time
        dt = math.nextafter(dt, 0.0)
        t_next = t + dt
    return dt, t_next


def _change(before: list[np.ndarray], after: list[np.ndarray]) -> float:
    """Largest ``|after - before| / (1 + |after|)`` over the buffers; a value that stays
    the same (NaN or infinite included) has not changed."""
    largest = 0.0
    for a, b in zip(before, after, strict=True):
        if len(a):
            x, y = a.astype(float), b.astype(float)
            with np.errstate(invalid="ignore"):
                diff = np.abs(y - x) / (1.0 + np.abs(y))
            same = (x == y) | (np.isnan(x) & np.isnan(y))
            diff[same] = 0.0
            largest = max(largest, float(np.nan_to_num(diff, nan=np.inf).max()))
    return largest
