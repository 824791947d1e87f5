"""Force-control laws of the slave robot and the chain around them (thesis 4.3, 5.5, 6.2).

The IRB 2000 follows the IRB 6 by parallel force/motion control: the built-in joint
position controllers do the motion, an outer force loop modifies their references
(thesis 4.3: "the modified trajectory is then obtained by X_ref - X_mod"). Three laws
act per degree of freedom on a 6-vector (translation x, y, z, rotation about x, y, z of
the contact frame = the IRB 2000 TCP frame; the thesis' gamma, beta, alpha of 5.4, whose
5.5 lists the activation parameters as "alpha-, beta- and gamma-rotation"):

* **direct force** (thesis 4.3.1, Figure 4.2, Siciliano and Villani): PI control of the
  force error with anti-windup by tracking (Astrom and Hagglund form)::

      v = Kc e + I,   X_mod = sat(v, limit),   dI/dt = Kc e / Ti + (X_mod - v) / Tt

  ``I`` is kept in output units (m, rad). Below the limit this is
  ``X_mod = Kc (e + (1/Ti) int e dt)``; at the limit ``I`` settles at
  ``limit - Kc e + Kc e Tt / Ti`` instead of winding up.
* **impedance** (thesis 4.3.2, Figure 4.3, Zeng and Hemami), inverse impedance with
  ``M = 0``: ``D dX_mod/dt + K X_mod = F``.
* **admittance** (thesis 4.3.3, Figure 4.4, Seraji) with ``M = K = 0``:
  ``D dX_mod/dt = e``.

Discretization
--------------
Every law is discretized *exactly* for an input held constant over the step
(zero-order hold): the admittance integrator is ``X += h e / D`` (for a held input this is
forward Euler and exact), the impedance is ``X = F/K + (X - F/K) exp(-h K / D)``, the PI
with tracking is solved piecewise in closed form across the instants the output enters or
leaves the limit (:func:`pi_tracking_step`), and the optional first-order low-pass filter
on the measured wrench (thesis 6.2, Figure C.10) is ``y = u + (y - u) exp(-h / Tf)``.
The only discretization error is that of holding the measured wrench over the step.

Sign convention
---------------
``F_est`` is the wrench *of the beam on the gripper* (the convention of
:mod:`robotics.wrench` and of the contact model), in the contact frame. The modified pose
is ``X_nom - X_mod`` (thesis 4.3.1). With a spring environment ``F = K_env (x_env - x)``
the force grows when ``X_mod`` grows, so:

* direct force and admittance act on ``e = F_ref - F_est`` (negative feedback: too much
  force, ``e < 0``, ``X_mod < 0``, the TCP moves towards the beam and relaxes it);
* impedance acts on ``F = -F_est``, the wrench of the gripper *on the beam*, which is the
  thesis' ``F = K (X_ref - X) + D d/dt (X_ref - X)`` of 4.3.2 (the robot pushed back from
  its reference pushes forward). The TCP then yields to the beam: ``X = X_nom + F_est / K``.
  Feeding ``+F_est`` instead would be positive feedback, unstable whenever the
  environment is stiffer than ``K`` (the beam is, 4000 N/m against 700 N/m).

Selection and variants
----------------------
``active[i]`` false leaves degree of freedom ``i`` unmodified and its law state frozen at
zero (thesis 5.5). ``reset`` zeroes the law states (the discrete integrator with reset of
thesis 6.2, Figure C.9). An optional dead-zone (width per DOF) and low-pass filter (time
constant) act on the measured wrench (thesis 6.2, Figure C.10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robotics import irb2000
from robotics.errors import RoboticsError, SingularityError
from robotics.frames import inv_transform, rot_from_rotvec, rows_from_rotvec
from robotics.plant import first_order_step
from robotics.wrench import (
    CONTACT_K,
    CONTACT_K_ROT,
    EE_COG,
    EE_MASS,
    SENSOR_OFFSETS,
    G,
    compensate_gravity,
    contact_wrench,
    sensor_reading,
    to_contact_frame,
)

__all__ = [
    "N_DOF",
    "DIRECT_FORCE_KC",
    "DIRECT_FORCE_TI",
    "DIRECT_FORCE_LIMIT",
    "IMPEDANCE_K",
    "IMPEDANCE_D",
    "ADMITTANCE_D",
    "DirectForceGains",
    "ImpedanceGains",
    "AdmittanceGains",
    "vector6",
    "positive_vector6",
    "pi_tracking_step",
    "pi_tracking_output",
    "impedance_step",
    "admittance_step",
    "lowpass_step",
    "dead_zone",
    "law_input",
    "law_step",
    "law_output",
    "law_rate",
    "SINGULAR_TOL",
    "estimate_contact_wrench",
    "modified_pose",
    "joint_references",
    "law_input_floats",
    "law_output_rate_floats",
    "law_state_step_floats",
    "estimate_contact_wrench_floats",
    "joint_references_floats",
    "HARNESS_Q0",
    "HARNESS_JOINT_T",
    "DEFAULT_STEP",
    "simulate_spring_contact",
    "default_rate_gain",
]

#: Number of Cartesian degrees of freedom: x, y, z translation, rotation about x, y, z.
N_DOF = 6

#: Direct force PI gain, m/N and rad/(N.m). Thesis 5.5 gives [0.5 x3, 1e-5 x3] without units;
#: like every gain below, they are read in the thesis' mm and N.mm (mm/N, rad/(N.mm)): it
#: wants the impedance stiffness below the beam's, which 0.7 N/mm < 4 N/mm satisfies.
DIRECT_FORCE_KC = np.array([5e-4, 5e-4, 5e-4, 1e-2, 1e-2, 1e-2])
#: Direct force integral time, s (thesis 5.5: [0.3 x3, 0.5 x3] s); the tracking time Tt = Ti.
DIRECT_FORCE_TI = np.array([0.3, 0.3, 0.3, 0.5, 0.5, 0.5])
#: Output limit of the direct force PI, m and rad. The thesis gives none; 50 mm and 0.1 rad
#: (5.7 deg) keep the beam force within the JR3 range (200 N at 4 N/mm, 100 N.m at 1e6 N.mm/rad
#: would exceed its 40 N.m, but the rotational loop never gets there in the experiments).
DIRECT_FORCE_LIMIT = np.array([0.05, 0.05, 0.05, 0.1, 0.1, 0.1])
#: Impedance stiffness, N/m and N.m/rad (thesis 5.5: [0.7 x3, 1e5 x3], read as N/mm, N.mm/rad).
IMPEDANCE_K = np.array([700.0, 700.0, 700.0, 100.0, 100.0, 100.0])
#: Impedance damping, N.s/m and N.m.s/rad (thesis 5.5: [0.01 x3, 5e2 x3], read as N.s/mm and
#: N.mm.s/rad).
IMPEDANCE_D = np.array([10.0, 10.0, 10.0, 0.5, 0.5, 0.5])
#: Admittance damping, N.s/m and N.m.s/rad (thesis 5.5: [0.7 x3, 5e4 x3], read as N.s/mm and
#: N.mm.s/rad).
ADMITTANCE_D = np.array([700.0, 700.0, 700.0, 50.0, 50.0, 50.0])

_MAX_PHASES = 8


def vector6(name: str, values) -> np.ndarray:
    """A copy of ``values`` as a float 6-vector of finite numbers.

    Parameters
    ----------
    name : str
        Name of the quantity, used in error messages.
    values : array_like
        Six numbers.

    Returns
    -------
    numpy.ndarray
        Shape (6,), float.

    Raises
    ------
    RoboticsError
        If ``values`` does not hold six finite numbers.
    """
    v = np.array(values, dtype=float).reshape(-1)
    if v.shape != (N_DOF,):
        raise RoboticsError(f"{name} must have {N_DOF} elements, got {v.size}")
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        i = int(bad[0])
        raise RoboticsError(f"{name}[{i + 1}] = {v[i]} is not a finite number")
    return v


def positive_vector6(name: str, values, allow_inf: bool = False) -> np.ndarray:
    """A copy of ``values`` as a 6-vector of strictly positive numbers.

    Parameters
    ----------
    name : str
        Parameter name as the FMU spells it (``"Ti"``, ``"D"``), used in error messages
        with the 1-based index of the culprit.
    values : array_like
        Six numbers.
    allow_inf : bool, optional
        Accept ``+inf`` (an output limit that never acts).

    Returns
    -------
    numpy.ndarray
        Shape (6,), float.

    Raises
    ------
    RoboticsError
        If an element is not positive (or not finite, unless ``allow_inf``).
    """
    v = np.array(values, dtype=float).reshape(-1)
    if v.shape != (N_DOF,):
        raise RoboticsError(f"{name} must have {N_DOF} elements, got {v.size}")
    for i, x in enumerate(v):
        if not x > 0.0 or (math.isinf(x) and not allow_inf):
            raise RoboticsError(f"{name}[{i + 1}] = {x} must be a positive finite number")
    return v


@dataclass(frozen=True)
class DirectForceGains:
    """Gains of the direct force PI with anti-windup by tracking (thesis 5.5).

    Attributes
    ----------
    kc : numpy.ndarray
        Proportional gain per DOF, m/N and rad/(N.m).
    ti : numpy.ndarray
        Integral time per DOF, s.
    tt : numpy.ndarray
        Tracking time of the anti-windup per DOF, s (thesis: Tt = Ti).
    limit : numpy.ndarray
        Output limit per DOF, m and rad (``inf``: none).
    """

    kc: np.ndarray
    ti: np.ndarray
    tt: np.ndarray
    limit: np.ndarray

    @classmethod
    def create(cls, kc=DIRECT_FORCE_KC, ti=DIRECT_FORCE_TI, tt=None, limit=DIRECT_FORCE_LIMIT):
        """Validated gains; ``tt`` defaults to ``ti`` (thesis 5.5).

        Raises
        ------
        RoboticsError
            Naming ``Kc``, ``Ti``, ``Tt`` or ``X_limit`` with the index of a non-positive entry.
        """
        ti_v = positive_vector6("Ti", ti)
        return cls(
            kc=positive_vector6("Kc", kc),
            ti=ti_v,
            tt=ti_v.copy() if tt is None else positive_vector6("Tt", tt),
            limit=positive_vector6("X_limit", limit, allow_inf=True),
        )


@dataclass(frozen=True)
class ImpedanceGains:
    """Inverse impedance ``D dX/dt + K X = F`` with ``M = 0`` (thesis 4.3.2, 5.5).

    Attributes
    ----------
    k : numpy.ndarray
        Stiffness per DOF, N/m and N.m/rad.
    d : numpy.ndarray
        Damping per DOF, N.s/m and N.m.s/rad.
    """

    k: np.ndarray
    d: np.ndarray

    @classmethod
    def create(cls, k=IMPEDANCE_K, d=IMPEDANCE_D):
        """Validated gains.

        Raises
        ------
        RoboticsError
            Naming ``K`` or ``D`` with the index of a non-positive entry.
        """
        return cls(k=positive_vector6("K", k), d=positive_vector6("D", d))


@dataclass(frozen=True)
class AdmittanceGains:
    """Admittance ``D dX/dt = e`` with ``M = K = 0`` (thesis 4.3.3, 5.5).

    Attributes
    ----------
    d : numpy.ndarray
        Damping per DOF, N.s/m and N.m.s/rad.
    """

    d: np.ndarray

    @classmethod
    def create(cls, d=ADMITTANCE_D):
        """Validated gains.

        Raises
        ------
        RoboticsError
            Naming ``D`` with the index of a non-positive entry.
        """
        return cls(d=positive_vector6("D", d))


def _pi_tracking_scalar(e, i0, kc, ti, tt, limit, h):
    """Exact integrator state of one DOF after ``h`` s of held error (see pi_tracking_step)."""
    p = kc * e
    r = kc * e / ti
    integ = i0
    t_left = h
    v = p + integ
    saturated = abs(v) > limit or (abs(v) == limit and r * v > 0.0)
    u = math.copysign(limit, v)
    for _ in range(_MAX_PHASES):
        if not saturated:
            if r == 0.0:
                break
            u = math.copysign(limit, r)
            tau = max((u - (p + integ)) / r, 0.0)
            if tau >= t_left:
                integ += r * t_left
                break
            integ = u - p
            t_left -= tau
            saturated = True
            continue
        i_inf = u - p + r * tt
        v_inf = u + r * tt
        if u * r < 0.0:
            ratio = (p + integ - v_inf) / (u - v_inf)
            tau = tt * math.log(ratio) if ratio > 1.0 else 0.0
            if tau < t_left:
                integ = u - p
                t_left -= tau
                saturated = False
                continue
        integ = i_inf + (integ - i_inf) * math.exp(-t_left / tt)
        break
    return integ


def pi_tracking_step(e, integral, gains: DirectForceGains, h: float, active=None) -> np.ndarray:
    """Advance the direct force PI integrator over one step, exactly, for a held error.

    The continuous law (thesis 4.3.1, Figure 4.2; anti-windup by tracking as in Astrom and
    Hagglund) is ``v = Kc e + I``, ``u = sat(v, limit)``, ``dI/dt = Kc e / Ti + (u - v) / Tt``.
    With ``e`` constant over the step the state is linear in each phase (``u = v``: ``I``
    grows at ``Kc e / Ti``; ``u = +-limit``: ``I`` relaxes with time constant ``Tt`` towards
    ``+-limit - Kc e + Kc e Tt / Ti``); the phases are chained at the instants ``|v|``
    reaches the limit or leaves it, each solved in closed form.

    Parameters
    ----------
    e : array_like
        Force error ``F_ref - F_est`` held over the step, N and N.m (6).
    integral : array_like
        Integrator state ``I`` at the start of the step, m and rad (6).
    gains : DirectForceGains
        PI gains, tracking times and output limits.
    h : float
        Step size, s (> 0).
    active : array_like of bool, optional
        Selection; an inactive DOF keeps ``I = 0``. Default: all active.

    Returns
    -------
    numpy.ndarray
        Integrator state at the end of the step.

    Raises
    ------
    RoboticsError
        If ``h`` is not positive.
    """
    _check_step(h)
    e = vector6("e", e)
    i0 = vector6("integral", integral)
    g = gains
    out = np.array(
        [
            _pi_tracking_scalar(e[j], i0[j], g.kc[j], g.ti[j], g.tt[j], g.limit[j], h)
            for j in range(N_DOF)
        ]
    )
    return _select(out, active)


def pi_tracking_output(e, integral, gains: DirectForceGains, active=None) -> np.ndarray:
    """Output ``X_mod = sat(Kc e + I, limit)`` of the direct force PI (thesis 4.3.1).

    Parameters
    ----------
    e : array_like
        Force error, N and N.m (6).
    integral : array_like
        Integrator state, m and rad (6).
    gains : DirectForceGains
        The gains.
    active : array_like of bool, optional
        Selection; an inactive DOF outputs 0. Default: all active.

    Returns
    -------
    numpy.ndarray
        ``X_mod``, m and rad.
    """
    v = gains.kc * vector6("e", e) + vector6("integral", integral)
    return _select(np.clip(v, -gains.limit, gains.limit), active)


def impedance_step(f, x_mod, gains: ImpedanceGains, h: float, active=None) -> np.ndarray:
    """Advance the inverse impedance ``D dX/dt + K X = F`` (M = 0) exactly over one step.

    Zero-order hold of ``F``: ``X(h) = F/K + (X(0) - F/K) exp(-h K / D)`` (thesis 4.3.2).

    Parameters
    ----------
    f : array_like
        Wrench driving the impedance, held over the step, N and N.m (6). In the chain this
        is the gripper's wrench on the beam, ``-F_est`` (see the module notes).
    x_mod : array_like
        ``X_mod`` at the start of the step, m and rad (6).
    gains : ImpedanceGains
        Stiffness and damping.
    h : float
        Step size, s (> 0).
    active : array_like of bool, optional
        Selection; an inactive DOF stays at 0. Default: all active.

    Returns
    -------
    numpy.ndarray
        ``X_mod`` at the end of the step.

    Raises
    ------
    RoboticsError
        If ``h`` is not positive.
    """
    _check_step(h)
    x = _impedance_step_floats(vector6("F", f).tolist(), vector6("X_mod", x_mod).tolist(),
                               gains.k.tolist(), gains.d.tolist(), h)
    return _select(np.array(x), active)


def admittance_step(e, x_mod, gains: AdmittanceGains, h: float, active=None) -> np.ndarray:
    """Advance the admittance ``D dX/dt = e`` (M = K = 0) exactly over one step.

    Zero-order hold of ``e``: ``X(h) = X(0) + h e / D`` (thesis 4.3.3; the discrete
    integrator of Figure C.9).

    Parameters
    ----------
    e : array_like
        Force error ``F_ref - F_est`` held over the step, N and N.m (6).
    x_mod : array_like
        ``X_mod`` at the start of the step, m and rad (6).
    gains : AdmittanceGains
        Damping.
    h : float
        Step size, s (> 0).
    active : array_like of bool, optional
        Selection; an inactive DOF stays at 0. Default: all active.

    Returns
    -------
    numpy.ndarray
        ``X_mod`` at the end of the step.

    Raises
    ------
    RoboticsError
        If ``h`` is not positive.
    """
    _check_step(h)
    return _select(vector6("X_mod", x_mod) + h * vector6("e", e) / gains.d, active)


def lowpass_step(y, u, time_constant: float, h: float) -> np.ndarray:
    """First-order low-pass ``Tf dy/dt = u - y`` advanced exactly over one held-input step.

    ``y(h) = u + (y(0) - u) exp(-h / Tf)`` (the measurement filter of thesis 6.2,
    Figure C.10). ``Tf = 0`` switches the filter off and returns ``u``.

    Parameters
    ----------
    y : array_like
        Filter state (filtered wrench) at the start of the step.
    u : array_like
        Filter input (measured wrench) held over the step.
    time_constant : float
        ``Tf`` in s, ``>= 0``.
    h : float
        Step size, s (> 0).

    Returns
    -------
    numpy.ndarray
        Filter state at the end of the step.

    Raises
    ------
    RoboticsError
        If ``time_constant`` is negative or ``h`` is not positive.
    """
    _check_step(h)
    if not time_constant >= 0.0:
        raise RoboticsError(
            f"T_filter = {time_constant} s must be >= 0 (0 switches the filter off)"
        )
    u = np.asarray(u, dtype=float)
    if time_constant == 0.0:
        return u.copy()
    return u + (np.asarray(y, dtype=float) - u) * math.exp(-h / time_constant)


def dead_zone(u, width) -> np.ndarray:
    """Continuous dead-zone ``sign(u) max(|u| - w, 0)`` per element (thesis 6.2, Figure C.10).

    Parameters
    ----------
    u : array_like
        Input, for example a wrench in N and N.m.
    width : array_like
        Half-width ``w >= 0`` per element (0: no dead-zone), same units as ``u``.

    Returns
    -------
    numpy.ndarray
        ``u`` with ``[-w, w]`` mapped to 0 and the rest shifted towards 0 by ``w``.

    Raises
    ------
    RoboticsError
        If a width is negative.
    """
    u = np.asarray(u, dtype=float)
    w = np.broadcast_to(np.asarray(width, dtype=float), u.shape)
    bad = np.flatnonzero(~(w >= 0.0))
    if bad.size:
        i = int(bad[0])
        raise RoboticsError(f"dead_zone[{i + 1}] = {w.flat[i]} must be >= 0")
    return np.sign(u) * np.maximum(np.abs(u) - w, 0.0)


def law_input(gains, f_est, f_ref) -> np.ndarray:
    """The signal each law acts on, with the signs of the module notes.

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    f_est : array_like
        Estimated contact wrench (beam on gripper, contact frame), N and N.m.
    f_ref : array_like
        Reference of ``f_est``, N and N.m (not used by the impedance, thesis 5.5).

    Returns
    -------
    numpy.ndarray
        ``F_ref - F_est`` (direct force, admittance) or ``-F_est`` (impedance).

    Raises
    ------
    RoboticsError
        For an unknown gains type.
    """
    f_est = vector6("F_est", f_est)
    if isinstance(gains, ImpedanceGains):
        return -f_est
    if isinstance(gains, DirectForceGains | AdmittanceGains):
        return vector6("F_ref", f_ref) - f_est
    raise RoboticsError(f"gains of type {type(gains).__name__} name no force-control scheme")


def law_step(gains, u, state, h: float, active=None) -> tuple[np.ndarray, np.ndarray]:
    """One step of the selected law: new state and the output ``X_mod`` at the step end.

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    u : array_like
        Law input from :func:`law_input`, held over the step.
    state : array_like
        Law state at the start of the step (PI integrator, or ``X_mod``).
    h : float
        Step size, s.
    active : array_like of bool, optional
        Selection, default all active.

    Returns
    -------
    state : numpy.ndarray
        Law state at the end of the step.
    x_mod : numpy.ndarray
        Output at the end of the step, m and rad (for the PI the proportional part uses
        the held input ``u``).

    Raises
    ------
    RoboticsError
        For an unknown gains type or a non-positive step.
    """
    if isinstance(gains, DirectForceGains):
        s = pi_tracking_step(u, state, gains, h, active)
        return s, pi_tracking_output(u, s, gains, active)
    if isinstance(gains, ImpedanceGains):
        s = impedance_step(u, state, gains, h, active)
    elif isinstance(gains, AdmittanceGains):
        s = admittance_step(u, state, gains, h, active)
    else:
        raise RoboticsError(f"gains of type {type(gains).__name__} name no force-control scheme")
    return s, s.copy()


def law_output(gains, u, state, active=None) -> np.ndarray:
    """Output ``X_mod`` of the selected law for a state and an input (no time advance).

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    u : array_like
        Law input.
    state : array_like
        Law state.
    active : array_like of bool, optional
        Selection, default all active.

    Returns
    -------
    numpy.ndarray
        ``X_mod``, m and rad.
    """
    if isinstance(gains, DirectForceGains):
        return pi_tracking_output(u, state, gains, active)
    return _select(vector6("state", state), active)


def law_rate(gains, u, state, active=None) -> np.ndarray:
    """Time derivative of ``X_mod`` for a held input, the feed-forward rate of the modification.

    Direct force: ``Kc e / Ti`` below the limit, 0 at the limit (the proportional part
    only changes with the measurement, whose derivative the controller does not
    estimate); impedance: ``(F - K X) / D``; admittance: ``e / D``.

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    u : array_like
        Law input.
    state : array_like
        Law state.
    active : array_like of bool, optional
        Selection, default all active.

    Returns
    -------
    numpy.ndarray
        ``dX_mod/dt``, m/s and rad/s.

    Raises
    ------
    RoboticsError
        For an unknown gains type.
    """
    u = vector6("u", u)
    s = vector6("state", state)
    if isinstance(gains, DirectForceGains):
        v = gains.kc * u + s
        rate = np.where(np.abs(v) < gains.limit, gains.kc * u / gains.ti, 0.0)
    elif isinstance(gains, ImpedanceGains):
        rate = (u - gains.k * s) / gains.d
    elif isinstance(gains, AdmittanceGains):
        rate = u / gains.d
    else:
        raise RoboticsError(f"gains of type {type(gains).__name__} name no force-control scheme")
    return _select(rate, active)


#: Smallest singular value of the IRB 2000 TCP Jacobian (mixed m and rad columns) below
#: which a modified pose counts as singular: a 1 mm/s modification could then ask for more
#: than 1 rad/s. Near the wrist singularity it is about ``0.4 |sin(q5)|``, so the
#: threshold means ``|q5| < 2.5 mrad`` (0.14 deg).
SINGULAR_TOL = 1e-3


# Pose of the TCP in the JR3 frame: constant (Table 2.1: a pure translation along z).
_Q_HOME = np.zeros(6)
_T_SENSOR_TCP = inv_transform(irb2000.fk_sensor(_Q_HOME)) @ irb2000.fk(_Q_HOME)


def estimate_contact_wrench(
    f_sensor, q, mass: float = EE_MASS, cog=EE_COG, offsets=SENSOR_OFFSETS
) -> np.ndarray:
    """Contact wrench from a JR3 reading: gravity compensation, then the contact frame (5.5).

    ``F_est = to_contact_frame(F_sensor - offsets - gravity(q, mass, cog), T_sensor_tcp)``
    with the sensor orientation of the *measured* joints ``q`` (thesis 5.5: "the sensor
    readings are first gravity-compensated and then transformed to the contact frame").

    Parameters
    ----------
    f_sensor : array_like
        JR3 reading in the sensor frame, N and N.m (6).
    q : array_like
        Measured IRB 2000 joint angles, rad (6).
    mass : float, optional
        The controller's estimate of the end-effector mass, kg (thesis 5.2: 5.564 kg).
    cog : array_like, optional
        Its estimate of the end-effector COG in the sensor frame, m (3).
    offsets : array_like, optional
        Its estimate of the sensor offsets, N and N.m (6).

    Returns
    -------
    numpy.ndarray
        Wrench of the beam on the gripper in the contact (TCP) frame, moments about the
        TCP, N and N.m (6).

    Raises
    ------
    RoboticsError
        If a vector has the wrong shape.
    """
    R_base_sensor = irb2000.fk_sensor(q)[:3, :3]
    compensated = compensate_gravity(f_sensor, R_base_sensor, mass, cog, offsets)
    return to_contact_frame(compensated, _T_SENSOR_TCP)


def modified_pose(T_nom, x_mod) -> np.ndarray:
    """The modified TCP pose ``X_nom - X_mod`` (thesis 4.3.1), ``X_mod`` in the TCP frame.

    ``p_ref = p_nom - R_nom x_mod[:3]`` and ``R_ref = R_nom rot(-x_mod[3:])``: the
    modification is a body-frame displacement of the nominal TCP frame, translation
    along and rotation (rotation vector) about its own axes, so that
    ``frames.pose_error(T_ref, T_nom) == -x_mod``.

    Parameters
    ----------
    T_nom : array_like
        Nominal TCP pose ``fk(q_nom)`` (4x4) in the IRB 2000 base frame.
    x_mod : array_like
        ``X_mod``, m and rad (6).

    Returns
    -------
    numpy.ndarray
        The modified pose (4x4).
    """
    T_nom = np.asarray(T_nom, dtype=float)
    x = vector6("X_mod", x_mod)
    T = np.array(T_nom, dtype=float)
    R = T_nom[:3, :3]
    T[:3, 3] = T_nom[:3, 3] - R @ x[:3]
    T[:3, :3] = R @ rot_from_rotvec(-x[3:])
    return T


def joint_references(
    q_nom, qd_nom, q, x_mod, x_mod_rate, singular_tol: float = SINGULAR_TOL
) -> tuple[np.ndarray, np.ndarray]:
    """Joint references of the modified pose (thesis 5.5, Figure C.8).

    ``q_ref = ik(X_nom - X_mod, q_near = q)``, the inverse kinematics solution nearest to
    the measured joints. ``qd_ref = qd_nom + J(q_ref)^-1 v_mod`` with ``J`` the absolute
    TCP Jacobian (base frame) and ``v_mod = -[R_nom dX_mod[:3]/dt, R_nom dX_mod[3:]/dt]``
    the base-frame twist of the modification (the angular part neglects the
    ``O(|X_mod[3:]| |dX_mod/dt|)`` difference between the rotation-vector rate and the
    angular velocity). With ``X_mod = 0`` and a zero rate the nominal references pass
    unchanged (thesis 5.5: no force control, no change of the references).

    Parameters
    ----------
    q_nom, qd_nom : array_like
        Nominal joint position and velocity references, rad and rad/s (6).
    q : array_like
        Measured joints, rad (6): the IK picks the solution nearest to them.
    x_mod, x_mod_rate : array_like
        ``X_mod`` (m, rad) and its time derivative (m/s, rad/s) in the nominal TCP frame.
    singular_tol : float, optional
        Smallest singular value of ``J(q_ref)`` accepted.

    Returns
    -------
    q_ref : numpy.ndarray
        Joint position references, rad (6).
    qd_ref : numpy.ndarray
        Joint velocity references, rad/s (6).

    Raises
    ------
    UnreachablePoseError
        If the modified pose is outside the workspace or every solution violates a joint
        limit (the message names the pose position).
    SingularityError
        If ``J(q_ref)`` is singular within ``singular_tol`` (the message names the pose).
    """
    q_ref, qd_ref = joint_references_floats(
        vector6("q_nom", q_nom).tolist(), vector6("qd_nom", qd_nom).tolist(),
        np.asarray(q, dtype=float).ravel().tolist(), vector6("X_mod", x_mod).tolist(),
        vector6("X_mod rate", x_mod_rate).tolist(), singular_tol)
    return np.array(q_ref), np.array(qd_ref)


#: Default control step of the controllers, s. The direct force rotational loop has the
#: gain Kc K_rot = 1e-2 * 1000 = 10: with first-order joints of time constant T the
#: sampled loop is stable for h < T ln(11/9) = 0.2 T (no extra delay) or h < 0.105 T
#: (one step of delay in a Jacobi master), so 1 ms leaves room down to T = 10 ms.
DEFAULT_STEP = 1e-3
#: Joint configuration of the closed-loop harness, rad: away from every singularity and
#: joint limit, the tool pointing forwards and down.
HARNESS_Q0 = np.radians([10.0, 20.0, 10.0, 30.0, 60.0, 40.0])
#: Time constant of the harness' first-order joint servos, s: the IRB2000 FMU's default
#: (the thesis models each joint as a first-order system, 5, without giving its time constant).
HARNESS_JOINT_T = 0.03


def default_rate_gain(gains) -> float:
    """Default weight of the modification rate in ``qd_ref``: 0 for the impedance, else 1.

    The joint servo ``dq/dt = qd_ref + (q_ref - q) / T`` turns a fed-forward rate into the
    position offset ``T qd_ref``. For the impedance that rate is ``(-F_est - K X_mod) / D``,
    so the sampled loop gets a direct path of gain ``K_env T / D`` from the measured
    contact to the commanded position: 12 (translation, 4000 N/m * 0.03 s / 10 N.s/m) and
    60 (rotation, 1000 * 0.03 / 0.5) at the thesis values, and one step of held input makes
    its pole ``1 - (1 + G) h / T`` leave the unit circle for ``h > 2 T / (1 + G)``, about
    1 ms. The direct force and admittance rates (``Kc e / Ti``, ``e / D``) give ``G`` of
    0.2 to 0.6 and are kept.

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.

    Returns
    -------
    float
        The weight.
    """
    return 0.0 if isinstance(gains, ImpedanceGains) else 1.0


# --------------------------------------------------------------------------------------------
# Plain-float chain: the per-step hot path of the controller FMUs
# --------------------------------------------------------------------------------------------
# The functions below take and return lists of Python floats and do not validate (the
# callers have checked that every input is finite); they compute the same numbers as the
# numpy functions above, which call some of them.


def _impedance_step_floats(f, x, k, d, h):
    out = []
    for fj, xj, kj, dj in zip(f, x, k, d, strict=True):
        x_inf = fj / kj
        out.append(x_inf + (xj - x_inf) * math.exp(-h * kj / dj))
    return out


def _select_floats(values, active):
    if active is None:
        return values
    return [v if a else 0.0 for v, a in zip(values, active, strict=True)]


def law_input_floats(gains, f_est, f_ref, width=None) -> list[float]:
    """:func:`law_input` of :func:`dead_zone` ``(f_est, width)`` in plain floats.

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    f_est, f_ref : sequence of 6 float
        Estimated contact wrench and its reference, N and N.m.
    width : sequence of 6 float, optional
        Dead-zone half-widths (>= 0); None or all zero: no dead zone.

    Returns
    -------
    list of 6 float
    """
    if width is not None and any(width):
        f_est = [math.copysign(max(abs(v) - w, 0.0), v) if v == v else v
                 for v, w in zip(f_est, width, strict=True)]
    if isinstance(gains, ImpedanceGains):
        return [-v for v in f_est]
    return [r - v for r, v in zip(f_ref, f_est, strict=True)]


def law_output_rate_floats(gains, u, state, active=None) -> tuple[list[float], list[float]]:
    """:func:`law_output` and :func:`law_rate` together, in plain floats.

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    u, state : sequence of 6 float
        Law input and law state.
    active : sequence of 6 bool, optional
        Selection, default all active.

    Returns
    -------
    x_mod, rate : list of 6 float
        ``X_mod`` (m, rad) and ``dX_mod/dt`` (m/s, rad/s).

    Raises
    ------
    RoboticsError
        For an unknown gains type.
    """
    if isinstance(gains, DirectForceGains):
        x_mod, rate = [], []
        for uj, sj, kc, ti, lim in zip(u, state, gains.kc.tolist(), gains.ti.tolist(),
                                       gains.limit.tolist(), strict=True):
            v = kc * uj + sj
            x_mod.append(min(max(v, -lim), lim))
            rate.append(kc * uj / ti if abs(v) < lim else 0.0)
    elif isinstance(gains, ImpedanceGains):
        x_mod = list(state)
        rate = [(uj - k * sj) / d for uj, sj, k, d in zip(u, state, gains.k.tolist(),
                                                          gains.d.tolist(), strict=True)]
    elif isinstance(gains, AdmittanceGains):
        x_mod = list(state)
        rate = [uj / d for uj, d in zip(u, gains.d.tolist(), strict=True)]
    else:
        raise RoboticsError(f"gains of type {type(gains).__name__} name no force-control scheme")
    return _select_floats(x_mod, active), _select_floats(rate, active)


def law_state_step_floats(gains, u, state, h: float, active=None) -> list[float]:
    """The new law state of :func:`law_step`, in plain floats (``h > 0`` not checked).

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        Selects the scheme.
    u, state : sequence of 6 float
        Law input held over the step, state at its start.
    h : float
        Step size, s.
    active : sequence of 6 bool, optional
        Selection, default all active.

    Returns
    -------
    list of 6 float

    Raises
    ------
    RoboticsError
        For an unknown gains type.
    """
    if isinstance(gains, DirectForceGains):
        out = [_pi_tracking_scalar(e, i0, kc, ti, tt, lim, h)
               for e, i0, kc, ti, tt, lim in zip(u, state, gains.kc.tolist(), gains.ti.tolist(),
                                                 gains.tt.tolist(), gains.limit.tolist(),
                                                 strict=True)]
    elif isinstance(gains, ImpedanceGains):
        out = _impedance_step_floats(u, state, gains.k.tolist(), gains.d.tolist(), h)
    elif isinstance(gains, AdmittanceGains):
        out = [x + h * e / d for x, e, d in zip(state, u, gains.d.tolist(), strict=True)]
    else:
        raise RoboticsError(f"gains of type {type(gains).__name__} name no force-control scheme")
    return _select_floats(out, active)


_T_SENSOR_TCP_ROWS = _T_SENSOR_TCP[:3, :].ravel().tolist()


def estimate_contact_wrench_floats(f_sensor, q, mass: float, cog, offsets) -> list[float]:
    """:func:`estimate_contact_wrench` in plain floats (same numbers, no validation).

    Parameters
    ----------
    f_sensor : sequence of 6 float
        JR3 reading, sensor frame, N and N.m.
    q : sequence of 6 float
        Measured joints, rad.
    mass : float
        Estimated end-effector mass, kg.
    cog : sequence of 3 float
        Estimated COG in the sensor frame, m.
    offsets : sequence of 6 float
        Estimated sensor offsets, N and N.m.

    Returns
    -------
    list of 6 float
        Wrench of the beam on the gripper, contact frame, N and N.m.
    """
    rows = irb2000.fk_rows(q, "S")
    w = float(mass) * G
    f = (-w * rows[8], -w * rows[9], -w * rows[10])
    cx, cy, cz = cog
    grav = (f[0], f[1], f[2], cy * f[2] - cz * f[1], cz * f[0] - cx * f[2], cx * f[1] - cy * f[0])
    r1, r2, r3, r4, r5, r6 = f_sensor
    o1, o2, o3, o4, o5, o6 = offsets
    g1, g2, g3, g4, g5, g6 = grav
    fx, fy, fz = r1 - o1 - g1, r2 - o2 - g2, r3 - o3 - g3
    mx, my, mz = r4 - o4 - g4, r5 - o5 - g5, r6 - o6 - g6
    r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz = _T_SENSOR_TCP_ROWS
    mx, my, mz = mx - (py * fz - pz * fy), my - (pz * fx - px * fz), mz - (px * fy - py * fx)
    return [r11 * fx + r21 * fy + r31 * fz, r12 * fx + r22 * fy + r32 * fz,
            r13 * fx + r23 * fy + r33 * fz, r11 * mx + r21 * my + r31 * mz,
            r12 * mx + r22 * my + r32 * mz, r13 * mx + r23 * my + r33 * mz]  # fmt: skip


def joint_references_floats(q_nom, qd_nom, q, x_mod, x_mod_rate,
                            singular_tol: float = SINGULAR_TOL,
                            nominal_rows=None) -> tuple[list[float], list[float]]:
    """:func:`joint_references` in plain floats (thesis 5.5, Figure C.8).

    The joint rates come from :func:`robotics.irb2000.joint_rates` (two 3x3 solves by
    the spherical-wrist structure). The singularity test is the one of
    :func:`joint_references`, ``sigma_min(J(q_ref)) >= singular_tol``, decided without an
    SVD whenever the structural lower bound of ``sigma_min`` already passes; only below
    it is the SVD computed (and then also the 6x6 solve).

    Parameters
    ----------
    q_nom, qd_nom, q, x_mod, x_mod_rate : sequence of 6 float
        As in :func:`joint_references` (finite, not checked).
    singular_tol : float, optional
        Smallest singular value of ``J(q_ref)`` accepted.
    nominal_rows : sequence of 12 float, optional
        ``irb2000.fk_rows(q_nom)`` when the caller has it already (a controller whose
        ``q_nom`` did not change since the last step); None computes it.

    Returns
    -------
    q_ref, qd_ref : list of 6 float

    Raises
    ------
    UnreachablePoseError, SingularityError
        As :func:`joint_references`.
    """
    if not (any(x_mod) or any(x_mod_rate)):
        return list(q_nom), list(qd_nom)
    if nominal_rows is None:
        nominal_rows = irb2000.fk_rows(q_nom)
    compiled = irb2000._C  # the chain below in C, with the same bits (robotics.compiled)
    if compiled is not None:
        lower, upper = irb2000._DEFAULT_LIMIT_LISTS
        done = compiled.joint_references(qd_nom, q, x_mod, x_mod_rate, nominal_rows,
                                         singular_tol, lower, upper)
        if done is not None:
            return done
    n11, n12, n13, px, n21, n22, n23, py, n31, n32, n33, pz = nominal_rows
    x1, x2, x3, x4, x5, x6 = x_mod
    d11, d12, d13, d21, d22, d23, d31, d32, d33 = rows_from_rotvec((-x4, -x5, -x6))
    rows = (n11 * d11 + n12 * d21 + n13 * d31, n11 * d12 + n12 * d22 + n13 * d32,
            n11 * d13 + n12 * d23 + n13 * d33, px - (n11 * x1 + n12 * x2 + n13 * x3),
            n21 * d11 + n22 * d21 + n23 * d31, n21 * d12 + n22 * d22 + n23 * d32,
            n21 * d13 + n22 * d23 + n23 * d33, py - (n21 * x1 + n22 * x2 + n23 * x3),
            n31 * d11 + n32 * d21 + n33 * d31, n31 * d12 + n32 * d22 + n33 * d32,
            n31 * d13 + n32 * d23 + n33 * d33, pz - (n31 * x1 + n32 * x2 + n33 * x3))  # fmt: skip
    # The target rotation is a product of two rotations (orthonormal to rounding) and
    # every input is finite: the IK's validation of the pose cannot fail and is skipped.
    near = list(map(float, q))
    if len(near) != 6:
        raise RoboticsError(f"{irb2000.ROBOT}: q_near must hold 6 joint values, got {len(near)}")
    q_ref = irb2000.ik_rows(rows, near, check=False)
    r1, r2, r3, w1, w2, w3 = x_mod_rate
    twist = [-(n11 * r1 + n12 * r2 + n13 * r3), -(n21 * r1 + n22 * r2 + n23 * r3),
             -(n31 * r1 + n32 * r2 + n33 * r3), -(n11 * w1 + n12 * w2 + n13 * w3),
             -(n21 * w1 + n22 * w2 + n23 * w3), -(n31 * w1 + n32 * w2 + n33 * w3)]  # fmt: skip
    rates, sigma_lower = irb2000.joint_rates(q_ref, twist)
    if not sigma_lower >= singular_tol:
        J = irb2000.jacobian(q_ref, absolute=True)
        sigma = np.linalg.svd(J, compute_uv=False)
        if not sigma[-1] >= singular_tol:
            p = ", ".join(f"{v:.6g}" for v in rows[3::4])
            raise SingularityError(
                f"{irb2000.ROBOT}: modified pose with position [{p}] m is singular: smallest "
                f"singular value of the Jacobian {sigma[-1]:.3g} < {singular_tol:g} "
                f"(q_ref = {np.round(q_ref, 6).tolist()} rad)"
            )
        rates = np.linalg.solve(J, twist).tolist()
    return q_ref, [a + b for a, b in zip(qd_nom, rates, strict=True)]


def simulate_spring_contact(
    gains,
    f_ref,
    t_end: float,
    h: float = DEFAULT_STEP,
    env_offset=None,
    active=None,
    q0=HARNESS_Q0,
    joint_t: float = HARNESS_JOINT_T,
    k_env: float = CONTACT_K,
    k_rot_env: float = CONTACT_K_ROT,
    rate_gain: float | None = None,
) -> dict[str, np.ndarray]:
    """Closed loop of one controller with first-order joints and a plain spring environment.

    The test harness of the force controllers (no FMI, no SSP). The nominal references are
    constant, ``q_nom = q0``, ``qd_nom = 0``. The environment is a spring (no damping)
    whose rest pose is ``modified_pose(fk(q0), -env_offset)`` (the nominal TCP pose moved
    by ``env_offset`` in its own frame); the JR3 reads the spring's wrench moved to the
    sensor frame plus the end-effector weight and the offsets, noise-free, with the same
    gravity parameters the controller uses. Each step ``k``: read the sensor at ``q_k``,
    evaluate the controller chain (``X_mod``, ``q_ref``, ``qd_ref`` at ``t_k``), advance the
    law over ``[t_k, t_k + h]``, advance the joints ``dq/dt = qd_ref + (q_ref - q) / T``
    exactly (:func:`robotics.plant.first_order_step`, the IRB2000 FMU's plant).

    Parameters
    ----------
    gains : DirectForceGains or ImpedanceGains or AdmittanceGains
        The controller.
    f_ref : array_like
        Constant contact wrench reference, N and N.m (6).
    t_end : float
        Simulated time, s.
    h : float, optional
        Control step, s.
    env_offset : array_like, optional
        Rest pose of the spring relative to the nominal TCP, m and rad (6); default 0.
    active : array_like of bool, optional
        Selection, default all active.
    q0 : array_like, optional
        Initial and nominal joints, rad.
    joint_t : float, optional
        Joint servo time constant, s.
    k_env, k_rot_env : float, optional
        Spring stiffness, N/m and N.m/rad (thesis 5.4: 4 N/mm, 1e6 N.mm/rad).
    rate_gain : float, optional
        Weight of the modification rate in ``qd_ref``; :func:`default_rate_gain` by default.

    Returns
    -------
    dict of numpy.ndarray
        ``t`` (n), ``F`` the true contact wrench (n, 6), ``F_est`` (n, 6), ``X_mod`` (n, 6),
        ``q`` (n, 6), all at ``t_k = k h``.

    Raises
    ------
    RoboticsError
        If the modified pose leaves the workspace.
    """
    n = int(round(t_end / h)) + 1
    q_nom = vector6("q0", q0)
    qd_nom = np.zeros(N_DOF)
    offset = np.zeros(N_DOF) if env_offset is None else vector6("env_offset", env_offset)
    T_env = modified_pose(irb2000.fk(q_nom), -offset)
    q = q_nom.copy()
    state = np.zeros(N_DOF)
    f_ref = vector6("F_ref", f_ref)
    w_rate = default_rate_gain(gains) if rate_gain is None else float(rate_gain)
    out = {key: np.zeros((n, N_DOF)) for key in ("F", "F_est", "X_mod", "q")}
    for k in range(n):
        T_tcp = irb2000.fk(q)
        T_sensor = irb2000.fk_sensor(q)
        wrench = contact_wrench(inv_transform(T_tcp) @ T_env, np.zeros(N_DOF), k_env, 0.0,
                                k_rot_env)
        reading = sensor_reading(wrench, inv_transform(T_sensor) @ T_tcp, T_sensor[:3, :3],
                                 clip=False)
        f_est = estimate_contact_wrench(reading, q)
        u = law_input(gains, f_est, f_ref)
        x_mod = law_output(gains, u, state, active)
        rate = w_rate * law_rate(gains, u, state, active)
        q_ref, qd_ref = joint_references(q_nom, qd_nom, q, x_mod, rate)
        for key, value in (("F", wrench), ("F_est", f_est), ("X_mod", x_mod), ("q", q)):
            out[key][k] = value
        state, _ = law_step(gains, u, state, h, active)
        q, _ = first_order_step(q, q_ref, qd_ref, joint_t, h)
    out["t"] = h * np.arange(n)
    return out


def _check_step(h: float) -> None:
    if not h > 0.0 or not math.isfinite(h):
        raise RoboticsError(f"step size h = {h} s must be a positive finite number")


def _select(values: np.ndarray, active) -> np.ndarray:
    if active is None:
        return values
    mask = np.asarray(active, dtype=bool).reshape(-1)
    if mask.shape != (N_DOF,):
        raise RoboticsError(f"active must have {N_DOF} elements, got {mask.size}")
    return np.where(mask, values, 0.0)
