"""IRB6 FMU: the master robot's five first-order joints and its forward kinematics.

Equations and variables: ``fmus/irb6/README.md``. Joint model: :mod:`robotics.plant`;
kinematics: :func:`robotics.irb6.fk`.
"""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.common import InvalidParameterError  # noqa: E402
from fmus.plant import JointPlant  # noqa: E402
from robotics import irb6  # noqa: E402
from robotics.plant import first_order_step_floats, saturate_floats  # noqa: E402
from robotics.trajectory import load_table  # noqa: E402

N = irb6.N_JOINTS
#: Default joint time constant, s. The thesis gives none (chapter 5: "first order
#: systems"); 0.03 s is a stiff industrial position loop (about 5 Hz bandwidth).
T_DEFAULT = 0.03
_ZEROS = (0.0,) * N
_LIMITS = (irb6.JOINT_LIMITS[0].tolist(), irb6.JOINT_LIMITS[1].tolist())
#: Default initial joints: the first row of the bundled default trajectory table, so the
#: robot starts where the default Trajectory FMU starts.
Q0_DEFAULT = fmus.once("IRB6.q0", lambda: tuple(load_table(fmus.default_table(_ROOT))[1][0]
                                                  .tolist()))


class IRB6(JointPlant):
    """Five decoupled first-order joints ``dq/dt = (q_ref - q)/T`` with joint stops."""

    robot = "IRB6"
    joint_names = irb6.JOINT_NAMES

    description = "ABB IRB 6 master: 5 first-order position-servo joints, TCP pose by forward6"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameter("T", T_DEFAULT, "s", "Joint time constant (thesis: none given)",
                           size=N, minimum=0.0)
        self.add_parameter("q0", Q0_DEFAULT, "rad",
                           "Initial joint value (default: first trajectory row)",
                           size=N)
        self.add_parameter("tool_length", 0.0, "m",
                           "Tool length beyond the flange along tool x (forward6.m: tool)")
        self.add_input("q_ref", 0.0, "rad", "Joint position reference", size=N)
        self.add_output("q", "rad", "Joint value (absolute angle)", size=N)
        self.add_output("qd", "rad/s", "Joint velocity at the end of the step", size=N)
        self.add_output("p", "m", "TCP position in the IRB 6 base frame (world)", size=3)
        self.add_output("quat", None, "TCP orientation quaternion [w, x, y, z], w >= 0",
                        size=4)
        self.declare_state()

    def check_parameters(self) -> None:
        """T positive, q0 inside the joint limits of forward6.m."""
        super().check_parameters()
        self.check_time_constants()
        lower, upper = irb6.JOINT_LIMITS
        for i in range(N):
            if not lower[i] <= self.q0[i] <= upper[i]:
                raise InvalidParameterError(
                    f"IRB6: parameter q0[{i + 1}] = {math.degrees(self.q0[i]):.4f} deg is "
                    f"outside {irb6.JOINT_NAMES[i]}'s limits [{math.degrees(lower[i]):.1f}, "
                    f"{math.degrees(upper[i]):.1f}] deg")
        d23 = self.q0[1] - self.q0[2]
        if abs(d23) > irb6.J23_LIMIT:
            raise InvalidParameterError(
                f"IRB6: parameters q0[2] - q0[3] = {math.degrees(d23):.4f} deg exceed the "
                f"parallelogram limit +-{math.degrees(irb6.J23_LIMIT):.1f} deg")

    def evaluate(self) -> None:
        """Outputs from the joint state: q, qd and the TCP pose by forward kinematics."""
        self.publish(irb6.fk_rows(self.x, tool_length=self.tool_length, check=False))

    def advance(self, current_time: float, step_size: float) -> None:
        """Exact step of the first-order joints, then the joint stops (robotics.plant)."""
        q_ref = self.q_ref
        T, factors = self.step_factors(step_size)
        x, xd = first_order_step_floats(self.x, q_ref, _ZEROS, T, step_size, factors)
        lower, upper = _LIMITS
        x, xd, hit = saturate_floats(x, xd, lower, upper)
        # Parallelogram stop |q2 - q3| <= J23_LIMIT: joint 3 is held relative to joint 2.
        d23 = x[1] - x[2]
        if abs(d23) > irb6.J23_LIMIT:
            x[2] = x[1] - math.copysign(irb6.J23_LIMIT, d23)
            xd[2] = xd[1]
            x, xd, hit3 = saturate_floats(x, xd, lower, upper)
            hit = [a or b for a, b in zip(hit, hit3, strict=True)]
            hit[2] = True
        if any(hit):
            self.warn_new_stops(x, q_ref, hit, current_time + step_size)
        self.store(x, xd, hit)
