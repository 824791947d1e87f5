"""Excitation waveforms: the thesis' ``Exc_handler`` signals (thesis 1.2.2, 5.6).

``Exc_handler`` fed step, ramp, sinusoid and arbitrary workspace signals to the robot;
section 5.6 needs a constant force reference, a 10 N pulse of 0.05 s on Fz at 2.5 s and a
varying force reference. Every waveform here is a pure function of time ``t`` (s) that
accepts a scalar or an array and returns the same shape.

Edge conventions: a step is on for ``t >= start``; a pulse is on for
``start <= t < start + duration``; ramps and sines are at their offset before ``start``;
a table is linearly interpolated and held constant outside its time range.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable

import numpy as np

from robotics.errors import RoboticsError

__all__ = [
    "KINDS",
    "constant",
    "step",
    "pulse",
    "ramp",
    "sine",
    "table",
    "parse_table",
    "waveform",
    "waveform_function",
    "waveform_value",
]

#: Waveform names understood by :func:`waveform`.
KINDS = ("constant", "step", "pulse", "ramp", "sine", "table")


def constant(t, offset: float = 0.0):
    """``y = offset`` for every ``t``."""
    return np.zeros_like(np.asarray(t, dtype=float)) + offset


def step(t, start: float, amplitude: float, offset: float = 0.0):
    """Step: ``y = offset + amplitude`` for ``t >= start``, ``offset`` before."""
    t = np.asarray(t, dtype=float)
    return offset + amplitude * (t >= start)


def pulse(t, start: float, duration: float, amplitude: float, offset: float = 0.0):
    """Rectangular pulse: ``offset + amplitude`` for ``start <= t < start + duration``.

    The disturbance of thesis 5.6 is ``pulse(t, 2.5, 0.05, 10.0)`` on Fz (N).

    Raises
    ------
    RoboticsError
        If ``duration`` is negative.
    """
    if duration < 0.0:
        raise RoboticsError(f"pulse: duration = {duration} s must not be negative")
    t = np.asarray(t, dtype=float)
    return offset + amplitude * ((t >= start) & (t < start + duration))


def ramp(t, start: float, slope: float, offset: float = 0.0):
    """Ramp: ``y = offset + slope * (t - start)`` for ``t >= start``, ``offset`` before."""
    t = np.asarray(t, dtype=float)
    return offset + slope * np.maximum(t - start, 0.0)


def sine(t, amplitude: float, freq: float, phase: float = 0.0, offset: float = 0.0,
         start: float = 0.0):
    """Sinusoid: ``offset + amplitude * sin(2 pi freq (t - start) + phase)`` for ``t >= start``.

    Before ``start`` the output is ``offset``. ``freq`` in Hz, ``phase`` in rad.
    """
    t = np.asarray(t, dtype=float)
    on = t >= start
    return offset + on * amplitude * np.sin(2.0 * math.pi * freq * (t - start) + phase)


def parse_table(text: str, name: str = "table") -> tuple[np.ndarray, np.ndarray]:
    """Parse a breakpoint table ``"t0:v0;t1:v1;..."`` into times and values.

    Parameters
    ----------
    text : str
        Breakpoints separated by ``;`` (a trailing ``;`` and blanks are allowed), each
        ``time:value``; times strictly increasing.
    name : str
        Name used in error messages (e.g. the FMU parameter ``table[3]``).

    Returns
    -------
    times, values : numpy.ndarray
        The breakpoints, at least one.

    Raises
    ------
    RoboticsError
        On an empty table, a malformed entry, a non-finite number or non-increasing times;
        the message names ``name`` and the entry.
    """
    entries = [e.strip() for e in text.split(";") if e.strip()]
    if not entries:
        raise RoboticsError(f"{name}: empty table {text!r}; expected 't0:v0;t1:v1;...'")
    times, values = [], []
    for k, entry in enumerate(entries, start=1):
        parts = entry.split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            tk, vk = float(parts[0]), float(parts[1])
        except ValueError:
            raise RoboticsError(f"{name}: entry {k} {entry!r} is not 'time:value'") from None
        if not (math.isfinite(tk) and math.isfinite(vk)):
            raise RoboticsError(f"{name}: entry {k} {entry!r} is not finite")
        if times and tk <= times[-1]:
            raise RoboticsError(f"{name}: entry {k} {entry!r}: time {tk} s does not increase")
        times.append(tk)
        values.append(vk)
    return np.array(times), np.array(values)


def table(t, times, values):
    """Piecewise-linear interpolation of ``(times, values)``, held constant outside."""
    return np.interp(np.asarray(t, dtype=float), times, values)


def waveform(kind: str, t, *, offset: float = 0.0, amplitude: float = 0.0, start: float = 0.0,
             duration: float = 0.0, slope: float = 0.0, freq: float = 0.0, phase: float = 0.0,
             times=None, values=None):
    """Evaluate the waveform named ``kind`` (one of :data:`KINDS`) with its parameters.

    Parameters not used by ``kind`` are ignored: ``constant`` uses ``offset``; ``step``
    ``start, amplitude, offset``; ``pulse`` adds ``duration``; ``ramp`` uses
    ``start, slope, offset``; ``sine`` ``amplitude, freq, phase, offset, start``;
    ``table`` uses ``times, values``.

    Raises
    ------
    RoboticsError
        For an unknown ``kind`` or a ``table`` without breakpoints.
    """
    if kind == "constant":
        return constant(t, offset)
    if kind == "step":
        return step(t, start, amplitude, offset)
    if kind == "pulse":
        return pulse(t, start, duration, amplitude, offset)
    if kind == "ramp":
        return ramp(t, start, slope, offset)
    if kind == "sine":
        return sine(t, amplitude, freq, phase, offset, start)
    if kind == "table":
        if times is None or values is None:
            raise RoboticsError("waveform 'table' needs times and values")
        return table(t, times, values)
    raise RoboticsError(f"unknown waveform kind {kind!r}; expected one of {', '.join(KINDS)}")


def waveform_value(kind: str, t: float, *, offset: float = 0.0, amplitude: float = 0.0,
                   start: float = 0.0, duration: float = 0.0, slope: float = 0.0,
                   freq: float = 0.0, phase: float = 0.0, times=None, values=None) -> float:
    """:func:`waveform` at one time ``t``, as a plain float.

    The same numbers as ``float(waveform(kind, t, ...))`` (the sine through ``np.sin``, the
    table by the interpolation rule of ``np.interp``) without numpy arrays.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    t : float
        Time, s.
    offset, amplitude, start, duration, slope, freq, phase : float
        As in :func:`waveform`.
    times, values : sequence of float, optional
        Breakpoints of a ``table``.

    Returns
    -------
    float

    Raises
    ------
    RoboticsError
        For an unknown ``kind``, a negative pulse ``duration`` or a ``table`` without
        breakpoints.
    """
    return waveform_function(kind, offset=offset, amplitude=amplitude, start=start,
                             duration=duration, slope=slope, freq=freq, phase=phase,
                             times=times, values=values)(t)


def waveform_function(kind: str, *, offset: float = 0.0, amplitude: float = 0.0,
                      start: float = 0.0, duration: float = 0.0, slope: float = 0.0,
                      freq: float = 0.0, phase: float = 0.0, times=None,
                      values=None) -> Callable[[float], float]:
    """The function ``t -> waveform_value(kind, t, ...)`` of fixed arguments (the
    per-step hot path: the arguments are checked and bound once).

    Parameters and raises as :func:`waveform_value`.
    """
    if kind == "constant":
        value = 0.0 + offset
        return lambda t: value
    if kind == "step":
        return lambda t: offset + amplitude * float(t >= start)
    if kind == "pulse":
        if duration < 0.0:
            raise RoboticsError(f"pulse: duration = {duration} s must not be negative")
        return lambda t: offset + amplitude * float(t >= start and t < start + duration)
    if kind == "ramp":
        return lambda t: offset + slope * max(t - start, 0.0)
    if kind == "sine":
        def sine(t: float) -> float:
            on = float(t >= start)
            return float(offset + on * amplitude
                         * np.sin(2.0 * math.pi * freq * (t - start) + phase))
        return sine
    if kind == "table":
        if times is None or values is None:
            raise RoboticsError("waveform 'table' needs times and values")
        xp, fp = list(map(float, times)), list(map(float, values))
        return lambda t: _interp(t, xp, fp)
    raise RoboticsError(f"unknown waveform kind {kind!r}; expected one of {', '.join(KINDS)}")


def _interp(x: float, xp: list[float], fp: list[float]) -> float:
    """``np.interp`` of one point, with numpy's rule (exact at breakpoints, NaN guards)."""
    if x != x:
        return x
    if x < xp[0]:
        return fp[0]
    if x >= xp[-1]:
        return fp[-1]
    j = bisect.bisect_right(xp, x) - 1
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    y = slope * (x - xp[j]) + fp[j]
    if y != y:
        y = slope * (x - xp[j + 1]) + fp[j + 1]
        if y != y and fp[j] == fp[j + 1]:
            y = fp[j]
    return y
