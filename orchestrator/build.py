"""Build the execution's slaves: read modelDescriptions, extract FMUs, instantiate them.

The master (:mod:`orchestrator.master`) drives anything that follows the small
:class:`~orchestrator.master.Slave` protocol. :class:`FmuSlave` implements it for an
FMI 2.0 co-simulation FMU through fmpy, with a fast path for the stepping loop: the
hot calls (``fmi2SetReal``, ``fmi2DoStep``, ``fmi2GetReal`` and the Integer/Boolean
twins) go straight to the FMU's own library functions through ctypes prototypes that
take raw addresses, bound once with :func:`functools.partial` to preallocated value
reference and value arrays. No fmpy wrapper, no per-call conversion or logging.

The hot calls of a pythonfmu FMU keep the GIL (``ctypes.PYFUNCTYPE``): it takes the GIL
back at once anyway, and skipping the release/acquire pair saves about 0.5 us per call.
Those of any other FMU release it (``ctypes.CFUNCTYPE``): its library may call the
logger from a thread of its own while ``fmi2DoStep`` waits for it, which would deadlock
with the GIL kept (``release_gil=True`` releases it for every FMU).

Each instance gets its own callback structure whose ``componentEnvironment`` is a
key into a registry of log lists, so every FMU's log messages are kept per instance
(:attr:`FmuSlave.messages`) and a :class:`~orchestrator.errors.SimulationError` can
quote them. fmpy's native logger proxy formats the variadic messages; it holds a
single Python logger per process, so messages of instances that are not ours (fmpy's
own default callbacks) are passed on to fmpy's printer as before.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import itertools
import re
import shutil
import sys
import tempfile
from collections import deque
from collections.abc import Callable, Sequence
from ctypes import CFUNCTYPE, PYFUNCTYPE, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from orchestrator.config import SystemConfig
from orchestrator.errors import PackageError, SimulationError, SystemStructureError
from orchestrator.native import NativeCall
from orchestrator.package import C_IDENTIFIER, Limits, extract_archive

#: FMI 2.0 status codes (fmi2Functions.h).
STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
FMI2_FATAL = 4

#: Largest total uncompressed size of one FMU archive (zip-bomb guard), bytes.
MAX_FMU_UNPACKED_BYTES = 2 * 1024**3
#: Zip-bomb limits of an FMU's extraction: at most :data:`MAX_FMU_UNPACKED_BYTES` unpacked
#: (counted while decompressing), 100 000 entries, and the compression-ratio check only
#: for entries over 64 MiB (an FMU may well carry a few MiB of a table that compresses
#: 500 to 1).
FMU_LIMITS = Limits(max_entries=100_000, max_entry_size=MAX_FMU_UNPACKED_BYTES,
                    max_total_size=MAX_FMU_UNPACKED_BYTES, ratio_threshold=64 * 2**20)

#: Log messages kept per instance: the first half and the last half of this many (see
#: :class:`MessageLog`).
MAX_LOG_MESSAGES = 1000

#: numpy dtype of the value buffers of each FMI base type.
BUFFER_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}


def status_name(status: int) -> str:
    """Return the FMI 2.0 name of a status code (``3`` -> ``'fmi2Error'``)."""
    if 0 <= status < len(STATUS_NAMES):
        return STATUS_NAMES[status]
    return f"illegal status {status}"


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a modelDescription.

    ``type`` is ``Real``, ``Integer``, ``Boolean`` or ``String`` (an Enumeration is an
    ``Integer``). ``start`` is a Python value of that type or None. ``dependencies`` is
    for outputs only: the names of the inputs the output depends on directly, or None
    when the modelDescription does not say, which FMI 2.0 (section 2.2.8) defines as
    "depends on all inputs".
    """

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    start: bool | int | float | str | None = None
    dependencies: tuple[str, ...] | None = None
    unit: str | None = None


@dataclass(frozen=True)
class ModelInfo:
    """What the orchestrator needs from one modelDescription.xml."""

    model_name: str
    model_identifier: str
    guid: str
    variables: dict[str, Variable]
    default_start_time: float | None = None
    default_stop_time: float | None = None
    default_step_size: float | None = None
    source: str = ""
    #: ``canHandleVariableCommunicationStepSize``: a shorter last step is allowed.
    variable_step: bool = True

    def of_causality(self, causality: str) -> list[Variable]:
        """Variables with that causality, in declaration order."""
        return [v for v in self.variables.values() if v.causality == causality]


def parse_start(type_name: str, text: str | None):
    """A modelDescription ``start`` text as a value of FMI type ``type_name`` (pass
    ``Integer`` for an Enumeration: its value); None without a start."""
    if text is None:
        return None
    if type_name == "Real":
        return float(text)
    if type_name == "Integer":
        return int(text)
    if type_name == "Boolean":
        return text.strip().lower() in ("true", "1")
    return text


def _float_or_none(text) -> float | None:
    return None if text is None else float(text)


def read_model_info(fmu: str | Path) -> ModelInfo:
    """Read the modelDescription of an FMU file or unpacked FMU folder.

    Parameters
    ----------
    fmu : str or Path
        ``.fmu`` archive or a folder holding ``modelDescription.xml``.

    Returns
    -------
    ModelInfo
        Variables (with start values and output dependencies), identifiers and the
        DefaultExperiment.

    Raises
    ------
    SystemStructureError
        The file is missing or unreadable, is not FMI 2.0, or has no CoSimulation.
    """
    fmu = Path(fmu)
    if not fmu.exists():
        raise SystemStructureError([f"FMU file {fmu} does not exist"])
    # The loader's checks read (and validated) the same file already. (Imported here:
    # worker processes import this module and need none of the SSD checks.)
    from orchestrator.validate import validated_model_description

    md = validated_model_description(fmu) if fmu.is_file() else None
    try:
        if md is None:
            md = fmpy.read_model_description(str(fmu), validate=False)
    except Exception as exc:  # fmpy raises plain Exception and lxml/zip errors
        raise SystemStructureError([f"{fmu}: cannot read modelDescription.xml: {exc}"]) from exc
    if md.fmiVersion != "2.0":
        raise SystemStructureError([f"{fmu}: fmiVersion {md.fmiVersion!r}, only 2.0 is supported"])
    if md.coSimulation is None:
        raise SystemStructureError(
            [f"{fmu}: model {md.modelName!r} does not support co-simulation"])
    deps: dict[str, tuple[str, ...] | None] = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:
            deps[unknown.variable.name] = None
        else:
            deps[unknown.variable.name] = tuple(d.name for d in unknown.dependencies)
    variables = {}
    for v in md.modelVariables:
        type_name = "Integer" if v.type == "Enumeration" else v.type
        variables[v.name] = Variable(
            name=v.name,
            value_reference=int(v.valueReference),
            type=type_name,
            causality=v.causality or "local",
            variability=v.variability or "continuous",
            start=parse_start(type_name, v.start),
            dependencies=deps.get(v.name),
            unit=v.unit,
        )
    de = md.defaultExperiment
    return ModelInfo(
        model_name=md.modelName,
        model_identifier=md.coSimulation.modelIdentifier,
        guid=md.guid,
        variables=variables,
        default_start_time=_float_or_none(de.startTime) if de else None,
        default_stop_time=_float_or_none(de.stopTime) if de else None,
        default_step_size=_float_or_none(de.stepSize) if de else None,
        source=str(fmu),
        variable_step=bool(md.coSimulation.canHandleVariableCommunicationStepSize),
    )


def missing_binary(fmu: str | Path, model: ModelInfo) -> str | None:
    """Why the FMU (a ``.fmu`` file or folder) cannot run on this platform: it has no
    ``binaries/<platform>/<modelIdentifier><ext>`` (FMI 2.0, 2.3), else None."""
    import zipfile

    from fmpy import platform, sharedLibraryExtension

    wanted = f"binaries/{platform}/{model.model_identifier}{sharedLibraryExtension}"
    fmu = Path(fmu)
    try:
        if fmu.is_dir():
            present = (fmu / wanted).is_file()
        else:
            with zipfile.ZipFile(fmu) as archive:
                present = wanted in set(archive.namelist())
    except (OSError, zipfile.BadZipFile) as exc:
        return f"{fmu.name}: cannot look for its binary ({exc})"
    return None if present else (f"{fmu.name} has no binary for this platform ({wanted}): "
                                 "it cannot run here")


def extract_fmu(fmu: str | Path, directory: str | Path) -> Path:
    """Extract an FMU archive into ``directory`` (a folder FMU is returned as is).

    Parameters
    ----------
    fmu : str or Path
        The ``.fmu`` file or an unpacked FMU folder.
    directory : str or Path
        Empty target folder.

    Returns
    -------
    Path
        The folder holding ``modelDescription.xml``, ``binaries`` and ``resources``.

    Raises
    ------
    PackageError
        Not a readable zip, an entry escaping the folder (absolute, ``..``, drive
        letter), a symbolic link, an entry that cannot be written, or over the limits of
        :data:`FMU_LIMITS` (the zip-bomb checks of the package's own extraction).
    """
    fmu = Path(fmu)
    if fmu.is_dir():
        return fmu
    extract_archive(fmu, Path(directory), FMU_LIMITS)
    return Path(directory)


# --- logging ----------------------------------------------------------------------------

class MessageLog:
    """One instance's log lines, ``[fmi2Warning] name: text``: the first ``keep // 2``
    lines of status fmi2Warning and above and the last ``keep - keep // 2`` lines of any
    status are kept, and the warnings and errors in between counted by status. The first
    show when trouble started, the last how the run ended; fmi2OK and fmi2Pending lines
    (an FMU's debug chatter) only ever go to the last.

    Iterating gives the kept lines in order, with one line for the dropped ones where
    they were: ``[dropped] contact: 6200 messages not kept (fmi2Warning 6200); the first
    500 and the last 500 are`` (:func:`dropped_counts` reads it back).
    """

    def __init__(self, name: str = "", keep: int = MAX_LOG_MESSAGES):  # keep >= 2
        self.name = name
        self.head: list[str] = []
        self._head_size = keep // 2
        self.tail: deque[str] = deque(maxlen=keep - keep // 2)
        #: Status name (``fmi2Warning``) -> lines of fmi2Warning and above not kept.
        self.dropped: dict[str, int] = {}

    def append(self, line: str) -> None:
        quiet = line.startswith(QUIET)
        if not quiet and len(self.head) < self._head_size:
            self.head.append(line)
            return
        if len(self.tail) == self.tail.maxlen:  # the oldest of the tail goes
            old = self.tail[0]
            if not old.startswith(QUIET):
                status = old[1:old.find("]")]
                self.dropped[status] = self.dropped.get(status, 0) + 1
        self.tail.append(line)

    def __iter__(self):
        yield from self.head
        if self.dropped:
            n = sum(self.dropped.values())
            by = ", ".join(f"{k} {v}" for k, v in sorted(self.dropped.items()))
            yield (f"[dropped] {self.name}: {n} messages not kept ({by}); the first "
                   f"{len(self.head)} and the last {len(self.tail)} are")
        yield from self.tail

    def __len__(self) -> int:
        return len(self.head) + bool(self.dropped) + len(self.tail)


#: The line starts of an FMU's chatter, not its warnings (``[fmi2OK] name: text``).
QUIET = ("[fmi2OK]", "[fmi2Pending]")


_DROPPED = re.compile(r"(\w+) (\d+)")


def dropped_counts(line: str) -> dict[str, int]:
    """The counts by status of a ``[dropped]`` line of :class:`MessageLog` ({} for another
    line)."""
    if not line.startswith("[dropped]"):
        return {}
    counts = line[line.find("(") + 1:line.find(")")]
    return {k: int(v) for k, v in _DROPPED.findall(counts)}


_LOG_LISTS: dict[int, MessageLog] = {}
_LOG_KEYS = itertools.count(1)
#: Also called with each message line of our instances (see :func:`mirror_log`).
_log_mirror: Callable[[str], None] | None = None


def mirror_log(write: Callable[[str], None] | None) -> None:
    """Call ``write(line)`` with every message of this process's instances as it arrives,
    besides keeping it in their ``messages`` (None: stop). A worker process copies them
    to memory its master reads should the worker crash."""
    global _log_mirror
    _log_mirror = write


def _log_message(env, instance_name, status, category, message) -> None:
    key = env or 0
    text = (message or b"").decode("utf-8", "replace")
    name = (instance_name or b"").decode("utf-8", "replace")
    cat = (category or b"").decode("utf-8", "replace")
    line = f"[{status_name(status)}] {name}: {text}" + (f" ({cat})" if cat else "")
    target = _LOG_LISTS.get(key)
    if target is not None:
        target.append(line)
        if _log_mirror is not None:
            _log_mirror(line)
    else:  # fmpy's proxy keeps one Python logger per process: serve fmpy's own FMUs too
        printLogMessage(env, instance_name, status, category, message)


_LOGGER = fmi2CallbackLoggerTYPE(_log_message)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(fmpy.free)

# --- fast-path prototypes ---------------------------------------------------------------

_SET_GET_ARGS = (c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_DO_STEP_ARGS = (c_int, c_void_p, c_double, c_double, c_int)
_FAST_NAMES = {
    ("set", "Real"): "fmi2SetReal", ("get", "Real"): "fmi2GetReal",
    ("set", "Integer"): "fmi2SetInteger", ("get", "Integer"): "fmi2GetInteger",
    ("set", "Boolean"): "fmi2SetBoolean", ("get", "Boolean"): "fmi2GetBoolean",
}

#: Live instances (created and not yet freed), for leak checks in tests.
_LIVE: set[int] = set()


def fmu_identity(slave) -> object:
    """What makes two instances the same FMU: its GUID, else the slave object itself."""
    model = getattr(slave, "model", None)
    return getattr(model, "guid", None) or id(slave)


def live_instance_count() -> int:
    """Number of FMU instances created by this module and not freed yet."""
    return len(_LIVE)


@dataclass
class FmuSlave:
    """One instantiated FMI 2.0 co-simulation FMU, implementing the master's Slave protocol.

    Use :meth:`create`. ``messages`` collects the FMU's log messages.
    """

    name: str
    model: ModelInfo
    fmu: FMU2Slave
    messages: MessageLog
    release_gil: bool = False
    _keep: list = field(default_factory=list, repr=False)
    _log_key: int = 0
    _freed: bool = False

    @classmethod
    def create(cls, name: str, model: ModelInfo, unzip_dir: str | Path,
               logging_on: bool = True, release_gil: bool = False) -> FmuSlave:
        """Load the FMU's library and call ``fmi2Instantiate``.

        Parameters
        ----------
        name : str
            Instance (component) name.
        model : ModelInfo
            Its modelDescription.
        unzip_dir : str or Path
            The extracted FMU.
        logging_on : bool
            ``loggingOn`` argument of ``fmi2Instantiate``. On by default: pythonfmu
            forwards no message at all without it, not even its errors. The last
            first and the last of its messages are kept (:class:`MessageLog`).
        release_gil : bool
            Release the GIL around the hot FMI calls of a pythonfmu FMU too (those of
            another FMU always release it: the module docstring).

        Returns
        -------
        FmuSlave

        Raises
        ------
        SimulationError
            The library cannot be loaded or ``fmi2Instantiate`` returns NULL; the
            message names the component and holds the FMU's log. Also, before loading,
            for a Python FMU that would run modules of another (:func:`python_module_clash`).
        """
        clash = python_module_clash(Path(unzip_dir))
        if clash is not None:
            raise SimulationError(f"component {name!r} ({Path(model.source).name}): {clash}",
                                  component=name)
        _LOADED_FROM.setdefault(Path(unzip_dir).resolve(),
                                f"component {name!r} ({Path(model.source).name})")
        messages = MessageLog(name)
        key = next(_LOG_KEYS)
        _LOG_LISTS[key] = messages
        try:
            fmu = FMU2Slave(guid=model.guid, modelIdentifier=model.model_identifier,
                            unzipDirectory=str(unzip_dir), instanceName=name)
        except Exception as exc:  # fmpy raises plain Exception
            del _LOG_LISTS[key]
            # No binary for this platform: say so rather than name the extraction folder.
            missing = missing_binary(unzip_dir, model)
            why = str(exc) if missing is None else missing.replace(Path(unzip_dir).name, "it", 1)
            raise SimulationError(f"component {name!r}: cannot load the FMU library of "
                                  f"{Path(model.source).name}: {why}", component=name) from exc
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = _ALLOCATE
        callbacks.freeMemory = _FREE
        callbacks.componentEnvironment = key
        fmpy.fmi2.addLoggerProxy(byref(callbacks))
        try:
            fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
        except Exception as exc:  # fmpy raises plain Exception when NULL is returned
            del _LOG_LISTS[key]
            raise SimulationError(f"component {name!r}: fmi2Instantiate failed for "
                                  f"{Path(model.source).name}", component=name,
                                  log=messages) from exc
        slave = cls(name=name, model=model, fmu=fmu, messages=messages,
                    release_gil=release_gil or not is_python_fmu(Path(unzip_dir)),
                    _log_key=key)
        slave._keep.append(callbacks)
        _LIVE.add(id(slave))
        return slave

    # -- slow path (initialization, parameters) -----------------------------------------

    def _call(self, function: str, *args) -> int:
        return int(self.fmu._functions[function](*args))

    def setup_experiment(self, start_time: float, stop_time: float | None) -> int:
        """``fmi2SetupExperiment`` without tolerance."""
        return self._call("fmi2SetupExperiment", self.fmu.component, 0, 0.0, start_time,
                          0 if stop_time is None else 1,
                          0.0 if stop_time is None else stop_time)

    def enter_initialization_mode(self) -> int:
        """``fmi2EnterInitializationMode``."""
        return self._call("fmi2EnterInitializationMode", self.fmu.component)

    def exit_initialization_mode(self) -> int:
        """``fmi2ExitInitializationMode``."""
        return self._call("fmi2ExitInitializationMode", self.fmu.component)

    def terminate(self) -> int:
        """``fmi2Terminate``."""
        return self._call("fmi2Terminate", self.fmu.component)

    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence) -> int:
        """Set values of one type (``Real``, ``Integer``, ``Boolean``, ``String``)."""
        n = len(vrs)
        vr = (c_uint * n)(*vrs)
        if kind == "Real":
            buf = (c_double * n)(*values)
        elif kind in ("Integer", "Boolean"):
            buf = (c_int * n)(*(int(v) for v in values))
        else:
            buf = (ctypes.c_char_p * n)(*(str(v).encode("utf-8") for v in values))
        return self._call(f"fmi2Set{kind}", self.fmu.component, vr, n, buf)

    def get_values(self, kind: str, vrs: Sequence[int]) -> tuple[int, list]:
        """Get values of one type; returns ``(status, values)``."""
        n = len(vrs)
        vr = (c_uint * n)(*vrs)
        if kind == "Real":
            buf = (c_double * n)()
        elif kind in ("Integer", "Boolean"):
            buf = (c_int * n)()
        else:
            buf = (ctypes.c_char_p * n)()
        status = self._call(f"fmi2Get{kind}", self.fmu.component, vr, n, buf)
        if kind == "String":
            return status, [(b or b"").decode("utf-8") for b in buf]
        return status, list(buf)

    # -- fast path (stepping loop) ------------------------------------------------------

    def _raw(self, function: str, argtypes: tuple):
        prototype = (CFUNCTYPE if self.release_gil else PYFUNCTYPE)(*argtypes)
        return prototype(self._address(function))

    def _address(self, function: str) -> int:
        return ctypes.cast(getattr(self.fmu.dll, function), c_void_p).value

    def _bound(self, op: str, kind: str, vrs: Sequence[int],
               buffer: np.ndarray) -> Callable[[], int]:
        if buffer.dtype != BUFFER_DTYPES[kind] or not buffer.flags.c_contiguous:
            raise TypeError(f"component {self.name!r}: {kind} buffer must be a contiguous "
                            f"{np.dtype(BUFFER_DTYPES[kind]).name} array, got {buffer.dtype}")
        vr = np.ascontiguousarray(vrs, dtype=np.uint32)
        self._keep.extend((vr, buffer))
        name = _FAST_NAMES[(op, kind)]
        function = self._raw(name, _SET_GET_ARGS)
        self._keep.append(function)
        call = partial(function, self.fmu.component, vr.ctypes.data, len(vr), buffer.ctypes.data)
        call.native = NativeCall((self._address(name), self.fmu.component, vr.ctypes.data,
                                  len(vr), buffer.ctypes.data), not self.release_gil,
                                 (vr, buffer))
        return call

    def setter(self, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> Callable[[], int]:
        """A zero-argument call setting ``vrs`` from ``buffer``; returns the FMI status."""
        return self._bound("set", kind, vrs, buffer)

    def getter(self, kind: str, vrs: Sequence[int], buffer: np.ndarray) -> Callable[[], int]:
        """A zero-argument call reading ``vrs`` into ``buffer``; returns the FMI status."""
        return self._bound("get", kind, vrs, buffer)

    def stepper(self) -> Callable[[float, float, int], int]:
        """A call ``(t, h, no_set_prior) -> status``: ``fmi2DoStep`` of this instance."""
        function = self._raw("fmi2DoStep", _DO_STEP_ARGS)
        self._keep.append(function)
        call = partial(function, self.fmu.component)
        call.native = NativeCall((self._address("fmi2DoStep"), self.fmu.component),
                                 not self.release_gil)
        return call

    def abandon(self) -> None:
        """Give the instance up without any call (after ``fmi2Fatal``; see Master.close)."""
        self._freed = True
        _LIVE.discard(id(self))
        _LOG_LISTS.pop(self._log_key, None)

    def free(self) -> None:
        """``fmi2FreeInstance`` and unload the library (idempotent)."""
        if self._freed:
            return
        self._freed = True
        _LIVE.discard(id(self))
        try:
            self.fmu.freeInstance()
        finally:
            _LOG_LISTS.pop(self._log_key, None)


#: Python sources of a pythonfmu FMU's folder, ``[(module name, path)]``, by folder.
_PYTHON_SOURCES: dict[Path, list[tuple[str, Path]]] = {}
#: Extracted FMU folder -> the first component loaded from it in this process, named.
_LOADED_FROM: dict[Path, str] = {}
#: (an FMU's source file, a loaded module's file) found to be the same code, or the
#: second not from an FMU.
_SAME_SOURCE: set[tuple[Path, str]] = set()
#: SHA-256 of a source file of an FMU's folder, by path (extracted once per process).
_SOURCE_DIGESTS: dict[str, str | None] = {}


def _source_digest(path: str | Path) -> str | None:
    key = str(path)
    if key not in _SOURCE_DIGESTS:
        try:
            _SOURCE_DIGESTS[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError:
            _SOURCE_DIGESTS[key] = None
    return _SOURCE_DIGESTS[key]


def is_python_fmu(unzip_dir: Path) -> bool:
    """A pythonfmu FMU: its ``resources/slavemodule.txt`` names the slave module."""
    return (unzip_dir / "resources" / "slavemodule.txt").is_file()


def _python_sources(unzip_dir: Path) -> list[tuple[str, Path]]:
    """The modules a pythonfmu FMU brings in ``resources/`` (its slave module and its
    packages, not pythonfmu's own), with their source files; [] for another FMU."""
    folder = unzip_dir.resolve()
    if folder not in _PYTHON_SOURCES:
        resources = folder / "resources"
        found = []
        if is_python_fmu(folder):
            for path in sorted(resources.rglob("*.py")):
                parts = list(path.relative_to(resources).with_suffix("").parts)
                if "__pycache__" in parts or parts[0] == "pythonfmu":
                    continue
                if parts[-1] == "__init__":
                    parts.pop()
                if parts and all(p.isidentifier() for p in parts):
                    found.append((".".join(parts), path))
        _PYTHON_SOURCES[folder] = found
    return _PYTHON_SOURCES[folder]


def python_module_clash(unzip_dir: Path) -> str | None:
    """Why a pythonfmu FMU would not run its own code in this process, else None.

    pythonfmu imports an FMU's modules (``resources/<slave module>.py`` and the packages
    beside it) into the host's interpreter, where they stay in ``sys.modules``: a module
    of that name that another FMU brought in before is the one this FMU gets. When its
    source differs from this FMU's own (two FMUs with the same slave module name, two
    builds of one package), the FMU would silently run the other's code. Modules of the
    host itself (the standard library, site-packages, a checkout) are left to the host,
    and so is pythonfmu's own package, which FMUs of different pythonfmu versions share
    by pythonfmu's design.
    """
    for module_name, path in _python_sources(unzip_dir):
        loaded = getattr(sys.modules.get(module_name), "__file__", None)
        if not loaded or not loaded.endswith(".py") or (path, loaded) in _SAME_SOURCE:
            continue
        here = Path(loaded).resolve()
        origin = next((who for folder, who in _LOADED_FROM.items()
                       if here.is_relative_to(folder)), None)
        if origin is None or here == path or _source_digest(loaded) == _source_digest(path):
            _SAME_SOURCE.add((path, loaded))  # an FMU's files do not change once loaded
            continue
        rel = path.relative_to(unzip_dir.resolve() / "resources").as_posix()
        return (f"its Python module {module_name} (resources/{rel}) differs from the module "
                f"of that name that {origin} brought into this process before: Python FMUs "
                "share their modules through sys.modules, so this FMU would run that code "
                "instead of its own (run the component in another process, --place "
                "COMPONENT=1 with --jobs 2, or rename the module in one of the FMUs; two "
                "builds of one FMU cannot share a process)")
    return None


#: FMU content digest -> its extracted folder, for the life of the process.
_UNPACKED: dict[str, Path] = {}
_UNPACK_ROOT: list[Path] = []


def _remove_unpacked() -> None:
    for root in _UNPACK_ROOT:
        shutil.rmtree(root, ignore_errors=True)


def _check_resource_uri(folder: Path, fmu: Path, component: str) -> Path:
    """``folder``, unless it holds a pythonfmu FMU whose resource URI pythonfmu misreads.

    fmpy passes ``file:`` URIs percent-encoded (``Path.as_uri``); pythonfmu 0.7 decodes
    only ``%20`` of them, does not find a folder whose path needs another escape (``+``,
    ``#``, ``%``, a non-ASCII letter ...) and then crashes the process in
    ``fmi2Instantiate`` instead of failing it. Such an FMU (``resources/slavemodule.txt``
    marks pythonfmu's) is refused with a :class:`PackageError` before it is loaded.
    """
    uri = (folder.resolve() / "resources").as_uri()
    if "%" in uri.replace("%20", "") and (folder / "resources" / "slavemodule.txt").is_file():
        who = f"component {component!r}: " if component else ""
        raise PackageError(
            f"{who}{fmu}: a pythonfmu FMU cannot run from {folder}: its resource URI {uri} "
            "needs percent escapes other than %20, which pythonfmu does not decode (the "
            "FMU would crash the process in fmi2Instantiate); use a folder whose path has "
            "only ASCII letters, digits, spaces and - _ . ~ / (the orchestrator extracts "
            "FMUs under TMPDIR)")
    return folder


def unpacked_fmu(fmu: str | Path, model: ModelInfo, component: str = "") -> Path:
    """The extracted folder of an FMU, extracted once per process and content.

    A Python (pythonfmu) FMU imports its modules from its ``resources`` folder into the
    host interpreter, where they stay in ``sys.modules`` after the instance is freed; a
    later instance of the same FMU reuses them, and crashes the process if their folder has
    been deleted in between. So every distinct FMU (by SHA-256 of the file) is extracted
    once into a process-wide folder that is removed only when the process exits. An FMU
    given as a folder is used in place. A pythonfmu FMU in a folder whose path pythonfmu
    cannot decode is refused, naming ``component`` (:func:`_check_resource_uri`).
    """
    fmu = Path(fmu)
    if fmu.is_dir():
        return _check_resource_uri(fmu, fmu, component)
    if not C_IDENTIFIER.fullmatch(model.model_identifier or ""):
        # It names the extraction folder and the library fmpy loads: no path in it.
        raise PackageError(f"{fmu.name}: modelIdentifier {model.model_identifier!r} is not a "
                           "C identifier (FMI 2.0, section 2.2.1)")
    digest = hashlib.sha256(fmu.read_bytes()).hexdigest()
    if digest not in _UNPACKED:
        if not _UNPACK_ROOT:
            _UNPACK_ROOT.append(Path(tempfile.mkdtemp(prefix="orchestrator_fmus_")))
            atexit.register(_remove_unpacked)
        target = _UNPACK_ROOT[0] / f"{model.model_identifier}_{digest[:16]}"
        if target.exists():
            shutil.rmtree(target)
        target.mkdir()
        try:
            _UNPACKED[digest] = extract_fmu(fmu, target)
        except BaseException:
            shutil.rmtree(target, ignore_errors=True)
            raise
    return _check_resource_uri(_UNPACKED[digest], fmu, component)


def instantiate(config: SystemConfig, models: dict[str, ModelInfo] | None = None,
                logging_on: bool = True, release_gil: bool = False, jobs: int = 1,
                placement: dict[str, int] | None = None, pool=None) -> dict[str, FmuSlave]:
    """Instantiate every component, each FMU extracted once per process (:func:`unpacked_fmu`).

    Parameters
    ----------
    config : SystemConfig
        The flattened system.
    models : dict of str to ModelInfo, optional
        Already read modelDescriptions, by component name.
    logging_on, release_gil : bool
        See :meth:`FmuSlave.create`.
    jobs : int
        Processes of the run: with ``jobs > 1`` the components placed in processes
        ``1..jobs-1`` are instantiated in worker processes (:mod:`orchestrator.parallel`)
        and come back as :class:`~orchestrator.parallel.ProxySlave`.
    placement : dict of str to int, optional
        Process of a component (0 the master); the others are dealt out in order
        (:func:`orchestrator.parallel.place`).
    pool : orchestrator.parallel.WorkerPool, optional
        Workers started before (so that they start up while the package loads); by
        default they are started here.

    Returns
    -------
    dict of str to FmuSlave
        In the order of ``config.components``.

    Raises
    ------
    SimulationError, PackageError, SystemStructureError
        On the first component that cannot be built; the ones built before are freed.
    """
    from orchestrator.parallel import WorkerPool, place

    processes = place(list(config.components), jobs, placement)
    slaves: dict[str, FmuSlave] = {}
    failures: dict[str, BaseException] = {}
    try:
        if pool is None and any(processes.values()):
            pool = WorkerPool.take(jobs - 1)
        # The workers' components first: they are created there while this process
        # creates its own.
        for name in sorted(config.components, key=lambda n: processes[n] == 0):
            try:
                fmu = Path(config.components[name].fmu)
                model = (models or {}).get(name) or read_model_info(fmu)
                where = unpacked_fmu(fmu, model, name)
                if processes[name]:
                    slaves[name] = pool.proxy(processes[name], name, model, where,
                                              logging_on=logging_on, release_gil=release_gil)
                else:
                    slaves[name] = FmuSlave.create(name, model, where, logging_on=logging_on,
                                                   release_gil=release_gil)
            except (SimulationError, PackageError, SystemStructureError) as exc:
                if pool is None:
                    raise
                # With workers the others are built on, and the failure reported is the
                # first in the components' order, the one a single process meets first.
                failures[name] = exc
        if pool is not None:
            failures.update(pool.collect())
        if failures:
            raise failures[next(name for name in config.components if name in failures)]
        slaves = {name: slaves[name] for name in config.components}
    except BaseException:
        for slave in slaves.values():
            slave.free()
        if pool is not None:
            pool.close()
        raise
    return slaves
