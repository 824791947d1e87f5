"""Forward and inverse kinematics of the ABB IRB 6 master robot (thesis 2.2, Appendix A).

The IRB 6 has five revolute joints. Following the thesis (2.2.1, after Nilsson) and its
Matlab functions ``forward6.m`` / ``invkin6.m`` (Appendix A.1), the joint values are
*absolute* angles of a parallelogram arm, all in rad:

* ``q[0]`` (joint 1) turns the whole arm about the vertical base axis,
* ``q[1]`` (joint 2) tilts the upper arm (length ``L3``) from the vertical, ``D_y(q2)``,
* ``q[2]`` (joint 3) tilts the forearm (length ``L4``) from the horizontal, ``D_y(q3)``,
* ``q[3]``, ``q[4]`` (joints 4, 5) give the wrist orientation ``C = D_y(q4) D_x(q5)``.

Forward kinematics, world = IRB 6 base frame, SI units::

    v4 = [0, 0, B + L1] + D_z(q1) ([0, 0, L3] rotated by D_y(q2) + [L4, 0, 0] rotated by D_y(q3))
    R  = D_z(q1) D_y(q4) D_x(q5)
    p  = v4 + R [F + tool_length, 0, 0]

Differences from the thesis text, and the fixes kept here
--------------------------------------------------------
* The text of 2.2.1 writes the base offset as ``v1 = [b, 0, 0]``; the code puts it on z,
  ``v1 = [0 0 157]``, which is the geometry of Figure 2.3. The code is followed.
* The text of 2.2.2 takes ``k = C [f, 0, 0]``; the code takes ``k = C [f + tool, 0, 0]``,
  consistent with its forward kinematics. The code is followed.
* ``invkin6.m`` computes the horizontal distance of the wrist as an unsigned
  ``sqrt(x4^2 + y4^2)``; here it is the signed component along the arm direction
  ``(cos q1, sin q1)``, so that a wrist behind the base axis is not silently mirrored.
  Inside the joint limits the wrist is always in front (distance >= 0.22 m), so the two
  agree wherever the Matlab code gives a correct answer.
* ``invkin6.m`` uses the full matrix ``C = D_z(q1)^T R`` in ``k = C xi`` even when ``R``
  is not reachable (see below), so its answer then misses the requested *position* too.
  Here ``k`` is computed from the ``q4`` actually returned, ``k = D_y(q4) D_x(q5) xi``, so
  the position is always reached exactly. For reachable orientations both are identical.
* ``acos`` arguments outside [-1, 1] (the Matlab code returns complex numbers) raise
  :class:`~robotics.errors.UnreachablePoseError`.

Unreachable orientations (5 DOF)
--------------------------------
Only rotations ``R = D_z(q1) D_y(q4) D_x(q5)`` are reachable, with ``q1`` fixed by the
position (``q1 = atan2(y, x)``): the tool x axis must lie in the vertical plane through
the base axis and the tool centre point, which means ``C[1, 0] == 0`` for
``C = D_z(q1)^T R``. Like ``invkin6.m``, :func:`ik` takes ``q4 = atan2(-C31, C11)`` and
``q5 = atan2(-C23, C22)`` and ignores the rest of ``C``. With ``strict=True`` it raises
:class:`~robotics.errors.UnreachablePoseError` instead when the orientation reached,
``fk(ik(T))``, differs from the requested one by more than ``orientation_tol`` rad.

Joint limits
------------
Those checked by ``forward6.m``: joint 1 +-170 deg, joint 2 +-40 deg, joint 3 -25..40 deg,
joint 4 +-90 deg, and the parallelogram limit ``|q2 - q3| <= 40 deg``. The Matlab code
checks no limit on joint 5; here it is unlimited (+-inf) and :func:`ik` returns it in
(-pi, pi].
"""

from __future__ import annotations

import math

import numpy as np

from robotics import compiled
from robotics.errors import JointLimitError, RoboticsError, UnreachablePoseError
from robotics.frames import orientation_error

__all__ = [
    "ROBOT",
    "N_JOINTS",
    "BASE_HEIGHT",
    "L1",
    "L3",
    "L4",
    "FLANGE",
    "JOINT_NAMES",
    "JOINT_LIMITS",
    "J23_LIMIT",
    "check_joint_limits",
    "orientation_from_j45",
    "fk",
    "fk_rows",
    "ik",
    "link_points",
]

#: Robot name used in error messages.
ROBOT = "IRB6"
#: Number of joints.
N_JOINTS = 5

#: Height of the base plate (start of the column L1) above the base frame, m
#: (forward6.m: v1 = [0 0 157] mm).
BASE_HEIGHT = 0.157
#: Vertical column from the base plate to joint 2, m (forward6.m: L1 = 700 mm).
L1 = 0.700
#: Upper arm, joint 2 to joint 3, m (forward6.m: L3 = 450 mm).
L3 = 0.450
#: Forearm, joint 3 to the wrist (joint 4), m (forward6.m: L4 = 670 mm).
L4 = 0.670
#: Wrist centre to flange along the tool x axis, m (forward6.m: wrist2Flange = 95 mm).
FLANGE = 0.095

#: Joint names as used in error messages.
JOINT_NAMES = ("joint 1", "joint 2", "joint 3", "joint 4", "joint 5")

_DEG = math.pi / 180.0
#: Lower and upper joint limits, rad, shape (2, 5) (forward6.m; joint 5 is unlimited there).
JOINT_LIMITS = np.array(
    [
        [-170 * _DEG, -40 * _DEG, -25 * _DEG, -90 * _DEG, -math.inf],
        [170 * _DEG, 40 * _DEG, 40 * _DEG, 90 * _DEG, math.inf],
    ]
)
#: Limit of the parallelogram angle ``|q2 - q3|``, rad (forward6.m: 40 deg).
J23_LIMIT = 40 * _DEG
#: Name of the parallelogram constraint in error messages.
J23_NAME = "joint 2 - joint 3"


_LOWER = tuple(float(v) for v in JOINT_LIMITS[0])
_UPPER = tuple(float(v) for v in JOINT_LIMITS[1])


def _as_joints(q) -> list[float]:
    """Validate a joint vector (five finite values) and return it as plain floats."""
    if type(q) is list and len(q) == N_JOINTS:  # the plain-float hot path
        qf = list(map(float, q))
    else:
        q = np.asarray(q, dtype=float)
        if q.shape != (N_JOINTS,):
            raise RoboticsError(f"{ROBOT}: joint vector q must have shape (5,), got {q.shape}")
        qf = q.tolist()
    if not all(math.isfinite(v) for v in qf):
        raise RoboticsError(f"{ROBOT}: joint vector q must be finite, got {qf}")
    return qf


def _check_limits(qf: list[float]) -> None:
    """Limit check of :func:`check_joint_limits` on an already validated float list."""
    for i in range(N_JOINTS):
        if not _LOWER[i] <= qf[i] <= _UPPER[i]:
            raise JointLimitError(ROBOT, JOINT_NAMES[i], qf[i], _LOWER[i], _UPPER[i])
    d23 = qf[1] - qf[2]
    if not -J23_LIMIT <= d23 <= J23_LIMIT:
        raise JointLimitError(ROBOT, J23_NAME, d23, -J23_LIMIT, J23_LIMIT)


def check_joint_limits(q) -> None:
    """Raise if a joint of the IRB 6 is outside the limits of ``forward6.m`` (thesis A.1).

    Parameters
    ----------
    q : array_like, shape (5,)
        Joint values, rad.

    Raises
    ------
    JointLimitError
        Naming the first offending joint (``"joint 1"`` ... ``"joint 4"``, then the
        parallelogram constraint ``"joint 2 - joint 3"``), in the order ``forward6.m``
        checks them.
    RoboticsError
        If ``q`` does not have five finite values.
    """
    _check_limits(_as_joints(q))


def orientation_from_j45(j1: float, j4: float, j5: float) -> np.ndarray:
    """Tool orientation ``R = D_z(j1) D_y(j4) D_x(j5)`` of the IRB 6 (thesis 2.2.1).

    Parameters
    ----------
    j1, j4, j5 : float
        Joints 1, 4 and 5, rad.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        Rotation of the tool frame in the base frame.
    """
    r = _orientation_rows(j1, j4, j5)
    return np.array([r[0:3], r[3:6], r[6:9]])


def _orientation_rows(j1: float, j4: float, j5: float) -> tuple[float, ...]:
    """:func:`orientation_from_j45` as 9 plain floats, row-major."""
    c1, s1 = math.cos(j1), math.sin(j1)
    c4, s4 = math.cos(j4), math.sin(j4)
    c5, s5 = math.cos(j5), math.sin(j5)
    # C = D_y(j4) D_x(j5), then R = D_z(j1) C.
    c11, c12, c13 = c4, s4 * s5, s4 * c5
    c22, c23 = c5, -s5
    c31, c32, c33 = -s4, c4 * s5, c4 * c5
    return (c1 * c11, c1 * c12 - s1 * c22, c1 * c13 - s1 * c23,
            s1 * c11, s1 * c12 + c1 * c22, s1 * c13 + c1 * c23,
            c31, c32, c33)  # fmt: skip


def fk(q, tool_length: float = 0.0, check: bool = True) -> np.ndarray:
    """Forward kinematics of the IRB 6, ``forward6.m`` of thesis Appendix A.1 in metres.

    Parameters
    ----------
    q : array_like, shape (5,)
        Joint values, rad (absolute arm angles, see the module docstring).
    tool_length : float, optional
        Tool length beyond the flange along the tool x axis, m.
    check : bool, optional
        Check the joint limits first (as ``forward6.m`` does).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        Pose ``T_world_tool`` of the tool frame in the IRB 6 base frame (= world).

    Raises
    ------
    JointLimitError
        If ``check`` and a joint is outside its limits.
    RoboticsError
        If ``q`` does not have five finite values.
    """
    v = fk_rows(q, tool_length, check)
    return np.array([v[0:4], v[4:8], v[8:12], (0.0, 0.0, 0.0, 1.0)])


def fk_rows(q, tool_length: float = 0.0, check: bool = True) -> tuple[float, ...]:
    """:func:`fk` as plain floats: the top three rows of the pose, row-major (hot paths).

    Parameters
    ----------
    q : array_like, shape (5,)
        Joint values, rad.
    tool_length : float, optional
        Tool length beyond the flange along the tool x axis, m.
    check : bool, optional
        Check the joint limits first.

    Returns
    -------
    tuple of 12 float
        ``(r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz)``, m.

    Raises
    ------
    JointLimitError, RoboticsError
        As :func:`fk`.
    """
    if _C is not None and type(tool_length) is float:
        rows = _C.irb6_rows(q, FLANGE + tool_length, check)
        if rows is not None:
            return rows
    qf = _as_joints(q)
    if check:
        _check_limits(qf)
    q1, q2, q3, q4, q5 = qf
    xi = FLANGE + float(tool_length)
    radial = L3 * math.sin(q2) + L4 * math.cos(q3) + xi * math.cos(q4)
    z = BASE_HEIGHT + L1 + L3 * math.cos(q2) - L4 * math.sin(q3) - xi * math.sin(q4)
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = _orientation_rows(q1, q4, q5)
    return (r11, r12, r13, math.cos(q1) * radial, r21, r22, r23, math.sin(q1) * radial,
            r31, r32, r33, z)  # fmt: skip


def _acos_checked(arg: float, position, what: str) -> float:
    """``acos`` that raises :class:`UnreachablePoseError` outside [-1, 1] (rounding allowed)."""
    if arg > 1.0 or arg < -1.0:
        if abs(arg) - 1.0 > 1e-12:
            raise UnreachablePoseError(
                ROBOT, position, f"{what}: acos argument {arg:.9g} is outside [-1, 1]"
            )
        arg = 1.0 if arg > 0.0 else -1.0
    return math.acos(arg)


def ik(
    T,
    tool_length: float = 0.0,
    check: bool = True,
    strict: bool = False,
    orientation_tol: float = 1e-6,
) -> np.ndarray:
    """Inverse kinematics of the IRB 6, ``invkin6.m`` of thesis Appendix A.1 (thesis 2.2.2).

    ``ik(fk(q)) == q`` for every ``q`` inside the joint limits with ``q5`` in (-pi, pi].

    Parameters
    ----------
    T : array_like, shape (4, 4)
        Requested pose of the tool frame in the IRB 6 base frame.
    tool_length : float, optional
        Tool length beyond the flange along the tool x axis, m.
    check : bool, optional
        Check the joint limits of the result.
    strict : bool, optional
        Raise if the orientation of ``T`` is not reachable with 5 DOF, instead of
        returning the joints 4 and 5 that ``invkin6.m`` picks (module docstring).
    orientation_tol : float, optional
        With ``strict``, largest accepted angle between the requested orientation and
        the one reached, rad.

    Returns
    -------
    numpy.ndarray, shape (5,)
        Joint values, rad. The position of ``T`` is always reached exactly.

    Raises
    ------
    UnreachablePoseError
        If the wrist point is out of the arm's reach (an ``acos`` argument outside
        [-1, 1]), or, with ``strict``, if the orientation is not reachable.
    JointLimitError
        If ``check`` and the solution violates a joint limit (the joint is named).
    RoboticsError
        If ``T`` is not a finite 4x4 matrix.
    """
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise RoboticsError(f"{ROBOT}: pose T must be a finite 4x4 matrix, got shape {T.shape}")
    x, y, z = float(T[0, 3]), float(T[1, 3]), float(T[2, 3])
    R = T[:3, :3]
    j1 = math.atan2(y, x)
    c1, s1 = math.cos(j1), math.sin(j1)
    # C = D_z(j1)^T R; only C11, C31 (joint 4) and C22, C23 (joint 5) are used.
    c11 = c1 * R[0, 0] + s1 * R[1, 0]
    c31 = R[2, 0]
    c22 = -s1 * R[0, 1] + c1 * R[1, 1]
    c23 = -s1 * R[0, 2] + c1 * R[1, 2]
    j4 = math.atan2(-c31, c11)
    j5 = math.atan2(-c23, c22)
    xi = FLANGE + float(tool_length)
    # Wrist point: tool centre minus k = D_z(j1) D_y(j4) D_x(j5) [xi, 0, 0].
    r4 = c1 * x + s1 * y - xi * math.cos(j4)
    z4 = z + xi * math.sin(j4) - L1 - BASE_HEIGHT
    L = math.hypot(r4, z4)
    if L < 1e-12:
        raise UnreachablePoseError(ROBOT, (x, y, z), "the wrist point lies on joint 2")
    a0 = _acos_checked((L3 * L3 + L * L - L4 * L4) / (2.0 * L3 * L), (x, y, z), "joint 2")
    a1 = math.atan2(z4, r4)
    j2 = -a1 - a0 + math.pi / 2
    k0 = _acos_checked((L4 * L4 + L3 * L3 - L * L) / (2.0 * L3 * L4), (x, y, z), "joint 3")
    j3 = -k0 + j2 + math.pi / 2
    if strict:
        err = orientation_error(R, orientation_from_j45(j1, j4, j5))
        angle = float(np.linalg.norm(err))
        if angle > orientation_tol:
            raise UnreachablePoseError(
                ROBOT,
                (x, y, z),
                f"orientation is {angle:.3g} rad away from the one reached by joints 4 and 5 "
                f"(tolerance {orientation_tol:.3g} rad): the tool x axis must lie in the "
                "vertical plane through the base axis and the tool centre point",
            )
    if check:
        _check_limits([j1, j2, j3, j4, j5])
    return np.array([j1, j2, j3, j4, j5])


def link_points(q, tool_length: float = 0.0) -> np.ndarray:
    """Points ``v1 .. v5`` of ``forward6.m`` (thesis Appendix A.1) in world, m, for drawing.

    Parameters
    ----------
    q : array_like, shape (5,)
        Joint values, rad (limits are not checked, so an arm out of its limits can be drawn).
    tool_length : float, optional
        Tool length beyond the flange along the tool x axis, m.

    Returns
    -------
    numpy.ndarray, shape (5, 3)
        ``v1`` top of the base plate, ``v2`` joint 2 (top of the column ``L1``), ``v3`` joint
        3 (end of ``L3``), ``v4`` the wrist (end of ``L4``), ``v5`` the tool centre point,
        equal to the position of ``fk(q, tool_length)``.

    Raises
    ------
    RoboticsError
        If ``q`` does not have five finite values.
    """
    q = _as_joints(q)
    q1, q2, q3, q4, q5 = map(float, q)
    xi = FLANGE + float(tool_length)
    v1 = np.array([0.0, 0.0, BASE_HEIGHT])
    v2 = v1 + np.array([0.0, 0.0, L1])
    radial3, radial4 = L3 * math.sin(q2), L4 * math.cos(q3)
    v3 = v2 + np.array([math.cos(q1) * radial3, math.sin(q1) * radial3, L3 * math.cos(q2)])
    v4 = v3 + np.array([math.cos(q1) * radial4, math.sin(q1) * radial4, -L4 * math.sin(q3)])
    v5 = v4 + orientation_from_j45(q1, q4, q5) @ np.array([xi, 0.0, 0.0])
    return np.vstack([v1, v2, v3, v4, v5])


def _compiled():
    """``robotics._kernels`` configured with this module's constants, or None: it makes
    :func:`fk_rows` with the same bits (:mod:`robotics.compiled`)."""
    kernels = compiled.module()
    if kernels is not None:
        kernels.configure_irb6({"L1": L1, "L3": L3, "L4": L4, "BASE_HEIGHT": BASE_HEIGHT,
                                "J23_LIMIT": J23_LIMIT, "LOWER": _LOWER, "UPPER": _UPPER})
    return kernels


_C = _compiled()
