"""Figures of merit of one run, the columns of ``results/summary.csv``.

All are computed from the recorded columns of the run (``time``, ``contact.F_contact[i]``
the true wrench of the beam on the gripper in the contact frame, ``contact.dX[i]`` the
beam end's displacement from the gripper (TCP) in the TCP frame, and ``fref.y[i]`` the
force reference when the run has one), so they apply to a result of any tool that writes
the same columns.

Definitions
-----------
* ``rms_F[i]``, ``peak_F[i]``: RMS and largest absolute value of ``F_contact[i]`` over the
  run (N for i = 1..3, N.m for 4..6).
* ``ss_err[i]``: steady-state force error, the mean of ``F_ref[i] - F_contact[i]`` over the
  last :data:`STEADY_WINDOW` s (F_ref = 0 without a reference).
* ``rise[i]``: rise time to a constant F_ref, s: the 10-90 % rise time (crossings
  interpolated between samples) of the *response to the reference*,
  ``F_contact[i] - F_contact,ref-twin[i]``, where the reference twin is the same run with
  F_ref = 0. The motion alone pushes the contact force by tens of newtons
  (the IRB 6 lags its reference, the IRB 2000 does not), so the raw force would measure
  the motion, not the force loop; the difference removes it (exactly for a linear loop).
  NaN when F_ref[i] is 0, not constant, or not reached.
* ``lag[i]``, ``track_rms[i]``: for a varying F_ref, the time shift (s, 0 to 1 s in 1 ms
  steps) that best aligns the response to the reference with ``F_ref[i]``, and the RMS of
  what is left after that shift.
* ``peak_dev``: the largest translational deviation ``|dX_xyz|`` over the run, m.
* ``pulse_peak``: the peak *extra* position deviation the disturbance causes, m: the
  largest ``|dX_xyz(t) - dX_xyz,twin(t)|`` after the pulse starts, where the twin is the
  same scheme and reference without the pulse.
* ``pulse_removal``: time from the pulse start until that extra deviation falls below
  :data:`REMOVED_FRACTION` of its peak for good, s (the time to remove it). The bar is
  relative to each scheme's own peak; against one absolute bar of 10-20 um the direct
  force PI's slow integral tail makes it the slowest (0.7-1.0 s against 0.66-0.79 s for
  admittance, default experiments).
* ``results/summary.csv`` writes each figure's unit in its header (:func:`unit`).
* The RMS and peak figures are over the whole run, the motion (0-4.2 s) and the hold
  after it; ``ss_err`` is over the hold only (the end of the run).
"""

from __future__ import annotations

import numpy as np

#: Length of the window at the end of a run over which the steady state is averaged, s.
STEADY_WINDOW = 0.5
#: Fraction of the peak extra deviation below which the disturbance counts as removed.
REMOVED_FRACTION = 0.05
N = 6


def unit(figure: str) -> str:
    """Unit of a figure of :func:`summarize` (``"rms_F[4]"`` -> ``"N.m"``), as
    ``results/summary.csv`` writes it in its header."""
    base, _, index = figure.partition("[")
    if base in ("rise", "lag", "pulse_removal"):
        return "s"
    if base in ("peak_dev", "pulse_peak"):
        return "m"
    if base in ("rms_F", "peak_F", "ss_err", "track_rms") and index:
        return "N" if int(index.rstrip("]")) <= 3 else "N.m"
    raise KeyError(f"no unit known for the figure {figure!r}")


def column(result: np.ndarray, name: str) -> np.ndarray:
    """One recorded column, with an error naming it and the columns there are."""
    if name not in result.dtype.names:
        raise KeyError(f"result has no column {name!r}; it has {len(result.dtype.names)} "
                       f"columns such as {', '.join(result.dtype.names[:8])}")
    return np.asarray(result[name], dtype=float)


def wrench(result: np.ndarray, prefix: str = "contact.F_contact") -> np.ndarray:
    """(n, 6) array of a recorded wrench."""
    return np.column_stack([column(result, f"{prefix}[{i}]") for i in range(1, N + 1)])


def reference(result: np.ndarray) -> np.ndarray:
    """(n, 6) force reference; zeros when the run has no ``fref`` component."""
    if "fref.y[1]" in result.dtype.names:
        return wrench(result, "fref.y")
    return np.zeros((len(result), N))


def deviation(result: np.ndarray) -> np.ndarray:
    """(n, 3) translational displacement of the beam end from the gripper (TCP), TCP frame,
    m: ``contact.dX[1..3]`` (``F_contact = K dX`` for the undamped beam)."""
    return np.column_stack([column(result, f"contact.dX[{i}]") for i in range(1, 4)])


def rise_time(t: np.ndarray, y: np.ndarray, target: float) -> float:
    """10-90 % rise time of ``y`` towards ``target`` (NaN if target is 0 or not reached).

    Each level's first crossing is interpolated linearly between the samples around it,
    so a rise of a few samples is not rounded to whole steps.
    """
    if target == 0.0:
        return float("nan")
    s = np.asarray(y, dtype=float) / target
    times = []
    for level in (0.1, 0.9):
        above = np.flatnonzero(s >= level)
        if len(above) == 0:
            return float("nan")
        i = int(above[0])
        if i == 0:
            times.append(float(t[0]))
        else:
            times.append(float(t[i - 1] + (level - s[i - 1]) / (s[i] - s[i - 1])
                               * (t[i] - t[i - 1])))
    return times[1] - times[0]


def pulse_effect(t: np.ndarray, dev: np.ndarray, dev_twin: np.ndarray, start: float,
                 fraction: float = REMOVED_FRACTION) -> tuple[float, float]:
    """(peak extra deviation in m, time to remove it in s) of a disturbance at ``start``:
    removed when it stays below ``fraction`` of its peak."""
    after = t >= start
    extra = np.linalg.norm(dev[after] - dev_twin[after], axis=1)
    if len(extra) == 0:
        return float("nan"), float("nan")
    peak = float(extra.max())
    if peak == 0.0:
        return 0.0, 0.0
    above = np.flatnonzero(extra >= fraction * peak)
    last = above[-1]
    if last + 1 >= len(extra):
        return peak, float("nan")
    return peak, float(t[after][last + 1] - start)


def tracking_lag(t: np.ndarray, y: np.ndarray, ref: np.ndarray, max_lag: float = 1.0
                 ) -> tuple[float, float]:
    """(lag in s, RMS error after the shift) of ``y`` following ``ref`` (uniform ``t``)."""
    h = float(t[1] - t[0])
    best = (float("nan"), float("inf"))
    for k in range(int(round(max_lag / h)) + 1):
        err = y[k:] - ref[: len(ref) - k]
        rms = float(np.sqrt(np.mean(err ** 2)))
        if rms < best[1]:
            best = (k * h, rms)
    return best


def summarize(result: np.ndarray, pulse_twin: np.ndarray | None = None,
              pulse_start: float | None = None, ref_twin: np.ndarray | None = None
              ) -> dict[str, float]:
    """The figures of merit of one run (see the module docstring).

    ``pulse_twin`` is the same run without the disturbance, ``ref_twin`` the same run with
    F_ref = 0; each figure that needs a twin is NaN without it.
    """
    t = column(result, "time")
    F = wrench(result)
    ref = reference(result)
    steady = t >= t[-1] - STEADY_WINDOW
    response = None
    if ref_twin is not None:
        n = min(len(result), len(ref_twin))
        t, F, ref = t[:n], F[:n], ref[:n]
        response = F - wrench(ref_twin)[:n]
        steady = steady[:n]
    out: dict[str, float] = {}
    for i in range(N):
        out[f"rms_F[{i + 1}]"] = float(np.sqrt(np.mean(F[:, i] ** 2)))
        out[f"peak_F[{i + 1}]"] = float(np.max(np.abs(F[:, i])))
        out[f"ss_err[{i + 1}]"] = float(np.mean(ref[steady, i] - F[steady, i]))
        constant = bool(np.all(ref[:, i] == ref[0, i]))
        rise = lag = track = float("nan")
        if response is not None and np.any(ref[:, i] != 0.0):
            if constant:
                rise = rise_time(t, response[:, i], float(ref[0, i]))
            else:
                lag, track = tracking_lag(t, response[:, i], ref[:, i])
        out[f"rise[{i + 1}]"] = rise
        out[f"lag[{i + 1}]"] = lag
        out[f"track_rms[{i + 1}]"] = track
    out["peak_dev"] = float(np.max(np.linalg.norm(deviation(result), axis=1)))
    out["pulse_peak"], out["pulse_removal"] = float("nan"), float("nan")
    if pulse_twin is not None and pulse_start is not None:
        n = min(len(result), len(pulse_twin))
        out["pulse_peak"], out["pulse_removal"] = pulse_effect(
            column(result, "time")[:n], deviation(result)[:n], deviation(pulse_twin)[:n],
            pulse_start)
    return out
