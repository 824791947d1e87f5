"""FMI wrapper shared by the three force-controller FMUs (thesis 4.3, 5.5, 6.2).

Each controller FMU reads the JR3 reading, the measured and nominal IRB 2000 joints and
the force reference, and writes modified joint references. Every formula is in
:mod:`robotics.forcectl`; this class only holds the state and maps FMI calls onto it:

* ``evaluate`` (lazy, on every output read after an input changed):
  ``F_est`` = gravity-compensated, contact-frame, low-passed wrench; ``X_mod`` and its
  rate from the law state and the current input; ``q_ref, qd_ref`` from the IK and the
  Jacobian. A modified pose that is unreachable or singular is kept as an error message
  and the joint references keep their last valid values (never NaN).
* ``do_step``: the law state and the filter state advance exactly over the step with the
  inputs held (zero-order hold); the step ends in ``fmi2Discard`` with an error naming the
  pose when the chain fails on the new state.

Equations, variables and defaults: ``fmus/forcectl/README.md``.
"""

from __future__ import annotations

import math

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Variability

import fmus
from fmus.common import POSE_UNITS, WRENCH_UNITS, CoopSlave, InvalidParameterError, exact_key
from robotics import irb2000
from robotics.errors import RoboticsError
from robotics.forcectl import (
    N_DOF,
    default_rate_gain,
    estimate_contact_wrench_floats,
    joint_references_floats,
    law_input_floats,
    law_output_rate_floats,
    law_state_step_floats,
)
from robotics.trajectory import load_table
from robotics.wrench import EE_COG, EE_MASS, SENSOR_OFFSETS, gravity_wrench_sensor_floats

__all__ = ["ForceControllerBase", "DEFAULT_EXPERIMENT"]

#: Default experiment of the controller FMUs: the default step is 1 ms (see the README).
DEFAULT_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=0.001)

_CHAIN_INPUTS = ("F_sensor", "q", "q_nom", "qd_nom", "F_ref")


def _input_starts() -> tuple[list[float], list[float], list[float]]:
    """Start values of ``q`` (= ``q_nom``), ``qd_nom`` and ``F_sensor``: at rest at the first
    sample of the bundled default trajectory (where the default Trajectory and IRB2000
    FMUs start), with the JR3 reading of that pose without contact for the default
    gravity parameters (offsets + end-effector gravity, thesis 5.3). A controller run on
    its own with these inputs holds ``F_est = 0`` and ``q_ref = q_nom``; all-zero inputs
    would put the IRB 2000 at its wrist singularity (q5 = 0)."""
    _, _, q_nom, qd_nom = load_table(fmus.default_table(fmus.own_bundle(__file__)))
    q0 = q_nom[0].tolist()
    gravity = gravity_wrench_sensor_floats(irb2000.fk_rows(q0, "S")[8:11], EE_MASS,
                                           EE_COG.tolist())
    return q0, qd_nom[0].tolist(), [o + g for o, g in zip(SENSOR_OFFSETS.tolist(), gravity,
                                                          strict=True)]


Q_START, QD_START, F_SENSOR_START = _input_starts()


class ForceControllerBase(CoopSlave):
    """Common variables and FMI behaviour of DirectForce, Impedance and Admittance.

    Subclasses call :meth:`declare_common_parameters`, declare their gains, then call
    :meth:`declare_signals`, and implement :meth:`gains` (returning a gains object of
    :mod:`robotics.forcectl`, raising :class:`robotics.errors.RoboticsError` for a bad
    value).
    """

    default_experiment = DEFAULT_EXPERIMENT
    #: Inputs ``X_mod`` depends on directly (PI: yes; impedance and admittance: state only).
    x_mod_feedthrough: tuple[str, ...] = ()

    # ----------------------------------------------------------------- declaration
    def declare_common_parameters(self, default_gains) -> None:
        """Selection, estimated gravity parameters, the variants of 6.2 and ``rate_gain``.

        ``default_gains`` (the scheme's default gains) selects the default ``rate_gain``
        (:func:`robotics.forcectl.default_rate_gain`).
        """
        self.active = [True] * N_DOF
        for k in range(N_DOF):
            self.register_variable(Boolean(
                f"active[{k + 1}]", start=True, causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                description=f"Force control of DOF {k + 1} (x, y, z, rot x, rot y, rot z) "
                            "on; off leaves it unmodified (thesis 5.5)",
                getter=self._active_getter(k), setter=self._active_setter(k)))
        self._state_names.append("active")
        self.add_parameter("mass_est", EE_MASS, "kg",
                           "Estimated end-effector mass (thesis 5.2: 5.564 kg)", minimum=0.0)
        self.add_parameter("cog_est", EE_COG, "m", "Estimated end-effector COG in the sensor "
                           "frame (thesis 5.2: [10.8151 0 136.3124] mm)", size=3)
        self.add_parameter("offset_est", SENSOR_OFFSETS, None, "Estimated JR3 offsets, N and "
                           "N.m (thesis 5.2: [39.3229 -39.6195 0] N, [6318.82 4388.85 "
                           "-443.42] N.mm)", size=N_DOF)
        self.set_units("offset_est", WRENCH_UNITS)
        self.add_parameter("T_filter", 0.0, "s", "Time constant of the first-order low-pass "
                           "filter on the measured wrench, 0 = off (thesis 6.2, Figure C.10)",
                           minimum=0.0)
        self.add_parameter("dead_zone", 0.0, None, "Dead-zone half-width on the measured "
                           "wrench, N and N.m, 0 = off (thesis 6.2, Figure C.10)", size=N_DOF,
                           minimum=0.0)
        self.set_units("dead_zone", WRENCH_UNITS)
        self.add_parameter("rate_gain", default_rate_gain(default_gains), "1", "Weight of the "
                           "modification rate fed forward in qd_ref (1 = J^-1 dX_mod/dt; the "
                           "impedance defaults to 0, see README)")

    def declare_signals(self) -> None:
        """Inputs, outputs and internal state, the same for the three controllers."""
        # Start values: see _input_starts (a consistent pose at rest, no contact).
        self.add_input("F_sensor", F_SENSOR_START, None, "JR3 reading in the sensor frame, "
                       "N and N.m (start: the reading at the start pose without contact)",
                       size=N_DOF)
        self.set_units("F_sensor", WRENCH_UNITS)
        self.add_input("q", Q_START, "rad", "Measured IRB 2000 joint angles (start: the "
                       "first sample of the default trajectory)", size=N_DOF)
        self.add_input("q_nom", Q_START, "rad", "Nominal joint position references (start: "
                       "the first sample of the default trajectory)", size=N_DOF)
        self.add_input("qd_nom", QD_START, "rad/s", "Nominal joint velocity references",
                       size=N_DOF)
        self.add_input("F_ref", 0.0, None, "Reference of the contact wrench F_est, N and N.m",
                       size=N_DOF)
        self.set_units("F_ref", WRENCH_UNITS)
        self.reset = False
        self.register_variable(Boolean(
            "reset", start=False, causality=Fmi2Causality.input,
            variability=Fmi2Variability.discrete,
            description="While true the law state (integrator) is held at zero "
                        "(thesis 6.2, Figure C.9)",
            getter=lambda: bool(self.reset), setter=self._set_reset))
        self._state_names.append("reset")
        self._input_names.append("reset")
        self._scalars["reset"] = ["reset"]
        every = (*_CHAIN_INPUTS, "reset")
        x_deps = (*self.x_mod_feedthrough, "reset") if self.x_mod_feedthrough else ("reset",)
        self.add_output("q_ref", "rad", "Modified joint position references", size=N_DOF,
                        depends_on=("q", "q_nom", *x_deps))
        self.add_output("qd_ref", "rad/s", "Modified joint velocity references", size=N_DOF,
                        depends_on=every)
        self.add_output("X_mod", None, "Cartesian modification in the TCP frame, m and rad; "
                        "the pose sent to the IK is X_nom - X_mod", size=N_DOF,
                        depends_on=x_deps)
        self.set_units("X_mod", POSE_UNITS)
        self.add_output("F_est", None, "Estimated contact wrench (beam on gripper, TCP "
                        "frame), N and N.m", size=N_DOF, depends_on=("F_sensor", "q"))
        self.set_units("F_est", WRENCH_UNITS)
        self.law_state = [0.0] * N_DOF
        self.filter_state = [0.0] * N_DOF
        self.last_q_ref = [0.0] * N_DOF
        self.last_qd_ref = [0.0] * N_DOF
        self.chain_error = ""
        self.add_state("law_state", "filter_state", "last_q_ref", "last_qd_ref", flat=True)
        self.add_state("chain_error")
        self._gains = None
        self._measured_key = None
        self._measured_value = [0.0] * N_DOF
        self._nominal_key = None
        self._nominal_value = ()
        self._inputs_checked = False
        self._step_signal: tuple[list[float], list[float]] | None = None

    def _active_getter(self, k):
        return lambda: bool(self.active[k])

    def _active_setter(self, k):
        def set_(value):
            self.active[k] = bool(value)
            self._dirty = True
        return set_

    def _set_reset(self, value) -> None:
        self.reset = bool(value)
        self._dirty = True

    # ----------------------------------------------------------------- hooks
    def gains(self):
        """The law's gains from the parameters (subclass)."""
        raise NotImplementedError

    def check_parameters(self) -> None:
        """Finite values, positive gains, non-negative ``T_filter``, ``dead_zone``, ``mass_est``."""
        super().check_parameters()
        name = self.modelName
        if self.T_filter < 0.0:
            raise InvalidParameterError(
                f"{name}: parameter T_filter = {self.T_filter} s must be >= 0 (0 = no filter)")
        if self.mass_est < 0.0:
            raise InvalidParameterError(
                f"{name}: parameter mass_est = {self.mass_est} kg must be >= 0")
        for k, w in enumerate(self.dead_zone):
            if w < 0.0:
                raise InvalidParameterError(
                    f"{name}: parameter dead_zone[{k + 1}] = {w} must be >= 0 (0 = none)")
        try:
            self.gains()
        except RoboticsError as exc:
            raise InvalidParameterError(f"{name}: parameter {exc}") from None

    def initialize(self) -> None:
        """Zero law state; the filter starts at the current measurement; nominal references."""
        self._gains = self.gains()
        self.law_state = [0.0] * N_DOF
        self.last_q_ref = list(self.q_nom)
        self.last_qd_ref = list(self.qd_nom)
        self.chain_error = ""
        self.filter_state = (self._measured() if self.check_inputs() is None
                             else [0.0] * N_DOF)

    # ----------------------------------------------------------------- computation
    # The per-step chain runs on plain floats (robotics.forcectl's *_floats functions,
    # the same numbers as its numpy functions); the inputs are checked finite first.
    def _measured(self) -> list[float]:
        """Gravity-compensated contact-frame wrench of the current inputs (memoized)."""
        key = exact_key(*self.F_sensor, *self.q, self.mass_est, *self.cog_est,
                        *self.offset_est)
        if self._measured_key != key:
            self._measured_value = estimate_contact_wrench_floats(
                self.F_sensor, self.q, self.mass_est, self.cog_est, self.offset_est)
            self._measured_key = key
        return self._measured_value

    def _estimate(self) -> tuple[list[float], list[float]]:
        """Measured contact wrench and the (filtered) estimate the law sees."""
        measured = self._measured()
        return measured, (list(self.filter_state) if self.T_filter > 0.0 else measured)

    def _law_signal(self, f_est: list[float]) -> list[float]:
        return law_input_floats(self._gains, f_est, self.F_ref, self.dead_zone)

    def _current_law_state(self) -> list[float]:
        return [0.0] * N_DOF if self.reset else list(self.law_state)

    def _selection(self) -> list[bool] | None:
        active = self.active
        return None if all(active) else list(active)

    def _nominal_rows(self, q_nom: list[float]) -> tuple[float, ...]:
        """``irb2000.fk_rows(q_nom)``, memoized on the last ``q_nom`` (the nominal
        references are often held over several steps)."""
        key = exact_key(*q_nom)
        if key != self._nominal_key:
            self._nominal_value = irb2000.fk_rows(q_nom)
            self._nominal_key = key
        return self._nominal_value

    def evaluate(self) -> None:
        """Outputs at the current time from the state and the current inputs."""
        if self._gains is None:
            self._gains = self.gains()
        # A refresh right after a do_step that checked these very inputs skips the check.
        bad = None if self._inputs_checked else self.check_inputs()
        try:
            if bad is not None:
                raise RoboticsError(f"input {bad} is not finite")
            if self._inputs_checked and self._step_signal is not None:
                f_est, u = self._step_signal
            else:
                _, f_est = self._estimate()
                u = self._law_signal(f_est)
            x_mod, rate = law_output_rate_floats(self._gains, u, self._current_law_state(),
                                                 self._selection())
            gain = self.rate_gain
            q_nom = list(self.q_nom)
            if any(x_mod) or any(rate):
                q_ref, qd_ref = joint_references_floats(
                    q_nom, self.qd_nom, self.q, x_mod,
                    [gain * r for r in rate], nominal_rows=self._nominal_rows(q_nom))
            else:
                q_ref, qd_ref = q_nom, list(self.qd_nom)
        except RoboticsError as exc:
            self.chain_error = str(exc)
            self.q_ref[:] = self.last_q_ref
            self.qd_ref[:] = self.last_qd_ref
            return
        self.chain_error = ""
        self.F_est[:] = f_est
        self.X_mod[:] = x_mod
        self.q_ref[:] = q_ref
        self.qd_ref[:] = qd_ref
        self.last_q_ref = q_ref
        self.last_qd_ref = qd_ref

    def advance(self, current_time: float, step_size: float) -> None:
        """Law and filter states over one step, inputs held (exact ZOH)."""
        if not math.isfinite(step_size):
            raise RoboticsError(f"step size h = {step_size} s must be a positive finite number")
        measured, f_est = self._estimate()
        u = self._law_signal(f_est)
        # Unfiltered, the evaluation at the end of the step sees the same estimate and law
        # input (the inputs are held): do_step hands them over.
        self._step_signal = (f_est, u) if self.T_filter == 0.0 else None
        state = law_state_step_floats(self._gains, u, self._current_law_state(), step_size,
                                      self._selection())
        self.law_state = [0.0] * N_DOF if self.reset else state
        if self.T_filter > 0.0:
            decay = math.exp(-step_size / self.T_filter)
            self.filter_state = [m + (y - m) * decay
                                 for y, m in zip(self.filter_state, measured, strict=True)]

    def do_step(self, current_time: float, step_size: float) -> bool:
        """``fmi2Discard`` naming the pose when the chain fails at the end of the step."""
        if not super().do_step(current_time, step_size):
            return False
        self._inputs_checked = True
        try:
            self._refresh()
        finally:
            self._inputs_checked = False
            self._step_signal = None
        if self.chain_error:
            self.error(f"{self.modelName}: at t = {current_time + step_size} s: "
                       f"{self.chain_error}")
            return False
        return True
