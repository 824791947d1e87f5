"""Optimal velocity profile along a joint-space path (thesis 3.3; linearprog5, path2traj).

Notation
--------
The path is sampled at ``l_i = i dl``, ``i = 0 ... N-1`` (``dl`` chosen so the last sample is
the path end; the thesis drops the last partial step). ``v_i = dl/dt`` is the path speed at
sample ``i``, ``b_i = v_i^2`` and ``a_i`` the path acceleration on the interval from sample
``i - 1`` to ``i``, constant there, so ``b_i = b_{i-1} + 2 a_i dl`` and the interval lasts
``2 dl / (v_{i-1} + v_i)``. With ``phi'`` and ``phi''`` the derivatives of the joint path with
respect to ``l``, joint velocity and acceleration are

    qd = phi' v,        qdd = phi'' v^2 + phi' a,

both linear in ``(b, a)`` for the constraint ``phi'^2 b <= qd_max^2`` and
``qdd_min <= phi'' b + phi' a <= qdd_max``. Each interval's acceleration is constrained at
both ends of the interval (the thesis only at its end), so that the limits hold on the
resampled trajectory, not only at the samples.

Methods
-------
``"linear"`` (thesis)
    ``linearprog5``: at each sample one LP over a horizon of ``n`` samples with variables
    ``a_i ... a_{i+n-1}``, maximising ``a_i`` (scipy ``linprog``, HiGHS). The velocity limit is
    ramped down linearly over the last five samples to reach 0 at the end (``path2traj``).
    Unlike ``linearprog5``, every row of the horizon uses the path derivatives of its own
    sample (the thesis reuses the current sample's), and the acceleration row of sample ``k``
    uses ``a_k`` (``linearprog5`` puts ``a_i`` in every row). The ramp is a cap on the speed
    of each of the last five samples, seen by every LP whose horizon reaches them;
    ``path2traj`` instead lowers ``vmax`` for the whole horizon, and only in the LPs of
    those five samples.
``"symmetric"`` (thesis)
    The same receding LP from the first sample forwards and from the last sample backwards
    (on the reversed path). The profile is the slower of the two at each sample: the passes
    meet where they cross, the middle for a symmetric path.
``"optimal"`` (beyond the thesis)
    One LP over all samples in ``b``: ``maximise sum(b_i)`` subject to every limit, ``b_0 =
    b_{N-1} = 0``. The constraints link neighbouring samples only, with coefficients of
    opposite sign as long as ``|phi''| dl < |phi'|``, so the feasible set is closed under
    the pointwise maximum and the LP optimum is the pointwise largest feasible speed, hence
    time-optimal (time is decreasing in every ``b_i``).

Limits may vary along the path (thesis future work 7.2): every field of :class:`Limits` is a
scalar, a per-joint array or a per-sample array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robotics.errors import RoboticsError

# scipy is imported by the two LP solvers, not with this module: the IRB6 and Trajectory
# FMUs import it (through robotics.trajectory) only to read the table, and scipy in an FMU's
# process costs import time and can crash a C host when pythonfmu finalizes the embedded
# interpreter at exit (scipy's _uarray frees an object still in use; fmus/README.md).

__all__ = [
    "ProfileError",
    "InfeasibleProfileError",
    "Limits",
    "THESIS_LIMITS",
    "PathSamples",
    "VelocityProfile",
    "Resampled",
    "METHODS",
    "sample_path",
    "profile",
    "profile_thesis",
    "profile_optimal",
    "resample",
    "filtered_derivative",
    "limit_violations",
]

#: Methods of :func:`profile`.
METHODS = ("linear", "symmetric", "optimal")
#: Number of final samples over which the "linear" method ramps v_max to 0 (path2traj: 5).
RAMP_SAMPLES = 5
#: Resampling period, s (path2traj: h = 0.005).
H_RESAMPLE = 0.005
#: Time constant of the derivative filter 1/(0.01 s + 1), s (derjoints).
TAU_FILTER = 0.01


class ProfileError(RoboticsError):
    """Bad arguments to the velocity-profile functions."""


class InfeasibleProfileError(ProfileError):
    """The limits admit no motion along the path (for example a zero velocity limit)."""


@dataclass(frozen=True)
class Limits:
    """Limits of the trajectory (thesis 3.3), SI.

    Each field is a scalar, or an array broadcastable to ``(N,)`` (path limits) or
    ``(N, n_joints)`` (joint limits): per joint ``(n_joints,)`` or per sample ``(N, 1)`` /
    ``(N, n_joints)``.

    Attributes
    ----------
    v_max : float or array
        Largest path speed ``dl/dt``, m/s (thesis: 0.25).
    a_min, a_max : float or array
        Path acceleration bounds, m/s^2 (thesis: -2, 2).
    qd_max : float or array
        Largest joint speed ``|qd|``, rad/s (thesis: 4).
    qdd_min, qdd_max : float or array
        Joint acceleration bounds, rad/s^2 (thesis: -2, 2).
    """

    v_max: float | np.ndarray = 0.25
    a_min: float | np.ndarray = -2.0
    a_max: float | np.ndarray = 2.0
    qd_max: float | np.ndarray = 4.0
    qdd_min: float | np.ndarray = -2.0
    qdd_max: float | np.ndarray = 2.0

    def resolve(self, n_samples: int, n_joints: int) -> dict[str, np.ndarray]:
        """The limits as arrays, path limits ``(N,)`` and joint limits ``(N, n_joints)``.

        Raises
        ------
        ProfileError
            A limit has a shape that does not broadcast, or is not finite where it must be.
        InfeasibleProfileError
            ``v_max <= 0``, ``a_min >= 0``, ``a_max <= 0``, ``qd_max <= 0``, ``qdd_min >= 0`` or
            ``qdd_max <= 0`` somewhere: the path cannot be traversed from rest to rest.
        """
        out = {}
        for name in ("v_max", "a_min", "a_max"):
            out[name] = _broadcast(getattr(self, name), (n_samples,), name)
        for name in ("qd_max", "qdd_min", "qdd_max"):
            out[name] = _broadcast(getattr(self, name), (n_samples, n_joints), name)
        checks = (
            ("v_max", out["v_max"] > 0.0, "> 0"),
            ("a_min", out["a_min"] < 0.0, "< 0"),
            ("a_max", out["a_max"] > 0.0, "> 0"),
            ("qd_max", out["qd_max"] > 0.0, "> 0"),
            ("qdd_min", out["qdd_min"] < 0.0, "< 0"),
            ("qdd_max", out["qdd_max"] > 0.0, "> 0"),
        )
        for name, ok, need in checks:
            if not np.all(ok):
                where = np.argwhere(~ok)[0]
                value = float(out[name][tuple(where)])
                raise InfeasibleProfileError(
                    f"limit {name} = {value!r} at sample {int(where[0])} must be {need}: "
                    "the path cannot be traversed"
                )
        return out


#: Limits of the thesis' test case and path2traj defaults: [0.25 -2 2 4 -2 2].
THESIS_LIMITS = Limits()


@dataclass(frozen=True)
class PathSamples:
    """Joint path derivatives at uniformly spaced path samples.

    Attributes
    ----------
    l : ndarray, shape (N,)
        ``l_i = i dl`` (m).
    dphi, ddphi : ndarray, shape (N, n)
        ``dphi/dl`` (rad/m), ``d^2 phi/dl^2`` (rad/m^2).
    """

    l: np.ndarray
    dphi: np.ndarray
    ddphi: np.ndarray

    @property
    def dl(self) -> float:
        """Sample spacing (m)."""
        return float(self.l[1] - self.l[0])

    def reversed(self) -> PathSamples:
        """The same path run from its end: ``phi'`` changes sign, ``phi''`` does not."""
        return PathSamples(self.l[-1] - self.l[::-1], -self.dphi[::-1], self.ddphi[::-1])


@dataclass(frozen=True)
class VelocityProfile:
    """Path speed at the samples and the time of each sample.

    Attributes
    ----------
    l, v, t : ndarray, shape (N,)
        Sample parameter (m), path speed (m/s), time (s).
    a : ndarray, shape (N,)
        ``a[i]`` is the acceleration on the interval ending at sample ``i`` (m/s^2); ``a[0] = 0``.
    method : str
    """

    l: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: np.ndarray
    method: str

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.t[-1])


@dataclass(frozen=True)
class Resampled:
    """The trajectory at a fixed period (thesis ``tdi``): time, path parameter, speed, accel."""

    t: np.ndarray
    l: np.ndarray
    v: np.ndarray
    a: np.ndarray


def sample_path(spline, dl: float) -> PathSamples:
    """Sample a joint spline uniformly for the profile LPs (path2traj: ``0:dlc:...``).

    Parameters
    ----------
    spline : robotics.jointpath.JointSpline
        Anything with ``knots`` and ``evaluate(l, order)``.
    dl : float
        Requested spacing (m); the actual spacing is ``length / ceil(length / dl)`` so that the
        last sample is the path end.

    Returns
    -------
    PathSamples

    Raises
    ------
    ProfileError
        If ``dl`` is not positive or gives fewer than 3 samples.
    """
    if not (math.isfinite(dl) and dl > 0.0):
        raise ProfileError(f"dl = {dl!r} must be finite and > 0")
    l0, l1 = float(spline.knots[0]), float(spline.knots[-1])
    n_int = int(math.ceil((l1 - l0) / dl - 1e-9))
    if n_int < 2:
        raise ProfileError(f"dl = {dl:.6g} m gives fewer than 3 samples on a {l1 - l0:.6g} m path")
    l = np.linspace(l0, l1, n_int + 1)
    return PathSamples(l - l0, spline.evaluate(l, 1), spline.evaluate(l, 2))


def profile(samples: PathSamples, limits: Limits = THESIS_LIMITS, method: str = "optimal",
            n: int = 10, ramp_samples: int = RAMP_SAMPLES) -> VelocityProfile:
    """Velocity profile by one of :data:`METHODS` (see the module docstring).

    Parameters
    ----------
    samples : PathSamples
    limits : Limits, optional
        Default the thesis' limits.
    method : {"linear", "symmetric", "optimal"}
    n : int, optional
        Horizon of the thesis' receding LP (thesis: 10); unused by ``"optimal"``.
    ramp_samples : int, optional
        Samples of the ``"linear"`` end ramp (thesis: 5).

    Returns
    -------
    VelocityProfile

    Raises
    ------
    ProfileError
        Unknown method or bad horizon.
    InfeasibleProfileError
        The limits admit no motion.
    """
    if method == "optimal":
        return profile_optimal(samples, limits)
    if method in ("linear", "symmetric"):
        return profile_thesis(samples, limits, n=n, end=method, ramp_samples=ramp_samples)
    raise ProfileError(f"method = {method!r} is not one of {METHODS}")


def profile_thesis(samples: PathSamples, limits: Limits = THESIS_LIMITS, n: int = 10,
                   end: str = "linear", ramp_samples: int = RAMP_SAMPLES) -> VelocityProfile:
    """The thesis' receding-horizon LP (linearprog5, path2traj) with either end strategy.

    Parameters
    ----------
    samples : PathSamples
    limits : Limits, optional
    n : int, optional
        Horizon length in samples (thesis: 10).
    end : {"linear", "symmetric"}
        ``"linear"``: v_max ramped to 0 over the last five samples; ``"symmetric"``: forward and
        backward passes meeting where they cross.
    ramp_samples : int, optional
        Samples over which ``"linear"`` ramps v_max down to 0 (thesis: 5). With a fixed horizon
        ``n`` and a fine ``dl`` the ramp and the horizon get short in metres and the LP becomes
        infeasible (braking needs ``v^2 / (2 |a|)`` of path); scale both with ``1 / dl`` then.

    Returns
    -------
    VelocityProfile

    Raises
    ------
    ProfileError
        ``n < 1`` or unknown ``end``.
    InfeasibleProfileError
        An LP of the horizon has no solution (names the sample and ``l``).
    """
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ProfileError(f"horizon n = {n!r} must be an integer >= 1")
    N, nj = samples.dphi.shape
    if not (isinstance(ramp_samples, int | np.integer) and 1 <= ramp_samples <= N - 1):
        raise ProfileError(f"ramp_samples = {ramp_samples!r} must be an integer in [1, {N - 1}]")
    lim = limits.resolve(N, nj)
    bmax = _speed_cap(samples, lim)
    if end == "linear":
        m = int(ramp_samples)
        ramp = lim["v_max"][N - m:] * np.arange(m - 1, -1, -1) / m
        bmax[N - m:] = np.minimum(bmax[N - m:], ramp**2)
        b = _receding_pass(samples, lim, bmax, n, "linear")
    elif end == "symmetric":
        forward = _receding_pass(samples, lim, bmax, n, "symmetric (forward)")
        rev = samples.reversed()
        lim_rev = {k: v[::-1] for k, v in lim.items()}
        lim_rev["a_min"], lim_rev["a_max"] = -lim["a_max"][::-1], -lim["a_min"][::-1]
        backward = _receding_pass(rev, lim_rev, bmax[::-1].copy(), n, "symmetric (backward)")
        b = np.minimum(forward, backward[::-1])
    else:
        raise ProfileError(f"end = {end!r} is not 'linear' or 'symmetric'")
    return _make_profile(samples.l, b, end)


def profile_optimal(samples: PathSamples, limits: Limits = THESIS_LIMITS) -> VelocityProfile:
    """Whole-path time-optimal profile: one sparse LP in ``b = v^2`` (module docstring).

    Parameters
    ----------
    samples : PathSamples
    limits : Limits, optional

    Returns
    -------
    VelocityProfile

    Raises
    ------
    InfeasibleProfileError
        If the LP has no solution.
    """
    N, nj = samples.dphi.shape
    lim = limits.resolve(N, nj)
    bmax = _speed_cap(samples, lim)
    dl = samples.dl
    k = 1.0 / (2.0 * dl)
    i = np.arange(1, N)  # interval i joins samples i-1 and i; a_i = k (b_i - b_{i-1})
    rows, cols, vals, lo, hi = [], [], [], [], []
    r = 0

    def add(coef_prev, coef_cur, lower, upper):
        """Rows lower <= coef_prev b_{i-1} + coef_cur b_i <= upper, one per interval."""
        nonlocal r
        m = i.size
        idx = r + np.arange(m)
        rows.extend([idx, idx])
        cols.extend([i - 1, i])
        vals.extend([coef_prev, coef_cur])
        lo.append(lower)
        hi.append(upper)
        r += m

    add(np.full(i.size, -k), np.full(i.size, k), lim["a_min"][i], lim["a_max"][i])
    for j in range(nj):
        for s in (i - 1, i):  # the interval's acceleration at both of its ends
            d1, d2 = samples.dphi[s, j], samples.ddphi[s, j]
            at_cur = s == i
            coef_prev = -d1 * k + np.where(at_cur, 0.0, d2)
            coef_cur = d1 * k + np.where(at_cur, d2, 0.0)
            add(coef_prev, coef_cur, lim["qdd_min"][s, j], lim["qdd_max"][s, j])
    import scipy.sparse as sp
    from scipy.optimize import linprog

    A = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, N)
    )
    lo_all, hi_all = np.concatenate(lo), np.concatenate(hi)
    A_ub = sp.vstack([A, -A]).tocsr()
    b_ub = np.concatenate([hi_all, -lo_all])
    bounds = np.column_stack([np.zeros(N), bmax])
    bounds[0, 1] = bounds[-1, 1] = 0.0
    res = linprog(-np.ones(N), A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:
        raise InfeasibleProfileError(
            f"whole-path optimum: the limits admit no motion along the path ({res.message})"
        )
    b = np.clip(res.x, 0.0, bmax)
    return _make_profile(samples.l, b, "optimal")


def resample(prof: VelocityProfile, h: float = H_RESAMPLE, hold: float = 0.0) -> Resampled:
    """The trajectory at times ``t_k = k h`` (thesis ``tdi`` of path2traj), exactly.

    Within each interval the acceleration is constant, so ``l(t)`` is the exact quadratic
    (path2traj steps ``tdi`` with the interval's mean speed instead). After the end the
    final sample is held.

    Parameters
    ----------
    prof : VelocityProfile
    h : float, optional
        Period (s) (thesis: 0.005).
    hold : float, optional
        Smallest duration of the result (s); the end is held until then.

    Returns
    -------
    Resampled

    Raises
    ------
    ProfileError
        If ``h`` is not positive.
    """
    if not (math.isfinite(h) and h > 0.0):
        raise ProfileError(f"h = {h!r} must be finite and > 0")
    T = prof.duration
    n_steps = int(math.ceil(max(T, hold) / h - 1e-9))
    t = np.arange(n_steps + 1) * h
    i = np.clip(np.searchsorted(prof.t, t, side="right"), 1, prof.t.size - 1)
    tau = t - prof.t[i - 1]
    a = prof.a[i]
    v = prof.v[i - 1] + a * tau
    l = prof.l[i - 1] + prof.v[i - 1] * tau + 0.5 * a * tau**2
    after = t >= T
    l = np.where(after, prof.l[-1], np.minimum(l, prof.l[i]))
    v = np.where(after, 0.0, np.maximum(v, 0.0))
    a = np.where(after, 0.0, a)
    return Resampled(t, l, v, a)


def filtered_derivative(q, h: float = H_RESAMPLE, tau: float = TAU_FILTER) -> np.ndarray:
    """Joint velocity references: ``q`` through ``s / (tau s + 1)`` (thesis derjoints).

    ``derjoints`` runs ``lsim`` of ``s/(0.01 s + 1)``; here the filter is discretised exactly
    for an input linear between samples (first-order hold, as the Trajectory FMU interpolates),
    written as ``y = (q - x) / tau`` with ``tau x' = q - x``. The initial state follows the
    intent of ``derjoints``, output = the first difference: ``x_0 = q_0 - tau (q_1 - q_0) / h``
    (``derjoints`` computes ``y0 = (q_0 - q_1)/h``, of the wrong sign, and a state that does not
    give ``y0`` for its state-space realisation). A ramp then gives its slope from the first
    sample on.

    Parameters
    ----------
    q : array_like, shape (K,) or (K, n)
        Joint positions at ``t_k = k h`` (rad).
    h : float, optional
        Period (s).
    tau : float, optional
        Filter time constant (s) (thesis: 0.01).

    Returns
    -------
    ndarray, same shape as ``q``
        Joint velocities (rad/s).

    Raises
    ------
    ProfileError
        Fewer than two samples, or ``h`` or ``tau`` not positive.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[0] < 2:
        raise ProfileError(f"filtered_derivative needs at least two samples, got {q.shape[0]}")
    if not (h > 0.0 and tau > 0.0):
        raise ProfileError(f"h = {h!r} and tau = {tau!r} must be > 0")
    e = math.exp(-h / tau)
    c1 = 1.0 - tau * (1.0 - e) / h
    c0 = (1.0 - e) - c1
    x = np.empty_like(q)
    x[0] = q[0] - tau * (q[1] - q[0]) / h
    for k in range(q.shape[0] - 1):
        x[k + 1] = e * x[k] + c1 * q[k + 1] + c0 * q[k]
    return (q - x) / tau


def limit_violations(res: Resampled, spline, limits: Limits = THESIS_LIMITS,
                     samples: PathSamples | None = None) -> dict[str, float]:
    """Largest excess over each limit on a resampled trajectory (0 where every limit holds).

    Joint velocity and acceleration come from the exact spline derivatives at each resampled
    ``l``: ``qd = phi'(l) v``, ``qdd = phi''(l) v^2 + phi'(l) a``.

    Parameters
    ----------
    res : Resampled
    spline : robotics.jointpath.JointSpline
        The joint path the profile was computed for.
    limits : Limits
    samples : PathSamples, optional
        The samples the profile was computed on; needed for limits that vary per sample.
        Between samples a limit is interpolated linearly in ``l`` (``v_max`` and ``qd_max``
        squared, since ``v^2`` is linear in ``l`` within an interval).

    Returns
    -------
    dict
        ``{"v": ..., "a": ..., "qd": ..., "qdd": ...}``, excess in the limit's unit.
    """
    l = res.l + float(spline.knots[0])
    d1, d2 = spline.evaluate(l, 1), spline.evaluate(l, 2)
    nj = d1.shape[1]
    if samples is None:
        grid = np.array([0.0, float(spline.knots[-1] - spline.knots[0])])
    else:
        grid = samples.l
    lim = limits.resolve(grid.size, nj)

    def at(name, squared=False):
        """The limit at each resampled l, linear in l between samples (squared for speeds)."""
        values = lim[name] ** 2 if squared else lim[name]
        if values.ndim == 1:
            out = np.interp(res.l, grid, values)
        else:
            out = np.column_stack([np.interp(res.l, grid, c) for c in values.T])
        return np.sqrt(out) if squared else out

    qd = d1 * res.v[:, None]
    qdd = d2 * res.v[:, None] ** 2 + d1 * res.a[:, None]
    return {
        "v": float(max(0.0, np.max(res.v - at("v_max", squared=True)))),
        "a": float(max(0.0, np.max(res.a - at("a_max")), np.max(at("a_min") - res.a))),
        "qd": float(max(0.0, np.max(np.abs(qd) - at("qd_max", squared=True)))),
        "qdd": float(max(0.0, np.max(qdd - at("qdd_max")), np.max(at("qdd_min") - qdd))),
    }


def _broadcast(value, shape, name: str) -> np.ndarray:
    """Broadcast a limit to ``shape``, naming it on failure."""
    arr = np.asarray(value, dtype=float)
    try:
        out = np.broadcast_to(arr, shape).copy()
    except ValueError:
        raise ProfileError(
            f"limit {name} has shape {arr.shape}, not broadcastable to {shape}"
        ) from None
    if np.any(np.isnan(out)):
        raise ProfileError(f"limit {name} contains NaN")
    return out


def _speed_cap(samples: PathSamples, lim: dict[str, np.ndarray]) -> np.ndarray:
    """Largest ``b = v^2`` at each sample from v_max and the joint speed limits.

    ``phi'^2 b <= qd_max^2`` for every joint (thesis A3-A7 of linearprog5).
    """
    with np.errstate(divide="ignore"):
        joint = np.where(samples.dphi != 0.0, (lim["qd_max"] / np.abs(samples.dphi)) ** 2, np.inf)
    return np.minimum(lim["v_max"] ** 2, np.min(joint, axis=1))


def _receding_pass(samples: PathSamples, lim, bmax: np.ndarray, n: int, name: str) -> np.ndarray:
    """One pass of linearprog5 from sample 0 (at rest) to the end; returns ``b``."""
    from scipy.optimize import linprog

    N = samples.l.size
    dl = samples.dl
    b = np.zeros(N)
    for i in range(1, N):
        H = min(n, N - i)
        s = i + np.arange(H)  # samples whose b the horizon variables a_i..a_{i+H-1} set
        L = np.tril(np.ones((H, H))) * (2.0 * dl)  # b_s = b_{i-1} + L @ x
        b_prev = b[i - 1]
        rows = [L, -L]
        rhs = [bmax[s] - b_prev, np.full(H, b_prev)]
        # b at the start of each interval: b_{s-1} = b_{i-1} + L_shift @ x.
        L_prev = np.vstack([np.zeros((1, H)), L[:-1]])
        for j in range(samples.dphi.shape[1]):
            for ss, Lb in ((s, L), (s - 1, L_prev)):
                d1 = samples.dphi[ss, j][:, None]
                d2 = samples.ddphi[ss, j][:, None]
                # qdd = d2 (b_prev + Lb x) + d1 x_k, row k uses x_k.
                A = d2 * Lb + np.diag(d1[:, 0])
                base = d2[:, 0] * b_prev
                rows += [A, -A]
                rhs += [lim["qdd_max"][ss, j] - base, base - lim["qdd_min"][ss, j]]
        A_ub = np.vstack(rows)
        b_ub = np.concatenate(rhs)
        c = np.zeros(H)
        c[0] = -1.0
        bounds = np.column_stack([lim["a_min"][s], lim["a_max"][s]])
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
        if res.status != 0:
            raise InfeasibleProfileError(
                f"{name}: the LP at sample {i} (l = {samples.l[i]:.6g} m, speed "
                f"{math.sqrt(b_prev):.6g} m/s) has no solution: {res.message}"
            )
        b[i] = min(max(b_prev + 2.0 * dl * res.x[0], 0.0), bmax[i])
    return b


def _make_profile(l: np.ndarray, b: np.ndarray, method: str) -> VelocityProfile:
    """Speeds, interval accelerations and times from ``b`` at the samples."""
    v = np.sqrt(np.maximum(b, 0.0))
    dl = np.diff(l)
    a = np.concatenate([[0.0], np.diff(b) / (2.0 * dl)])
    vsum = v[:-1] + v[1:]
    stuck = np.flatnonzero(vsum <= 1e-12)
    if stuck.size:
        k = int(stuck[0])
        raise InfeasibleProfileError(
            f"{method}: the speed is zero on the interval from l = {l[k]:.6g} m to "
            f"{l[k + 1]:.6g} m: the limits do not let the path be traversed"
        )
    t = np.concatenate([[0.0], np.cumsum(2.0 * dl / vsum)])
    return VelocityProfile(l, v, a, t, method)
