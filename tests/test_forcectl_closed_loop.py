"""Closed loop of each force controller with first-order joints and a plain spring (no SSP).

The harness is :func:`robotics.forcectl.simulate_spring_contact`: IRB 2000 kinematics,
first-order joints (T = 0.03 s, the IRB2000 FMU's default, with the qd_ref feed-forward),
a JR3 reading with weight and offsets, the spring of thesis 5.4 without damping, the
thesis gains of 5.5 and the default step of 1 ms. Expectations are the analytic
steady states: F = F_ref for the schemes with integral action; for the impedance, the
series connection of the controller stiffness K and the spring K_env.
"""

from __future__ import annotations

import numpy as np
import pytest

from robotics.forcectl import (
    AdmittanceGains,
    DirectForceGains,
    ImpedanceGains,
    simulate_spring_contact,
)

F_REF = np.array([1.0, 2.0, 3.0, 0.2, 0.1, 0.05])  # thesis 5.6: (1 2 3) N, (200 100 50) N.mm
K_ENV = np.array([4000.0] * 3 + [1000.0] * 3)  # thesis 5.4: 4 N/mm, 1e6 N.mm/rad


@pytest.mark.parametrize(
    ("gains", "t_end"),
    [(DirectForceGains.create(), 8.0), (AdmittanceGains.create(), 4.0)],
    ids=["direct_force", "admittance"],
)
def test_integral_schemes_reach_f_ref_with_zero_steady_state_error(gains, t_end):
    run = simulate_spring_contact(gains, F_REF, t_end)
    np.testing.assert_allclose(run["F"][-1], F_REF, rtol=1e-6, atol=1e-9)
    # the estimate (exact gravity parameters, no noise) is the true contact wrench
    np.testing.assert_allclose(run["F_est"], run["F"], atol=1e-9)
    # the TCP moved away from the spring's rest pose until the spring pulls with F_ref:
    # X = X_nom - X_mod with X_mod = F_ref / K_env (to first order in the small rotations)
    np.testing.assert_allclose(run["X_mod"][-1], F_REF / K_ENV, rtol=1e-3)


def test_impedance_settles_at_the_compliance_it_promises():
    offset = np.array([1e-3, 2e-3, -1e-3, 1e-3, 2e-3, -1e-3])  # m and rad
    imp = ImpedanceGains.create()
    run = simulate_spring_contact(imp, F_REF, 1.5, env_offset=offset)
    # springs in series: the controller yields F / K while the beam takes F / K_env
    k = np.array([700.0] * 3 + [100.0] * 3)
    f_expected = offset * k * K_ENV / (k + K_ENV)
    np.testing.assert_allclose(run["F"][-1], f_expected, rtol=2e-3)
    np.testing.assert_allclose(run["X_mod"][-1], -run["F"][-1] / k, rtol=1e-6)


def test_impedance_ignores_f_ref():
    run = simulate_spring_contact(ImpedanceGains.create(), F_REF, 0.2)
    without = simulate_spring_contact(ImpedanceGains.create(), np.zeros(6), 0.2)
    for name in ("F", "F_est", "X_mod", "q"):
        np.testing.assert_array_equal(run[name], without[name], err_msg=name)
    # With the spring at rest at the nominal pose the wrench is the rounding of the poses
    # (FK, IK: a few units in the last place of the 1-2 m reach) times the stiffness; the
    # platform's libm and numpy decide the last bits, so the bound is 32 eps (7e-15 m).
    peak = np.abs(run["F"]).max(axis=0)
    assert np.all(peak <= K_ENV * 32 * np.finfo(float).eps), f"peak |F| {peak} N, N.m"


def test_inactive_dof_keeps_its_contact_force():
    active = np.array([True, True, False, True, True, True])
    run = simulate_spring_contact(DirectForceGains.create(), F_REF, 1.0, active=active)
    assert np.all(run["X_mod"][:, 2] == 0.0)
    # F_z stays (nearly) at its initial 0 N while the other forces move towards F_ref
    assert np.max(np.abs(run["F"][:, 2])) < 1e-3 * F_REF[2]
    assert run["F"][-1, 1] > 0.5 * F_REF[1]
