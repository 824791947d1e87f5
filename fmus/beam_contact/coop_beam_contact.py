"""BeamContact FMU: beam spring-damper, end-effector gravity and the JR3 reading (5.2-5.4).

Equations and variables: ``fmus/beam_contact/README.md``. Formulas: :mod:`robotics.wrench`.
"""

from __future__ import annotations

import math

import numpy as np
from pythonfmu import DefaultExperiment

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.common import (  # noqa: E402
    POSE_UNITS,
    WRENCH_UNITS,
    CoopSlave,
    InvalidParameterError,
    exact_key,
)
from robotics import irb6, irb2000, wrench  # noqa: E402
from robotics.cell import (  # noqa: E402
    BEAM_LENGTH,
    IRB2000_BASE_POSITION,
    IRB2000_BASE_YAW,
)
from robotics.errors import RoboticsError  # noqa: E402
from robotics.frames import (  # noqa: E402
    inv_transform,
    quat_from_rot,
    rot_z,
    rows_from_quat,
    transform,
)
from robotics.trajectory import load_table  # noqa: E402

#: Pose of the TCP in the JR3 sensor frame: fixed (Table 2.1, TCP row: 281 mm along z).
T_SENSOR_TCP = inv_transform(irb2000.fk_sensor(np.zeros(6))) @ irb2000.fk(np.zeros(6))
_SENSOR_TCP_ROWS = T_SENSOR_TCP[:3, :].ravel().tolist()
#: Default noise standard deviations, N and N.m (thesis: noise added, values not given).
NOISE_STD_DEFAULT = np.array([0.2, 0.2, 0.2, 0.01, 0.01, 0.01])
#: Noise samples (of six draws) taken from the generator at once.
NOISE_BLOCK = 128


def _default_poses() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Consistent default input poses: the IRB 6 at the first row of the default trajectory,
    the IRB 2000 TCP exactly at the beam end (dX = 0)."""
    T6 = irb6.fk(load_table(fmus.default_table(_ROOT))[1][0])
    T_world_base = transform(rot_z(IRB2000_BASE_YAW), IRB2000_BASE_POSITION)
    Tb = inv_transform(T_world_base) @ wrench.beam_end_pose(T6, BEAM_LENGTH)
    return T6[:3, 3], quat_from_rot(T6[:3, :3]), Tb[:3, 3], quat_from_rot(Tb[:3, :3])


#: Computed once per process (see fmus/__init__.py): this file runs again on every
#: fmi2Instantiate, perhaps from the deleted folder of an earlier extraction.
_DEFAULT_POSES = fmus.once("BeamContact.poses", _default_poses)


class BeamContact(CoopSlave):
    """Contact wrench of the beam on the IRB 2000 gripper and the simulated JR3 reading."""

    description = ("Beam contact (spring-damper, thesis 5.4), end-effector gravity (5.3) and "
                   "JR3 reading with offsets, seeded noise and range (5.2, 1.2.3)")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p6, quat6, p2000, quat2000 = _DEFAULT_POSES
        self.add_parameter("beam_length", BEAM_LENGTH, "m",
                           "Beam length along the IRB 6 tool x axis (thesis 5.1: 1.0 m)",
                           minimum=0.0)
        self.add_parameter("base_p", IRB2000_BASE_POSITION, "m",
                           "IRB 2000 base origin in world (thesis 1.2.5: [1.15 -2.15 0] m)",
                           size=3)
        self.add_parameter("base_yaw", IRB2000_BASE_YAW, "rad",
                           "IRB 2000 base rotation about world z (thesis 1.2.5: pi/4)")
        self.add_parameter("K", wrench.CONTACT_K, "N/m",
                           "Translational beam stiffness (thesis 5.4: 4 N/mm)", size=3, minimum=0.0)
        self.add_parameter("D", wrench.CONTACT_D, "N.s/m",
                           "Translational beam damping (thesis 5.4: 0.1 N.s/mm)", size=3,
                           minimum=0.0)
        self.add_parameter("K_rot", wrench.CONTACT_K_ROT, "N.m/rad",
                           "Rotational beam stiffness (thesis 5.4: 1e6 N.mm/rad)", size=3,
                           minimum=0.0)
        self.add_parameter("mass", wrench.EE_MASS, "kg",
                           "End-effector mass beyond the JR3 (thesis 5.2: 5.564 kg)", minimum=0.0)
        self.add_parameter("cog", wrench.EE_COG, "m",
                           "End-effector COG, sensor frame (thesis 5.2: [10.8151 0 136.3124] mm)",
                           size=3)
        self.add_parameter("offsets", wrench.SENSOR_OFFSETS, None,
                           "JR3 offsets, N and N.m (thesis 5.2: [39.3229 -39.6195 0] N, "
                           "[6318.82 4388.85 -443.42] N.mm)", size=6)
        self.set_units("offsets", WRENCH_UNITS)
        self.add_parameter("noise_std", NOISE_STD_DEFAULT, None,
                           "Noise standard deviation per channel, N and N.m (thesis: none "
                           "given)", size=6, minimum=0.0)
        self.set_units("noise_std", WRENCH_UNITS)
        self.add_integer_parameter("seed", 2005, "Seed of the sensor noise generator")
        self.add_parameter("force_range", wrench.JR3_FORCE_RANGE, "N",
                           "JR3 force range (thesis 1.2.3: 400 N)", minimum=0.0)
        self.add_parameter("torque_range", wrench.JR3_TORQUE_RANGE, "N.m",
                           "JR3 torque range (thesis 1.2.3: 40 N.m)", minimum=0.0)
        self.add_input("p6", p6, "m", "IRB 6 tool position in world", size=3)
        self.add_input("quat6", quat6, None, "IRB 6 tool orientation [w, x, y, z] in world",
                       size=4)
        self.add_input("p2000", p2000, "m", "IRB 2000 TCP position in its base frame", size=3)
        self.add_input("quat2000", quat2000, None,
                       "IRB 2000 TCP orientation [w, x, y, z] in its base frame", size=4)
        self.add_input("F_dist", 0.0, None,
                       "Disturbance wrench added to the contact wrench, contact frame, "
                       "N and N.m", size=6)
        self.set_units("F_dist", WRENCH_UNITS)
        poses = ("p6", "quat6", "p2000", "quat2000")
        self.add_output("F_sensor", None, "JR3 reading, sensor frame, N and N.m", size=6,
                        depends_on=poses + ("F_dist",))
        self.set_units("F_sensor", WRENCH_UNITS)
        self.add_output("F_contact", None,
                        "Wrench on the gripper, contact (TCP) frame, N and N.m", size=6,
                        depends_on=poses + ("F_dist",))
        self.set_units("F_contact", WRENCH_UNITS)
        self.add_output("dX", None,
                        "Beam-end displacement from the TCP, TCP frame, m and rad", size=6,
                        depends_on=poses)
        self.set_units("dX", POSE_UNITS)
        self.rng = np.random.default_rng(self.seed)
        self.noise_block = np.empty(0)  # drawn from rng, not used yet from noise_pos
        self.noise_pos = 0
        self.noise = [0.0] * 6
        self.dX_prev = [0.0] * 6
        self.dX_held = [0.0] * 6
        self.held_key = None
        self.h_prev = 0.0
        self.clipped = [False] * 6
        self.input_problem = ""
        self.raw_reading = [0.0] * 6
        self._displacement_key = None
        self._displacement_value = ([0.0] * 6, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0))
        # One evaluation per step (see advance): the noise-free part of the reading and
        # whether the last evaluation's damper rate is the one after the coming step.
        self._partial_reading = [0.0] * 6
        self._rate_carries_over = False
        self._outputs_current = False
        self.add_state("rng", "noise_block", "noise_pos", "held_key", "h_prev", "input_problem")
        self.add_state("noise", "dX_prev", "dX_held", "clipped", "raw_reading", flat=True)

    def check_parameters(self) -> None:
        """Finite values, non-negative stiffness/damping/noise, positive ranges and mass."""
        super().check_parameters()
        for name in ("K", "D", "K_rot", "noise_std"):
            values = getattr(self, name)
            for i, v in enumerate(values):
                if v < 0.0:
                    raise InvalidParameterError(
                        f"BeamContact: parameter {name}[{i + 1}] = {v} must not be negative")
        for name in ("mass", "force_range", "torque_range", "beam_length"):
            if not getattr(self, name) > 0.0:
                raise InvalidParameterError(
                    f"BeamContact: parameter {name} = {getattr(self, name)} must be positive")

    def initialize(self) -> None:
        """Seed the noise, draw the first sample; no displacement history yet (rate 0)."""
        self.rng = np.random.default_rng(self.seed)
        self.noise_block, self.noise_pos = np.empty(0), 0
        self.noise = self._draw_noise()
        self.dX_prev = [0.0] * 6
        self.dX_held = [0.0] * 6
        self.held_key = None
        self.h_prev = 0.0
        self.clipped = [False] * 6

    # The per-step work runs on plain floats (the *_floats functions of robotics.wrench
    # and robotics.frames, the same formulas as their numpy forms).
    def _rotation(self, name: str) -> tuple[float, ...]:
        try:
            return rows_from_quat(getattr(self, name))
        except RoboticsError as exc:
            raise RoboticsError(f"input {name}: {exc}") from None

    def _displacement(self) -> tuple[list[float], tuple[float, ...]]:
        """dX and the TCP rotation (row-major) of the current inputs, memoized: the
        outputs are evaluated twice per step with the same poses (in the step, for the
        damper memory, and after it)."""
        key = exact_key(*self.p6, *self.quat6, *self.p2000, *self.quat2000, *self.base_p,
                        self.base_yaw, self.beam_length)
        if key != self._displacement_key:
            self._displacement_value = self._compute_displacement()
            self._displacement_key = key
        return self._displacement_value

    def _compute_displacement(self) -> tuple[list[float], tuple[float, ...]]:
        try:
            return wrench.beam_displacement_floats(self.p6, self.quat6, self.p2000,
                                                   self.quat2000, self.base_p, self.base_yaw,
                                                   self.beam_length)
        except RoboticsError:
            for name in ("quat6", "quat2000"):  # the input at fault, by name
                self._rotation(name)
            raise

    def evaluate(self) -> None:
        """dX, its backward-difference rate, the contact wrench and the JR3 reading."""
        try:
            dX, t_rot = self._displacement()
        except RoboticsError as exc:
            self.input_problem = str(exc)
            self._rate_carries_over = False
            for out in (self.dX, self.F_contact, self.F_sensor):
                out[:] = [math.nan] * 6
            return
        self.input_problem = ""
        x1, x2, x3, x4, x5, x6 = dX
        k1, k2, k3 = self.K
        f1, f2, f3 = k1 * x1, k2 * x2, k3 * x3
        self._rate_carries_over = False
        if self.h_prev > 0.0:
            # Backward difference over the last communication step: from the inputs held
            # over the last step to the current ones if new inputs were set since, else
            # from the inputs of the step before to those of the last step.
            if self._displacement_key == self.held_key:
                new_x, old_x = self.dX_held, self.dX_prev
            else:
                new_x, old_x = dX, self.dX_held
                self._rate_carries_over = True
            h = self.h_prev
            d1, d2, d3 = self.D
            f1 += d1 * ((new_x[0] - old_x[0]) / h)
            f2 += d2 * ((new_x[1] - old_x[1]) / h)
            f3 += d3 * ((new_x[2] - old_x[2]) / h)
        kr1, kr2, kr3 = self.K_rot
        e1, e2, e3, e4, e5, e6 = self.F_dist
        F = [f1 + e1, f2 + e2, f3 + e3, kr1 * x4 + e4, kr2 * x5 + e5, kr3 * x6 + e6]
        # R_base_sensor = R_base_tcp R_sensor_tcp^T: its third row.
        s11, s12, s13, _, s21, s22, s23, _, s31, s32, s33, _ = _SENSOR_TCP_ROWS
        t31, t32, t33 = t_rot[6:9]
        r3 = (t31 * s11 + t32 * s12 + t33 * s13, t31 * s21 + t32 * s22 + t33 * s23,
              t31 * s31 + t32 * s32 + t33 * s33)
        a1, a2, a3, a4, a5, a6 = wrench.to_sensor_frame_floats(F, _SENSOR_TCP_ROWS)
        g1, g2, g3, g4, g5, g6 = wrench.gravity_wrench_sensor_floats(r3, self.mass, self.cog)
        o1, o2, o3, o4, o5, o6 = self.offsets
        self._partial_reading = [a1 + g1 + o1, a2 + g2 + o2, a3 + g3 + o3, a4 + g4 + o4,
                                 a5 + g5 + o5, a6 + g6 + o6]
        self.dX[:] = dX
        self.F_contact[:] = F
        self._set_reading()

    def _within_range(self, reading) -> bool:
        """Every element of a reading within the JR3 range (False for a NaN too)."""
        fr, tr = self.force_range, self.torque_range
        r1, r2, r3, r4, r5, r6 = reading
        return (-fr <= r1 <= fr and -fr <= r2 <= fr and -fr <= r3 <= fr
                and -tr <= r4 <= tr and -tr <= r5 <= tr and -tr <= r6 <= tr)

    def _set_reading(self) -> None:
        """``raw_reading`` and the saturated ``F_sensor`` from the noise-free part and the
        current noise sample (``(a + g + o) + n``: the sum of evaluate, term by term)."""
        p1, p2, p3, p4, p5, p6 = self._partial_reading
        n1, n2, n3, n4, n5, n6 = self.noise
        raw = [p1 + n1, p2 + n2, p3 + n3, p4 + n4, p5 + n5, p6 + n6]
        self.raw_reading = raw
        if self._within_range(raw):
            self.F_sensor[:] = raw
        else:
            fr, tr = self.force_range, self.torque_range
            self.F_sensor[:] = [min(max(v, -r), r)
                                for v, r in zip(raw, (fr, fr, fr, tr, tr, tr), strict=True)]

    def advance(self, current_time: float, step_size: float) -> None:
        """Remember dX for the next rate, warn on saturation, draw the next noise sample.

        The outputs after the step are set here without a second evaluation when they
        are known to equal it: the evaluation before the step saw inputs newer than the
        held ones (its rate ``(dX(u_k) - dX(u_k-1)) / h_k-1``) and ``h_k = h_k-1``; after
        the step the held pair is exactly ``(dX(u_k), dX(u_k-1))``, so ``dX`` and
        ``F_contact`` are unchanged and only the noise of ``F_sensor`` is new.
        """
        self._refresh()
        if self.input_problem:
            raise RoboticsError(self.input_problem)
        fr, tr = self.force_range, self.torque_range
        limits = (fr, fr, fr, tr, tr, tr)
        if self._within_range(self.raw_reading):
            clipped = [False] * 6
        else:
            clipped = [abs(v) > r for v, r in zip(self.raw_reading, limits, strict=True)]
        if any(clipped):
            labels = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
            for i, (now, before) in enumerate(zip(clipped, self.clipped, strict=True)):
                if now and not before:
                    self.warn(f"BeamContact: JR3 reading F_sensor[{i + 1}] ({labels[i]}) = "
                              f"{self.raw_reading[i]:.6g} exceeds the range +-{limits[i]:g}; "
                              f"saturated at t = {current_time:.6g} s")
        self.clipped = clipped
        # Damper memory: the displacement of the inputs held over this step and over the
        # one before (see evaluate).
        held = list(self.dX)
        self.dX_prev = self.dX_held if self.h_prev > 0.0 else held
        self.dX_held = held
        self.held_key = self._displacement_key
        carries_over = self._rate_carries_over and step_size == self.h_prev
        self.h_prev = step_size
        self.noise = self._draw_noise()
        if carries_over:
            self._set_reading()
            self._rate_carries_over = False
            self._outputs_current = True

    def _draw_noise(self) -> list[float]:
        """The next noise sample: six standard normal draws times ``noise_std``.

        The draws come from ``rng`` in blocks of :data:`NOISE_BLOCK` samples: the same
        numbers as six draws per step (a numpy Generator's stream does not depend on how
        it is cut), for a fraction of the cost of a generator call per step.
        """
        pos = self.noise_pos
        if pos + 6 > len(self.noise_block):
            self.noise_block = self.rng.standard_normal(6 * NOISE_BLOCK)
            pos = 0
        z1, z2, z3, z4, z5, z6 = self.noise_block[pos:pos + 6].tolist()
        self.noise_pos = pos + 6
        s1, s2, s3, s4, s5, s6 = self.noise_std
        return [z1 * s1, z2 * s2, z3 * s3, z4 * s4, z5 * s5, z6 * s6]

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep; outputs left current when :meth:`advance` could set them."""
        self._outputs_current = False
        ok = super().do_step(current_time, step_size)
        if ok and self._outputs_current:
            self._dirty = False
        return ok
