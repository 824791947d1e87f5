"""Kinematics of the ABB IRB 2000 slave robot (thesis 2.1, Table 2.1).

Joint variables
---------------
``q = [theta1, ..., theta6]`` are the ABSOLUTE joint angles of the thesis (rad). The
Denavit-Hartenberg joint angles ``phi`` of Table 2.1 are *relative*: ``phi2 = theta2 - pi/2``
and ``phi3 = theta3 - theta2`` (the IRB 2000 drives its upper arm through a parallelogram, so
``theta3`` is the angle of the upper arm itself, not relative to the lower arm), and
``phi6 = theta6 + pi``. :func:`relative_angles` and :func:`absolute_angles` convert.

Frames
------
Standard DH (thesis 2.1.1): ``T_{i-1,i} = Rot_z(phi_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i)``.
Frame 0 is the robot base, frames 1..6 the links, ``S`` the JR3 sensor frame (110 mm beyond the
flange, turned 230 deg about the flange z axis) and ``TCP`` the gripper's tool centre point
(281 mm beyond the sensor). Frames 4 and 5 share their origin, the wrist centre point (WCP);
the TCP lies 0.491 m from the WCP along the tool z axis.

Implementation
--------------
The public :func:`fk`, :func:`fk_sensor`, :func:`fk_frames`, :func:`jacobian` and :func:`ik`
use closed-form
expressions in plain Python floats (``math``), derived from the table with the structure
``alpha in {0, +-pi/2}``; each is several times faster than the generic 4x4 numpy chain
(``bench/bench_kinematics.py`` measures both). The generic chain is kept as
:func:`fk_frames_numpy`, :func:`jacobian_numpy` and :func:`ik_all_numpy`: they are the
reference implementations the tests compare against and the benchmark's baseline. The
closed forms that run every step (:func:`_rows_at` behind :func:`fk`, :func:`fk_sensor`,
:func:`fk_rows`; :func:`_nearest` behind :func:`ik` and
:func:`ik_rows`; :func:`joint_rates`) also exist in C, with the same bits
(:mod:`robotics.compiled`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from robotics import compiled
from robotics.errors import JointLimitError, RoboticsError, UnreachablePoseError

__all__ = [
    "ROBOT",
    "DHRow",
    "DH",
    "JOINT_LIMITS",
    "WCP_TO_TCP",
    "ARM_SINGULAR_TOL",
    "WRIST_SINGULAR_TOL",
    "relative_angles",
    "absolute_angles",
    "check_joint_limits",
    "fk",
    "fk_sensor",
    "fk_rows",
    "fk_frames",
    "wrist_centre",
    "ik",
    "ik_all",
    "ik_rows",
    "jacobian",
    "joint_rates",
    "joint_torques",
    "fk_frames_numpy",
    "fk_numpy",
    "jacobian_numpy",
    "ik_all_numpy",
]

#: Robot name used in error messages.
ROBOT = "IRB2000"

_PI = math.pi
_TWO_PI = 2.0 * math.pi


class DHRow(NamedTuple):
    """One row of Table 2.1.

    The DH joint angle of the row is ``phi = offset + sum(q_coeffs[j] * q[j])`` with ``q`` the
    absolute joint angles.
    """

    frame: str
    a: float
    alpha: float
    d: float
    offset: float
    q_coeffs: tuple[float, float, float, float, float, float]


#: Table 2.1 in SI units (thesis values in mm in the comments).
DH: tuple[DHRow, ...] = (
    DHRow("1", 0.0, -_PI / 2, 0.750, 0.0, (1, 0, 0, 0, 0, 0)),  # d 750 mm, phi = theta1
    DHRow("2", 0.710, 0.0, 0.0, -_PI / 2, (0, 1, 0, 0, 0, 0)),  # a 710 mm, phi = theta2 - pi/2
    DHRow("3", 0.125, -_PI / 2, 0.0, 0.0, (0, -1, 1, 0, 0, 0)),  # a 125 mm, phi = theta3 - theta2
    DHRow("4", 0.0, _PI / 2, 0.850, 0.0, (0, 0, 0, 1, 0, 0)),  # d 850 mm, phi = theta4
    DHRow("5", 0.0, -_PI / 2, 0.0, 0.0, (0, 0, 0, 0, 1, 0)),  # phi = theta5
    DHRow("6", 0.0, 0.0, 0.100, _PI, (0, 0, 0, 0, 0, 1)),  # d 100 mm, phi = theta6 + pi
    DHRow("S", 0.0, 0.0, 0.110, 230.0 / 180.0 * _PI, (0, 0, 0, 0, 0, 0)),  # d 110 mm, 230 deg
    DHRow("TCP", 0.0, 0.0, 0.281, 0.0, (0, 0, 0, 0, 0, 0)),  # d 281 mm
)

_D1 = DH[0].d
_A2 = DH[1].a
_A3 = DH[2].a
_D4 = DH[3].d
_D6 = DH[5].d
_DS = DH[6].d
_DT = DH[7].d
#: Distance from the wrist centre point to the TCP along the tool z axis, m (100+110+281 mm).
WCP_TO_TCP = _D6 + _DS + _DT
#: Distance from the WCP to each point the Jacobian can refer to, m.
_POINT_OFFSET = {"TCP": WCP_TO_TCP, "S": _D6 + _DS, "6": _D6}
# Fixed rotation about the tool z axis between the wrist's ZYZ Euler angles and the TCP frame:
# phi6 = theta6 + pi and the sensor's 230 deg.
_TOOL_ROT = _PI + DH[6].offset
_CT, _ST = math.cos(_TOOL_ROT), math.sin(_TOOL_ROT)
# Planar arm: the upper arm offset a3 and the wrist length d4 combine to one link.
_L3 = math.hypot(_A3, _D4)
_BETA3 = math.atan2(_D4, _A3)

#: Joint limits ``(lower, upper)`` in rad, absolute angles.
#:
#: The thesis gives none (5.1 only notes that the lab robot's mechanical stops are tighter
#: than what the trajectory first used). These are DEFAULTS chosen from the IRB 2000 product
#: data as remembered (not checked against the Product Manual IRB 2000, thesis ref. [1]):
#: axis 1 +-179 deg, axis 2 -100..+110 deg, axis 3 (upper arm, absolute) -60..+65 deg,
#: axis 4 +-200 deg, axis 5 +-120 deg, axis 6 +-200 deg. Override them where a real cell
#: is modelled.
JOINT_LIMITS: tuple[np.ndarray, np.ndarray] = (
    np.radians([-179.0, -100.0, -60.0, -200.0, -120.0, -200.0]),
    np.radians([179.0, 110.0, 65.0, 200.0, 120.0, 200.0]),
)

_DEFAULT_LIMIT_LISTS = (JOINT_LIMITS[0].tolist(), JOINT_LIMITS[1].tolist())

#: Arm singularity: the WCP lies within this distance (m) of the joint 1 axis.
ARM_SINGULAR_TOL = 1e-9
#: Wrist singularity: ``|sin(theta5)|`` below this value (joint 4 and 6 axes aligned).
#: Below 1e-10 the choice of joint 4 moves the TCP orientation by less than 1e-10 rad.
WRIST_SINGULAR_TOL = 1e-10
# Slack (rad) within which a solution on a joint limit is accepted and clipped onto it.
_LIMIT_SLACK = 1e-9
_FLOAT64 = np.dtype(np.float64)
# Constant pieces of the arm's law of cosines (the same products as written out inline).
_A2_SQ = _A2 * _A2
_L3_SQ = _L3 * _L3
_TWO_A2_L3 = 2.0 * _A2 * _L3
_HALF_PI = _PI / 2


def _q6(q, name: str = "q") -> list[float]:
    """Six joint values as Python floats; raises RoboticsError naming ``name``."""
    if type(q) is list and len(q) == 6:  # the plain-float hot path
        return list(map(float, q))
    values = q.tolist() if isinstance(q, np.ndarray) else list(q)
    if len(values) != 6:
        raise RoboticsError(f"{ROBOT}: {name} must hold 6 joint values, got {len(values)}")
    if type(q) is np.ndarray and q.dtype == _FLOAT64 and q.ndim == 1:
        return values  # tolist() gave Python floats already
    return list(map(float, values))


def relative_angles(q) -> np.ndarray:
    """DH joint angles ``phi1..phi6`` of Table 2.1 from the absolute joint angles ``q``.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``[theta1, theta2 - pi/2, theta3 - theta2, theta4, theta5, theta6 + pi]``.
    """
    t = _q6(q)
    return np.array([t[0], t[1] - _PI / 2, t[2] - t[1], t[3], t[4], t[5] + _PI])


def absolute_angles(phi) -> np.ndarray:
    """Absolute joint angles ``q`` from the DH joint angles ``phi`` (thesis Table 2.1).

    Inverse of :func:`relative_angles`.

    Parameters
    ----------
    phi : array_like, shape (6,)
        DH joint angles of Table 2.1, rad.

    Returns
    -------
    numpy.ndarray, shape (6,)
    """
    p = _q6(phi, "phi")
    theta2 = p[1] + _PI / 2
    return np.array([p[0], theta2, p[2] + theta2, p[3], p[4], p[5] - _PI])


def check_joint_limits(q, limits=JOINT_LIMITS) -> None:
    """Raise if a joint lies outside its limits.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.
    limits : tuple of two array_like, shape (6,)
        ``(lower, upper)`` in rad; :data:`JOINT_LIMITS` by default.

    Raises
    ------
    JointLimitError
        For the first joint outside its limits, named ``"joint i"`` (1-based).
    RoboticsError
        If ``q`` does not hold 6 values.
    """
    t = _q6(q)
    lower, upper = limits
    for i, (v, lo, hi) in enumerate(zip(t, lower, upper, strict=True)):
        if not lo <= v <= hi:
            raise JointLimitError(ROBOT, f"joint {i + 1}", v, float(lo), float(hi))


# --------------------------------------------------------------------------------------------
# Fast closed-form kinematics (plain floats)
# --------------------------------------------------------------------------------------------


def _fk_core(q1, q2, q3, q4, q5, q6):
    """Closed-form FK pieces.

    Derivation (absolute angles make the arm decouple): with ``c_i = cos(theta_i)``,
    frame 3 has ``x3 = (c1 s3, s1 s3, c3)``, ``y3 = (s1, -c1, 0)``, ``z3 = (c1 c3, s1 c3, -s3)``;
    the WCP is ``(c1 u, s1 u, d1 + a2 c2 + a3 c3 - d4 s3)`` with ``u = a2 s2 + a3 s3 + d4 c3``;
    the wrist is ``R36 = Rot_z(theta4) Rot_y(-theta5) Rot_z(theta6 + pi)`` (the two twisted
    frames 4 and 5 make a rotation about -y), followed by the sensor's 230 deg about z.

    Returns the rotation columns ``x, y, z`` of the TCP (9 floats), the WCP (3 floats) and the
    frame-3 axes, as a flat tuple.
    """
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c3, s3 = math.cos(q3), math.sin(q3)
    c4, s4 = math.cos(q4), math.sin(q4)
    c5, s5 = math.cos(q5), math.sin(q5)
    c6t, s6t = math.cos(q6 + _TOOL_ROT), math.sin(q6 + _TOOL_ROT)
    # W = Rot_z(q4) Rot_y(-q5) Rot_z(q6 + tool): wrist rotation in frame 3.
    w11 = c4 * c5 * c6t - s4 * s6t
    w21 = s4 * c5 * c6t + c4 * s6t
    w31 = s5 * c6t
    w12 = -c4 * c5 * s6t - s4 * c6t
    w22 = -s4 * c5 * s6t + c4 * c6t
    w32 = -s5 * s6t
    w13 = -c4 * s5
    w23 = -s4 * s5
    w33 = c5
    # R03 columns.
    x3x, x3y, x3z = c1 * s3, s1 * s3, c3
    y3x, y3y = s1, -c1
    z3x, z3y, z3z = c1 * c3, s1 * c3, -s3
    # R = R03 W (y3z = 0).
    xx = x3x * w11 + y3x * w21 + z3x * w31
    xy = x3y * w11 + y3y * w21 + z3y * w31
    xz = x3z * w11 + z3z * w31
    yx = x3x * w12 + y3x * w22 + z3x * w32
    yy = x3y * w12 + y3y * w22 + z3y * w32
    yz = x3z * w12 + z3z * w32
    zx = x3x * w13 + y3x * w23 + z3x * w33
    zy = x3y * w13 + y3y * w23 + z3y * w33
    zz = x3z * w13 + z3z * w33
    u = _A2 * s2 + _A3 * s3 + _D4 * c3
    wx, wy, wz = c1 * u, s1 * u, _D1 + _A2 * c2 + _A3 * c3 - _D4 * s3
    return (xx, xy, xz, yx, yy, yz, zx, zy, zz, wx, wy, wz,
            c1, s1, c2, s2, x3x, x3y, x3z, y3x, y3y, z3x, z3y, z3z, c4, s4, s5, c5)  # fmt: skip


def _pose_at(q, offset: float) -> np.ndarray:
    """Pose of the frame at ``offset`` m beyond the WCP along the tool z axis (TCP orientation)."""
    r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz = _rows_at(q, offset)
    return np.array(
        [
            [r11, r12, r13, px],
            [r21, r22, r23, py],
            [r31, r32, r33, pz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _rows_at(q, offset: float) -> tuple[float, ...]:
    """The top three rows of :func:`_pose_at` as 12 plain floats (row-major)."""
    q1, q2, q3, q4, q5, q6 = _q6(q)
    if _C is not None:
        rows = _C.rows_at(q1, q2, q3, q4, q5, q6, offset)
        if rows is not None:
            return rows
    xx, xy, xz, yx, yy, yz, zx, zy, zz, wx, wy, wz = _fk_core(q1, q2, q3, q4, q5, q6)[:12]
    return (xx, yx, zx, wx + offset * zx,
            xy, yy, zy, wy + offset * zy,
            xz, yz, zz, wz + offset * zz)  # fmt: skip


def fk_rows(q, point: str = "TCP") -> tuple[float, ...]:
    """Forward kinematics as plain floats: the top three rows of the pose, row-major.

    The same numbers as ``fk(q)[:3, :]`` (``point="TCP"``) or ``fk_sensor(q)[:3, :]``
    (``point="S"``), without building a numpy array: for the per-step hot paths.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.
    point : {"TCP", "S", "6"}
        Origin of the frame: the TCP, the JR3 sensor or the flange (all with the TCP
        orientation).

    Returns
    -------
    tuple of 12 float
        ``(r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz)``, m.

    Raises
    ------
    RoboticsError
        For a wrong ``point`` or a ``q`` without 6 values.
    """
    return _rows_at(q, _check_point(point))


def fk(q) -> np.ndarray:
    """Forward kinematics base -> TCP (thesis 2.1.1, Table 2.1).

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        Pose of the TCP frame in the IRB 2000 base frame (m).

    Raises
    ------
    RoboticsError
        If ``q`` does not hold 6 values.
    """
    return _pose_at(q, WCP_TO_TCP)


def fk_sensor(q) -> np.ndarray:
    """Forward kinematics base -> JR3 sensor frame ``S`` (thesis 2.1.1, 1.2.3).

    The sensor frame has the TCP's orientation (the TCP row of Table 2.1 is a pure
    translation of 0.281 m along z).

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
    """
    return _pose_at(q, _D6 + _DS)


def wrist_centre(q) -> np.ndarray:
    """Position of the wrist centre point (origin of frames 4 and 5) in the base frame, m.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.

    Returns
    -------
    numpy.ndarray, shape (3,)
    """
    q1, q2, q3, _, _, _ = _q6(q)
    u = _A2 * math.sin(q2) + _A3 * math.sin(q3) + _D4 * math.cos(q3)
    return np.array(
        [math.cos(q1) * u, math.sin(q1) * u, _D1 + _A2 * math.cos(q2) + _A3 * math.cos(q3)
         - _D4 * math.sin(q3)]
    )  # fmt: skip


def _comb(a, u, b, v):
    """``a u + b v`` for 3-tuples."""
    return (a * u[0] + b * v[0], a * u[1] + b * v[1], a * u[2] + b * v[2])


def _frame(x, y, z, o) -> np.ndarray:
    return np.array(
        [
            [x[0], y[0], z[0], o[0]],
            [x[1], y[1], z[1], o[1]],
            [x[2], y[2], z[2], o[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_frames(q) -> list[np.ndarray]:
    """Poses of frames 1..6, S and TCP in the base frame (thesis 2.1.1).

    Closed form, frame by frame (``alpha = -pi/2`` maps ``(y, z)`` to ``(-z, y)``, ``+pi/2``
    to ``(z, -y)``); :func:`fk_frames_numpy` multiplies the DH matrices instead.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.

    Returns
    -------
    list of numpy.ndarray, 8 arrays of shape (4, 4)
        ``[T01, T02, T03, T04, T05, T06, T0S, T0TCP]``.
    """
    q1, q2, q3, q4, q5, q6 = _q6(q)
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c3, s3 = math.cos(q3), math.sin(q3)
    c4, s4 = math.cos(q4), math.sin(q4)
    c5, s5 = math.cos(q5), math.sin(q5)
    c6, s6 = math.cos(q6), math.sin(q6)
    cs, ss = math.cos(DH[6].offset), math.sin(DH[6].offset)

    x1, y1, z1 = (c1, s1, 0.0), (0.0, 0.0, -1.0), (-s1, c1, 0.0)
    o1 = (0.0, 0.0, _D1)
    x2, y2 = (c1 * s2, s1 * s2, c2), (c1 * c2, s1 * c2, -s2)
    o2 = _comb(1.0, o1, _A2, x2)
    x3, y3, z3 = (c1 * s3, s1 * s3, c3), (s1, -c1, 0.0), (c1 * c3, s1 * c3, -s3)
    o3 = _comb(1.0, o2, _A3, x3)
    o4 = _comb(1.0, o3, _D4, z3)
    x4, y4, z4 = _comb(c4, x3, s4, y3), z3, _comb(s4, x3, -c4, y3)
    x5, y5, z5 = _comb(c5, x4, s5, y4), (-z4[0], -z4[1], -z4[2]), _comb(-s5, x4, c5, y4)
    x6, y6 = _comb(-c6, x5, -s6, y5), _comb(s6, x5, -c6, y5)  # Rot_z(theta6 + pi)
    o6 = _comb(1.0, o4, _D6, z5)
    xs, ys = _comb(cs, x6, ss, y6), _comb(-ss, x6, cs, y6)
    os_ = _comb(1.0, o6, _DS, z5)
    ot = _comb(1.0, os_, _DT, z5)
    return [
        _frame(x1, y1, z1, o1),
        _frame(x2, y2, z1, o2),
        _frame(x3, y3, z3, o3),
        _frame(x4, y4, z4, o4),
        _frame(x5, y5, z5, o4),
        _frame(x6, y6, z5, o6),
        _frame(xs, ys, z5, os_),
        _frame(xs, ys, z5, ot),
    ]


def _check_point(point: str) -> float:
    try:
        return _POINT_OFFSET[point]
    except KeyError:
        raise RoboticsError(
            f"{ROBOT}: point must be one of {sorted(_POINT_OFFSET)}, got {point!r}"
        ) from None


def jacobian(q, absolute: bool = True, point: str = "TCP") -> np.ndarray:
    """Geometric Jacobian ``[v; w] = J qdot`` in the base frame (thesis 2.1.3).

    Column ``i`` of the relative-angle Jacobian is ``[z_{i-1} x (o_p - o_{i-1}); z_{i-1}]``
    (joint ``i`` turns about the z axis of frame ``i-1``; the thesis numbers the frames from
    the joint). For the absolute angles ``q``, ``phi2 = theta2 - pi/2`` and
    ``phi3 = theta3 - theta2`` give ``d(phi)/d(theta2) = e2 - e3``, so column 2 becomes
    ``J2 - J3`` as the thesis states; since ``z1 == z2`` it is a pure translation
    ``[z1 x (o2 - o1); 0]``. The finite-difference tests confirm both forms.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad (also when ``absolute`` is False).
    absolute : bool
        True: the columns refer to the absolute angles ``q`` (the FMUs' joint variables).
        False: they refer to the relative DH angles ``phi`` of Table 2.1.
    point : {"TCP", "S", "6"}
        Point whose linear velocity ``v`` is given: the TCP, the sensor origin or the flange.

    Returns
    -------
    numpy.ndarray, shape (6, 6)

    Raises
    ------
    RoboticsError
        For a wrong ``point`` or a ``q`` without 6 values.
    """
    offset = _check_point(point)
    q1, q2, q3, q4, q5, q6 = _q6(q)
    core = _fk_core(q1, q2, q3, q4, q5, q6)
    zx, zy, zz, wx, wy, wz, c1, s1, c2, s2 = core[6:16]
    x3x, x3y, x3z, y3x, y3y, z3x, z3y, z3z, c4, s4, s5, c5 = core[16:]
    px, py, pz = wx + offset * zx, wy + offset * zy, wz + offset * zz
    # Joint axes z0..z5 and origins o0..o5 (o3 is needed only through J3; o4 = o5 = WCP).
    a1x, a1y = -s1, c1  # z1 = z2, z component 0
    o2x, o2y, o2z = _A2 * c1 * s2, _A2 * s1 * s2, _D1 + _A2 * c2
    o3x, o3y, o3z = o2x + _A3 * x3x, o2y + _A3 * x3y, o2z + _A3 * x3z
    z4x, z4y, z4z = s4 * x3x - c4 * y3x, s4 * x3y - c4 * y3y, s4 * x3z
    z5x = -c4 * s5 * x3x - s4 * s5 * y3x + c5 * z3x
    z5y = -c4 * s5 * x3y - s4 * s5 * y3y + c5 * z3y
    z5z = -c4 * s5 * x3z + c5 * z3z
    # Column 1: z0 = (0, 0, 1), o0 = 0.
    j1 = (-py, px, 0.0, 0.0, 0.0, 1.0)
    # Column 3: z2 = z1 about o2.
    dx, dy, dz = px - o2x, py - o2y, pz - o2z
    j3 = (a1y * dz, -a1x * dz, a1x * dy - a1y * dx, a1x, a1y, 0.0)
    if absolute:
        ex, ey, ez = o2x, o2y, o2z - _D1
        j2 = (a1y * ez, -a1x * ez, a1x * ey - a1y * ex, 0.0, 0.0, 0.0)
    else:
        dx, dy, dz = px, py, pz - _D1
        j2 = (a1y * dz, -a1x * dz, a1x * dy - a1y * dx, a1x, a1y, 0.0)
    # Columns 4..6 about the WCP (o3 for column 4), axes z3, z4, z5.
    dx, dy, dz = px - o3x, py - o3y, pz - o3z
    j4 = (z3y * dz - z3z * dy, z3z * dx - z3x * dz, z3x * dy - z3y * dx, z3x, z3y, z3z)
    dx, dy, dz = px - wx, py - wy, pz - wz
    j5 = (z4y * dz - z4z * dy, z4z * dx - z4x * dz, z4x * dy - z4y * dx, z4x, z4y, z4z)
    j6 = (z5y * dz - z5z * dy, z5z * dx - z5x * dz, z5x * dy - z5y * dx, z5x, z5y, z5z)
    return np.array([j1, j2, j3, j4, j5, j6]).T


def _solve3(c1, c2, c3, b):
    """Solve ``[c1 c2 c3] x = b`` by Cramer's rule; also ``||inverse||_F`` (inf if singular).

    The rows of the inverse are ``(c2 x c3, c3 x c1, c1 x c2) / det`` (written out in
    scalars: the per-step hot path of :func:`joint_rates`).
    """
    ax, ay, az = c1
    bx, by, bz = c2
    cx, cy, cz = c3
    p1, p2, p3 = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx  # c2 x c3
    q1, q2, q3 = cy * az - cz * ay, cz * ax - cx * az, cx * ay - cy * ax  # c3 x c1
    s1, s2, s3 = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx  # c1 x c2
    det = ax * p1 + ay * p2 + az * p3
    if det == 0.0 or not math.isfinite(det):
        return (math.nan, math.nan, math.nan), math.inf
    u, v, w = b
    x = ((p1 * u + p2 * v + p3 * w) / det, (q1 * u + q2 * v + q3 * w) / det,
         (s1 * u + s2 * v + s3 * w) / det)
    norm2 = (p1 * p1 + p2 * p2 + p3 * p3) + (q1 * q1 + q2 * q2 + q3 * q3) + \
        (s1 * s1 + s2 * s2 + s3 * s3)
    return x, math.sqrt(norm2) / abs(det)


#: Smallest singular value of ``[[I, -skew(r)], [0, I]]`` with ``|r| = WCP_TO_TCP``, the
#: twist transmission from the WCP to the TCP: ``sqrt(1 + r^2/4) - r/2`` (the singular
#: values of ``[[I, X], [0, I]]`` are ``sqrt(1 + s^2/4) +- s/2`` for those ``s`` of ``X``).
_SIGMA_MIN_SHIFT = 1.0 / (math.sqrt(1.0 + 0.25 * WCP_TO_TCP**2) + 0.5 * WCP_TO_TCP)


def joint_rates(q, twist) -> tuple[list[float], float]:
    """Solve ``J(q) qdot = twist`` (TCP, absolute angles) by the spherical-wrist structure.

    Joints 4..6 turn about axes through the wrist centre (WCP), so at the WCP the Jacobian
    is block lower triangular, ``[[J11, 0], [J21, J22]]`` (``J11`` the arm's linear
    columns, ``J21 = [z0, 0, z1]`` its angular ones, absolute angles; ``J22 = [z3, z4, z5]``
    the wrist axes), and the TCP Jacobian is ``J = [[I, -skew(r)], [0, I]] J_wcp`` with
    ``r = p_tcp - p_wcp`` (thesis 2.1.3). Hence, for ``twist = [v, w]``::

        qd[:3] = J11^-1 (v - w x r),   qd[3:] = J22^-1 (w - J21 qd[:3])

    two 3x3 solves (Cramer's rule) instead of a 6x6 one. The same structure bounds the
    smallest singular value of ``J`` from below without an SVD:
    ``sigma_min(J) >= sigma_min(shift) / ||J_wcp^-1||_F`` and
    ``||J_wcp^-1||_F^2 <= a^2 + b^2 + (a b ||J21||_F)^2`` with ``a = ||J11^-1||_F``,
    ``b = ||J22^-1||_F`` and ``||J21||_F = sqrt(2)``; the bound is reduced by a relative
    1e-9 for rounding. It is within a factor of a few of the true value away from
    singularities and 0 at an exact one.

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.
    twist : sequence of 6 float
        ``[v, w]`` of the TCP in the base frame, m/s and rad/s.

    Returns
    -------
    qdot : list of 6 float
        Joint rates, rad/s (NaN at an exact singularity).
    sigma_lower : float
        A lower bound of the smallest singular value of :func:`jacobian` ``(q)``.

    Raises
    ------
    RoboticsError
        If ``q`` or ``twist`` does not hold 6 values.
    """
    q1, q2, q3, q4, q5, q6 = _q6(q)
    vx, vy, vz, ox, oy, oz = _q6(twist, "twist")
    if _C is not None:
        done = _C.joint_rates(q1, q2, q3, q4, q5, q6, vx, vy, vz, ox, oy, oz)
        if done is not None:
            return done
    core = _fk_core(q1, q2, q3, q4, q5, q6)
    zx, zy, zz, wx, wy, wz, c1, s1, c2, s2 = core[6:16]
    x3x, x3y, x3z, y3x, y3y, z3x, z3y, z3z, c4, s4, s5, c5 = core[16:]
    a1x, a1y = -s1, c1
    ex, ey, ez = _A2 * c1 * s2, _A2 * s1 * s2, _A2 * c2  # o2 - o1
    dx, dy, dz = wx - ex, wy - ey, wz - _D1 - ez  # WCP - o2
    j11 = ((-wy, wx, 0.0), (a1y * ez, -a1x * ez, a1x * ey - a1y * ex),
           (a1y * dz, -a1x * dz, a1x * dy - a1y * dx))
    rx, ry, rz = WCP_TO_TCP * zx, WCP_TO_TCP * zy, WCP_TO_TCP * zz
    v_wcp = (vx - (oy * rz - oz * ry), vy - (oz * rx - ox * rz), vz - (ox * ry - oy * rx))
    arm, a = _solve3(*j11, v_wcp)
    z4 = (s4 * x3x - c4 * y3x, s4 * x3y - c4 * y3y, s4 * x3z)
    z5 = (-c4 * s5 * x3x - s4 * s5 * y3x + c5 * z3x, -c4 * s5 * x3y - s4 * s5 * y3y + c5 * z3y,
          -c4 * s5 * x3z + c5 * z3z)
    w_wrist = (ox - arm[2] * a1x, oy - arm[2] * a1y, oz - arm[0])
    wrist, b = _solve3((z3x, z3y, z3z), z4, z5, w_wrist)
    bound = _SIGMA_MIN_SHIFT * (1.0 - 1e-9) / math.sqrt(a * a + b * b + 2.0 * a * a * b * b)
    return [*arm, *wrist], bound


def joint_torques(q, wrench, point: str = "TCP") -> np.ndarray:
    """Joint torques balancing a wrench at the end effector, ``tau = J(q)^T F`` (thesis 2.1.4).

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.
    wrench : array_like, shape (6,)
        ``[Fx, Fy, Fz, Mx, My, Mz]`` in the base frame, moments about ``point`` (N, N.m).
    point : {"TCP", "S", "6"}
        Point about which the moments are taken.

    Returns
    -------
    numpy.ndarray, shape (6,)
        Torques on the absolute joint variables, N.m (power conjugate to ``qdot``).

    Raises
    ------
    RoboticsError
        If ``wrench`` does not hold 6 values.
    """
    w = np.asarray(wrench, dtype=float)
    if w.shape != (6,):
        raise RoboticsError(f"{ROBOT}: wrench must hold 6 values, got shape {w.shape}")
    return jacobian(q, absolute=True, point=point).T @ w


# --------------------------------------------------------------------------------------------
# Inverse kinematics
# --------------------------------------------------------------------------------------------


def _pose_floats(T) -> tuple[float, ...]:
    """Rotation (row-major) and position of a pose as 12 floats, validated."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise RoboticsError(f"{ROBOT}: T must be a 4x4 homogeneous transform, got shape {T.shape}")
    return _check_rows(T[:3, :].ravel().tolist())


def _check_rows(v) -> tuple[float, ...]:
    """Validate the 12 row-major floats of a pose; return rotation (row-major), position."""
    if not math.isfinite(sum(v)) and not all(math.isfinite(x) for x in v):
        raise RoboticsError(f"{ROBOT}: T must be finite, got {[v[0:4], v[4:8], v[8:12]]}")
    r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz = v
    # Orthonormality of R (columns unit length and mutually orthogonal).
    err = max(
        abs(r11 * r11 + r21 * r21 + r31 * r31 - 1.0),
        abs(r12 * r12 + r22 * r22 + r32 * r32 - 1.0),
        abs(r13 * r13 + r23 * r23 + r33 * r33 - 1.0),
        abs(r11 * r12 + r21 * r22 + r31 * r32),
        abs(r11 * r13 + r21 * r23 + r31 * r33),
        abs(r12 * r13 + r22 * r23 + r32 * r33),
    )
    if err > 1e-6:
        raise RoboticsError(
            f"{ROBOT}: the rotation part of T is not orthonormal (deviation {err:.3g})"
        )
    return r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz


def _arm_solutions(px, py, pz, r13, r23, r33):
    """Joints 1..3 for the WCP of the pose: up to 4 ``(theta1, theta2, theta3)`` triples.

    Raises UnreachablePoseError when the WCP is out of the arm's reach.
    """
    wx, wy, wz = px - WCP_TO_TCP * r13, py - WCP_TO_TCP * r23, pz - WCP_TO_TCP * r33
    r = math.hypot(wx, wy)
    # Arm singularity (thesis 2.1.2): joint 1 free, set to 0 as in the thesis.
    t1 = 0.0 if r < ARM_SINGULAR_TOL else math.atan2(wy, wx)
    c1, s1 = math.cos(t1), math.sin(t1)
    u = c1 * wx + s1 * wy  # the back shoulder sees -u: the same u * u, cg and elbow angles
    v = _D1 - wz  # WCP along frame-1 y axis (y1 = -z0)
    dist2 = u * u + v * v
    cg = (dist2 - _A2_SQ - _L3_SQ) / _TWO_A2_L3
    if cg > 1.0 + 1e-12 or cg < -1.0 - 1e-12:
        dist = math.sqrt(dist2)
        if cg > 1.0:
            why = f"beyond the arm's reach {_A2 + _L3:.6g} m"
        else:
            why = f"inside the arm's minimum reach {abs(_A2 - _L3):.6g} m"
        raise UnreachablePoseError(
            ROBOT,
            (px, py, pz),
            f"the wrist centre [{wx:.6g}, {wy:.6g}, {wz:.6g}] m lies {dist:.6g} m from "
            f"the joint 2 axis, {why}",
        )
    cg = min(1.0, max(-1.0, cg))
    g0 = math.acos(cg)
    e = _A2 + _L3 * cg
    elbows = ((g0, math.atan2(_L3 * math.sin(g0), e)),
              (-g0, math.atan2(_L3 * math.sin(-g0), e))) if g0 > 0.0 else \
        ((g0, math.atan2(_L3 * math.sin(g0), e)),)
    out = []
    for t1_s, base in ((t1, math.atan2(v, u)),
                       (t1 + _PI if t1 <= 0.0 else t1 - _PI, math.atan2(v, -u))):
        for g, k in elbows:
            phi2 = base - k
            out.append((t1_s, phi2 + _HALF_PI, phi2 + g - _BETA3 + _HALF_PI))
    return out


def _wrist_solutions(t1, t3, rot, near45=None):
    """Joints 4..6 for given joints 1 and 3: two ``(theta4, theta5, theta6)`` triples, or one
    at a wrist singularity.

    ``M = R03^T R Rot_z(-tool) = Rot_z(theta4) Rot_y(-theta5) Rot_z(theta6)`` (ZYZ Euler with
    middle angle ``-theta5``). Joint 6 is computed from the residual rotation
    ``Rot_y(theta5) Rot_z(-theta4) M`` rather than from its own atan2, so that near the wrist
    singularity the pose stays exact although joint 4 is ill-conditioned.

    At the singularity (``|sin theta5| < WRIST_SINGULAR_TOL``) joints 4 and 6 turn about the
    same axis and only ``theta4 + theta6`` (for ``theta5 ~ 0``) is determined. The thesis sets
    both to 0, which reproduces the pose only when the required sum is 0. Here the sum is kept
    right: without ``near45`` joint 4 is 0 and joint 6 takes the whole sum; with
    ``near45 = (n4, n6)`` the sum is split so that ``(theta4, theta6)`` is the nearest point
    of the solution line to ``(n4, n6)``.
    """
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rot
    c1, s1, c3, s3 = math.cos(t1), math.sin(t1), math.cos(t3), math.sin(t3)
    # R03 rows are its columns transposed: x3, y3, z3 (y3 has a zero z).
    ax, ay, az = c1 * s3, s1 * s3, c3
    bx, by, bz = s1, -c1, 0.0
    cx, cy, cz = c1 * c3, s1 * c3, -s3
    # B = R03^T R, then M = B Rot_z(-tool): M[:,0] = ct B0 - st B1 (M[:,1] is not needed).
    m11 = _CT * (ax * r11 + ay * r21 + az * r31) - _ST * (ax * r12 + ay * r22 + az * r32)
    m21 = _CT * (bx * r11 + by * r21 + bz * r31) - _ST * (bx * r12 + by * r22 + bz * r32)
    m31 = _CT * (cx * r11 + cy * r21 + cz * r31) - _ST * (cx * r12 + cy * r22 + cz * r32)
    m13 = ax * r13 + ay * r23 + az * r33
    m23 = bx * r13 + by * r23 + bz * r33
    m33 = cx * r13 + cy * r23 + cz * r33
    s5a = math.hypot(m13, m23)
    t5 = math.atan2(s5a, m33)  # in [0, pi]
    if s5a < WRIST_SINGULAR_TOL:
        if m33 > 0.0:  # theta5 ~ 0: M = Rot_z(theta4 + theta6)
            total = math.atan2(m21, m11)
            sign = 1.0
        else:  # theta5 ~ pi: M = Rot_z(theta4 - theta6) Rot_y(pi)
            total = math.atan2(-m21, -m11)
            sign = -1.0
        if near45 is None:
            t4 = 0.0
        else:
            n4, n6 = near45
            target = n4 + sign * n6
            total += _TWO_PI * round((target - total) / _TWO_PI)
            t4 = n4 + 0.5 * (total - target)
        return [(t4, t5, _residual_t6(m11, m21, m31, t4, t5))]
    # theta5 > 0 branch: m13 = -c4 s5, m23 = -s4 s5.
    t4 = math.atan2(-m23, -m13)
    t6 = _residual_t6(m11, m21, m31, t4, t5)
    t4f = t4 - _PI if t4 > 0.0 else t4 + _PI
    t6f = t6 - _PI if t6 > 0.0 else t6 + _PI
    return [(t4, t5, t6), (t4f, -t5, t6f)]


def _residual_t6(m11, m21, m31, t4, t5):
    """Joint 6 from ``Rot_y(theta5) Rot_z(-theta4) M = Rot_z(theta6)`` (first column of M)."""
    c4, s4, c5, s5 = math.cos(t4), math.sin(t4), math.cos(t5), math.sin(t5)
    a00 = c4 * m11 + s4 * m21
    a10 = -s4 * m11 + c4 * m21
    return math.atan2(a10, c5 * a00 + s5 * m31)


def _limit_lists(limits) -> tuple[list[float], list[float]]:
    """Joint limits as two lists of 6 floats (cached for the default limits)."""
    if limits is JOINT_LIMITS:
        return _DEFAULT_LIMIT_LISTS
    lower, upper = (np.asarray(lim, dtype=float).ravel().tolist() for lim in limits)
    if len(lower) != 6 or len(upper) != 6:
        raise RoboticsError(f"{ROBOT}: limits must be two arrays of 6 values")
    return lower, upper


def _fit(value, near, lo, hi):
    """``value + 2 pi k`` nearest to ``near`` within ``[lo, hi]`` (slack ``_LIMIT_SLACK``,
    clipped onto the limit); None when no ``k`` fits."""
    v = value + _TWO_PI * round((near - value) / _TWO_PI)
    if lo <= v <= hi:
        return v
    kmin = math.ceil((lo - _LIMIT_SLACK - value) / _TWO_PI)
    kmax = math.floor((hi + _LIMIT_SLACK - value) / _TWO_PI)
    if kmin > kmax:
        return None
    k = min(kmax, max(kmin, round((near - value) / _TWO_PI)))
    return min(hi, max(lo, value + _TWO_PI * k))


def _solutions(T, near, limits):
    """All IK solutions as lists of floats, wrapped toward ``near`` and within ``limits``.

    Returns ``(solutions, n_raw, rejected)`` where ``rejected`` names the first limit
    violation met.
    """
    return _solutions_of(_pose_floats(T), near, limits)


def _solutions_of(pose, near, limits):
    """:func:`_solutions` of a validated pose ``(r11, ..., r33, px, py, pz)``."""
    r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz = pose
    rot = (r11, r12, r13, r21, r22, r23, r31, r32, r33)
    near45 = None if near is None else (near[3], near[5])
    raw = []
    for t1, t2, t3 in _arm_solutions(px, py, pz, r13, r23, r33):
        for t4, t5, t6 in _wrist_solutions(t1, t3, rot, near45):
            raw.append((t1, t2, t3, t4, t5, t6))
    if limits is None:
        lower = upper = None
    else:
        lower, upper = _limit_lists(limits)
    ref = near if near is not None else (0.0,) * 6
    out, rejected = [], None
    for sol in raw:
        fitted = []
        for i, v in enumerate(sol):
            if lower is None:
                fitted.append(v + _TWO_PI * round((ref[i] - v) / _TWO_PI))
                continue
            f = _fit(v, ref[i], lower[i], upper[i])
            if f is None:
                rejected = rejected or (
                    f"joint {i + 1} = {math.degrees(v):.4f} deg outside "
                    f"[{math.degrees(lower[i]):.1f}, {math.degrees(upper[i]):.1f}] deg"
                )
                break
            fitted.append(f)
        else:
            out.append(fitted)
    return out, len(raw), rejected


def ik_all(T, limits=JOINT_LIMITS) -> list[np.ndarray]:
    """Every joint solution of a TCP pose, closed form (thesis 2.1.2).

    The WCP ``p - 0.491 m * z_tcp`` fixes joints 1..3 (shoulder front/back times elbow
    up/down), then the wrist (joints 4..6) gives the orientation, with and without the wrist
    flip ``(theta4 + pi, -theta5, theta6 + pi)``: up to 8 solutions. Angles are reported in
    ``[-pi, pi]`` where the limits allow, else shifted by ``2 pi`` into them.

    Singularities: arm (WCP within :data:`ARM_SINGULAR_TOL` of the joint 1 axis): joint 1 is
    set to 0 as in the thesis; wrist (``|sin theta5| < WRIST_SINGULAR_TOL``): joint 4 is set to
    0 and joint 6 takes the whole rotation about the aligned axes (the thesis sets both to 0,
    which misses the pose unless that rotation is 0), and the flip is not listed twice.

    Parameters
    ----------
    T : array_like, shape (4, 4)
        TCP pose in the IRB 2000 base frame (m).
    limits : tuple of two array_like, shape (6,), or None
        Joint limits; solutions outside are dropped. None keeps every solution.

    Returns
    -------
    list of numpy.ndarray, each shape (6,)
        Possibly empty when every solution violates the limits.

    Raises
    ------
    UnreachablePoseError
        When the wrist centre is out of the arm's reach.
    RoboticsError
        When ``T`` is not a finite 4x4 transform with an orthonormal rotation.
    """
    sols, _, _ = _solutions(T, None, limits)
    return [np.array(s) for s in sols]


def ik(T, q_near, limits=JOINT_LIMITS) -> np.ndarray:
    """The IK solution of a TCP pose nearest to ``q_near`` (thesis 2.1.2).

    All solutions of :func:`ik_all` are formed; each joint angle is shifted by a multiple of
    ``2 pi`` toward ``q_near`` as far as the joint limits allow (joints 4 and 6 span more than
    one turn), and the solution with the smallest Euclidean joint-space distance
    ``||q - q_near||`` is returned. At a wrist singularity the split of the free rotation
    between joints 4 and 6 is the one nearest to ``q_near`` (see :func:`ik_all`). At an arm
    singularity (wrist centre within :data:`ARM_SINGULAR_TOL` of the joint 1 axis) joint 1
    is set to 0 as in the thesis (2.1.2), not to ``q_near[0]``: the solution is exact but
    joints 1, 4 and 6 may jump although ``q_near`` itself solves the pose.

    Parameters
    ----------
    T : array_like, shape (4, 4)
        TCP pose in the IRB 2000 base frame (m).
    q_near : array_like, shape (6,)
        Reference configuration, usually the current joint angles (rad).
    limits : tuple of two array_like, shape (6,), or None
        Joint limits (:data:`JOINT_LIMITS` by default); None disables them.

    Returns
    -------
    numpy.ndarray, shape (6,)

    Raises
    ------
    UnreachablePoseError
        When the wrist centre is out of reach, or when every solution violates the limits.
    RoboticsError
        When ``T`` or ``q_near`` is malformed.
    """
    near = _q6(q_near, "q_near")
    return np.array(_nearest(_pose_floats(T), near, limits))


def ik_rows(rows, q_near, limits=JOINT_LIMITS, check: bool = True) -> list[float]:
    """:func:`ik` of a pose given as plain floats, returning plain floats (hot paths).

    Parameters
    ----------
    rows : sequence of 12 float
        The top three rows of the TCP pose, row-major (as :func:`fk_rows` returns them).
    q_near : sequence of 6 float
        Reference configuration, rad.
    limits : tuple of two array_like, shape (6,), or None
        As in :func:`ik`.
    check : bool, optional
        Validate ``rows`` (12 finite values, orthonormal rotation) and ``q_near``. False
        skips it for a caller whose pose is a product of rotations by construction and
        whose ``q_near`` is a list of 6 floats (the result is the same).

    Returns
    -------
    list of 6 float
        The same solution as ``ik``.

    Raises
    ------
    UnreachablePoseError, RoboticsError
        As :func:`ik`.
    """
    if not check:
        r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz = rows
        return _nearest((r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz), q_near,
                        limits)
    if len(rows) != 12:
        raise RoboticsError(f"{ROBOT}: rows must hold the 12 values of a pose's top three "
                            f"rows, got {len(rows)}")
    near = _q6(q_near, "q_near")
    return _nearest(_check_rows(list(rows)), near, limits)


def _wrapped_gap2(values, near, start: int) -> float:
    """Squared distance of ``values`` (joints ``start``..) from ``near`` after the free
    ``2 pi`` shift of each toward it: a lower bound of the distance :func:`_fit` gives."""
    total = 0.0
    for i, v in enumerate(values, start):
        d = v + _TWO_PI * round((near[i] - v) / _TWO_PI) - near[i]
        total += d * d
    return total


def _nearest(pose, near, limits) -> list[float]:
    """The solution of a validated pose nearest to ``near`` (see :func:`ik`): that of
    the compiled module when it answers, else :func:`_nearest_py`."""
    if _C is not None:
        lower, upper = (None, None) if limits is None else _limit_lists(limits)
        best = _C.nearest(pose, near, lower, upper)
        if best is not None:
            return best
    return _nearest_py(pose, near, limits)


def _nearest_py(pose, near, limits) -> list[float]:
    """The solution of a validated pose nearest to ``near`` (see :func:`ik`).

    Branch and bound over the solutions of :func:`_solutions_of`, with the same result:
    the arm solutions are visited by increasing lower bound of their distance (joints
    1..3 shifted freely by ``2 pi``), the wrist solutions of an arm solution only while
    that bound can still beat the best distance found, and the limit fit only for a
    solution whose free-shift distance can; ties keep the first solution in the order
    of :func:`_solutions_of`. The bounds are relaxed by 1e-6 rad for the clipping slack
    of :func:`_fit`. When no solution fits the limits, the complete enumeration names
    the first violation.

    The arithmetic is that of :func:`_wrapped_gap2` and :func:`_fit`, shared instead of
    repeated: each angle is shifted toward ``near`` once, the arm's partial sum of
    squares is continued by the wrist terms (the same left-to-right sum), and a solution
    whose shifted angles are all within the limits is its own fit, with that sum as its
    distance; only an angle outside its limits goes through :func:`_fit`.
    """
    r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz = pose
    rot = (r11, r12, r13, r21, r22, r23, r31, r32, r33)
    if limits is None:
        lower = upper = None
    else:
        lower, upper = _limit_lists(limits)
        lo1, lo2, lo3, lo4, lo5, lo6 = lower
        hi1, hi2, hi3, hi4, hi5, hi6 = upper
    n1, n2, n3, n4, n5, n6 = near
    tau = _TWO_PI
    order = []
    for a, (t1, t2, t3) in enumerate(_arm_solutions(px, py, pz, r13, r23, r33)):
        w1 = t1 + tau * round((n1 - t1) / tau)
        w2 = t2 + tau * round((n2 - t2) / tau)
        w3 = t3 + tau * round((n3 - t3) / tau)
        d1, d2, d3 = w1 - n1, w2 - n2, w3 - n3
        order.append((d1 * d1 + d2 * d2 + d3 * d3, a, t1, t2, t3, w1, w2, w3))
    order.sort()
    best, best_key, best_gap = None, None, math.inf
    near45 = (n4, n6)
    for gap2, a, t1, t2, t3, w1, w2, w3 in order:
        if math.sqrt(gap2) - 1e-6 > best_gap:
            break
        for w, (t4, t5, t6) in enumerate(_wrist_solutions(t1, t3, rot, near45)):
            w4 = t4 + tau * round((n4 - t4) / tau)
            w5 = t5 + tau * round((n5 - t5) / tau)
            w6 = t6 + tau * round((n6 - t6) / tau)
            d4, d5, d6 = w4 - n4, w5 - n5, w6 - n6
            d = gap2 + d4 * d4 + d5 * d5 + d6 * d6
            if math.sqrt(d) - 1e-6 > best_gap:
                continue
            fitted = [w1, w2, w3, w4, w5, w6]
            if lower is not None and not (
                    lo1 <= w1 <= hi1 and lo2 <= w2 <= hi2 and lo3 <= w3 <= hi3
                    and lo4 <= w4 <= hi4 and lo5 <= w5 <= hi5 and lo6 <= w6 <= hi6):
                sol = (t1, t2, t3, t4, t5, t6)
                refit = False
                for i in range(6):
                    if not lower[i] <= fitted[i] <= upper[i]:
                        fitted[i] = _fit(sol[i], near[i], lower[i], upper[i])
                        refit = True
                if refit:
                    if None in fitted:
                        continue
                    d = _distance2(fitted, near)
            if best_key is None or (d, a, w) < best_key:
                best, best_key, best_gap = fitted, (d, a, w), math.sqrt(d)
    if best is not None:
        return best
    return _nearest_exhaustive(pose, near, limits)


def _distance2(q, near) -> float:
    """``sum((a - b)^2)`` added left to right (plain additions, as the compiled kernel does:
    ``sum()`` of floats compensates its rounding from Python 3.12 on)."""
    total = 0.0
    for a, b in zip(q, near, strict=True):
        total += (a - b) * (a - b)
    return total


def _nearest_exhaustive(pose, near, limits) -> list[float]:
    """:func:`_nearest` by complete enumeration (the reference; names a limit violation)."""
    sols, n_raw, rejected = _solutions_of(pose, near, limits)
    if not sols:
        raise UnreachablePoseError(
            ROBOT, pose[9:], f"all {n_raw} solutions violate the joint limits (first: "
            f"{rejected})"
        )
    best, best_d = None, math.inf
    for s in sols:
        d = _distance2(s, near)
        if d < best_d:
            best, best_d = s, d
    return best


# --------------------------------------------------------------------------------------------
# Reference implementations: the generic numpy DH chain (tests and benchmark baseline)
# --------------------------------------------------------------------------------------------


def _dh_matrix(a: float, alpha: float, d: float, phi: float) -> np.ndarray:
    """``Rot_z(phi) Trans_z(d) Trans_x(a) Rot_x(alpha)`` (thesis 2.1.1)."""
    cp, sp = np.cos(phi), np.sin(phi)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [cp, -sp * ca, sp * sa, a * cp],
            [sp, cp * ca, -cp * sa, a * sp],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_frames_numpy(q) -> list[np.ndarray]:
    """Frames 1..6, S, TCP by multiplying the 8 DH matrices of Table 2.1 (numpy reference).

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint angles, rad.

    Returns
    -------
    list of numpy.ndarray, 8 arrays of shape (4, 4)
    """
    qv = np.asarray(_q6(q))
    T = np.eye(4)
    frames = []
    for row in DH:
        phi = row.offset + float(np.dot(row.q_coeffs, qv))
        T = T @ _dh_matrix(row.a, row.alpha, row.d, phi)
        frames.append(T)
    return frames


def fk_numpy(q) -> np.ndarray:
    """Base -> TCP by the generic numpy DH chain (reference for :func:`fk`)."""
    return fk_frames_numpy(q)[-1]


def jacobian_numpy(q, absolute: bool = True, point: str = "TCP") -> np.ndarray:
    """Geometric Jacobian from the numpy frames (reference for :func:`jacobian`).

    Columns ``[z_{i-1} x (o_p - o_{i-1}); z_{i-1}]``, then column 2 := J2 - J3 for absolute
    angles (thesis 2.1.3).
    """
    index = {"6": 5, "S": 6, "TCP": 7}
    _check_point(point)
    frames = [np.eye(4)] + fk_frames_numpy(q)
    p = frames[index[point] + 1][:3, 3]
    J = np.empty((6, 6))
    for i in range(6):
        z, o = frames[i][:3, 2], frames[i][:3, 3]
        J[:3, i] = np.cross(z, p - o)
        J[3:, i] = z
    if absolute:
        J[:, 1] = J[:, 1] - J[:, 2]
    return J


def ik_all_numpy(T) -> list[np.ndarray]:
    """All IK solutions with numpy arithmetic, no limits (reference for :func:`ik_all`).

    Same method as :func:`ik_all`: WCP, planar two-link arm in frame 1, ZYZ wrist; the wrist
    singularity is not treated specially (joint 4 comes from atan2 of the tiny terms).
    """
    T = np.asarray(T, dtype=float)
    R, p = T[:3, :3], T[:3, 3]
    w = p - WCP_TO_TCP * R[:, 2]
    t1 = np.arctan2(w[1], w[0])
    u0 = np.hypot(w[0], w[1])
    v = _D1 - w[2]
    sols = []
    rz_tool = np.array([[_CT, _ST, 0.0], [-_ST, _CT, 0.0], [0.0, 0.0, 1.0]])  # Rot_z(-tool)
    for t1_s, u in ((t1, u0), (t1 - np.sign(t1 or 1.0) * np.pi, -u0)):
        cg = (u * u + v * v - _A2**2 - _L3**2) / (2 * _A2 * _L3)
        if abs(cg) > 1.0:
            raise UnreachablePoseError(ROBOT, p, "wrist centre out of reach")
        for g in (np.arccos(cg), -np.arccos(cg)):
            phi2 = np.arctan2(v, u) - np.arctan2(_L3 * np.sin(g), _A2 + _L3 * np.cos(g))
            t2, t3 = phi2 + np.pi / 2, phi2 + g - _BETA3 + np.pi / 2
            R03 = fk_frames_numpy([t1_s, t2, t3, 0.0, 0.0, 0.0])[2][:3, :3]
            M = R03.T @ R @ rz_tool
            t5 = np.arctan2(np.hypot(M[0, 2], M[1, 2]), M[2, 2])
            t4 = np.arctan2(-M[1, 2], -M[0, 2])
            t6 = np.arctan2(-M[2, 1], M[2, 0])
            sols.append(np.array([t1_s, t2, t3, t4, t5, t6]))
            t4f = t4 - np.pi if t4 > 0 else t4 + np.pi
            t6f = t6 - np.pi if t6 > 0 else t6 + np.pi
            sols.append(np.array([t1_s, t2, t3, t4f, -t5, t6f]))
    return sols


# --------------------------------------------------------------------------------------------
# The compiled per-step kernels (robotics/_kernels.c, see robotics.compiled)
# --------------------------------------------------------------------------------------------


def _compiled():
    """``robotics._kernels`` configured with this module's constants, or None. It makes
    :func:`_rows_at`, :func:`joint_rates` and :func:`_nearest` (so :func:`fk`,
    :func:`fk_sensor`, :func:`fk_rows`, :func:`ik`, :func:`ik_rows` and the controllers'
    chain) with the same bits."""
    kernels = compiled.module()
    if kernels is not None:
        kernels.configure_irb2000({
            "A2": _A2, "A3": _A3, "D1": _D1, "D4": _D4, "TOOL_ROT": _TOOL_ROT,
            "WCP_TO_TCP": WCP_TO_TCP, "A2_SQ": _A2_SQ, "L3": _L3, "L3_SQ": _L3_SQ,
            "TWO_A2_L3": _TWO_A2_L3, "BETA3": _BETA3, "HALF_PI": _HALF_PI, "PI": _PI,
            "TWO_PI": _TWO_PI, "CT": _CT, "ST": _ST, "ARM_SINGULAR_TOL": ARM_SINGULAR_TOL,
            "WRIST_SINGULAR_TOL": WRIST_SINGULAR_TOL, "LIMIT_SLACK": _LIMIT_SLACK,
            "SIGMA_MIN_SHIFT": _SIGMA_MIN_SHIFT,
        }, math.hypot)
    return kernels


_C = _compiled()
