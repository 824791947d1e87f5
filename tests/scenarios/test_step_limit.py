"""The largest stable step of the direct force experiment, against the sampled loop's analysis.

``fmus/forcectl/README.md`` ("Default step") derives it from the rotational loop alone:
the PI of gain ``Kc K_rot`` with its rate fed forward, first-order joints of time
constant ``T``, the beam a spring, and the steps of delay the algorithm puts around the
loop: none with Gauss-Seidel in the SSD's order (trajectory, plants, contact,
controller), two with Jacobi (BeamContact's output lags the plant by one step, the
controller's the contact by another). The analysis here is the spectral radius of that
scalar loop's state matrix, independent of the FMUs' code; the co-simulation must be
stable below its bound and diverge (into a limit cycle bounded by the PI's output limit)
above it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.run import run
from robotics import forcectl
from scenarios import experiments as ex

pytestmark = pytest.mark.slow

T_JOINT = 0.03  # the IRB2000 FMU's default joint time constant, s
K_ROT = 1000.0  # the beam's rotational stiffness, N.m/rad (thesis 5.4)


def spectral_radius(h: float, delays: int) -> float:
    """Of the rotational loop at step ``h`` with ``delays`` steps between the joint angle
    and the controller's input. State ``[x_k, x_k-1, ..., x_k-delays, I_k]``."""
    kc, ti = forcectl.DIRECT_FORCE_KC[3], forcectl.DIRECT_FORCE_TI[3]
    a = math.exp(-h / T_JOINT)
    n = delays + 2
    e = np.zeros(n)
    e[delays] = K_ROT  # e = F_ref - F_est = K_rot x (F_est grows with X_mod = -x)
    v = kc * e
    v[n - 1] += 1.0  # v = Kc e + I, the joint reference is -v
    x_ss = -v - T_JOINT * kc * e / ti  # the reference plus T times the fed-forward rate
    A = np.zeros((n, n))
    A[0] = (1.0 - a) * x_ss
    A[0, 0] += a
    for j in range(1, delays + 1):
        A[j, j - 1] = 1.0
    A[n - 1] = h * kc * e / ti
    A[n - 1, n - 1] += 1.0
    return float(max(abs(np.linalg.eigvals(A))))


def step_limit(delays: int) -> float:
    """The smallest step (to 10 us) at which the loop's spectral radius exceeds 1."""
    h = 1e-5
    while spectral_radius(h, delays) <= 1.0:
        h += 1e-5
    return h


def test_the_analysis_gives_the_documented_limits():
    assert step_limit(0) == pytest.approx(5.7e-3, abs=0.05e-3)
    assert step_limit(2) == pytest.approx(1.86e-3, abs=0.05e-3)


@pytest.mark.parametrize("algorithm,delays", [("jacobi", 2), ("gauss-seidel", 0)])
def test_direct_force_is_stable_below_the_limit_and_not_above(ssp_package, algorithm,
                                                               delays):
    limit = step_limit(delays)
    peaks = {}
    for factor in (0.8, 1.25):
        result = run(ssp_package, ssd=ex.experiment("direct_force_fref0").ssd,
                     step_size=factor * limit, stop_time=3.0, algorithm=algorithm,
                     record=["contact.F_contact[*]"])
        torque = np.column_stack([result[f"contact.F_contact[{i}]"] for i in (4, 5, 6)])
        peaks[factor] = float(np.abs(torque).max())
    figures = (f"{algorithm}, limit {limit * 1e3:.2f} ms: peak |M| {peaks[0.8]:.3g} N.m at "
               f"0.8 x, {peaks[1.25]:.3g} N.m at 1.25 x")
    # At 1 ms the peak is 0.74 N.m (the motion's own torque); diverged, the PI's output
    # limit (0.1 rad on the 1000 N.m/rad beam) bounds it near 10 N.m and more.
    assert peaks[0.8] < 1.5, figures
    assert peaks[1.25] > 5.0, figures
