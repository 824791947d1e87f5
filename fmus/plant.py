"""Shared body of the two robot plant FMUs (IRB6, IRB2000): first-order joints with stops.

A plant declares its variables (parameters ``T``, ``q0``; inputs ``q_ref``; outputs ``q``,
``qd``, ``p``, ``quat``), calls :meth:`JointPlant.declare_state` and implements
``evaluate`` (with :meth:`JointPlant.publish`) and ``advance`` (with
:meth:`JointPlant.step_factors`, :meth:`JointPlant.warn_new_stops` and
:meth:`JointPlant.store`). Equations: :mod:`robotics.plant`.
"""

from __future__ import annotations

import math

from fmus.common import CoopSlave, InvalidParameterError
from robotics.errors import RoboticsError
from robotics.frames import quat_from_rows
from robotics.plant import check_time_constants, first_order_factors

__all__ = ["JointPlant"]


class JointPlant(CoopSlave):
    """Joint state ``x``, ``xd``, ``at_stop`` and the helpers both robot plants share."""

    #: Robot name in messages, and the joint names (``joint 1`` ...), set by the subclass.
    robot = ""
    joint_names: tuple[str, ...] = ()

    def declare_state(self) -> None:
        """Joint state (part of the FMU state) and the memo of the step factors."""
        n = len(self.joint_names)
        self.x = [0.0] * n
        self.xd = [0.0] * n
        self.at_stop = [False] * n
        self.add_state("x", "xd", "at_stop", flat=True)
        self._factor_T: list[float] = []
        self._factors: dict[float, tuple[list[float], list[float]]] = {}

    def check_time_constants(self) -> None:
        """Every ``T[i]`` positive and finite, else an error naming the parameter."""
        try:
            check_time_constants(self.T, "T")
        except RoboticsError as exc:
            raise InvalidParameterError(f"{self.robot}: parameter {exc}") from None

    def initialize(self) -> None:
        """Start at rest at q0."""
        self.x = list(self.q0)
        self.xd = [0.0] * len(self.x)
        self.at_stop = [False] * len(self.x)

    def publish(self, rows) -> None:
        """Outputs ``q``, ``qd`` from the state and ``p``, ``quat`` from the TCP pose rows
        ``(r11, r12, r13, px, r21, ..., pz)`` of the forward kinematics."""
        r11, r12, r13, px, r21, r22, r23, py, r31, r32, r33, pz = rows
        self.q[:] = self.x
        self.qd[:] = self.xd
        self.p[:] = (px, py, pz)
        self.quat[:] = quat_from_rows((r11, r12, r13, r21, r22, r23, r31, r32, r33))

    def step_factors(self, step_size: float) -> tuple[list[float], list[float]]:
        """A copy of ``T`` and :func:`robotics.plant.first_order_factors` ``(T, h)``,
        memoized on ``T`` and the step size (positive: equal values are the same bits).

        Several step sizes are kept: a master passes ``t_k+1 - t_k`` of its time grid,
        which takes a handful of values one ulp apart (12 over the 8000 steps of 1 ms of
        the experiments)."""
        if self.T != self._factor_T:
            self._factor_T = list(self.T)
            self._factors.clear()
        value = self._factors.get(step_size)
        if value is None:
            if len(self._factors) >= 64:  # a master with a varying step size
                self._factors.clear()
            T = list(self.T)
            value = self._factors[step_size] = (T, first_order_factors(T, step_size))
        return value

    def warn_new_stops(self, x, q_ref, hit, t_end: float) -> None:
        """One fmi2Warning for each joint that has just reached its stop."""
        for i, name in enumerate(self.joint_names):
            if hit[i] and not self.at_stop[i]:
                self.warn(f"{self.robot}: {name} at its stop, q[{i + 1}] = "
                          f"{math.degrees(x[i]):.4f} deg (q_ref[{i + 1}] = "
                          f"{math.degrees(q_ref[i]):.4f} deg) at t = {t_end:.6g} s")

    def store(self, x, xd, hit) -> None:
        """The joint state at the end of a step (lists the step made: kept as they are)."""
        self.x, self.xd, self.at_stop = x, xd, hit
