"""End-effector gravity, beam contact and the JR3 sensor reading (thesis 5.2, 5.3, 5.4).

Frames and sign conventions
---------------------------
* ``base``: the IRB 2000 base frame. Its z axis is world z, pointing up, so gravity is
  ``[0, 0, -g]`` there (the base is only turned about z, thesis 1.2.5).
* ``sensor``: the JR3 frame of the IRB 2000 wrist. ``R_base_sensor`` is its rotation in
  the base frame.
* ``tcp`` (the contact frame): the IRB 2000 TCP, the gripper that holds the beam.
* ``beam end``: the desired pose of the IRB 2000 TCP carried by the beam, 1.0 m along the
  IRB 6 tool x axis and turned by the grasp rotation of thesis 5.1
  (:data:`robotics.cell.BEAM_LENGTH`, :data:`robotics.cell.GRASP_ROTATION`).

**Every wrench here is a wrench acting ON the IRB 2000 end-effector** (gripper plus
everything beyond the JR3), ``[Fx, Fy, Fz, Mx, My, Mz]`` in N and N.m, moments about the
origin of the frame it is expressed in. The JR3 reads the sum of those wrenches, moved to
the sensor frame by force transmission (thesis 2.1.4), plus its offsets:

``reading = gravity_wrench_sensor + to_sensor_frame(contact wrench) + offsets``.

* Gravity (5.3): the weight ``m g`` pulls the end-effector down at its COG. When the tool
  hangs straight below the sensor (sensor z pointing down, ``R_base_sensor = D_x(pi)``)
  the JR3 reads ``Fz = +m g = +54.58 N`` and, from the thesis COG ``x`` offset of
  10.8 mm, ``My = -cog_x m g = -0.590 N.m``.
* Contact (5.4): the displacement ``dX = [dx, dy, dz, dgamma, dbeta, dalpha]`` is the pose
  of the beam end relative to the TCP, in the TCP frame: ``dx, dy, dz`` the beam-end
  position and ``dgamma, dbeta, dalpha`` the small rotations about the TCP x, y, z axes
  that turn the TCP onto the beam end (:func:`robotics.frames.pose_error`). The beam is a
  spring-damper between the beam end and the gripper, ``F = K dX + D dX_dot``,
  ``M = K_rot dphi``: **the beam pulls the gripper towards the beam end**. A gripper
  displaced by +d along its own x axis away from the beam end sees ``dx = -d`` and the
  force ``Fx = -K d``; a gripper turned by +a about its own z axis sees ``dalpha = -a``
  and ``Mz = -K_rot a``.

The functions are called every control step: they work on plain floats and small arrays.
"""

from __future__ import annotations

import math

import numpy as np

from robotics import compiled
from robotics.cell import BEAM_LENGTH, GRASP_ROTATION
from robotics.errors import RoboticsError
from robotics.frames import rotvec_from_rot, rotvec_from_rows, rows_from_quat

__all__ = [
    "G",
    "EE_MASS",
    "EE_COG",
    "SENSOR_OFFSETS",
    "CONTACT_K",
    "CONTACT_D",
    "CONTACT_K_ROT",
    "JR3_FORCE_RANGE",
    "JR3_TORQUE_RANGE",
    "gravity_wrench_sensor",
    "gravity_wrench_sensor_floats",
    "compensate_gravity",
    "beam_end_pose",
    "contact_displacement",
    "contact_displacement_floats",
    "beam_displacement_floats",
    "spring_damper_wrench",
    "contact_wrench",
    "to_sensor_frame",
    "to_sensor_frame_floats",
    "to_contact_frame",
    "saturate",
    "sensor_reading",
]

#: Gravitational acceleration, m/s^2 (thesis 5.2: g = 9.81).
G = 9.81
#: Mass of the IRB 2000 end-effector beyond the JR3, kg (thesis 5.2: 5.564 kg, weight 54.58 N).
EE_MASS = 5.564
#: Centre of gravity of the end-effector in the sensor frame, m
#: (thesis 5.2: [10.8151 0 136.3124] mm).
EE_COG = np.array([0.0108151, 0.0, 0.1363124])
#: JR3 offsets added to every reading, N and N.m
#: (thesis 5.2: [39.3229 -39.6195 0] N and [6318.82 4388.85 -443.42] N.mm).
SENSOR_OFFSETS = np.array([39.3229, -39.6195, 0.0, 6.31882, 4.38885, -0.44342])
#: Translational beam stiffness, N/m (thesis 5.4: 4 N/mm).
CONTACT_K = 4000.0
#: Translational beam damping, N.s/m (thesis 5.4: 0.1 N.s/mm).
CONTACT_D = 100.0
#: Rotational beam stiffness, N.m/rad (thesis 5.4: 1e6 N.mm/rad).
CONTACT_K_ROT = 1000.0
#: JR3 100M40A force range, N (thesis 1.2.3: 400 N).
JR3_FORCE_RANGE = 400.0
#: JR3 100M40A torque range, N.m (thesis 1.2.3: 40 N.m).
JR3_TORQUE_RANGE = 40.0


def _vec(x, n: int, name: str) -> np.ndarray:
    """Validate a finite float vector of length ``n``."""
    x = np.asarray(x, dtype=float)
    if x.shape != (n,):
        raise RoboticsError(f"{name} must have shape ({n},), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise RoboticsError(f"{name} must be finite, got {x.tolist()}")
    return x


def _transform(T, name: str) -> np.ndarray:
    """Validate a finite 4x4 homogeneous transform."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise RoboticsError(f"{name} must be a finite 4x4 transform, got shape {T.shape}")
    return T


def _cross(a, b) -> tuple[float, float, float]:
    """Cross product of two 3-sequences as plain floats."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def gravity_wrench_sensor(R_base_sensor, mass: float = EE_MASS, cog=EE_COG, g: float = G):
    """Wrench of the end-effector weight on the JR3, in the sensor frame (thesis 5.3).

    The weight ``[0, 0, -m g]`` (IRB 2000 base frame) acts at the COG; moved to the
    sensor frame by force transmission: ``F = R^T [0, 0, -m g]``, ``M = cog x F``.

    Parameters
    ----------
    R_base_sensor : array_like, shape (3, 3)
        Rotation of the sensor frame in the IRB 2000 base frame.
    mass : float, optional
        End-effector mass, kg.
    cog : array_like, shape (3,), optional
        Centre of gravity in the sensor frame, m.
    g : float, optional
        Gravitational acceleration, m/s^2.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``[Fx, Fy, Fz, Mx, My, Mz]`` in N and N.m, what the JR3 reads from gravity
        alone (no offsets). Sign: see the module docstring (tool hanging: ``Fz = +m g``).

    Raises
    ------
    RoboticsError
        If ``R_base_sensor`` is not 3x3 or ``cog`` not a 3-vector.
    """
    R = np.asarray(R_base_sensor, dtype=float)
    if R.shape != (3, 3):
        raise RoboticsError(f"R_base_sensor must have shape (3, 3), got {R.shape}")
    c = _vec(cog, 3, "cog")
    return np.array(gravity_wrench_sensor_floats(R[2].tolist(), float(mass), c.tolist(),
                                                 float(g)))


def gravity_wrench_sensor_floats(r3, mass: float, cog, g: float = G) -> list[float]:
    """:func:`gravity_wrench_sensor` in plain floats, from the third row of ``R_base_sensor``.

    Parameters
    ----------
    r3 : sequence of 3 float
        ``(R[2, 0], R[2, 1], R[2, 2])``: ``R^T [0, 0, -m g]`` is ``-m g`` times it.
    mass, g : float
        kg and m/s^2.
    cog : sequence of 3 float
        Centre of gravity in the sensor frame, m.

    Returns
    -------
    list of 6 float
        ``[Fx, Fy, Fz, Mx, My, Mz]``, sensor frame, N and N.m.
    """
    w = mass * g
    f = (-w * r3[0], -w * r3[1], -w * r3[2])
    m = _cross(cog, f)
    return [f[0], f[1], f[2], m[0], m[1], m[2]]


def compensate_gravity(
    reading,
    R_base_sensor,
    mass: float = EE_MASS,
    cog=EE_COG,
    offsets=SENSOR_OFFSETS,
    g: float = G,
) -> np.ndarray:
    """Remove offsets and end-effector weight from a JR3 reading (thesis 5.2, 5.5).

    The inverse of the sensor model: ``reading - offsets - gravity_wrench_sensor(...)``.

    Parameters
    ----------
    reading : array_like, shape (6,)
        JR3 reading in the sensor frame, N and N.m.
    R_base_sensor : array_like, shape (3, 3)
        Rotation of the sensor frame in the IRB 2000 base frame.
    mass, cog, g
        As in :func:`gravity_wrench_sensor` (the *estimated* values, which may differ
        from the true ones).
    offsets : array_like, shape (6,), optional
        Sensor offsets, N and N.m.

    Returns
    -------
    numpy.ndarray, shape (6,)
        The remaining external wrench on the end-effector, sensor frame.

    Raises
    ------
    RoboticsError
        If a vector has the wrong shape.
    """
    r = _vec(reading, 6, "reading")
    o = _vec(offsets, 6, "offsets")
    return r - o - gravity_wrench_sensor(R_base_sensor, mass, cog, g)


def beam_end_pose(T_world_tool6, beam_length: float = BEAM_LENGTH, grasp=GRASP_ROTATION):
    """Desired pose of the IRB 2000 TCP: the far end of the beam (thesis 5.1, 5.4).

    ``T_world_beamend = T_world_tool6 @ [[grasp, [beam_length, 0, 0]], [0, 0, 0, 1]]``:
    the beam keeps the IRB 6 tool orientation and extends along its x axis; the IRB 2000
    TCP is turned by ``grasp`` relative to the IRB 6 tool.

    Parameters
    ----------
    T_world_tool6 : array_like, shape (4, 4)
        IRB 6 tool pose in world.
    beam_length : float, optional
        Distance between the two TCPs along the IRB 6 tool x axis, m.
    grasp : array_like, shape (3, 3), optional
        Orientation of the IRB 2000 TCP relative to the IRB 6 tool frame.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        Beam-end (desired IRB 2000 TCP) pose in world.

    Raises
    ------
    RoboticsError
        If ``T_world_tool6`` is not a 4x4 transform.
    """
    T6 = _transform(T_world_tool6, "T_world_tool6")
    R6 = T6[:3, :3]
    T = np.eye(4)
    T[:3, :3] = R6 @ np.asarray(grasp, dtype=float)
    T[:3, 3] = T6[:3, 3] + float(beam_length) * R6[:, 0]
    return T


def contact_displacement(T_world_beamend, T_world_tcp) -> np.ndarray:
    """Contact displacement ``dX`` of the beam end relative to the IRB 2000 TCP (thesis 5.4).

    Parameters
    ----------
    T_world_beamend : array_like, shape (4, 4)
        Beam-end pose (:func:`beam_end_pose`) in any frame.
    T_world_tcp : array_like, shape (4, 4)
        IRB 2000 TCP pose in the same frame.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``[dx, dy, dz, dgamma, dbeta, dalpha]`` in the TCP (contact) frame, m and rad:
        the beam-end position and the rotation vector turning the TCP onto the beam end.

    Raises
    ------
    RoboticsError
        If an argument is not a 4x4 transform.
    """
    Tb = _transform(T_world_beamend, "T_world_beamend")[:3, :].ravel().tolist()
    Tt = _transform(T_world_tcp, "T_world_tcp")[:3, :].ravel().tolist()
    return np.array(contact_displacement_floats(Tb, Tt))


def contact_displacement_floats(beamend_rows, tcp_rows) -> list[float]:
    """:func:`contact_displacement` of two poses given as plain floats (thesis 5.4).

    Parameters
    ----------
    beamend_rows, tcp_rows : sequence of 12 float
        The top three rows, row-major, of the beam-end and TCP poses in one frame.

    Returns
    -------
    list of 6 float
        ``[dx, dy, dz, dgamma, dbeta, dalpha]``, TCP frame, m and rad.
    """
    b11, b12, b13, bx, b21, b22, b23, by, b31, b32, b33, bz = beamend_rows
    t11, t12, t13, tx, t21, t22, t23, ty, t31, t32, t33, tz = tcp_rows
    dx, dy, dz = bx - tx, by - ty, bz - tz
    rel = (t11 * b11 + t21 * b21 + t31 * b31, t11 * b12 + t21 * b22 + t31 * b32,
           t11 * b13 + t21 * b23 + t31 * b33, t12 * b11 + t22 * b21 + t32 * b31,
           t12 * b12 + t22 * b22 + t32 * b32, t12 * b13 + t22 * b23 + t32 * b33,
           t13 * b11 + t23 * b21 + t33 * b31, t13 * b12 + t23 * b22 + t33 * b32,
           t13 * b13 + t23 * b23 + t33 * b33)  # fmt: skip
    return [t11 * dx + t21 * dy + t31 * dz, t12 * dx + t22 * dy + t32 * dz,
            t13 * dx + t23 * dy + t33 * dz, *rotvec_from_rows(rel)]


#: :data:`robotics.cell.GRASP_ROTATION` as 9 floats, row-major.
_GRASP_ROWS = GRASP_ROTATION.ravel().tolist()


def beam_displacement_floats(p6, quat6, p2000, quat2000, base_p, base_yaw: float,
                             beam_length: float) -> tuple[list[float], tuple[float, ...]]:
    """``dX`` of the beam end relative to the IRB 2000 TCP from the two robots' poses
    (thesis 5.4): what the BeamContact FMU computes from its inputs, in plain floats.

    The beam end is :func:`beam_end_pose` of the IRB 6 tool pose (world), brought into the
    IRB 2000 base frame ``Rz(base_yaw)^T (R, p - base_p)``; then
    :func:`contact_displacement_floats` against the TCP pose there. The numbers of
    ``contact_displacement(inv(T_world_base) @ beam_end_pose(T6), T_tcp)`` to rounding
    (1e-12; the matrix products add in another order).

    Parameters
    ----------
    p6, quat6 : sequence of 3 and 4 float
        IRB 6 tool position (m) and orientation ``[w, x, y, z]`` in world.
    p2000, quat2000 : sequence of 3 and 4 float
        IRB 2000 TCP position (m) and orientation in the IRB 2000 base frame.
    base_p : sequence of 3 float
        IRB 2000 base position in world, m.
    base_yaw : float
        IRB 2000 base rotation about the world z axis, rad.
    beam_length : float
        Distance between the two TCPs along the IRB 6 tool x axis, m.

    Returns
    -------
    dX : list of 6 float
        ``[dx, dy, dz, dgamma, dbeta, dalpha]``, TCP frame, m and rad.
    tcp_rotation : tuple of 9 float
        The IRB 2000 TCP rotation (base frame), row-major.

    Raises
    ------
    RoboticsError
        For a quaternion of zero norm.
    """
    if _C is not None:
        done = _C.beam_displacement(p6, quat6, p2000, quat2000, base_p, base_yaw, beam_length,
                                    _GRASP_ROWS)
        if done is not None:
            return done
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = rows_from_quat(quat6)
    t_rot = rows_from_quat(quat2000)
    p6x, p6y, p6z = p6
    g11, g12, g13, g21, g22, g23, g31, g32, g33 = _GRASP_ROWS
    length = float(beam_length)
    # Beam end in world: R6 GRASP, p6 + L x6 (beam_end_pose).
    e11, e12, e13 = (a11 * g11 + a12 * g21 + a13 * g31, a11 * g12 + a12 * g22 + a13 * g32,
                     a11 * g13 + a12 * g23 + a13 * g33)
    e21, e22, e23 = (a21 * g11 + a22 * g21 + a23 * g31, a21 * g12 + a22 * g22 + a23 * g32,
                     a21 * g13 + a22 * g23 + a23 * g33)
    e31, e32, e33 = (a31 * g11 + a32 * g21 + a33 * g31, a31 * g12 + a32 * g22 + a33 * g32,
                     a31 * g13 + a32 * g23 + a33 * g33)
    ex, ey, ez = p6x + length * a11, p6y + length * a21, p6z + length * a31
    # ... in the IRB 2000 base frame: Rz(yaw)^T (R, p - base_p).
    c, sn = math.cos(base_yaw), math.sin(base_yaw)
    bx, by, bz = base_p
    dx, dy, dz = ex - bx, ey - by, ez - bz
    end = (c * e11 + sn * e21, c * e12 + sn * e22, c * e13 + sn * e23, c * dx + sn * dy,
           -sn * e11 + c * e21, -sn * e12 + c * e22, -sn * e13 + c * e23, -sn * dx + c * dy,
           e31, e32, e33, dz)  # fmt: skip
    px, py, pz = p2000
    tcp = (*t_rot[0:3], px, *t_rot[3:6], py, *t_rot[6:9], pz)
    return contact_displacement_floats(end, tcp), t_rot


def spring_damper_wrench(
    dX,
    dX_dot,
    K=CONTACT_K,
    D=CONTACT_D,
    K_rot=CONTACT_K_ROT,
    D_rot=0.0,
) -> np.ndarray:
    """Beam contact wrench from the displacement and its rate (thesis 5.4).

    ``F = K dX[:3] + D dX_dot[:3]``, ``M = K_rot dX[3:] + D_rot dX_dot[3:]`` (the thesis
    has no rotational damping: ``D_rot = 0``).

    Parameters
    ----------
    dX : array_like, shape (6,)
        Displacement of :func:`contact_displacement`, m and rad.
    dX_dot : array_like, shape (6,)
        Its time derivative, m/s and rad/s.
    K, D, K_rot, D_rot : float or array_like of shape (3,), optional
        Stiffness N/m, damping N.s/m, rotational stiffness N.m/rad, rotational damping
        N.m.s/rad (per axis when given as 3-vectors).

    Returns
    -------
    numpy.ndarray, shape (6,)
        Wrench the beam exerts on the gripper, TCP frame, N and N.m.

    Raises
    ------
    RoboticsError
        If ``dX`` or ``dX_dot`` is not a finite 6-vector.
    """
    x = _vec(dX, 6, "dX")
    v = _vec(dX_dot, 6, "dX_dot")
    k = np.empty(6)
    d = np.empty(6)
    k[:3], k[3:], d[:3], d[3:] = K, K_rot, D, D_rot
    return k * x + d * v


def contact_wrench(
    T_tcp_beamend,
    twist_rel,
    K=CONTACT_K,
    D=CONTACT_D,
    K_rot=CONTACT_K_ROT,
) -> np.ndarray:
    """Beam contact wrench on the IRB 2000 gripper, contact (TCP) frame (thesis 5.4).

    Parameters
    ----------
    T_tcp_beamend : array_like, shape (4, 4)
        Beam-end pose in the TCP frame, ``inv(T_world_tcp) @ T_world_beamend``.
    twist_rel : array_like, shape (6,)
        Rate of the displacement ``d(dX)/dt`` (only the first three enter, the thesis
        has no rotational damping); the BeamContact FMU differentiates ``dX`` in time.
    K, D, K_rot : float or array_like of shape (3,), optional
        As in :func:`spring_damper_wrench`.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``[Fx, Fy, Fz, Mx, My, Mz]``: the beam pulls the gripper towards the beam end.

    Raises
    ------
    RoboticsError
        If the arguments have the wrong shape.
    """
    T = _transform(T_tcp_beamend, "T_tcp_beamend")
    dX = np.concatenate([T[:3, 3], rotvec_from_rot(T[:3, :3])])
    return spring_damper_wrench(dX, twist_rel, K, D, K_rot)


def to_sensor_frame(wrench_contact, T_sensor_tcp) -> np.ndarray:
    """Move a wrench from the contact (TCP) frame to the sensor frame (thesis 2.1.4, 5.4).

    Force transmission, the same as ``frames.wrench_transmission(T_sensor_tcp) @ w``:
    ``F_s = R F``, ``M_s = R M + p x F_s``.

    Parameters
    ----------
    wrench_contact : array_like, shape (6,)
        Wrench at the TCP origin, TCP frame.
    T_sensor_tcp : array_like, shape (4, 4)
        Pose of the TCP frame in the sensor frame.

    Returns
    -------
    numpy.ndarray, shape (6,)
        The same force system about the sensor origin, sensor frame.

    Raises
    ------
    RoboticsError
        If the arguments have the wrong shape.
    """
    return np.array(to_sensor_frame_floats(
        _vec(wrench_contact, 6, "wrench_contact").tolist(),
        _transform(T_sensor_tcp, "T_sensor_tcp")[:3, :].ravel().tolist()))


def to_sensor_frame_floats(wrench_contact, sensor_tcp_rows) -> list[float]:
    """:func:`to_sensor_frame` in plain floats.

    Parameters
    ----------
    wrench_contact : sequence of 6 float
        Wrench at the TCP origin, TCP frame.
    sensor_tcp_rows : sequence of 12 float
        Top three rows, row-major, of the pose of the TCP frame in the sensor frame.

    Returns
    -------
    list of 6 float
    """
    fx, fy, fz, mx, my, mz = wrench_contact
    r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz = sensor_tcp_rows
    f = (
        r11 * fx + r12 * fy + r13 * fz,
        r21 * fx + r22 * fy + r23 * fz,
        r31 * fx + r32 * fy + r33 * fz,
    )
    pf = _cross((px, py, pz), f)
    return [
        f[0],
        f[1],
        f[2],
        r11 * mx + r12 * my + r13 * mz + pf[0],
        r21 * mx + r22 * my + r23 * mz + pf[1],
        r31 * mx + r32 * my + r33 * mz + pf[2],
    ]


def to_contact_frame(wrench_sensor, T_sensor_tcp) -> np.ndarray:
    """Move a wrench from the sensor frame to the contact (TCP) frame (thesis 5.5).

    Inverse of :func:`to_sensor_frame`: ``F = R^T F_s``, ``M = R^T (M_s - p x F_s)``.

    Parameters
    ----------
    wrench_sensor : array_like, shape (6,)
        Wrench about the sensor origin, sensor frame (a gravity-compensated reading).
    T_sensor_tcp : array_like, shape (4, 4)
        Pose of the TCP frame in the sensor frame.

    Returns
    -------
    numpy.ndarray, shape (6,)
        The same force system about the TCP origin, TCP frame.

    Raises
    ------
    RoboticsError
        If the arguments have the wrong shape.
    """
    fx, fy, fz, mx, my, mz = _vec(wrench_sensor, 6, "wrench_sensor").tolist()
    (r11, r12, r13, px), (r21, r22, r23, py), (r31, r32, r33, pz) = _transform(
        T_sensor_tcp, "T_sensor_tcp"
    ).tolist()[:3]
    pf = _cross((px, py, pz), (fx, fy, fz))
    mx, my, mz = mx - pf[0], my - pf[1], mz - pf[2]
    return np.array(
        [
            r11 * fx + r21 * fy + r31 * fz,
            r12 * fx + r22 * fy + r32 * fz,
            r13 * fx + r23 * fy + r33 * fz,
            r11 * mx + r21 * my + r31 * mz,
            r12 * mx + r22 * my + r32 * mz,
            r13 * mx + r23 * my + r33 * mz,
        ]
    )


def saturate(
    wrench,
    force_range: float = JR3_FORCE_RANGE,
    torque_range: float = JR3_TORQUE_RANGE,
) -> np.ndarray:
    """Clip a reading to the JR3 measuring range, per component (thesis 1.2.3).

    Parameters
    ----------
    wrench : array_like, shape (6,)
        Wrench, N and N.m.
    force_range, torque_range : float, optional
        Largest magnitude of each force (N) and torque (N.m) component.

    Returns
    -------
    numpy.ndarray, shape (6,)
        The clipped wrench.

    Raises
    ------
    RoboticsError
        If ``wrench`` is not a 6-vector or a range is not positive.
    """
    w = _vec(wrench, 6, "wrench")
    if not (force_range > 0.0 and torque_range > 0.0):
        raise RoboticsError(
            f"force_range ({force_range}) and torque_range ({torque_range}) must be positive"
        )
    f, t = float(force_range), float(torque_range)
    limits = (f, f, f, t, t, t)
    return np.array([min(max(v, -r), r) for v, r in zip(w.tolist(), limits, strict=True)])


def sensor_reading(
    wrench_contact,
    T_sensor_tcp,
    R_base_sensor,
    mass: float = EE_MASS,
    cog=EE_COG,
    offsets=SENSOR_OFFSETS,
    clip: bool = True,
) -> np.ndarray:
    """Simulated JR3 reading without noise (thesis 5, "simulated sensor readings").

    ``saturate(to_sensor_frame(wrench_contact) + gravity_wrench_sensor + offsets)``.
    Noise is left to the caller (the FMU owns its seeded generator).

    Parameters
    ----------
    wrench_contact : array_like, shape (6,)
        Contact wrench on the gripper, TCP frame (:func:`contact_wrench`).
    T_sensor_tcp : array_like, shape (4, 4)
        Pose of the TCP frame in the sensor frame.
    R_base_sensor : array_like, shape (3, 3)
        Rotation of the sensor frame in the IRB 2000 base frame.
    mass, cog, offsets
        True end-effector mass (kg), COG (m, sensor frame) and sensor offsets.
    clip : bool, optional
        Clip to the JR3 range (:func:`saturate`).

    Returns
    -------
    numpy.ndarray, shape (6,)
        The reading in the sensor frame, N and N.m.

    Raises
    ------
    RoboticsError
        If an argument has the wrong shape.
    """
    r = (
        to_sensor_frame(wrench_contact, T_sensor_tcp)
        + gravity_wrench_sensor(R_base_sensor, mass, cog)
        + _vec(offsets, 6, "offsets")
    )
    return saturate(r) if clip else r


#: The compiled :func:`beam_displacement_floats` (the same bits), or None
#: (:mod:`robotics.compiled`).
_C = compiled.module()
