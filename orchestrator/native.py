"""The Jacobi step in C (``orchestrator/_jacobi.c``).

:class:`JacobiStep` runs one communication step of :meth:`Master._run_jacobi
<orchestrator.master.Master._run_jacobi>` (the input gathers, then every setter, every
``fmi2DoStep`` and every getter, in the same order, stopping at the first status above
fmi2Warning) in one call, instead of some 18 ctypes calls and their Python loop per step
of the cooperative experiments. With worker processes (``jobs``) each process steps its
own components so: a worker with its gathers, the master without (it gathers before it
records the last row). The values are the same to the bit: the gathers copy
(and, for a connection with a linear transformation, multiply, then add, as numpy does),
and the FMI calls get the same arguments.

It applies when every call of the step is a plain FMI call or gather, which each says by
its ``native`` attribute (:meth:`orchestrator.build.FmuSlave.setter` and the others,
:func:`orchestrator.transfer.gather_call`): not for a component that is a Python object
instead of an FMU, a connection with a value map, the timers of ``--timing``, or without
the compiled module (an install without a C compiler: ``optional`` in
``pyproject.toml``). Then the Python loop runs, as before. Each FMU is called as the
Python loop calls it: with the GIL held when every FMU of the plan wants it held
(pythonfmu FMUs), else released.
"""

from __future__ import annotations

import ctypes
import importlib.util
from collections.abc import Callable, Sequence
from ctypes import POINTER, Structure, byref, c_double, c_int, c_long, c_size_t, c_void_p
from functools import cache

import numpy as np

__all__ = ["JacobiStep", "NativeCall", "NativeGather", "available"]


class _Gather(Structure):
    _fields_ = [("kind", c_int), ("src", c_void_p), ("index", c_void_p), ("n", c_size_t),
                ("dst", c_void_p), ("factor", c_void_p), ("offset", c_void_p)]


class _Transfer(Structure):
    _fields_ = [("function", c_void_p), ("component", c_void_p), ("vr", c_void_p),
                ("n", c_size_t), ("values", c_void_p)]


class _Stepper(Structure):
    _fields_ = [("function", c_void_p), ("component", c_void_p)]


class _Plan(Structure):
    _fields_ = [("gathers", POINTER(_Gather)), ("n_gathers", c_size_t),
                ("setters", POINTER(_Transfer)), ("n_setters", c_size_t),
                ("steppers", POINTER(_Stepper)), ("n_steppers", c_size_t),
                ("getters", POINTER(_Transfer)), ("n_getters", c_size_t)]


#: Phase of a failed call in the C step's report (``phase * 1000000 + index``).
_PHASES = {1: "set", 2: "step", 3: "get"}

#: The layout of the structures above, as ``coop_jacobi_layout()`` of the module says it
#: (a module compiled from an older ``_jacobi.c`` is not used).
LAYOUT = 1


@cache
def _functions() -> tuple[Callable, Callable] | None:
    """``coop_jacobi_step`` called with the GIL held and with it released, or None when
    the compiled module is not installed or was compiled for another layout."""
    spec = importlib.util.find_spec("orchestrator._jacobi")
    if spec is None or not spec.origin:
        return None
    held = ctypes.PyDLL(spec.origin)
    if not hasattr(held, "coop_jacobi_layout") or held.coop_jacobi_layout() != LAYOUT:
        return None
    functions = (held.coop_jacobi_step, ctypes.CDLL(spec.origin).coop_jacobi_step)
    for function in functions:
        function.restype = c_int
        function.argtypes = [POINTER(_Plan), c_double, c_double, POINTER(c_long)]
    return functions


def available() -> bool:
    """Whether the compiled step is installed, for this layout."""
    return _functions() is not None


class NativeGather:
    """What a gather copies, for the C step: ``dst[k] = src[index[k]]`` (Real: times
    ``factor[k]`` plus ``offset[k]`` when ``factor`` is given)."""

    def __init__(self, src: np.ndarray, index: np.ndarray, dst: np.ndarray,
                 factor: np.ndarray | None = None, offset: np.ndarray | None = None):
        kinds = {np.dtype(np.float64): 0, np.dtype(np.int32): 1}
        self.kind = kinds[src.dtype]
        if dst.dtype != src.dtype or (factor is not None and self.kind != 0):
            raise TypeError("a native gather copies float64 or int32 values to their type, "
                            "a linear transformation only of float64")
        if (factor is None) != (offset is None) or any(
                a is not None and a.dtype != np.float64 for a in (factor, offset)):
            raise TypeError("a native gather's factors and offsets are float64, both given")
        if not all(a.flags.c_contiguous for a in (src, dst)):
            raise TypeError("a native gather needs contiguous value buffers")
        # The buffers themselves (never copies); the index and factors as contiguous.
        self.arrays = (src, np.ascontiguousarray(index, dtype=np.intp), dst,
                       *(None if a is None else np.ascontiguousarray(a)
                         for a in (factor, offset)))

    def structure(self) -> _Gather:
        src, index, dst, factor, offset = self.arrays
        return _Gather(self.kind, src.ctypes.data, index.ctypes.data, len(index),
                       dst.ctypes.data, None if factor is None else factor.ctypes.data,
                       None if offset is None else offset.ctypes.data)


class JacobiStep:
    """One Jacobi step of the given calls in C; build with :meth:`plan`.

    ``step(t, h)`` returns 0, or ``(status, phase, index)`` of the first call that
    returned a status above fmi2Warning: phase ``"set"``, ``"step"`` or ``"get"`` and the
    call's index in the list of that phase given to :meth:`plan`.
    """

    def __init__(self, function: Callable, plan: _Plan, keep: list):
        self._function = function
        self._plan = plan
        self._keep = keep  # the arrays and ctypes objects the plan points into
        self._failed = c_long(0)
        self._plan_ref, self._failed_ref = byref(plan), byref(self._failed)

    @classmethod
    def plan(cls, gathers: Sequence, setters: Sequence, steppers: Sequence,
             getters: Sequence) -> JacobiStep | None:
        """The C step of these calls (each with its ``native`` attribute), or None when
        one has none or the compiled module is missing."""
        functions = _functions()
        if functions is None:
            return None
        natives = [[getattr(call, "native", None) for call in calls]
                   for calls in (gathers, setters, steppers, getters)]
        if any(native is None for calls in natives for native in calls):
            return None
        g, s, st, gt = natives
        gather_array = (_Gather * len(g))(*(n.structure() for n in g))
        set_array = (_Transfer * len(s))(*(_Transfer(*n.call) for n in s))
        step_array = (_Stepper * len(st))(*(_Stepper(*n.call) for n in st))
        get_array = (_Transfer * len(gt))(*(_Transfer(*n.call) for n in gt))
        plan = _Plan(gather_array, len(g), set_array, len(s), step_array, len(st),
                     get_array, len(gt))
        hold_gil = all(n.hold_gil for n in (*s, *st, *gt))
        keep = [gather_array, set_array, step_array, get_array, g, s, st, gt]
        return cls(functions[0] if hold_gil else functions[1], plan, keep)

    def step(self, t: float, h: float) -> int | tuple[int, str, int]:
        status = self._function(self._plan_ref, t, h, self._failed_ref)
        if status == 0:
            return 0
        phase, index = divmod(self._failed.value, 1000000)
        return status, _PHASES[phase], index


class NativeCall:
    """An FMI call the C step can make: ``call`` its fields (function address, component,
    and for a transfer the value references, their number and the value buffer), and
    whether the FMU is called with the GIL held. ``keep`` holds what they point into."""

    __slots__ = ("call", "hold_gil", "keep")

    def __init__(self, call: tuple, hold_gil: bool, keep: Sequence = ()):
        self.call = call
        self.hold_gil = hold_gil
        self.keep = tuple(keep)
