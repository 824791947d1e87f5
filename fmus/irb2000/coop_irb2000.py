"""IRB2000 FMU: the slave robot's six first-order joints and its forward kinematics.

Equations and variables: ``fmus/irb2000/README.md``. Joint model: :mod:`robotics.plant`;
kinematics: :func:`robotics.irb2000.fk` (Table 2.1, TCP of the gripper).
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
from robotics import irb2000  # noqa: E402
from robotics.plant import first_order_step_floats, saturate_floats  # noqa: E402
from robotics.trajectory import load_table  # noqa: E402

N = 6
#: Default joint time constant, s. The thesis gives none (chapter 5: "first order
#: systems"); 0.03 s is a stiff industrial position loop (about 5 Hz bandwidth).
T_DEFAULT = 0.03
#: Default initial joints: the first row of the bundled default trajectory table, so the
#: robot starts where the default Trajectory FMU starts.
Q0_DEFAULT = fmus.once("IRB2000.q0", lambda: tuple(load_table(fmus.default_table(_ROOT))[2][0]
                                                     .tolist()))


class IRB2000(JointPlant):
    """Six first-order joints ``dq/dt = qd_ref + (q_ref - q)/T`` with joint stops."""

    robot = "IRB2000"
    joint_names = tuple(f"joint {i + 1}" for i in range(N))

    description = ("ABB IRB 2000 slave: 6 first-order position-servo joints with velocity "
                   "feed-forward, TCP pose by Table 2.1")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        lower, upper = irb2000.JOINT_LIMITS
        self.add_parameter("T", T_DEFAULT, "s", "Joint time constant (thesis: none given)",
                           size=N, minimum=0.0)
        self.add_parameter("q0", Q0_DEFAULT, "rad",
                           "Initial joint value (absolute angle; default: first trajectory row)",
                           size=N)
        self.add_parameter("q_min", lower, "rad", "Lower joint stop (thesis: none given)",
                           size=N)
        self.add_parameter("q_max", upper, "rad", "Upper joint stop (thesis: none given)",
                           size=N)
        self.add_input("q_ref", 0.0, "rad", "Joint position reference", size=N)
        self.add_input("qd_ref", 0.0, "rad/s", "Joint velocity reference (feed-forward)",
                       size=N)
        self.add_output("q", "rad", "Joint value (absolute angle)", size=N)
        self.add_output("qd", "rad/s", "Joint velocity at the end of the step", size=N)
        self.add_output("p", "m", "TCP position in the IRB 2000 base frame", size=3)
        self.add_output("quat", None, "TCP orientation quaternion [w, x, y, z], w >= 0",
                        size=4)
        self.declare_state()

    def check_parameters(self) -> None:
        """T positive, q_min < q_max, q0 between them."""
        super().check_parameters()
        self.check_time_constants()
        for i in range(N):
            if not self.q_min[i] < self.q_max[i]:
                raise InvalidParameterError(
                    f"IRB2000: parameters q_min[{i + 1}] = {self.q_min[i]} rad and "
                    f"q_max[{i + 1}] = {self.q_max[i]} rad: need q_min < q_max")
            if not self.q_min[i] <= self.q0[i] <= self.q_max[i]:
                raise InvalidParameterError(
                    f"IRB2000: parameter q0[{i + 1}] = {math.degrees(self.q0[i]):.4f} deg is "
                    f"outside joint {i + 1}'s limits [{math.degrees(self.q_min[i]):.1f}, "
                    f"{math.degrees(self.q_max[i]):.1f}] deg")

    def evaluate(self) -> None:
        """Outputs from the joint state: q, qd and the TCP pose by forward kinematics."""
        self.publish(irb2000.fk_rows(self.x))

    def advance(self, current_time: float, step_size: float) -> None:
        """Exact step of the first-order joints, then the joint stops (robotics.plant)."""
        q_ref = self.q_ref
        T, factors = self.step_factors(step_size)
        x, xd = first_order_step_floats(self.x, q_ref, self.qd_ref, T, step_size, factors)
        x, xd, hit = saturate_floats(x, xd, self.q_min, self.q_max)
        if any(hit):
            self.warn_new_stops(x, q_ref, hit, current_time + step_size)
        self.store(x, xd, hit)
