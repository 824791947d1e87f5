"""Impedance FMU: inverse impedance with M = 0 (thesis 4.3.2, 5.5).

Equations and variables: ``fmus/forcectl/README.md``; laws: :mod:`robotics.forcectl`.
"""

from __future__ import annotations

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.forcectl.base import ForceControllerBase  # noqa: E402
from robotics.forcectl import IMPEDANCE_D, IMPEDANCE_K, N_DOF, ImpedanceGains  # noqa: E402


class Impedance(ForceControllerBase):
    """``D dX_mod/dt + K X_mod = -F_est`` (the gripper's wrench on the beam); F_ref unused."""

    description = "Position-based impedance control of the IRB 2000 (thesis 4.3.2)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_common_parameters(ImpedanceGains.create())
        self.add_parameter("K", IMPEDANCE_K, None, "Stiffness, N/m and N.m/rad (thesis 5.5: "
                           "0.7 N/mm, 1e5 N.mm/rad)", size=N_DOF, minimum=0.0)
        self.set_units("K", ("N/m",) * 3 + ("N.m/rad",) * 3)
        self.add_parameter("D", IMPEDANCE_D, None, "Damping, N.s/m and N.m.s/rad (thesis "
                           "5.5: 0.01 N.s/mm, 500 N.mm.s/rad)", size=N_DOF, minimum=0.0)
        self.set_units("D", ("N.s/m",) * 3 + ("N.m.s/rad",) * 3)
        self.declare_signals()

    def gains(self) -> ImpedanceGains:
        """Stiffness and damping from the parameters."""
        return ImpedanceGains.create(self.K, self.D)
