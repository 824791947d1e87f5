"""Admittance FMU: D dX_mod/dt = F_ref - F_est with M = K = 0 (thesis 4.3.3, 5.5).

Equations and variables: ``fmus/forcectl/README.md``; laws: :mod:`robotics.forcectl`.
"""

from __future__ import annotations

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.forcectl.base import ForceControllerBase  # noqa: E402
from robotics.forcectl import ADMITTANCE_D, N_DOF, AdmittanceGains  # noqa: E402


class Admittance(ForceControllerBase):
    """``D dX_mod/dt = e``, ``e = F_ref - F_est``."""

    description = "Position-based admittance control of the IRB 2000 (thesis 4.3.3)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_common_parameters(AdmittanceGains.create())
        self.add_parameter("D", ADMITTANCE_D, None, "Damping, N.s/m and N.m.s/rad (thesis "
                           "5.5: 0.7 N.s/mm, 5e4 N.mm.s/rad)", size=N_DOF, minimum=0.0)
        self.set_units("D", ("N.s/m",) * 3 + ("N.m.s/rad",) * 3)
        self.declare_signals()

    def gains(self) -> AdmittanceGains:
        """Damping from the parameters."""
        return AdmittanceGains.create(self.D)
