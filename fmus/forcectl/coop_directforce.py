"""DirectForce FMU: PI force control with anti-windup by tracking (thesis 4.3.1, 5.5).

Equations and variables: ``fmus/forcectl/README.md``; laws: :mod:`robotics.forcectl`.
"""

from __future__ import annotations

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.forcectl.base import ForceControllerBase  # noqa: E402
from robotics.forcectl import (  # noqa: E402
    DIRECT_FORCE_KC,
    DIRECT_FORCE_LIMIT,
    DIRECT_FORCE_TI,
    N_DOF,
    DirectForceGains,
)


class DirectForce(ForceControllerBase):
    """``X_mod = sat(Kc e + I)``, ``dI/dt = Kc e / Ti + (X_mod - v) / Tt``, ``e = F_ref - F_est``.

    ``v = Kc e + I`` is the unsaturated output.
    """

    description = "Direct force control of the IRB 2000 (PI with anti-windup, thesis 4.3.1)"
    x_mod_feedthrough = ("F_sensor", "q", "F_ref")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_common_parameters(DirectForceGains.create())
        self.add_parameter("Kc", DIRECT_FORCE_KC, None, "PI gain, m/N and rad/(N.m) "
                           "(thesis 5.5: 0.5 mm/N, 1e-5 rad/(N.mm))", size=N_DOF, minimum=0.0)
        self.set_units("Kc", ("m/N",) * 3 + ("rad/(N.m)",) * 3)
        self.add_parameter("Ti", DIRECT_FORCE_TI, "s", "Integral time (thesis 5.5: 0.3 s, "
                           "0.5 s)", size=N_DOF, minimum=0.0)
        self.add_parameter("Tt", DIRECT_FORCE_TI, "s", "Anti-windup tracking time (thesis "
                           "5.5: Tt = Ti)", size=N_DOF, minimum=0.0)
        self.add_parameter("X_limit", DIRECT_FORCE_LIMIT, None, "Output limit of X_mod, m "
                           "and rad (not in the thesis: 50 mm, 0.1 rad)", size=N_DOF, minimum=0.0)
        self.set_units("X_limit", ("m",) * 3 + ("rad",) * 3)
        self.declare_signals()

    def gains(self) -> DirectForceGains:
        """PI gains from the parameters."""
        return DirectForceGains.create(self.Kc, self.Ti, self.Tt, self.X_limit)
