"""Rotations, transforms, quaternions, wrench/twist transmission (thesis 2.1.1, 2.1.3, 2.1.4).

Conventions
-----------
* A transform ``T_ab`` (4x4) is the pose of frame *b* expressed in frame *a*:
  ``p_a = T_ab @ [p_b, 1]``. Its rotation is ``R_ab`` and its translation ``p_ab``
  (the origin of *b* in *a*).
* Quaternions are ``[w, x, y, z]`` (the thesis' ``u, v1, v2, v3``), unit norm,
  returned with ``w >= 0``.
* Twists are ``[v, w]`` (linear velocity of the frame origin, angular velocity),
  wrenches ``[F, M]`` (force, moment about the frame origin), both 6-vectors.
"""

from __future__ import annotations

import math

import numpy as np

from robotics import compiled
from robotics.errors import RoboticsError

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "transform",
    "inv_transform",
    "skew",
    "quat_from_rot",
    "quat_from_rows",
    "rot_from_quat",
    "rows_from_quat",
    "rotvec_from_rot",
    "rotvec_from_rows",
    "rot_from_rotvec",
    "rows_from_rotvec",
    "orientation_error",
    "pose_error",
    "velocity_transmission",
    "wrench_transmission",
]


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by ``a`` rad (the thesis' ``D_x``)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by ``a`` rad (the thesis' ``D_y``)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by ``a`` rad (the thesis' ``D_z``)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def transform(R, p) -> np.ndarray:
    """Homogeneous 4x4 transform from a rotation ``R`` (3x3) and a translation ``p`` (3)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def inv_transform(T) -> np.ndarray:
    """Inverse of a homogeneous transform, using ``R^T`` (no general matrix inverse)."""
    T = np.asarray(T, dtype=float)
    R = T[:3, :3]
    Ti = np.eye(4)
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ T[:3, 3]
    return Ti


def skew(p) -> np.ndarray:
    """Cross-product matrix ``P x`` of a 3-vector (thesis 2.1.3): ``skew(p) @ v == cross(p, v)``."""
    x, y, z = float(p[0]), float(p[1]), float(p[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def quat_from_rot(R) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` of a rotation matrix, ``w >= 0``.

    The thesis (2.1.1) takes all four components from square roots of the diagonal
    and the signs from the off-diagonal terms; that loses accuracy near 180 deg
    where ``w`` and two of the signs vanish. This uses Shepperd's method instead:
    the largest of ``w, |x|, |y|, |z|`` is taken from the diagonal and the other
    three from the off-diagonal terms, which is accurate for every rotation.
    """
    return np.array(quat_from_rows(np.asarray(R, dtype=float)[:3, :3].ravel().tolist()))


def quat_from_rows(rot) -> tuple[float, float, float, float]:
    """:func:`quat_from_rot` of a rotation given as 9 plain floats, row-major.

    Parameters
    ----------
    rot : sequence of 9 float
        ``(r11, r12, r13, r21, r22, r23, r31, r32, r33)``.

    Returns
    -------
    tuple of 4 float
        ``(w, x, y, z)``, unit norm, ``w >= 0`` (the same numbers as ``quat_from_rot``).
    """
    if _C is not None:
        done = _C.quat_from_rows(rot)
        if done is not None:
            return done
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rot
    tr = r11 + r22 + r33
    if tr >= r11 and tr >= r22 and tr >= r33:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        w, x, y, z = 0.25 * s, (r32 - r23) / s, (r13 - r31) / s, (r21 - r12) / s
    elif r11 >= r22 and r11 >= r33:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r22 - r33, 0.0))
        w, x, y, z = (r32 - r23) / s, 0.25 * s, (r12 + r21) / s, (r13 + r31) / s
    elif r22 >= r33:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r11 - r33, 0.0))
        w, x, y, z = (r13 - r31) / s, (r12 + r21) / s, 0.25 * s, (r23 + r32) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r33 - r11 - r22, 0.0))
        w, x, y, z = (r21 - r12) / s, (r13 + r31) / s, (r23 + r32) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (-w, -x, -y, -z) if w < 0.0 else (w, x, y, z)


def rot_from_quat(q) -> np.ndarray:
    """Rotation matrix of a quaternion ``[w, x, y, z]`` (thesis 2.1.1).

    The quaternion is normalized first; a zero quaternion raises :class:`RoboticsError`.
    """
    r = rows_from_quat(q)
    return np.array([r[0:3], r[3:6], r[6:9]])


def rows_from_quat(q) -> tuple[float, ...]:
    """:func:`rot_from_quat` as 9 plain floats, row-major (thesis 2.1.1).

    Parameters
    ----------
    q : sequence of 4 float
        ``[w, x, y, z]``, normalized here.

    Returns
    -------
    tuple of 9 float
        ``(r11, r12, r13, r21, r22, r23, r31, r32, r33)``.

    Raises
    ------
    RoboticsError
        For a zero quaternion (norm below 1e-12).
    """
    if _C is not None:
        done = _C.rows_from_quat(q)
        if done is not None:
            return done
    w, x, y, z = map(float, q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 1e-12:
        raise RoboticsError(f"quaternion {list(q)} has zero norm and describes no rotation")
    w, x, y, z = w / n, x / n, y / n, z / n
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))  # fmt: skip


def rotvec_from_rot(R) -> np.ndarray:
    """Rotation vector (axis times angle, angle in [0, pi]) of a rotation matrix.

    Computed from the quaternion, so it stays accurate near 0 and near 180 deg.
    """
    return np.array(rotvec_from_rows(np.asarray(R, dtype=float)[:3, :3].ravel().tolist()))


def rotvec_from_rows(rot) -> tuple[float, float, float]:
    """:func:`rotvec_from_rot` of a rotation given as 9 plain floats, row-major."""
    w, x, y, z = quat_from_rows(rot)
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-15:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    f = 2.0 * math.atan2(s, w) / s
    return (x * f, y * f, z * f)


def rot_from_rotvec(r) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues' formula)."""
    v = rows_from_rotvec(np.asarray(r, dtype=float).ravel().tolist())
    return np.array([v[0:3], v[3:6], v[6:9]])


def rows_from_rotvec(r) -> tuple[float, ...]:
    """:func:`rot_from_rotvec` as 9 plain floats, row-major.

    ``R = I + sin(a) K + (1 - cos(a)) K^2`` with ``K`` the cross-product matrix of the
    unit axis (Rodrigues); below 1e-12 rad ``R = I + skew(r)``.

    Parameters
    ----------
    r : sequence of 3 float
        Rotation vector, rad.

    Returns
    -------
    tuple of 9 float
        ``(r11, r12, r13, r21, r22, r23, r31, r32, r33)``.
    """
    rx, ry, rz = map(float, r)
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return (1.0, -rz, ry, rz, 1.0, -rx, -ry, rx, 1.0)
    x, y, z = rx / angle, ry / angle, rz / angle
    s, c = math.sin(angle), 1.0 - math.cos(angle)
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    return (1.0 + c * (-yy - zz), -s * z + c * xy, s * y + c * xz,
            s * z + c * xy, 1.0 + c * (-xx - zz), -s * x + c * yz,
            -s * y + c * xz, s * x + c * yz, 1.0 + c * (-xx - yy))  # fmt: skip


def orientation_error(R_desired, R_actual) -> np.ndarray:
    """Rotation vector, in the actual frame, that turns ``R_actual`` into ``R_desired``.

    ``R_desired = R_actual @ rot_from_rotvec(e)``. For small errors the components are
    the small rotation angles about the actual frame's x, y and z axes.
    """
    R_rel = np.asarray(R_actual, dtype=float).T @ np.asarray(R_desired, dtype=float)
    return rotvec_from_rot(R_rel)


def pose_error(T_desired, T_actual) -> np.ndarray:
    """Pose error ``[dp, dphi]`` of ``T_desired`` relative to ``T_actual``, in the actual frame.

    ``dp`` is the position of the desired origin in the actual frame and ``dphi`` the
    :func:`orientation_error`.
    """
    Ta = np.asarray(T_actual, dtype=float)
    Td = np.asarray(T_desired, dtype=float)
    R = Ta[:3, :3]
    dp = R.T @ (Td[:3, 3] - Ta[:3, 3])
    return np.concatenate([dp, orientation_error(Td[:3, :3], R)])


def velocity_transmission(T_ab) -> np.ndarray:
    """6x6 matrix taking a rigid-body twist given in frame *a* to frame *b* (thesis 2.1.3).

    ``twist_b = velocity_transmission(T_ab) @ twist_a`` where both twists describe the
    same rigid-body motion, ``twist_a = [v, w]`` with ``v`` the velocity of the point at
    the origin of *a*, in *a* coordinates, and likewise for *b* (Craig):
    ``w_b = R^T w_a`` and ``v_b = R^T (v_a + w_a x p_ab)``.
    """
    T_ab = np.asarray(T_ab, dtype=float)
    Rt = T_ab[:3, :3].T
    J = np.zeros((6, 6))
    J[:3, :3] = Rt
    J[:3, 3:] = -Rt @ skew(T_ab[:3, 3])
    J[3:, 3:] = Rt
    return J


def wrench_transmission(T_ab) -> np.ndarray:
    """6x6 matrix taking a wrench given in frame *b* to frame *a* (thesis 2.1.4).

    ``wrench_a = wrench_transmission(T_ab) @ wrench_b`` with ``F_a = R F_b`` and
    ``M_a = R M_b + p_ab x (R F_b)``: the same force system, moments taken about the
    origin of *a*. It is the transpose of :func:`velocity_transmission`, so
    ``wrench_a . twist_a == wrench_b . twist_b``.

    The thesis (2.1.3, after Craig) calls this very matrix, ``[[R, 0], [P x R, R]]``,
    the Jacobian for *velocity* transmission: it is one for twists ordered ``[w, v]``.
    With wrenches ordered ``[F, M]`` and twists ``[v, w]``, as here, it transmits
    wrenches, and its transpose, the thesis' force Jacobian of 2.1.4, is
    :func:`velocity_transmission` (twists ``[v, w]``).
    """
    T_ab = np.asarray(T_ab, dtype=float)
    R = T_ab[:3, :3]
    J = np.zeros((6, 6))
    J[:3, :3] = R
    J[3:, :3] = skew(T_ab[:3, 3]) @ R
    J[3:, 3:] = R
    return J


#: The compiled :func:`quat_from_rows` and :func:`rows_from_quat` (the same bits), or None
#: (:mod:`robotics.compiled`).
_C = compiled.module()
