"""Shared FMI plumbing of every FMU of the project (a thin layer over pythonfmu).

Every slave class derives from :class:`CoopSlave` and declares its interface with
:meth:`CoopSlave.add_parameter`, :meth:`CoopSlave.add_input`, :meth:`CoopSlave.add_output`
and :meth:`CoopSlave.add_state`, grouped in that order. Each call creates the numpy
attribute behind the variable and registers the FMI scalars (``q[1]`` .. ``q[n]`` for a
vector), with a unit and a description. The base class then provides:

* units, ``initial`` attributes, ``ModelStructure/Outputs`` dependencies and
  ``InitialUnknowns`` in the generated modelDescription.xml (:meth:`CoopSlave.to_xml`);
* direct feedthrough: output getters call :meth:`CoopSlave.evaluate` whenever an input,
  a parameter or the state changed since the last evaluation, so ``fmi2GetReal`` after
  ``fmi2SetReal`` returns the output for the new input;
* fast ``fmi2GetReal``/``fmi2SetReal`` (:meth:`CoopSlave.get_real`,
  :meth:`CoopSlave.set_real`): a list of value references is compiled once into a
  function of the attributes and elements it touches (one list display to read, one
  slice assignment per run of consecutive elements to write), instead of pythonfmu's
  per-scalar getter and setter calls (the per-scalar getters stay registered and give
  the same values); the last list of each is remembered with its plan (a master passes
  the same one every step). A vector variable is a plain list of floats, the form the
  plain-float ``robotics`` kernels take and return (assign in place, ``x[:] = values``,
  or a new list); a scalar is a float. Their memos key on :func:`exact_key`;
* input checking: a ``doStep`` with a NaN or infinite input is refused with
  ``fmi2Discard`` and an error message naming the input (the values of each fmi2SetReal
  are summed; the inputs are searched for the culprit only after a sum that is not
  finite, a state restore or a per-scalar write); so is a step whose
  :meth:`CoopSlave.advance` raises :class:`robotics.errors.RoboticsError`;
* the FMI 2.0 call order pythonfmu leaves to the slave (4.2.4): ``fmi2DoStep`` before
  ``fmi2ExitInitializationMode`` or after ``fmi2Terminate`` is refused (``fmi2Discard``
  and a message); ``fmi2SetupExperiment``, ``fmi2EnterInitializationMode``,
  ``fmi2ExitInitializationMode`` and ``fmi2Terminate`` outside their states are ignored
  and logged as errors (an exit without an enter, a second exit that would start the run
  over, a terminate before initialization); a fixed parameter set after initialization
  keeps its value (the write is dropped and logged as an ``fmi2Warning`` naming it;
  tunable parameters are taken, unless not finite);
* complete state save/restore (``fmi2GetFMUstate``/``fmi2SetFMUstate``): every
  parameter, input, output and every attribute declared with :meth:`CoopSlave.add_state`
  (integrators, random generators, memories) is deep-copied;
* FMI logger helpers :meth:`CoopSlave.warn` and :meth:`CoopSlave.error`.

How pythonfmu 0.7 maps Python to FMI statuses (measured, see ``fmus/README.md``):
``do_step`` returning ``False`` gives ``fmi2Discard``; any Python exception, in any FMI
call, gives ``fmi2Fatal`` with the exception text in the log. pythonfmu has no way to
return ``fmi2Error``, so invalid parameters (checked in ``exitInitializationMode``) and
unreadable files end in ``fmi2Fatal`` with a message naming the variable, and bad
inputs end a step in ``fmi2Discard``.
"""

from __future__ import annotations

import copy
import keyword
import math
import struct
from collections.abc import Callable, Sequence
from functools import partial
from typing import NamedTuple
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

from robotics.errors import RoboticsError

__all__ = ["CoopSlave", "UNITS", "UnitReal", "InvalidParameterError", "WRENCH_UNITS",
           "POSE_UNITS", "exact_key"]

#: SI base-unit exponents of every unit used on an FMU interface (FMI 2.0 ``BaseUnit``).
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "Hz": {"s": -1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "m/N": {"kg": -1, "s": 2},
    "rad/(N.m)": {"kg": -1, "m": -2, "s": 2, "rad": 1},
    "m/s2": {"m": 1, "s": -2},
}


#: Element units of a 6-vector wrench (force, torque) and of a pose or pose change
#: (translation, rotation), for :meth:`CoopSlave.set_units`.
WRENCH_UNITS = ("N", "N", "N", "N.m", "N.m", "N.m")
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")


class InvalidParameterError(ValueError):
    """A parameter has a value the model cannot work with.

    Raised from ``exit_initialization_mode``; pythonfmu reports it as ``fmi2Fatal`` with
    this message in the log.
    """


class UnitReal(Real):
    """A pythonfmu ``Real`` with a ``unit`` and a round-trip exact ``start`` attribute."""

    def __init__(self, name: str, unit: str | None = None, minimum: float | None = None,
                 **kwargs):
        super().__init__(name, **kwargs)
        if unit is not None and unit not in UNITS:
            raise ValueError(f"variable {name}: unit {unit!r} is not in fmus.common.UNITS")
        self.unit = unit
        self.minimum = minimum

    def to_xml(self) -> Element:
        """ScalarVariable node with ``unit``, ``min`` and a 17-digit ``start``."""
        node = super().to_xml()
        real = node.find("Real")
        if self.unit is not None:
            real.set("unit", self.unit)
        if self.minimum is not None:
            real.set("min", repr(float(self.minimum)))
        if self.start is not None:
            real.set("start", repr(float(self.start)))
        return node


_PACKERS: dict[int, Callable] = {}


def exact_key(*values: float) -> bytes:
    """The IEEE 754 bits of ``values`` (floats), for a memo that must tell every input
    apart: ``-0.0`` from ``0.0`` (which ``==`` does not) and a NaN from itself (which
    ``==`` never matches)."""
    pack = _PACKERS.get(len(values))
    if pack is None:
        pack = _PACKERS[len(values)] = struct.Struct(f"<{len(values)}d").pack
    return pack(*values)


def _scalar_names(name: str, size: int | None) -> list[str]:
    return [name] if size is None else [f"{name}[{i + 1}]" for i in range(size)]


#: Marks a vr list without a compiled plan yet (a plan may be None: per-scalar path).
_UNSEEN = object()


class _Slot(NamedTuple):
    """Where the FMI scalar of one value reference lives: ``getattr(slave, attr)[index]``
    of a vector of ``size`` elements (``index`` None: the attribute itself is the scalar,
    ``size`` 1); ``output`` marks an output."""

    attr: str
    index: int | None
    size: int
    output: bool


def _get_plan(slots: Sequence[_Slot]) -> tuple:
    """Compiled read of a list of scalars: ``(refresh, read)``.

    ``read(slave)`` returns the list of their values: a function generated for this list
    (one list display of whole vectors or of single elements), or, for an attribute name
    that is no Python identifier, a loop doing the same. ``refresh``: an output is among
    them.
    """
    refresh = any(slot.output for slot in slots)
    if not all(_plain_name(slot.attr) for slot in slots):
        return refresh, partial(_read_slots, tuple(slots))
    attrs: list[tuple[str, bool]] = []
    offsets: dict[str, int] = {}
    picks = []
    width = 0
    for slot in slots:
        if slot.attr not in offsets:
            offsets[slot.attr] = width
            attrs.append((slot.attr, slot.index is not None))
            width += slot.size
        picks.append(offsets[slot.attr] + (slot.index or 0))
    if picks == list(range(width)):  # whole attributes, in order
        items = [f"*s.{name}" if vector else f"float(s.{name})" for name, vector in attrs]
    else:
        items = [f"s.{slot.attr}[{slot.index}]" if slot.index is not None
                 else f"float(s.{slot.attr})" for slot in slots]
    return refresh, _compiled("read(s)", [f"return [{', '.join(items)}]"])


def _plain_name(name: str) -> bool:
    """A name generated code can spell ``s.name``: an ASCII identifier, no keyword (a
    non-ASCII one may be normalized to another name by the compiler)."""
    return name.isascii() and name.isidentifier() and not keyword.iskeyword(name)


def _read_slots(slots: tuple[_Slot, ...], slave) -> list:
    return [getattr(slave, slot.attr)[slot.index] if slot.index is not None
            else float(getattr(slave, slot.attr)) for slot in slots]


def _set_plan(slots: Sequence[_Slot]) -> Callable:
    """Compiled write ``write(slave, values)``: one slice assignment per run of consecutive
    elements of a vector (``attr[lo:hi] = values[a:b]``), ``attr = float(values[a])`` for
    a scalar; generated like the reads of :func:`_get_plan`. The elements of a vector are
    stored as given: fmi2SetReal gives floats (pythonfmu builds them from the C
    doubles)."""
    runs: list[list] = []
    for a, slot in enumerate(slots):
        last = runs[-1] if runs else None
        if (last is not None and slot.index is not None and last[0] == slot.attr
                and last[1] is not None and last[2] == slot.index and last[4] == a):
            last[2] += 1
            last[4] += 1
            continue
        lo = slot.index
        runs.append([slot.attr, lo, None if lo is None else lo + 1, a, a + 1])
    if not all(_plain_name(r[0]) for r in runs):
        return partial(_write_runs, tuple(tuple(r) for r in runs))
    lines = [f"s.{name} = float(v[{a}])" if lo is None
             else f"s.{name}[{lo}:{hi}] = v[{a}:{b}]"
             for name, lo, hi, a, b in runs] or ["pass"]
    return _compiled("write(s, v)", lines)


def _write_runs(runs: tuple, slave, values) -> None:
    for name, lo, hi, a, b in runs:
        if lo is None:
            setattr(slave, name, float(values[a]))
        else:
            getattr(slave, name)[lo:hi] = values[a:b]


def _compiled(signature: str, lines: list[str]) -> Callable:
    """The function ``def <signature>:`` with the body ``lines``, compiled."""
    namespace = {"float": float}
    exec(f"def {signature}:\n    " + "\n    ".join(lines) + "\n", namespace)  # noqa: S102
    return namespace[signature.partition("(")[0]]


class _GeneratorState(NamedTuple):
    """A saved numpy random generator: the type and the state of its bit generator."""

    kind: type
    state: dict

    def restore_into(self, slave, name: str) -> None:
        """Put the saved stream back into ``slave.<name>``: into the generator there when
        it has the same kind of bit generator (no new one seeded), else a new one."""
        current = getattr(slave, name, None)
        if not (isinstance(current, np.random.Generator)
                and type(current.bit_generator) is self.kind):
            current = np.random.Generator(self.kind())
            setattr(slave, name, current)
        current.bit_generator.state = copy.deepcopy(self.state)


class CoopSlave(Fmi2Slave):
    """Base class of the project's FMUs: declaration helpers, feedthrough, state, logging.

    Subclasses set the class attributes ``description`` (and ``author``, ``license``,
    ``default_experiment``), call ``super().__init__(**kwargs)``, declare their variables
    and implement :meth:`advance` (one communication step) and, when they have outputs
    that are not plain states, :meth:`evaluate`.
    """

    author = "cooperative-robots project"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.start_time = 0.0
        self.initialized = False
        self.terminated = False
        self._in_initialization = False
        self._dirty = True
        # An input may be NaN or infinite: set by every write of an input except a write
        # of finite values through set_real's compiled path; cleared by check_inputs.
        self._inputs_unchecked = True
        self._input_names: list[str] = []
        self._parameter_names: list[str] = []  # the Real ones
        self._output_deps: dict[str, tuple[str, ...]] = {}
        self._state_names: list[str] = ["start_time", "initialized", "_in_initialization"]
        self._flat_names: set[str] = set()  # declared vectors: lists of immutable values
        self._shared_names: set[str] = set()  # states saved by reference (add_state)
        self._scalars: dict[str, list[str]] = {}
        # Fast fmi2GetReal/fmi2SetReal (see get_real): value reference -> where it lives,
        # and the compiled plan of every vr list seen so far.
        self._real_slots: dict[int, _Slot] = {}
        self._get_plans: dict[tuple[int, ...], tuple | None] = {}
        self._set_plans: dict[tuple[int, ...], tuple | None] = {}
        # The last vr list of each (a master passes the same one every step) and its plan:
        # a list comparison instead of a tuple, its hash and the look-up.
        self._last_get: tuple[list | None, tuple | None] = (None, None)
        self._last_set: tuple[list | None, Callable | None] = (None, None)
        # Value references of the fixed parameters by type and of the Real parameters
        # (computed when first needed) and, per vr list of set_real, whether it holds a
        # Real parameter (checked after initialization, see _drop_fixed).
        self._fixed_vrs: dict[type, frozenset[int]] = {}
        self._real_parameters: frozenset[int] | None = None
        self._set_guarded: dict[tuple[int, ...], bool] = {}
        #: Counts the writes that may have changed a parameter (fmi2Set* of a parameter,
        #: a per-scalar setter, a state restore): a memo of parameters keys on it.
        self.parameters_version = 0

    # ------------------------------------------------------------------ declaration
    def _register_real(self, name, size, causality, variability, initial, unit, description,
                       getter_of: Callable[[int], Callable], setter_of, minimum=None):
        names = _scalar_names(name, size)
        for k, scalar in enumerate(names):
            var = UnitReal(
                scalar,
                unit=unit,
                minimum=minimum,
                causality=causality,
                variability=variability,
                initial=initial,
                description=description if size is None else f"{description} ({k + 1})",
                getter=getter_of(k),
                setter=None if setter_of is None else setter_of(k),
            )
            self.register_variable(var)
            self._real_slots[var.value_reference] = _Slot(
                name, None if size is None else k, 1 if size is None else size,
                causality == Fmi2Causality.output)
        self._scalars[name] = names
        self._get_plans.clear()
        self._set_plans.clear()
        self._last_get = self._last_set = (None, None)

    def set_units(self, name: str, units: Sequence[str]) -> None:
        """Give each element ``name[k]`` of a declared vector its own unit (a vector of
        mixed quantities: a wrench in N and N.m, a pose change in m and rad)."""
        names = self._scalars[name]
        if len(units) != len(names):
            raise ValueError(f"variable {name}: {len(units)} units for {len(names)} elements")
        by_name = {v.name: v for v in self.vars.values()}
        for scalar, unit in zip(names, units, strict=True):
            if unit not in UNITS:
                raise ValueError(f"variable {scalar}: unit {unit!r} is not in fmus.common.UNITS")
            by_name[scalar].unit = unit

    def _array_getter(self, name: str, size: int | None, refresh: bool):
        def getter_of(k):
            if size is None:
                def get():
                    if refresh:
                        self._refresh()
                    return float(getattr(self, name))
            else:
                def get():
                    if refresh:
                        self._refresh()
                    return float(getattr(self, name)[k])
            return get
        return getter_of

    def _array_setter(self, name: str, size: int | None):
        def setter_of(k):
            if size is None:
                def set_(value):
                    setattr(self, name, float(value))
                    self._dirty = True
                    self._inputs_unchecked = True
                    self.parameters_version += 1
            else:
                def set_(value):
                    getattr(self, name)[k] = float(value)
                    self._dirty = True
                    self._inputs_unchecked = True
                    self.parameters_version += 1
            return set_
        return setter_of

    def _init_value(self, name, value, size):
        if size is None:
            setattr(self, name, float(value))
        else:
            setattr(self, name, np.broadcast_to(np.asarray(value, dtype=float), (size,)).tolist())
            self._flat_names.add(name)
        self._state_names.append(name)

    def add_parameter(self, name: str, value, unit: str | None, description: str,
                      size: int | None = None, tunable: bool = False,
                      minimum: float | None = None) -> None:
        """Declare a Real parameter (scalar, or a vector ``name[1..size]``) with its default.

        Parameters
        ----------
        name : str
            Attribute and FMI base name.
        value : float or array_like
            Default (broadcast to ``size``); becomes the FMI ``start``.
        unit : str or None
            A key of :data:`UNITS`, or None for a dimensionless/unit-less value.
        description : str
            Text for modelDescription.xml; cite the thesis value behind the default.
        size : int, optional
            Vector length; None declares a scalar.
        tunable : bool
            ``variability="tunable"`` (settable between steps) instead of ``"fixed"``.
        minimum : float, optional
            The FMI ``min`` (inclusive), for importers to check values against: 0 for a
            value that must not be negative, and for one that must be positive (FMI has
            no exclusive bound; :meth:`check_parameters` refuses 0).
        """
        self._init_value(name, value, size)
        self._register_real(
            name, size, Fmi2Causality.parameter,
            Fmi2Variability.tunable if tunable else Fmi2Variability.fixed, Fmi2Initial.exact,
            unit, description, self._array_getter(name, size, False),
            self._array_setter(name, size), minimum,
        )
        self._parameter_names.append(name)

    def add_string_parameter(self, name: str, value, description: str,
                             size: int | None = None) -> None:
        """Declare a fixed String parameter (scalar, or a list ``name[1..size]``)."""
        if size is None:
            setattr(self, name, str(value))
        else:
            values = [value] * size if isinstance(value, str) else list(value)
            if len(values) != size:
                raise ValueError(f"parameter {name}: {len(values)} defaults for size {size}")
            setattr(self, name, [str(v) for v in values])
            self._flat_names.add(name)
        self._state_names.append(name)
        names = _scalar_names(name, size)
        for k, scalar in enumerate(names):
            if size is None:
                def get():
                    return getattr(self, name)

                def set_(v):
                    setattr(self, name, str(v))
                    self._dirty = True
            else:
                def get(k=k):
                    return getattr(self, name)[k]

                def set_(v, k=k):
                    getattr(self, name)[k] = str(v)
                    self._dirty = True
            self.register_variable(
                String(scalar, causality=Fmi2Causality.parameter,
                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                       description=description if size is None else f"{description} ({k + 1})",
                       getter=get, setter=set_)
            )
        self._scalars[name] = names

    def add_integer_parameter(self, name: str, value: int, description: str) -> None:
        """Declare a fixed scalar Integer parameter ``name`` with default ``value``."""
        setattr(self, name, int(value))
        self._state_names.append(name)

        def set_(v):
            setattr(self, name, int(v))
            self._dirty = True

        self.register_variable(
            Integer(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                    initial=Fmi2Initial.exact, description=description,
                    getter=lambda: getattr(self, name), setter=set_)
        )
        self._scalars[name] = [name]

    def add_input(self, name: str, value, unit: str | None, description: str,
                  size: int | None = None) -> None:
        """Declare a continuous Real input with its start value (see :meth:`add_parameter`)."""
        self._init_value(name, value, size)
        self._register_real(
            name, size, Fmi2Causality.input, Fmi2Variability.continuous, None, unit,
            description, self._array_getter(name, size, False), self._array_setter(name, size),
        )
        self._input_names.append(name)

    def add_output(self, name: str, unit: str | None, description: str,
                   size: int | None = None, depends_on: Sequence[str] = ()) -> None:
        """Declare a continuous Real output, computed by :meth:`evaluate` or held as a state.

        Parameters
        ----------
        depends_on : sequence of str
            Names of the inputs (base names, each covering all its elements) this output
            depends on directly within a step. Empty: no direct feedthrough, the output is
            a state (``dependencies=""`` in ModelStructure/Outputs).
        """
        for dep in depends_on:
            if dep not in self._input_names:
                raise ValueError(f"output {name}: depends_on names {dep!r}, which is no input")
        self._init_value(name, 0.0, size)
        self._register_real(
            name, size, Fmi2Causality.output, Fmi2Variability.continuous,
            Fmi2Initial.calculated, unit, description,
            self._array_getter(name, size, True), None,
        )
        self._output_deps[name] = tuple(depends_on)

    def add_state(self, *names: str, flat: bool = False, shared: bool = False) -> None:
        """Declare internal attributes (integrators, RNG, memories) saved with the FMU state.

        ``flat``: each is a list of immutable values (floats, bools) whenever it is a list,
        so that saving and restoring the state copies it by slicing, not deep.
        ``shared``: each value is never changed in place, only replaced (a table loaded at
        initialization, its arrays read-only), so a saved state keeps a reference to it
        instead of a copy.
        """
        for name in names:
            if not hasattr(self, name):
                raise AttributeError(f"add_state: attribute {name!r} must be assigned first")
            self._state_names.append(name)
            if flat:
                self._flat_names.add(name)
            if shared:
                self._shared_names.add(name)

    # ------------------------------------------------------------------ logging
    def warn(self, msg: str) -> None:
        """Log ``msg`` with status fmi2Warning through the FMI logger."""
        self.log(msg, Fmi2Status.warning)

    def error(self, msg: str) -> None:
        """Log ``msg`` with status fmi2Error through the FMI logger."""
        self.log(msg, Fmi2Status.error)

    # ------------------------------------------------------------------ hooks
    def check_parameters(self) -> None:
        """Validate the parameters; raise :class:`InvalidParameterError` naming the culprit.

        Called at the end of initialization mode. The default checks that every Real
        parameter is finite.
        """
        for name in self._parameter_names:
            value = getattr(self, name)
            values = value if isinstance(value, list) else [value]
            for k, v in enumerate(values):
                if not math.isfinite(v):
                    label = name if not isinstance(value, list) else f"{name}[{k + 1}]"
                    raise InvalidParameterError(f"{self.modelName}: parameter {label} = {v} "
                                                "is not finite")

    def initialize(self) -> None:
        """Set the initial state from the parameters (end of initialization mode)."""

    def evaluate(self) -> None:
        """Compute the outputs from the current state and inputs (default: nothing to do)."""

    def advance(self, current_time: float, step_size: float) -> None:
        """Advance the state over one communication step; inputs are held over it."""
        raise NotImplementedError

    # ------------------------------------------------------------------ FMI calls
    def get_real(self, vrs: Sequence[int]) -> list[float]:
        """fmi2GetReal: the values of ``vrs``, outputs evaluated first when stale.

        The same values as pythonfmu's per-scalar getters, read in one go: the first
        call with a given list of value references compiles it into a read function
        (:func:`_get_plan`), which later calls run. Value references of variables not
        declared with the ``add_*`` helpers go through pythonfmu's per-scalar path (which
        raises ``TypeError`` for a non-Real variable).
        """
        last, plan = self._last_get
        if type(vrs) is not list or vrs != last:  # (pythonfmu passes a list)
            key = tuple(vrs)
            plan = self._get_plans.get(key, _UNSEEN)
            if plan is _UNSEEN:
                plan = self._compile(key, self._get_plans, _get_plan)
            self._last_get = (list(vrs), plan)
        if plan is None:
            return super().get_real(vrs)
        refresh, read = plan
        if refresh and self._dirty:
            self._refresh()
        return read(self)

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """fmi2SetReal: write ``values`` to ``vrs`` (runs of a vector at once), mark stale.

        ``values`` are floats, as fmi2SetReal passes them (a Python caller passing ints
        or numpy scalars gets them back as such from :meth:`get_real`).

        Raises
        ------
        TypeError
            For an output (it has no setter) or a non-Real variable, naming it.
        ValueError
            When ``values`` and ``vrs`` differ in length.
        """
        last, plan = self._last_set
        if type(vrs) is list and vrs == last and len(values) == len(last):  # see below
            self._write(plan, values)
            return
        key = tuple(vrs)
        if len(values) != len(key):
            raise ValueError(f"{self.modelName}: fmi2SetReal got {len(values)} values for "
                             f"{len(key)} value references")
        guarded = self._set_guarded.get(key)
        if guarded is None:
            guarded = self._set_guarded[key] = not self._guarded_reals().isdisjoint(key)
        if guarded:
            self.parameters_version += 1
            if self.initialized:
                kept = self._drop_fixed(vrs, values, Real)
                if kept is not None:
                    vrs, values = kept
                    if not vrs:
                        return
                    key = tuple(vrs)
        plan = self._set_plans.get(key, _UNSEEN)
        if plan is _UNSEEN:
            for vr in key:
                slot = self._real_slots.get(vr)
                if slot is not None and slot.output:
                    raise TypeError(f"{self.modelName}: variable {self.vars[vr].name} "
                                    f"(valueReference {vr}) is an output and cannot be set")
            plan = self._compile(key, self._set_plans, _set_plan)
        if plan is None:
            super().set_real(vrs, values)
            return
        if not guarded:  # no parameter: the next call with this list takes the fast path
            self._last_set = (list(vrs), plan)
        self._write(plan, values)

    def _write(self, plan: Callable, values: Sequence[float]) -> None:
        plan(self, values)
        self._dirty = True
        if not math.isfinite(sum(values)):  # finite values leave the inputs finite
            self._inputs_unchecked = True

    def _drop_fixed(self, vrs: Sequence[int], values: Sequence,
                    kind: type) -> tuple[list, list] | None:
        """After initialization a fixed parameter keeps its value (FMI 2.0, 2.2.7 and the
        state table of 4.2.4: in stepComplete only inputs and tunable parameters may be
        set). pythonfmu cannot return fmi2Error, so the write of a fixed parameter is
        dropped and logged as an fmi2Warning naming it (the call returns fmi2OK); so is a
        non-finite value of a tunable Real parameter, logged as an error. Returns None when
        nothing is dropped from ``vrs`` (of type ``kind``, a pythonfmu variable class),
        else the value references and values left to write."""
        fixed = self._fixed_of(kind)
        hit = {k for k, vr in enumerate(vrs) if vr in fixed}
        for k in sorted(hit):
            self.warn(f"{self.modelName}: parameter {self.vars[vrs[k]].name} is fixed: "
                      f"setting it to {values[k]!r} after initialization is ignored "
                      "(FMI 2.0, 4.2.4)")
        if kind is Real:  # a tunable Real parameter must stay finite (check_parameters)
            tunable = self._guarded_reals() - fixed
            for k, vr in enumerate(vrs):
                if vr in tunable and not math.isfinite(values[k]):
                    self.error(f"{self.modelName}: parameter {self.vars[vr].name} = "
                               f"{values[k]} is not finite: ignored, the value stays "
                               f"{self.vars[vr].getter()}")
                    hit.add(k)
        if not hit:
            return None
        keep = [k for k in range(len(vrs)) if k not in hit]
        return [vrs[k] for k in keep], [values[k] for k in keep]

    def _fixed_of(self, kind: type) -> frozenset[int]:
        """Value references of the fixed parameters of type ``kind`` (computed once, when
        every variable is registered)."""
        if not self._fixed_vrs:
            self._fixed_vrs = {k: frozenset(
                vr for vr, v in self.vars.items()
                if isinstance(v, k) and v.causality == Fmi2Causality.parameter
                and v.variability == Fmi2Variability.fixed)
                for k in (Real, Integer, Boolean, String)}
        return self._fixed_vrs[kind]

    def _guarded_reals(self) -> frozenset[int]:
        """Value references of the Real parameters (fixed and tunable): the ones
        :meth:`set_real` checks after initialization."""
        if self._real_parameters is None:
            self._real_parameters = frozenset(
                vr for vr, v in self.vars.items()
                if isinstance(v, Real) and v.causality == Fmi2Causality.parameter)
        return self._real_parameters

    def _set_checked(self, kind: type, setter: Callable, vrs, values) -> None:
        """pythonfmu's ``setter`` for what :meth:`_drop_fixed` leaves; outputs go stale."""
        kept = self._drop_fixed(vrs, values, kind) if self.initialized else None
        if kept is not None:
            vrs, values = kept
        if vrs:
            setter(vrs, values)
            self._dirty = True
            self.parameters_version += 1

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """fmi2SetInteger; a fixed parameter keeps its value after initialization."""
        self._set_checked(Integer, super().set_integer, vrs, values)

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """fmi2SetBoolean; a fixed parameter keeps its value after initialization."""
        self._set_checked(Boolean, super().set_boolean, vrs, values)

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        """fmi2SetString; a fixed parameter keeps its value after initialization."""
        self._set_checked(String, super().set_string, vrs, values)

    def _compile(self, key: tuple[int, ...], cache: dict, make: Callable) -> tuple | None:
        """Plan of ``key`` by ``make`` cached in ``cache``; None when a vr has no slot."""
        slots = [self._real_slots.get(vr) for vr in key]
        plan = None if None in slots else make(slots)
        cache[key] = plan
        return plan

    def _refresh(self) -> None:
        if self._dirty:
            if not self.initialized:
                # Initialization mode: outputs follow the parameters set so far. Invalid
                # ones leave the outputs as they are: fmi2ExitInitializationMode checks
                # them again and fails naming the parameter (a master reads outputs in
                # initialization mode, where the error would otherwise surface from
                # fmi2GetReal, as fmi2Fatal and without the parameter's name).
                try:
                    self.check_parameters()
                    self.initialize()
                except InvalidParameterError:
                    return
            self.evaluate()
            self._dirty = False

    def fmi_state(self) -> str:
        """The FMI 2.0 co-simulation state (4.2.4) the slave is in: ``instantiated``,
        ``initializationMode``, ``stepComplete`` or ``terminated``."""
        if self.terminated:
            return "terminated"
        if self.initialized:
            return "stepComplete"
        return "initializationMode" if self._in_initialization else "instantiated"

    def _refused(self, call: str, allowed: str) -> bool:
        """A call FMI 2.0 (4.2.4) does not allow in the current state is logged as an
        error and ignored (pythonfmu cannot return fmi2Error; an exception would be
        fmi2Fatal): True when refused."""
        state = self.fmi_state()
        if state == allowed:
            return False
        self.error(f"{self.modelName}: {call} in state {state} ignored (FMI 2.0, 4.2.4: only "
                   f"in {allowed})")
        return True

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        """Record the start time (fmi2SetupExperiment, before initialization only)."""
        if self._refused("fmi2SetupExperiment", "instantiated"):
            return
        self.start_time = float(start_time)
        self._dirty = True

    def enter_initialization_mode(self):
        """fmi2EnterInitializationMode: parameters and inputs may be set until the exit."""
        if not self._refused("fmi2EnterInitializationMode", "instantiated"):
            self._in_initialization = True

    def exit_initialization_mode(self):
        """Check the parameters, then set the initial state (fmi2ExitInitializationMode,
        once, after fmi2EnterInitializationMode: a second one would start the run over)."""
        if self._refused("fmi2ExitInitializationMode", "initializationMode"):
            return
        self.check_parameters()
        self.initialize()
        self.initialized = True
        self._in_initialization = False
        self._set_guarded.clear()
        self._last_set = (None, None)
        self._dirty = True

    def check_inputs(self) -> str | None:
        """:meth:`nonfinite_input`, searched only when an input may have become NaN or
        infinite since the inputs were last found finite (a write other than of finite
        values through :meth:`set_real`, which sums them: one C call per write instead of
        a search of every input per step)."""
        if not self._inputs_unchecked:
            return None
        bad = self.nonfinite_input()
        if bad is None:
            self._inputs_unchecked = False
        return bad

    def nonfinite_input(self) -> str | None:
        """Name of the first NaN or infinite input element (``"q_ref[3] = nan"``), else None.

        Fast path: the plain-float sum of every input element is finite when they all are
        (a NaN or an infinity makes it NaN or infinite); only when it is not are the
        elements searched for the culprit (a finite overflow then finds none).
        """
        total = 0.0
        for name in self._input_names:
            value = getattr(self, name)
            total += sum(value) if isinstance(value, list) else value
        if math.isfinite(total):
            return None
        for name in self._input_names:
            value = getattr(self, name)
            for k, v in enumerate(value if isinstance(value, list) else [value]):
                if not math.isfinite(v):
                    return f"{name if not isinstance(value, list) else f'{name}[{k + 1}]'} = {v}"
        return None

    def step_end_time(self, current_time: float, step_size: float) -> float:
        """End time of a step: ``current_time + step_size``, the next communication point
        (FMI 2.0, 4.2.2).

        A master that keeps its clock on a grid ``t_k = t0 + k h`` passes ``t_k+1 - t_k``
        (fmpy, libcosim, the project's orchestrator), and then the sum is ``t_k+1`` exactly,
        so a time-driven output (the 2.5 s pulse) switches at the sample the master
        records. No snapping to a grid of the step size: with the step sizes such a master
        passes, which differ from ``h`` in their last bits, the grid ``t0 + k*step_size``
        is not the master's, and snapping moved end times off it (a short last step ended
        an ulp early).
        """
        return current_time + step_size

    def terminate(self):
        """fmi2Terminate: no step may follow (FMI 2.0, 4.2.4: only after initialization)."""
        if not self._refused("fmi2Terminate", "stepComplete"):
            self.terminated = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step (fmi2DoStep): check inputs, :meth:`advance`, mark outputs.

        Refused with fmi2Discard and a message before fmi2ExitInitializationMode and after
        fmi2Terminate (FMI 2.0, 4.2.4: fmi2DoStep only in stepComplete).
        """
        if not self.initialized or self.terminated:
            when = "after fmi2Terminate" if self.terminated else \
                "before fmi2ExitInitializationMode"
            self.error(f"{self.modelName}: fmi2DoStep at t = {current_time} {when} refused "
                       "(FMI 2.0, 4.2.4)")
            return False
        bad = self.check_inputs()
        if bad is not None:
            self.error(f"{self.modelName}: input {bad} is not finite; step at t = "
                       f"{current_time} refused")
            return False
        # The end time finite: the step size and time are (a NaN fails the comparison).
        if not (step_size > 0.0 and math.isfinite(current_time + step_size)):
            self.error(f"{self.modelName}: communication step from t = {current_time} s by "
                       f"{step_size} s refused: the step size must be positive and both "
                       "finite")
            return False
        try:
            self.advance(float(current_time), float(step_size))
        except RoboticsError as exc:
            self.error(f"{self.modelName}: {exc}; step at t = {current_time} refused")
            return False
        self._dirty = True
        return True

    def _copy_state_value(self, name: str, value):
        """A copy of one state attribute: a declared vector (a list of floats, bools or
        strings) by slicing, a shared one by reference, a numpy random generator as the
        state of its bit generator (a deep copy of the generator costs some 90 us, its
        state 2 us), anything else deep."""
        if type(value) is list and name in self._flat_names:
            return value[:]
        if name in self._shared_names:
            return value
        if isinstance(value, np.random.Generator):
            return _GeneratorState(type(value.bit_generator), value.bit_generator.state)
        return copy.deepcopy(value)

    def _get_fmu_state(self):
        return {name: self._copy_state_value(name, getattr(self, name))
                for name in self._state_names}

    def _set_fmu_state(self, state):
        for name, value in state.items():
            if isinstance(value, _GeneratorState):
                value.restore_into(self, name)
            else:
                setattr(self, name, self._copy_state_value(name, value))
        self._dirty = True
        self._inputs_unchecked = True
        self.parameters_version += 1

    # ------------------------------------------------------------------ model description
    def to_xml(self, model_options=None) -> Element:
        """modelDescription.xml with units, ``initial`` and the complete ModelStructure.

        Adds what pythonfmu leaves out: ``UnitDefinitions`` (only the units in use),
        ``ModelStructure/Outputs`` with ``dependencies`` from :meth:`add_output`, and
        ``ModelStructure/InitialUnknowns`` (every output; its initial value depends on the
        same inputs and on the parameters, so no ``dependencies`` attribute is given).
        """
        root = super().to_xml({} if model_options is None else model_options)
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        used = sorted({v.unit for v in self.vars.values()
                       if isinstance(v, UnitReal) and v.unit is not None})
        if used:
            units = Element("UnitDefinitions")
            for unit in used:
                u = SubElement(units, "Unit", {"name": unit})
                SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[unit].items()})
            pos = list(root).index(root.find("CoSimulation")) + 1
            root.insert(pos, units)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        if self._output_deps:
            outputs = SubElement(structure, "Outputs")
            initial = Element("InitialUnknowns")
            for name, deps in self._output_deps.items():
                # FMI 2.0, 2.2.8: the indices ordered by magnitude, each once.
                dep_idx = [str(i) for i in sorted({index[s] for d in deps
                                                   for s in self._scalars[d]})]
                for scalar in self._scalars[name]:
                    SubElement(outputs, "Unknown",
                               {"index": str(index[scalar]), "dependencies": " ".join(dep_idx)})
                    SubElement(initial, "Unknown", {"index": str(index[scalar])})
            structure.append(initial)
        return root
