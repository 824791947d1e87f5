"""Path in joint space: inverse kinematics at variable steps and cubic Hermite splines (thesis 3.2).

The Cartesian path ``P(l)`` (:mod:`robotics.path`) plus an orientation gives a target pose
``T(l)``. The inverse kinematics is evaluated at discrete points ``l_k`` and a cubic Hermite
spline (the spline of thesis 3.2, step 3) joins them, with derivatives at the knots from
central differences of the inverse kinematics. The step is adapted as in the thesis' algorithm
(Norrlof): a step is kept and the next one doubled when the Cartesian error of the spline is below
``gamma``; otherwise the step is halved and retried.

Guarantee
---------
The thesis tests the error at the midpoint ``l_k + delta/2`` only, which cannot bound the
error elsewhere in the step. Here every step is tested at several interior points (default
fractions 1/8, 2/8, ... 7/8 of the step) against ``gamma_accept = 0.5 gamma``; the tests check on a
dense sampling that the deviation stays below ``gamma`` everywhere. Knots are also forced at
the path's breakpoints (zone entries and exits, where the curvature jumps, and the waypoints
when the orientation is interpolated), like the thesis' section-by-section conversion.

Orientation
-----------
The thesis keeps the orientation fixed along the path (``cart2jsp6``: IRB 6 joints 4 and 5
fixed). Beyond the thesis (its future work 7.2) the orientation may be interpolated:
:func:`slerp_orientation` rotates at constant rate in ``l`` between orientations given at the
waypoints (``l`` of each waypoint: :attr:`~robotics.path.CartesianPath.waypoint_parameters`);
for the 5-DOF IRB 6, :func:`irb6_pose_function` interpolates joints 4 and 5 linearly instead,
because only orientations ``D_z(q1) D_y(q4) D_x(q5)`` are reachable.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from robotics.errors import RoboticsError
from robotics.frames import inv_transform, orientation_error, rot_from_rotvec, rotvec_from_rot
from robotics.path import CartesianPath

__all__ = [
    "JointPathError",
    "JointSpline",
    "fixed_orientation",
    "slerp_orientation",
    "pose_function",
    "irb6_pose_function",
    "cart2jsp",
    "cart2jsp6",
    "cart2jsp2000",
    "path_deviation",
]

#: Step of the central differences of the inverse kinematics, m (cart2jsp6: h = 10e-7).
FD_STEP = 1e-6
#: Fractions of a step where the spline error is tested (the thesis tests 1/2 only).
DEFAULT_CHECK_FRACTIONS = tuple(k / 8.0 for k in range(1, 8))
#: Share of gamma a step must meet at the tested points.
ACCEPT_SHARE = 0.5


class JointPathError(RoboticsError):
    """The joint-space conversion of a path fails (tolerance not reachable, bad arguments)."""


@dataclass(frozen=True)
class JointSpline:
    """Piecewise cubic Hermite spline ``phi(l)`` in joint space (thesis 3.2, step 3).

    Attributes
    ----------
    knots : ndarray, shape (K,)
        Increasing path parameters ``l_k`` (m).
    q0, q1 : ndarray, shape (K - 1, n)
        Joint values at the start and end of each interval (rad).
    d0, d1 : ndarray, shape (K - 1, n)
        ``dphi/dl`` at the start and end of each interval (rad/m); equal across a knot except
        where the orientation is only continuous (interpolated orientations at waypoints).
    """

    knots: np.ndarray
    q0: np.ndarray
    q1: np.ndarray
    d0: np.ndarray
    d1: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.q0.shape[1]

    @property
    def length(self) -> float:
        """Parameter length covered (m)."""
        return float(self.knots[-1] - self.knots[0])

    def evaluate(self, l, order: int = 0) -> np.ndarray:
        """``phi(l)`` or its derivative ``d^order phi / dl^order``.

        Parameters
        ----------
        l : array_like, shape (k,) or scalar
            Path parameter (m); clipped to the knot range.
        order : {0, 1, 2, 3}
            Derivative order.

        Returns
        -------
        ndarray, shape (k, n), or (n,) for a scalar ``l``

        Raises
        ------
        JointPathError
            If ``order`` is not 0 to 3.
        """
        if order not in (0, 1, 2, 3):
            raise JointPathError(f"derivative order = {order!r} must be 0, 1, 2 or 3")
        scalar = np.ndim(l) == 0
        l = np.clip(np.atleast_1d(np.asarray(l, dtype=float)), self.knots[0], self.knots[-1])
        i = np.clip(np.searchsorted(self.knots, l, side="right") - 1, 0, len(self.knots) - 2)
        delta = (self.knots[i + 1] - self.knots[i])[:, None]
        s = (l - self.knots[i])[:, None]
        q0, q1, d0, d1 = self.q0[i], self.q1[i], self.d0[i], self.d1[i]
        # Thesis 3.2, step 3: phi = c3 s^3 + c2 s^2 + d0 s with
        # c3 = (2 (q0 - q1) + delta (d0 + d1)) / delta^3,
        # c2 = -(3 (q0 - q1) + delta (2 d0 + d1)) / delta^2;
        # the thesis leaves out the constant term q0, which the Hermite cubic through
        # (l_k, q0) and (l_k+1, q1) needs (with it phi(delta) = q1).
        c3 = (2.0 * (q0 - q1) + delta * (d0 + d1)) / delta**3
        c2 = -(3.0 * (q0 - q1) + delta * (2.0 * d0 + d1)) / delta**2
        if order == 0:
            out = ((c3 * s + c2) * s + d0) * s + q0
        elif order == 1:
            out = (3.0 * c3 * s + 2.0 * c2) * s + d0
        elif order == 2:
            out = 6.0 * c3 * s + 2.0 * c2
        else:
            out = np.broadcast_to(6.0 * c3, s.shape[:1] + c3.shape[1:]).copy()
        return out[0] if scalar else out


def fixed_orientation(R) -> Callable[[np.ndarray], np.ndarray]:
    """Orientation held fixed along the path (thesis 3.2).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        The rotation matrix.

    Returns
    -------
    callable
        ``f(l) -> ndarray (k, 3, 3)``.
    """
    R = _rotation(R, "R")
    return lambda l: np.broadcast_to(R, (np.size(l), 3, 3)).copy()


def slerp_orientation(path: CartesianPath, rotations) -> Callable[[np.ndarray], np.ndarray]:
    """Orientation interpolated along the path: slerp between waypoints (thesis future work 7.2).

    Between waypoints ``j`` and ``j + 1`` (at ``l_j``, ``l_{j+1}`` of
    :attr:`~robotics.path.CartesianPath.waypoint_parameters`) the frame turns at a constant
    rate about a fixed axis: ``R(l) = R_j exp(s log(R_j^T R_{j+1}))``, ``s = (l - l_j) /
    (l_{j+1} - l_j)``. The orientation is continuous; its rate jumps at the waypoints, where
    :func:`cart2jsp` puts knots.

    Parameters
    ----------
    path : CartesianPath
    rotations : array_like, shape (m, 3, 3)
        One rotation per waypoint.

    Returns
    -------
    callable
        ``f(l) -> ndarray (k, 3, 3)``.

    Raises
    ------
    JointPathError
        If the number of rotations is not the number of waypoints, or one is not a rotation.
    """
    Rs = np.asarray(rotations, dtype=float)
    m = path.waypoints.shape[0]
    if Rs.shape != (m, 3, 3):
        raise JointPathError(f"rotations must have shape ({m}, 3, 3), got {Rs.shape}")
    Rs = np.array([_rotation(R, f"rotations[{j}]") for j, R in enumerate(Rs)])
    lw = path.waypoint_parameters
    steps = [rotvec_from_rot(Rs[j].T @ Rs[j + 1]) for j in range(m - 1)]

    def orientation(l) -> np.ndarray:
        l = np.atleast_1d(np.asarray(l, dtype=float))
        j = np.clip(np.searchsorted(lw, l, side="right") - 1, 0, m - 2)
        s = np.clip((l - lw[j]) / (lw[j + 1] - lw[j]), 0.0, 1.0)
        return np.array(
            [Rs[jj] @ rot_from_rotvec(ss * steps[jj]) for jj, ss in zip(j, s, strict=True)]
        )

    return orientation


def pose_function(path: CartesianPath, orientation, frame=None) -> Callable[[float], np.ndarray]:
    """Target pose ``T(l)`` from a path and an orientation, optionally in another frame.

    Parameters
    ----------
    path : CartesianPath
        Positions, in world (m).
    orientation : callable
        ``f(l) -> (k, 3, 3)`` rotations in world (:func:`fixed_orientation`,
        :func:`slerp_orientation`).
    frame : array_like, shape (4, 4), optional
        Pose ``T_world_base`` of the frame the poses are wanted in (for example
        :data:`robotics.cell.T_WORLD_IRB2000`). Default world.

    Returns
    -------
    callable
        ``T(l) -> ndarray (4, 4)``, pose in that frame.
    """
    T_base_world = np.eye(4) if frame is None else inv_transform(frame)

    def pose(l: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = orientation(l)[0]
        T[:3, 3] = path.evaluate(float(l))
        return T_base_world @ T

    return pose


def irb6_pose_function(path: CartesianPath, j4=0.0, j5=0.0) -> Callable[[float], np.ndarray]:
    """Target pose of the IRB 6 tool: position from the path, joints 4 and 5 given (cart2jsp6).

    The thesis' ``cart2jsp6`` fixes ``C = D_y(j4) D_x(j5)``, so the tool orientation is
    ``D_z(q1) C`` with ``q1 = atan2(y, x)`` of the tool position (thesis 2.2.2). Beyond the
    thesis, ``j4`` and ``j5`` may be given per waypoint and are then interpolated linearly in
    ``l`` between waypoints.

    Parameters
    ----------
    path : CartesianPath
        Tool positions in world (m).
    j4, j5 : float or array_like, shape (m,)
        Joint 4 and 5 (rad): fixed, or one value per waypoint.

    Returns
    -------
    callable
        ``T(l) -> ndarray (4, 4)`` in world.

    Raises
    ------
    JointPathError
        If ``j4`` or ``j5`` has neither one value nor one per waypoint.
    """
    from robotics import irb6

    lw = path.waypoint_parameters
    j4s = _per_waypoint(j4, lw.size, "j4")
    j5s = _per_waypoint(j5, lw.size, "j5")

    def pose(l: float) -> np.ndarray:
        p = path.evaluate(float(l))
        T = np.eye(4)
        T[:3, :3] = irb6.orientation_from_j45(
            math.atan2(p[1], p[0]), float(np.interp(l, lw, j4s)), float(np.interp(l, lw, j5s))
        )
        T[:3, 3] = p
        return T

    return pose


def cart2jsp(
    pose_at: Callable[[float], np.ndarray],
    ik: Callable[[np.ndarray, np.ndarray | None], np.ndarray],
    fk: Callable[[np.ndarray], np.ndarray],
    length: float,
    gamma: float,
    delta: float,
    breakpoints: Sequence[float] = (),
    gamma_rot: float | None = None,
    check_fractions: Sequence[float] = DEFAULT_CHECK_FRACTIONS,
    min_step: float = 1e-7,
) -> JointSpline:
    """Convert a Cartesian path to a joint-space spline with variable steps (thesis 3.2).

    The algorithm of thesis 3.2 (Norrlof): inverse kinematics at ``l`` and ``l + delta``,
    derivatives by differences, a cubic spline between them; keep the step and double
    ``delta`` if the Cartesian error of the spline is below the tolerance, else halve ``delta``
    and retry. Here the error is tested at every fraction of ``check_fractions`` (not only the
    midpoint), against ``0.5 gamma`` (see the module docstring), and a step never crosses a
    breakpoint.

    Parameters
    ----------
    pose_at : callable
        ``T(l) -> (4, 4)``, the target pose for ``l in [0, length]`` in the robot's base frame.
    ik : callable
        ``ik(T, q_near) -> q``; ``q_near`` is the solution at the previous point (None at start).
    fk : callable
        ``fk(q) -> (4, 4)`` in the same frame as ``pose_at``.
    length : float
        Path length (m).
    gamma : float
        Largest position deviation of ``fk(spline)`` from ``P(l)`` (m) (thesis: maxerror).
    delta : float
        Initial step (m) (thesis: delta).
    breakpoints : sequence of float, optional
        Parameters where a knot is forced.
    gamma_rot : float, optional
        Largest orientation deviation (rad); default: orientation not tested, as in the thesis.
    check_fractions : sequence of float, optional
        Fractions of a step where the error is tested.
    min_step : float, optional
        Smallest step (m) before giving up.

    Returns
    -------
    JointSpline

    Raises
    ------
    JointPathError
        If ``gamma``, ``delta`` or ``length`` is not positive, or if the tolerance cannot be met
        with a step of ``min_step`` (names ``l``).
    RoboticsError
        Whatever the inverse kinematics raises (joint limits, unreachable poses).
    """
    for name, value in (("gamma", gamma), ("delta", delta), ("length", length)):
        if not (math.isfinite(value) and value > 0.0):
            raise JointPathError(f"{name} = {value!r} must be finite and > 0")
    fractions = np.asarray(check_fractions, dtype=float)
    if fractions.size == 0 or np.any((fractions <= 0.0) | (fractions >= 1.0)):
        raise JointPathError(f"check_fractions = {list(fractions)} must lie in (0, 1)")
    stops = np.unique(np.clip(np.concatenate([np.asarray(breakpoints, float), [length]]),
                              0.0, length))
    stops = stops[stops > 1e-12]
    tol = ACCEPT_SHARE * gamma
    tol_rot = None if gamma_rot is None else ACCEPT_SHARE * gamma_rot

    def solve(l: float, q_near):
        """``ik`` at ``l``; its error says where on the path (the same exception)."""
        T = pose_at(l)
        try:
            return ik(T, q_near)
        except RoboticsError as exc:
            if len(exc.args) == 1 and isinstance(exc.args[0], str):
                p = ", ".join(f"{v:.4f}" for v in T[:3, 3])
                exc.args = (f"{exc.args[0]}, at l = {l:.4f} m of the {length:.4f} m path "
                            f"(position [{p}] m)",)
            raise

    def joint_derivative(l: float, q: np.ndarray, side: int) -> np.ndarray:
        """dphi/dl at l: central difference, one-sided (side -1/+1) at stops and ends."""
        lo = l - FD_STEP if side <= 0 and l - FD_STEP >= 0.0 else l
        hi = l + FD_STEP if side >= 0 and l + FD_STEP <= length else l
        q_lo = q if lo == l else solve(lo, q)
        q_hi = q if hi == l else solve(hi, q)
        return (q_hi - q_lo) / (hi - lo)

    l0 = 0.0
    q_start = solve(0.0, None)
    d_start = joint_derivative(0.0, q_start, +1)
    knots, q0s, q1s, d0s, d1s = [0.0], [], [], [], []
    step = float(delta)
    stop_index = 0
    while l0 < length - 1e-12:
        while stop_index < stops.size - 1 and stops[stop_index] <= l0 + 1e-9:
            stop_index += 1
        stop = stops[stop_index]
        h = min(step, stop - l0)
        l1 = l0 + h
        at_stop = l1 >= stop - 1e-12
        if at_stop:
            l1 = stop
        q_end = solve(l1, q_start)
        d_end = joint_derivative(l1, q_end, -1 if at_stop else 0)
        trial = JointSpline(np.array([l0, l1]), q_start[None], q_end[None], d_start[None],
                            d_end[None])
        failed = None
        for f in fractions:
            lt = l0 + f * (l1 - l0)
            T_true = pose_at(lt)
            T_spline = fk(trial.evaluate(lt))
            if np.linalg.norm(T_spline[:3, 3] - T_true[:3, 3]) >= tol:
                failed = f"gamma = {gamma:.3g} m"
                break
            if tol_rot is not None and np.linalg.norm(
                orientation_error(T_true[:3, :3], T_spline[:3, :3])
            ) >= tol_rot:
                failed = f"gamma_rot = {gamma_rot:.3g} rad"
                break
        if failed is not None:
            step = 0.5 * (l1 - l0)
            if step < min_step:
                raise JointPathError(
                    f"cannot meet {failed} at l = {l0:.6g} m with a step of {min_step:.3g} m"
                )
            continue
        knots.append(l1)
        q0s.append(q_start)
        q1s.append(q_end)
        d0s.append(d_start)
        d1s.append(d_end)
        step = 2.0 * (l1 - l0)
        l0, q_start = l1, q_end
        if at_stop and l1 < length - 1e-12:
            d_start = joint_derivative(l1, q_end, +1)
        else:
            d_start = d_end
    return JointSpline(np.array(knots), np.array(q0s), np.array(q1s), np.array(d0s),
                       np.array(d1s))


def cart2jsp6(
    path: CartesianPath,
    gamma: float = 1e-4,
    delta: float = 0.01,
    j4=0.0,
    j5=0.0,
    tool_length: float = 0.0,
    gamma_rot: float | None = None,
) -> JointSpline:
    """The IRB 6 path in joint space, ``cart2jsp6`` of thesis Appendix A.2.

    Parameters
    ----------
    path : CartesianPath
        Tool positions in world (m).
    gamma : float, optional
        Largest tool position deviation (m) (thesis: maxerror).
    delta : float, optional
        Initial step (m).
    j4, j5 : float or array_like
        Wrist joints 4 and 5 (rad), fixed or one per waypoint (:func:`irb6_pose_function`).
    tool_length : float, optional
        IRB 6 tool length beyond the flange (m).
    gamma_rot : float, optional
        Largest orientation deviation (rad); default not tested.

    Returns
    -------
    JointSpline
        Five joints.

    Raises
    ------
    JointPathError, JointLimitError, UnreachablePoseError
        See :func:`cart2jsp` and :func:`robotics.irb6.ik`.
    """
    from robotics import irb6

    pose_at = irb6_pose_function(path, j4, j5)
    breaks = np.concatenate([path.breakpoints, path.waypoint_parameters])
    return cart2jsp(
        pose_at,
        lambda T, q_near: irb6.ik(T, tool_length=tool_length),
        lambda q: irb6.fk(q, tool_length=tool_length, check=False),
        path.length,
        gamma,
        delta,
        breakpoints=breaks,
        gamma_rot=gamma_rot,
    )


def cart2jsp2000(
    path: CartesianPath,
    orientation,
    gamma: float = 1e-4,
    delta: float = 0.01,
    q_near=None,
    gamma_rot: float | None = None,
) -> JointSpline:
    """The IRB 2000 path in joint space (thesis 3.2, the six-joint version of ``cart2jsp6``).

    Parameters
    ----------
    path : CartesianPath
        TCP positions in world (m).
    orientation : callable or array_like (3, 3)
        TCP orientation in world: a fixed rotation matrix or a function of ``l``
        (:func:`fixed_orientation`, :func:`slerp_orientation`).
    gamma : float, optional
        Largest TCP position deviation (m).
    delta : float, optional
        Initial step (m).
    q_near : array_like, shape (6,), optional
        Joint values the first inverse kinematics solution is chosen near (default zeros).
    gamma_rot : float, optional
        Largest orientation deviation (rad); default not tested.

    Returns
    -------
    JointSpline
        Six joints.

    Raises
    ------
    JointPathError, RoboticsError
        See :func:`cart2jsp` and :func:`robotics.irb2000.ik`.
    """
    from robotics import cell, irb2000

    if not callable(orientation):
        orientation = fixed_orientation(orientation)
    pose_at = pose_function(path, orientation, frame=cell.T_WORLD_IRB2000)
    first = np.zeros(6) if q_near is None else np.asarray(q_near, dtype=float)
    breaks = np.concatenate([path.breakpoints, path.waypoint_parameters])
    return cart2jsp(
        pose_at,
        lambda T, q_prev: irb2000.ik(T, first if q_prev is None else q_prev),
        irb2000.fk,
        path.length,
        gamma,
        delta,
        breakpoints=breaks,
        gamma_rot=gamma_rot,
    )


def path_deviation(spline: JointSpline, pose_at, fk, n: int = 2001) -> tuple[float, float]:
    """Largest position and orientation deviation of ``fk(spline)`` from the target, densely.

    Parameters
    ----------
    spline : JointSpline
    pose_at, fk : callable
        As for :func:`cart2jsp`.
    n : int, optional
        Number of uniformly spaced samples over the spline's range.

    Returns
    -------
    position_error : float
        m.
    orientation_error : float
        rad.
    """
    ls = np.linspace(spline.knots[0], spline.knots[-1], n)
    qs = spline.evaluate(ls)
    pos, rot = 0.0, 0.0
    for l, q in zip(ls, qs, strict=True):
        T_true, T_spline = pose_at(l), fk(q)
        pos = max(pos, float(np.linalg.norm(T_spline[:3, 3] - T_true[:3, 3])))
        rot = max(rot, float(np.linalg.norm(orientation_error(T_true[:3, :3], T_spline[:3, :3]))))
    return pos, rot


def _rotation(R, name: str) -> np.ndarray:
    """Validate a rotation matrix."""
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or (
        np.linalg.det(R) < 0.0
    ):
        raise JointPathError(f"{name} is not a 3x3 rotation matrix")
    return R


def _per_waypoint(value, m: int, name: str) -> np.ndarray:
    """One value per waypoint from a scalar or an array of length m."""
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.size == 1:
        return np.full(m, v[0])
    if v.size != m:
        raise JointPathError(f"{name} has {v.size} values; expected 1 or {m} (one per waypoint)")
    return v
