"""Joint plant of both robots: one first-order position servo per joint (thesis chapter 5).

Thesis 5 (introduction): "both robots are PID position-controlled internally, the IRB 2000
robot is modelled as six decoupled first order systems and the IRB 6 robot is modelled as
five decoupled first order systems". The thesis gives no equation; ours, per joint, with
time constant ``T`` (our choice too) and the velocity reference as feed-forward (zero for
the IRB 6; in 4.1 the robot's own controller is a cascade of position and velocity
loops)::

    dq/dt = qd_ref + (q_ref - q) / T

For ``q_ref`` and ``qd_ref`` held constant over a step of length ``h`` the solution is
exact (no integration error, any ``h``)::

    q_ss   = q_ref + T qd_ref                     (the value q tends to)
    q(h)   = q_ss + (q(0) - q_ss) exp(-h / T)
    dq/dt  = qd_ref + (q_ref - q(h)) / T          (at the end of the step)

Joint limits are mechanical stops: a joint reaching one stays there while the servo
pushes outward. Within a step ``q`` moves monotonically towards ``q_ss``, so clipping
``q(h)`` to the limits gives the exact saturated solution; at a stop the velocity is zero.
"""

from __future__ import annotations

import math

import numpy as np

from robotics import compiled
from robotics.errors import RoboticsError

__all__ = ["first_order_factors", "first_order_step", "first_order_step_floats", "saturate",
           "saturate_floats",
           "check_time_constants"]


def check_time_constants(T, name: str = "T") -> np.ndarray:
    """Return ``T`` as a float array after checking every element is finite and positive.

    Raises
    ------
    RoboticsError
        Naming the first bad element, e.g. ``T[3] = -0.1 s must be positive and finite``.
    """
    T = np.atleast_1d(np.asarray(T, dtype=float))
    for i, value in enumerate(T):
        if not (np.isfinite(value) and value > 0.0):
            raise RoboticsError(f"{name}[{i + 1}] = {value} s must be positive and finite")
    return T


def first_order_step(q, q_ref, qd_ref, T, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``dq/dt = qd_ref + (q_ref - q)/T`` exactly over ``h`` with held references.

    Parameters
    ----------
    q : array_like
        Joint values at the start of the step, rad.
    q_ref, qd_ref : array_like
        Position (rad) and velocity (rad/s) references, held over the step.
    T : array_like
        Time constants, s, positive (checked by :func:`check_time_constants`).
    h : float
        Step length, s, non-negative.

    Returns
    -------
    q_next : numpy.ndarray
        Joint values at the end of the step.
    qd_next : numpy.ndarray
        ``dq/dt`` at the end of the step.

    Raises
    ------
    RoboticsError
        If ``h`` is negative or not finite.
    """
    if not (np.isfinite(h) and h >= 0.0):
        raise RoboticsError(f"step length h = {h} s must be finite and non-negative")
    q = np.asarray(q, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    qd_ref = np.asarray(qd_ref, dtype=float)
    T = np.asarray(T, dtype=float)
    q_ss = q_ref + T * qd_ref
    # q(h) = q_ss + (q - q_ss) e^{-h/T} = q + (q_ss - q)(1 - e^{-h/T}); expm1 keeps small h exact.
    q_next = q + (q_ss - q) * -np.expm1(-h / T)
    qd_next = qd_ref + (q_ref - q_next) / T
    return q_next, qd_next


def saturate(q, qd, lower, upper) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip joints to mechanical stops; a joint held at a stop has zero velocity.

    Parameters
    ----------
    q, qd : array_like
        Joint values (rad) and velocities (rad/s) at the end of a step.
    lower, upper : array_like
        Joint limits, rad (``-inf``/``inf`` for an unlimited joint).

    Returns
    -------
    q_sat, qd_sat : numpy.ndarray
        Clipped values; the velocity of a clipped joint is 0 if it points out of the
        range (the stop holds the joint), else unchanged (the joint leaves the stop).
    at_stop : numpy.ndarray of bool
        True for each joint that was clipped.
    """
    q = np.asarray(q, dtype=float)
    qd = np.array(qd, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    below, above = q < lower, q > upper
    q_sat = np.clip(q, lower, upper)
    qd[(below & (qd < 0.0)) | (above & (qd > 0.0))] = 0.0
    return q_sat, qd, below | above


def first_order_factors(T, h: float) -> list[float]:
    """The step factors ``1 - exp(-h/T)`` of :func:`first_order_step_floats`, per joint.

    Computed as ``-expm1(-h/T)``, the expression of :func:`first_order_step`, so that a
    plant may compute them once per step size and time constants and pass them as
    ``factors``.

    Parameters
    ----------
    T : sequence of float
        Time constants, s (positive).
    h : float
        Step length, s (finite, >= 0).

    Returns
    -------
    list of float
    """
    return [-math.expm1(-h / t) for t in T]


def first_order_step_floats(q, q_ref, qd_ref, T, h: float,
                            factors=None) -> tuple[list[float], list[float]]:
    """:func:`first_order_step` on plain floats, element by element (per-step hot path).

    The same formula and the same numbers (``math.expm1`` is the C library's ``expm1``, as
    numpy's); no broadcasting and no check of ``h``.

    Parameters
    ----------
    q, q_ref, qd_ref, T : sequence of float
        Same length: joints, references, velocity references, time constants.
    h : float
        Step length, s (finite, >= 0).
    factors : sequence of float, optional
        :func:`first_order_factors` ``(T, h)`` when the caller has them (the same
        numbers); None computes them.

    Returns
    -------
    q_next, qd_next : list of float
    """
    if factors is None:
        factors = first_order_factors(T, h)
    if _C is not None:
        done = _C.first_order_step(q, q_ref, qd_ref, T, factors)
        if done is not None:
            return done
    q_next, qd_next = [], []
    for x, r, v, t, a in zip(q, q_ref, qd_ref, T, factors, strict=True):
        x_ss = r + t * v
        x1 = x + (x_ss - x) * a
        q_next.append(x1)
        qd_next.append(v + (r - x1) / t)
    return q_next, qd_next


def saturate_floats(q, qd, lower, upper) -> tuple[list[float], list[float], list[bool]]:
    """:func:`saturate` on plain floats (the same rule, element by element).

    Returns
    -------
    q_sat, qd_sat : list of float
    at_stop : list of bool
    """
    if _C is not None:
        done = _C.saturate(q, qd, lower, upper)
        if done is not None:
            return done
    for x, lo, hi in zip(q, lower, upper, strict=True):
        if not lo <= x <= hi:
            break
    else:  # every joint inside its limits (the usual case): nothing to change
        if len(qd) == len(q):
            return list(q), list(qd), [False] * len(q)
    q_sat, qd_sat, at_stop = [], [], []
    for x, v, lo, hi in zip(q, qd, lower, upper, strict=True):
        below, above = x < lo, x > hi
        q_sat.append(lo if below else hi if above else x)
        qd_sat.append(0.0 if (below and v < 0.0) or (above and v > 0.0) else v)
        at_stop.append(below or above)
    return q_sat, qd_sat, at_stop


#: The compiled :func:`first_order_step_floats` and :func:`saturate_floats` (the same
#: bits), or None (:mod:`robotics.compiled`).
_C = compiled.module()
