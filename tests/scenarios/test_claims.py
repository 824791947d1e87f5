"""The claims of thesis section 5.6, checked on the 14 co-simulations run by the orchestrator.

Every assertion message carries the figures it compared. Where a claim does not hold with
the parameters the thesis leaves open (joint time constants, sensor noise, the path), the
test stays as an expected failure (strict, so it is noticed if it starts to hold) with the
reason. Figures are those of :mod:`scenarios.metrics`; force norms are over Fx, Fy, Fz (N)
and torque norms over Mx, My, Mz (N.m).
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.run import run
from scenarios import experiments as ex
from scenarios.metrics import deviation, pulse_effect, wrench
from scenarios.summary import summary_rows

pytestmark = pytest.mark.slow

FORCE_SCHEMES = ("direct_force", "impedance", "admittance")


@pytest.fixture(scope="session")
def runs(ssp_package):
    """name -> recorded result of every experiment (contact wrench and deviation, references,
    joints), at the SSDs' default step and stop time."""
    out = {}
    for e in ex.all_experiments():
        patterns = ["contact.F_contact[*]", "contact.dX[*]", "irb6.q[*]", "irb2000.q[*]"]
        if e.controller:
            patterns += ["fref.y[*]", "controller.F_est[*]"]
        out[e.name] = run(ssp_package, ssd=e.ssd, record=patterns)
    return out


@pytest.fixture(scope="session")
def summary(runs):
    return {row["experiment"]: row for row in summary_rows(runs)}


def rms_norm(result, part: slice) -> float:
    F = wrench(result)[:, part]
    return float(np.sqrt(np.mean(np.sum(F ** 2, axis=1))))


def forces(result) -> float:
    return rms_norm(result, slice(0, 3))


def torques(result) -> float:
    return rms_norm(result, slice(3, 6))


def table(runs, names, fn) -> str:
    return ", ".join(f"{n}: {fn(runs[n]):.4g}" for n in names)


# 1. ------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", FORCE_SCHEMES)
def test_1_every_force_control_scheme_lowers_the_contact_forces(runs, scheme):
    pos, fc = runs["position_fref0"], runs[f"{scheme}_fref0"]
    assert forces(fc) < forces(pos), \
        f"RMS |F|: position {forces(pos):.4g} N, {scheme} {forces(fc):.4g} N"
    assert torques(fc) < torques(pos), \
        f"RMS |M|: position {torques(pos):.4g} N.m, {scheme} {torques(fc):.4g} N.m"


# 2. ------------------------------------------------------------------------------------
def test_2_admittance_keeps_the_forces_least_near_zero(runs):
    names = [f"{s}_fref0" for s in FORCE_SCHEMES]
    adm = forces(runs["admittance_fref0"])
    assert all(adm >= forces(runs[n]) for n in names), \
        f"RMS |F| with F_ref = 0: {table(runs, names, forces)} N"


@pytest.mark.xfail(strict=True, reason=(
    "With the thesis' gains on the 4 N/mm beam, impedance control (K = 0.7 N/mm in series "
    "with the beam, D/K = 14 ms) complies almost statically with the IRB 6's lag behind its "
    "reference (no velocity feed-forward on the master: 30 ms x 0.25 m/s = 7.5 mm), while the "
    "direct force PI needs 3 Ti / 2 = 0.45 s to integrate it away; the thesis' joint time "
    "constants and path are not given, so this order is not the thesis'."))
def test_2_direct_force_keeps_the_forces_nearest_zero(runs):
    names = [f"{s}_fref0" for s in FORCE_SCHEMES]
    df = forces(runs["direct_force_fref0"])
    assert all(df <= forces(runs[n]) for n in names), \
        f"RMS |F| with F_ref = 0: {table(runs, names, forces)} N"


# 3. ------------------------------------------------------------------------------------
def test_3_the_pulse_does_not_change_the_motion_under_position_control(runs):
    a, b = runs["position_fref0"], runs["position_fref0_pulse"]
    for name in a.dtype.names:
        if name.startswith(("irb6.q", "irb2000.q", "contact.dX")):
            diff = float(np.max(np.abs(a[name] - b[name])))
            assert diff == 0.0, f"{name} changes by {diff:.3g} with the pulse"
    # ... and the contact force differs only by the pulse itself, while it lasts. Outputs
    # recorded at t_k are those after the step ending at t_k, computed with the inputs held
    # over it (F_dist from t_k - h): the pulse shows one communication step late.
    dFz = b["contact.F_contact[3]"] - a["contact.F_contact[3]"]
    t = b["time"] - ex.STEP_SIZE
    start, end = ex.PULSE["start"], ex.PULSE["start"] + ex.PULSE["duration"]
    on = (t >= start - 1e-9) & (t < end - 1e-9)
    assert np.allclose(dFz[on], ex.PULSE["amplitude"]) and np.all(dFz[~on] == 0.0)


# 4. ------------------------------------------------------------------------------------
def _extra_z(runs, scheme):
    a, b = runs[f"{scheme}_fref0_pulse"], runs[f"{scheme}_fref0"]
    t = a["time"]
    after = t >= ex.PULSE["start"]
    return t[after], (deviation(a) - deviation(b))[after, 2]


@pytest.mark.parametrize("scheme", FORCE_SCHEMES)
def test_4_the_pulse_adds_position_error_that_is_then_removed(summary, scheme):
    s = summary[f"{scheme}_fref0_pulse"]
    assert s["pulse_peak"] > 1e-4, f"{scheme}: extra deviation {s['pulse_peak']:.3g} m"
    assert s["pulse_removal"] < 1.5, \
        f"{scheme}: extra deviation {s['pulse_peak']:.3g} m removed after {s['pulse_removal']} s"


def test_4_admittance_adds_the_smallest_extra_error_but_removes_it_slowest(runs, summary):
    rows = {s: summary[f"{s}_fref0_pulse"] for s in FORCE_SCHEMES}
    figures = ", ".join(f"{s}: peak {r['pulse_peak'] * 1e3:.3g} mm, removed in "
                        f"{r['pulse_removal']:.3g} s" for s, r in rows.items())
    adm = rows["admittance"]
    assert all(adm["pulse_peak"] <= r["pulse_peak"] for r in rows.values()), figures
    assert all(adm["pulse_removal"] >= r["pulse_removal"] for r in rows.values()), figures
    # The same order with a bar of 1 % of each peak instead of 5 % (the direct force PI's
    # integral tail is then counted longer; see scenarios.metrics for an absolute bar).
    removal = {}
    for scheme in FORCE_SCHEMES:
        a, b = runs[f"{scheme}_fref0_pulse"], runs[f"{scheme}_fref0"]
        removal[scheme] = pulse_effect(a["time"], deviation(a), deviation(b),
                                       ex.PULSE["start"], fraction=0.01)[1]
    text = ", ".join(f"{s}: {r:.3g} s" for s, r in removal.items())
    assert all(removal["admittance"] >= r for r in removal.values()), f"1 % bar: {text}"


def test_4_impedance_adds_the_largest_extra_error_and_oscillates(runs, summary):
    rows = {s: summary[f"{s}_fref0_pulse"] for s in FORCE_SCHEMES}
    peaks = ", ".join(f"{s}: {r['pulse_peak'] * 1e3:.3g} mm" for s, r in rows.items())
    assert all(rows["impedance"]["pulse_peak"] >= r["pulse_peak"] for r in rows.values()), peaks
    # Oscillation: the extra deviation along z swings past zero to the other side by more
    # than 10 % of its peak; the integrating schemes return without overshoot (< 2 %).
    overshoot = {}
    for s in FORCE_SCHEMES:
        _, dz = _extra_z(runs, s)
        main = dz[np.argmax(np.abs(dz))]
        overshoot[s] = float(np.max(-np.sign(main) * dz) / abs(main))
    text = ", ".join(f"{s}: {o:.1%}" for s, o in overshoot.items())
    assert overshoot["impedance"] > 0.10, f"overshoot of the extra z deviation: {text}"
    assert overshoot["direct_force"] < 0.02 and overshoot["admittance"] < 0.02, text


# 5. ------------------------------------------------------------------------------------
#: Steady-state error tolerance. In steady state the controller's estimate F_est equals
#: F_ref, and the true contact wrench differs from it by the sensor noise seen in the TCP
#: frame (std 0.2 N; 0.2 N x 0.281 m = 0.056 N.m through the sensor-to-TCP lever, measured
#: 0.054-0.059 N.m), so the mean error over the 500 samples of the window is that noise's
#: mean: 4 standard errors (0.036 N, 0.010 N.m) plus 1 % of the reference.
def _tolerance(ref: float, i: int) -> float:
    return 0.01 * abs(ref) + (0.036 if i < 3 else 0.010)


@pytest.mark.parametrize("variant", ["fref_const", "fref_const_pulse"])
@pytest.mark.parametrize("scheme", ["direct_force", "admittance"])
def test_5_direct_force_and_admittance_track_f_ref_with_zero_steady_state_error(
        summary, scheme, variant):
    s = summary[f"{scheme}_{variant}"]
    errors = [s[f"ss_err[{i + 1}]"] for i in range(6)]
    text = ", ".join(f"{e:.3g}" for e in errors)
    for i, (e, ref) in enumerate(zip(errors, ex.FREF_CONST, strict=True)):
        assert abs(e) <= _tolerance(ref, i), f"{scheme}_{variant}: F_ref - F = [{text}]"


def _rise(summary, name, part):
    return [summary[name][f"rise[{i + 1}]"] for i in part]


def test_5_admittance_responds_more_slowly_in_torque(summary):
    df = _rise(summary, "direct_force_fref_const", range(3, 6))
    adm = _rise(summary, "admittance_fref_const", range(3, 6))
    assert all(a > d for a, d in zip(adm, df, strict=True)), \
        f"10-90 % rise times of Mx, My, Mz: direct force {df} s, admittance {adm} s"


@pytest.mark.xfail(strict=True, reason=(
    "On the 4 N/mm beam the admittance loop is first order with time constant D / K_beam = "
    "0.7 / 4 = 0.175 s (rise 0.38 s), while the direct force PI with Kc K_beam = 2 completes "
    "only 2/3 of a step at once and integrates the rest with 3 Ti / 2 = 0.45 s (rise about "
    "0.5 s): with the thesis' gains admittance is the faster of the two for forces; the "
    "thesis' claim holds for the torques (test above)."))
def test_5_admittance_responds_more_slowly_in_force(summary):
    df = _rise(summary, "direct_force_fref_const", range(3))
    adm = _rise(summary, "admittance_fref_const", range(3))
    assert all(a > d for a, d in zip(adm, df, strict=True)), \
        f"10-90 % rise times of Fx, Fy, Fz: direct force {df} s, admittance {adm} s"


@pytest.mark.parametrize("scheme", ["direct_force", "admittance"])
def test_5_the_pulse_does_not_change_the_tracking(summary, scheme):
    a, b = summary[f"{scheme}_fref_const"], summary[f"{scheme}_fref_const_pulse"]
    for i in range(6):
        ea, eb = a[f"ss_err[{i + 1}]"], b[f"ss_err[{i + 1}]"]
        assert abs(ea - eb) < 1e-3, f"{scheme}: ss_err[{i + 1}] {ea:.4g} without, {eb:.4g} with"
        ra, rb = a[f"rise[{i + 1}]"], b[f"rise[{i + 1}]"]
        assert abs(ra - rb) < 0.01, f"{scheme}: rise[{i + 1}] {ra:.4g} s without, {rb:.4g} s with"
    # ... and tracking F_ref does not change how the pulse is removed ("as in earlier
    # simulations"): the same extra deviation and removal time as with F_ref = 0.
    p, q = summary[f"{scheme}_fref0_pulse"], b
    text = (f"{scheme}: F_ref = 0: peak {p['pulse_peak'] * 1e3:.4g} mm, removed in "
            f"{p['pulse_removal']:.4g} s; F_ref const: {q['pulse_peak'] * 1e3:.4g} mm, "
            f"{q['pulse_removal']:.4g} s")
    assert q["pulse_peak"] == pytest.approx(p["pulse_peak"], rel=0.01), text
    assert abs(q["pulse_removal"] - p["pulse_removal"]) <= 0.005, text


# 6. ------------------------------------------------------------------------------------
def test_6_direct_force_follows_a_varying_f_ref_faster_than_admittance(summary):
    df = [summary["direct_force_fref_varying"][f"lag[{i + 1}]"] for i in range(6)]
    adm = [summary["admittance_fref_varying"][f"lag[{i + 1}]"] for i in range(6)]
    text = f"best-fit lags: direct force {df} s, admittance {adm} s"
    assert np.mean(df) < np.mean(adm), text


# The beam's damper -----------------------------------------------------------------------
# Not a claim of 5.6: the reason the experiments bind D = 0 (README, "The beam runs without
# its damper"). With the thesis' D = 0.1 N.s/mm the direct force loop diverges through the
# communication step; the other schemes run with it and barely change.

THESIS_DAMPER = {f"contact.D[{i}]": 100.0 for i in (1, 2, 3)}


def test_the_thesis_damper_makes_direct_force_diverge(runs, ssp_package):
    name = "direct_force_fref0"
    damped = run(ssp_package, ssd=ex.experiment(name).ssd, parameters=THESIS_DAMPER,
                 record=["contact.F_contact[*]"])
    peak = float(np.abs(wrench(damped)[:, :3]).max())
    without = float(np.abs(wrench(runs[name])[:, :3]).max())
    # 10 times the undamped peak: the loop of gain Kc D / T = 1.7 per step diverged.
    assert peak > 10 * without, (f"{name}: peak |F| {peak:.4g} N with the thesis' damper, "
                                 f"{without:.4g} N without: expected divergence")


@pytest.mark.parametrize("name", ["position_fref0", "impedance_fref0", "admittance_fref0"])
def test_the_thesis_damper_changes_the_other_schemes_little(runs, ssp_package, name):
    damped = run(ssp_package, ssd=ex.experiment(name).ssd, parameters=THESIS_DAMPER,
                 record=["contact.F_contact[*]"])
    with_d, without = forces(damped), forces(runs[name])
    assert abs(with_d - without) <= 0.05 * without, (
        f"{name}: RMS |F| {with_d:.4g} N with the thesis' damper, {without:.4g} N without")
