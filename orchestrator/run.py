"""Python API: run an SSP package, or an already built system, and get the results.

``run(path, ...)`` is the whole chain: load (parse + validate, :mod:`orchestrator.loader`)
-> build (extract and instantiate, :mod:`orchestrator.build`) -> initialize and step
(:mod:`orchestrator.master`) -> record (:mod:`orchestrator.record`). It returns a numpy
structured array, ``time`` first, then one float64 field per recorded
``<component>.<variable>``: the same columns as the CSV it can stream at the same time.

Experiment rule. Start time: ``start_time`` argument, else the SSD DefaultExperiment
``startTime``, else 0 s. Stop time: ``stop_time`` argument, else the SSD
``stopTime``, else an error. Step size: ``step_size`` argument, else the SSD
(a ``FixedStepMaster stepSize`` or OSP ``baseStepSize`` annotation of its
DefaultExperiment or system), else the smallest
``DefaultExperiment stepSize`` of the FMUs, else an error. The number of steps is
``n``, the most whose end ``start + n*h`` is not after ``stop`` by more than ``1e-9 h``
(so 0.7 s / 0.1 s is 7 steps; a last point just after ``stop`` is taken as ``stop``).
A stop time between two points of that grid gets one more step, shorter than
``h``, that ends at ``stop`` (as fmpy does), when every FMU declares
``canHandleVariableCommunicationStepSize``; else the run ends at ``start + n*h`` with an
:class:`~orchestrator.errors.SspWarning` saying so. No run goes past ``stop``.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from time import perf_counter

import numpy as np

from orchestrator.build import QUIET, ModelInfo, instantiate, read_model_info
from orchestrator.config import SystemConfig
from orchestrator.errors import SimulationError, SspError, SspWarning
from orchestrator.master import Master, Slave
from orchestrator.record import CsvObserver, MemoryObserver


class ExperimentError(SspError):
    """The run cannot go as asked: no stop time or step size could be determined, they make
    no sense, or the results file would replace the package or one of its files."""


#: The most communication steps one run may take: 1e10 steps of a few microseconds each
#: would already run for days; more is a mistake in the step size or the stop time.
MAX_STEPS = 10 ** 10


def resolve_experiment(config: SystemConfig, start_time: float | None = None,
                       stop_time: float | None = None, step_size: float | None = None,
                       models: Mapping[str, ModelInfo] | None = None, required: bool = True
                       ) -> tuple[float, float, float, int]:
    """Apply the experiment rule of the module docstring.

    Parameters
    ----------
    config : SystemConfig
    start_time, stop_time, step_size : float, optional
        Overrides, in s.
    models : mapping of str to ModelInfo, optional
        For the FMUs' DefaultExperiment step sizes when the config has none.
    required : bool
        False: a stop time or step size that nothing gives is no error (``validate``: a
        run gives them); it comes back as None, with 0 steps, and the values it has
        are checked all the same; so is a run of more than :data:`MAX_STEPS` steps.

    Returns
    -------
    (start_time, stop_time, step_size, n_steps)

    Raises
    ------
    ExperimentError
        Missing stop time or step size, a time that is no finite number,
        ``step_size <= 0`` or not above the resolution of the times (an ulp), ``stop <
        start``, or more than :data:`MAX_STEPS` steps.
    """
    where = config.source or config.name
    t0 = start_time if start_time is not None else (config.experiment.start_time or 0.0)
    stop = stop_time if stop_time is not None else config.experiment.stop_time
    if stop is None and required:
        raise ExperimentError(f"{where}: no stop time: the SSD has no DefaultExperiment "
                              "stopTime; give one (--stop-time T, in s)")
    h = step_size if step_size is not None else config.experiment.step_size
    if h is None and models:
        steps = [m.default_step_size for m in models.values()
                 if m.default_step_size is not None and math.isfinite(m.default_step_size)
                 and m.default_step_size > 0.0]
        h = min(steps) if steps else None
    if h is None and required:
        raise ExperimentError(f"{where}: no step size: neither the SSD nor any FMU "
                              "DefaultExperiment gives one; give one (--step-size H, in s)")
    if h is not None and (not h > 0.0 or not math.isfinite(h)):
        raise ExperimentError(f"{where}: step size must be a positive number of s, got {h}")
    for label, value in (("start", t0), ("stop", stop)):
        if value is not None and not math.isfinite(value):
            raise ExperimentError(f"{where}: {label} time must be a finite number of s, "
                                  f"got {value}")
    if stop is not None and stop < t0:
        raise ExperimentError(f"{where}: stop time {stop} s is before start time {t0} s")
    if stop is None or h is None or (not required and not (stop - t0) / h <= MAX_STEPS):
        return float(t0), stop, h, 0  # type: ignore[return-value]  (required=False)
    steps = (stop - t0) / h
    if not steps <= MAX_STEPS:
        raise ExperimentError(f"{where}: {stop - t0:g} s at a step of {h:g} s is {steps:.3g} "
                              f"steps, more than {MAX_STEPS:.0e} (a step size in the wrong "
                              "unit?)")
    # Points t0 + k h a step apart must be distinct doubles (else a step is empty or goes
    # back): each is rounded by half an ulp at most, so a step over an ulp keeps them
    # increasing.
    largest = max(abs(t0), abs(stop))
    if not h > math.ulp(largest):
        raise ExperimentError(f"{where}: step size {h:g} s is not above the time resolution "
                              f"of doubles at {largest:g} s, where they are "
                              f"{math.ulp(largest):.3g} s apart: the communication points "
                              "would not increase")
    return float(t0), float(stop), float(h), step_count(t0, stop, h)


def step_count(t0: float, stop: float, h: float) -> int:
    """Whole steps of ``h`` from ``t0`` that end by ``stop``, a grid point within
    ``1e-9 h`` after it included (0.7 s / 0.1 s is 7 steps although ``7*0.1 > 0.7``): an
    absolute slack, not one that grows with the number of steps."""
    n_steps = int(math.floor((stop - t0) / h))
    while t0 + (n_steps + 1) * h <= stop + 1e-9 * h:
        n_steps += 1
    while n_steps > 0 and t0 + n_steps * h > stop + 1e-9 * h:
        n_steps -= 1
    return n_steps


def thin_run(t0: float, stop: float, h: float) -> str | None:
    """Why a run of these times is likely not what was meant, else None: no step at all
    (stop = start: only the initial row), or a step size longer than the run (one step,
    cut short to end on the stop time, or none for an FMU that cannot shorten it)."""
    if stop == t0:
        return (f"the stop time is the start time ({t0:g} s): no step, the results are the "
                "initial row only")
    if t0 + h > stop + 1e-9 * h:  # the slack of step_count: 0.1 s from 0.2 to 0.3 s fits
        return (f"the step size {h:g} s is longer than the run from {t0:g} to {stop:g} s: "
                "at most one step")
    return None


def last_steps(t0: float, stop: float, h: float, n_steps: int,
               models: Mapping[str, ModelInfo]) -> tuple[int, float, str | None]:
    """The steps a run takes and where it ends, by the experiment rule of the module
    docstring: ``(steps, end time, why it ends before stop)``, the last None when it
    ends at ``stop``."""
    end = t0 + n_steps * h
    if not stop - end > 1e-9 * h:  # on the grid, to rounding: a point just after stop is stop
        return n_steps, min(end, stop), None
    fixed = sorted(name for name, m in models.items() if not m.variable_step)
    if not fixed:
        return n_steps + 1, stop, None
    return n_steps, end, (f"the stop time {stop:g} s is not a whole number of steps of "
                          f"{h:g} s from {t0:g} s, and {', '.join(fixed)} cannot take a "
                          f"shorter last step (canHandleVariableCommunicationStepSize is "
                          f"false): the run ends at {end:.12g} s")


def simulate_system(config: SystemConfig, slaves: Mapping[str, Slave], *,
                    start_time: float | None = None, stop_time: float | None = None,
                    step_size: float | None = None, algorithm: str = "jacobi",
                    loop: str = "error", record: Sequence[str] | None = None,
                    output: str | Path | None = None, in_memory: bool = True,
                    progress: Callable[[int, int], None] | None = None,
                    tolerance: float = 1e-10, timing: dict | None = None,
                    log: list[str] | None = None,
                    phases: dict | None = None) -> np.ndarray | None:
    """Run already instantiated slaves; terminate and free them all in any case.

    Parameters
    ----------
    config : SystemConfig
    slaves : mapping of str to Slave
        One per component. Freed when this returns or raises.
    start_time, stop_time, step_size : float, optional
        Overrides of the experiment, in s.
    algorithm : {"jacobi", "gauss-seidel"}
    loop : {"error", "iterate"}
        Algebraic loops: an error, or solved by fixed-point iteration.
    record : sequence of str, optional
        Glob patterns of recorded ``component.variable`` (default: every output).
    output : str or Path, optional
        CSV file the rows are streamed to.
    in_memory : bool
        Keep the rows in memory and return them (False: return None; use with
        ``output`` for long runs).
    progress : callable (done, total), optional
    tolerance : float
        Relative tolerance of fixed-point iterations.
    timing : dict, optional
        Filled with where the stepping time went (see :func:`run`).
    log : list, optional
        Extended with the FMUs' messages above fmi2OK (see :func:`run`).
    phases : dict, optional
        Filled with the seconds of ``initialize``, ``step`` and ``finish``, and the
        ``simulated`` time (see :func:`run`).

    Returns
    -------
    numpy.ndarray or None
        Structured array, ``time`` then the recorded columns.

    Raises
    ------
    SystemStructureError, ExperimentError
        Before the first FMI call of initialization.
    SimulationError
        A slave failed; what was recorded before is in ``output`` (and in the
        exception's ``result`` attribute when ``in_memory``).
    """
    observers: list = []
    master = None
    memory = MemoryObserver() if in_memory else None
    clock = _Phases(phases)
    clock.enter("initialize")
    try:
        t0, stop, h, n_steps = resolve_experiment(
            config, start_time, stop_time, step_size,
            {n: s.model for n, s in slaves.items()})
        master = Master(config, slaves, algorithm=algorithm, loop=loop, record=record,
                        tolerance=tolerance, timing=timing is not None)
        if output is not None:
            observers.append(CsvObserver(output, types=master.column_types))
        if memory is not None:
            observers.append(memory)
        n_steps, end, _ = last_steps(t0, stop, h, n_steps,
                                     {n: s.model for n, s in slaves.items()})
        for observer in observers:
            observer.start(master.columns, n_steps + 1)
        master.initialize(t0, stop)
        clock.enter("step")
        try:
            master.simulate(t0, h, n_steps, observers, progress=progress, end_time=end)
        finally:
            if phases is not None:
                phases["simulated"] = max(0.0, master.time_reached - t0)
            if timing is not None:
                timing.update(seconds=dict(master.timing), steps=master.steps_done, process={
                    name: getattr(getattr(s, "worker", None), "index", 0)
                    for name, s in slaves.items()})
    except SimulationError as exc:
        if memory is not None:
            exc.result = memory.result()
        raise
    finally:
        clock.enter("finish")
        try:
            for observer in observers:
                observer.finish()
        finally:
            collect = None if log is None else (lambda: log.extend(fmu_messages(slaves)))
            if master is not None:
                # The messages after the terminates (theirs included), before the frees.
                problems = master.close(before_free=collect)
                if log is not None:  # the results are complete: reported, not raised
                    log.extend(f"[teardown] {p}" for p in problems)
            else:
                if collect is not None:
                    collect()
                for slave in slaves.values():
                    try:
                        slave.free()
                    except Exception:  # noqa: BLE001 - teardown never masks the error
                        pass
            clock.enter(None)
    return memory.result() if memory is not None else None


class _Phases:
    """The seconds of a run's phases, added into ``into`` (a dict; None: not timed): each
    :meth:`enter` ends the phase under way (if any) and begins the next (None: none)."""

    def __init__(self, into: dict | None):
        self.into = into
        self.name: str | None = None
        self.since = perf_counter()

    def enter(self, name: str | None) -> None:
        now = perf_counter()
        if self.into is not None and self.name is not None:
            self.into[self.name] = self.into.get(self.name, 0.0) + now - self.since
        self.name, self.since = name, now


def fmu_messages(slaves: Mapping[str, Slave]) -> list[str]:
    """Every slave's kept log lines of status fmi2Warning and above, component by
    component (the first and the last of each, with a ``[dropped]`` line counting the
    others: :class:`orchestrator.build.MessageLog`)."""
    lines = []
    for slave in slaves.values():
        try:
            lines.extend(m for m in slave.messages if not m.startswith(QUIET))
        except Exception:  # noqa: BLE001 - a dead worker's messages are in the error
            pass
    return lines


def run(path: str | Path, ssd: str | None = None, stop_time: float | None = None,
        step_size: float | None = None, algorithm: str = "jacobi",
        output: str | Path | None = None, record: Sequence[str] | None = None, *,
        start_time: float | None = None, loop: str = "error", in_memory: bool = True,
        progress: Callable[[int, int], None] | None = None, logging_on: bool = True,
        release_gil: bool = False, tolerance: float = 1e-10,
        parameter_sets: Sequence[str | Path] = (),
        parameters: Mapping[str, object] | None = None, jobs: int = 1,
        placement: Mapping[str, int] | None = None,
        timing: dict | None = None, log: list[str] | None = None,
        phases: dict | None = None) -> np.ndarray | None:
    """Load, validate, build and run an SSP package.

    Parameters
    ----------
    path : str or Path
        ``.ssp`` archive or unpacked package folder.
    ssd : str, optional
        SSD file in the package (default ``SystemStructure.ssd``).
    stop_time, step_size, start_time : float, optional
        Overrides of the experiment, in s (rule in the module docstring).
    algorithm : {"jacobi", "gauss-seidel"}
    output : str or Path, optional
        Results CSV, streamed while running.
    record : sequence of str, optional
        Glob patterns of recorded ``component.variable`` (``*``, ``?``; brackets are
        literal: ``irb2000.q[*]``); default every output.
    loop : {"error", "iterate"}
        Algebraic loops: reported by name (default) or solved by fixed-point iteration.
    in_memory : bool
        Return the rows (default); False returns None and only streams to ``output``.
    progress : callable (done, total), optional
        Progress callback (the CLI's tqdm bar).
    logging_on : bool
        ``loggingOn`` of ``fmi2Instantiate`` (default on, see :mod:`orchestrator.build`).
    release_gil : bool
        Release the GIL around the FMI calls of pythonfmu FMUs too (those of other FMUs
        always release it: :mod:`orchestrator.build`).
    tolerance : float
        Relative tolerance of fixed-point iterations.
    parameter_sets, parameters
        Parameter overrides, above every binding of the package: ``.ssv`` files, then
        single values ``{"controller.Kc[1]": 0.002}`` (see :func:`orchestrator.loader.load`).
    jobs : int
        Processes stepping the components (Jacobi only): 1 (default) runs every FMU in
        this process; ``N > 1`` starts ``N - 1`` worker processes (see
        :mod:`orchestrator.parallel`). The results are the same to the bit.
    placement : mapping of str to int, optional
        Process of a component, ``0`` this one, ``1..jobs-1`` a worker; above the
        SSD's own placement for ``jobs`` processes (its annotation
        :data:`orchestrator.ssd.PLACEMENT_ANNOTATION`), and the components neither
        places are dealt out in order (:func:`orchestrator.parallel.place`).
    timing : dict, optional
        Filled (also when the run fails) with ``seconds``: the stepping loop's seconds
        inside each component's FMI calls and the gathers of its inputs,
        ``"(orchestrator)"`` (rows and observers) and ``"(stepping)"`` (the whole loop);
        ``steps``: the steps done; ``process``: where each component ran. A timer around
        every call costs some 0.2 us each.
        :func:`orchestrator.parallel.format_timing` prints it.
    log : list, optional
        Extended, also when the run fails, with the FMUs' log messages of status
        fmi2Warning and above (``"[fmi2Warning] contact: BeamContact: JR3 reading ..."``),
        component by component: what a run that ends normally has to say, such as a
        saturated sensor or a joint at its stop. Messages come only from FMUs
        instantiated with logging on (``logging_on``). Then one ``[teardown] ...`` line
        per problem of the teardown (an ``fmi2Terminate`` that failed: the results are
        complete, so it is reported here, not raised).
    phases : dict, optional
        Filled with the wall seconds of each phase the run entered, also when it fails
        (the phase that failed included): ``load`` (the package read and validated, its
        experiment resolved), ``instantiate`` (the FMUs extracted and instantiated, the
        workers waited for), ``initialize`` (the master and the recorders set up,
        initialization mode), ``step`` (the steps, the results recorded) and ``finish``
        (the CSV completed, the FMUs terminated and freed). And, once the steps began,
        ``simulated``: the model time they covered, s
        (``simulated / step`` is the real-time factor of the stepping). Unlike ``timing``
        it adds no timer to the steps: they run as they do without it.

    Returns
    -------
    numpy.ndarray or None
        Structured array: ``time`` (s) first, then ``<component>.<variable>`` fields.

    Raises
    ------
    PackageError, SystemStructureError, ExperimentError
        Before any FMU is instantiated.
    SimulationError
        An FMU failed (the CSV holds the rows before the failure).
    """
    from orchestrator.loader import load
    from orchestrator.parallel import WorkerPool, place

    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if jobs > 1 and algorithm != "jacobi":
        raise ValueError(f"jobs = {jobs} needs the Jacobi algorithm (Gauss-Seidel steps one "
                         "component after the other)")
    # The workers start up (interpreter, imports) while this process loads the package.
    clock = _Phases(phases)
    clock.enter("load")
    pool = WorkerPool.take(jobs - 1) if jobs > 1 else None
    lease = pool.lease if pool is not None else None
    config = None
    try:
        config = load(path, ssd, parameter_sets=parameter_sets, parameters=parameters)
        if output is not None:
            _check_output(Path(output), Path(path), config.resources)
        models = {name: read_model_info(c.fmu) for name, c in config.components.items()}
        t0, stop, h, n_steps = resolve_experiment(config, start_time, stop_time, step_size,
                                                  models)
        n_steps, _, short = last_steps(t0, stop, h, n_steps, models)
        if short is not None:
            warnings.warn(f"{config.source or config.name}: {short}", SspWarning, stacklevel=2)
        thin = thin_run(t0, stop, h) if short is None else None  # one warning, one cause
        if thin is not None:
            warnings.warn(f"{config.source or config.name}: {thin}", SspWarning, stacklevel=2)
        described = Master(config, _Described(models), algorithm=algorithm, loop=loop,
                           record=record)
        if in_memory:
            _check_memory(n_steps + 1, len(described.columns))
        if jobs > 1:  # the SSD's placement for this many processes, under the caller's
            placement = {**config.placements.get(jobs, {}), **(placement or {})}
        where = place(list(config.components), jobs, placement)
        # A worker with nothing to step (process 0 may be left to the orchestrator's own
        # work: every FMU in workers isolates them from this process).
        idle = sorted(set(range(1, jobs)) - set(where.values()))
        if idle:
            warnings.warn(f"{config.source or config.name}: {jobs} processes for "
                          f"{len(where)} components: worker process"
                          f"{'es' * (len(idle) > 1)} {', '.join(map(str, idle))} "
                          f"step{'s' * (len(idle) == 1)} none", SspWarning, stacklevel=2)
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
            (os.cpu_count() or 1)
        if jobs > cores:
            warnings.warn(f"{jobs} processes on {cores} cores: a waiting process keeps its "
                          "core busy, so the processes slow each other down (use at most "
                          f"--jobs {cores})", SspWarning, stacklevel=2)
        clock.enter("instantiate")
        slaves = instantiate(config, models, logging_on=logging_on, release_gil=release_gil,
                             jobs=jobs, placement=where, pool=pool)
        clock.enter(None)
        return simulate_system(config, slaves, start_time=start_time, stop_time=stop_time,
                               step_size=step_size, algorithm=algorithm, loop=loop,
                               record=record, output=output, in_memory=in_memory,
                               progress=progress, tolerance=tolerance, timing=timing,
                               log=log, phases=phases)
    finally:
        clock.enter(None)  # a failed load or instantiation: its seconds so far
        if pool is not None:
            pool.retire(lease)  # kept for a next run, or closed (done when it ran)
        if config is not None:
            config.close()


def _check_memory(rows: int, columns: int) -> None:
    """The rows kept in memory (``in_memory``) must fit in this machine's memory."""
    need = 8 * rows * columns
    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # not a POSIX system: no check
        return
    if need > have:
        raise ExperimentError(f"{rows} rows of {columns} values kept in memory would take "
                              f"{need / 2 ** 30:.1f} GiB, more than the "
                              f"{have / 2 ** 30:.1f} GiB of this machine: stream them to a "
                              f"file instead (in_memory=False with an output; the command "
                              f"line does), or record fewer variables")


#: Files of a package folder a results file may not replace (a CSV of an earlier run may).
_PACKAGE_SUFFIXES = {".ssp", ".ssd", ".ssv", ".ssm", ".fmu"}


def _check_output(output: Path, path: Path, package) -> None:
    """The results file must not be the package (``-o cooperative.ssp``) or one of its
    files (an SSD, SSV, SSM or FMU, anything under ``resources/``): the run would replace
    what it runs."""
    target = output.resolve()
    root = getattr(package, "root", None)
    inside = root is not None and target.is_relative_to(root) and target.exists()
    if target == path.resolve() or (inside and (
            target.suffix.lower() in _PACKAGE_SUFFIXES
            or "resources" in target.relative_to(root).parts)) or _hard_link_into(
                target, path, root):
        raise ExperimentError(f"the results file {output} is the package {path} or one of "
                              f"its files: give another --output")


def _hard_link_into(target: Path, path: Path, root: Path | None) -> bool:
    """``target`` is another name (a hard link) of a file the run must not replace: the
    package archive ``path``, or, for a package folder (``root``, also the folder of an
    ``.ssd`` given alone), one of its SSD, SSV, SSM or FMU files or a file under
    ``resources/`` (an earlier run's CSV in the folder may be replaced)."""
    try:
        st = target.stat()
        if st.st_nlink < 2:
            return False
        source = path.resolve()
        if source.is_file() and source.suffix.lower() != ".ssd":
            return os.path.samestat(st, source.stat())
        return root is not None and any(
            os.path.samestat(st, p.stat()) for p in root.rglob("*")
            if p.is_file() and (p.suffix.lower() in _PACKAGE_SUFFIXES
                                or "resources" in p.relative_to(root).parts))
    except OSError:  # no such file yet, or one the check cannot read: the run's own error
        return False


class _Described(dict):
    """Model-only stand-ins, so the master's structure checks run before instantiation."""

    def __init__(self, models: Mapping[str, ModelInfo]):
        super().__init__({name: _ModelOnly(name, model) for name, model in models.items()})


class _ModelOnly:
    """A slave that only has a model: building a Master on it checks the structure."""

    def __init__(self, name: str, model: ModelInfo):
        self.name = name
        self.model = model
        self.messages: list[str] = []

    def setter(self, kind, vrs, buffer):
        return _noop

    def getter(self, kind, vrs, buffer):
        return _noop

    def stepper(self):
        return _noop


def _noop(*args) -> int:
    return 0
