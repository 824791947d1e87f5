"""Another tool runs the same SSP files: libcosim (libcosimpy) against the orchestrator.

Same FMUs, same SSD, same Jacobi ordering: the results must agree. Stated tolerance:
1e-9 absolute (N, N.m, rad) on every recorded signal. Measured: ~5e-12 N, from libcosim's
time in integer nanoseconds (``t = k * 1000000 ns`` converted to s differs from the
orchestrator's ``k * 1e-3`` in the last bits, and the trajectory is interpolated at that
time). Stop time 1 s instead of 6 s to keep the suite fast.
"""

from __future__ import annotations

import numpy as np
import pytest

from scenarios import cosim_libcosim, monolithic

pytestmark = pytest.mark.interop

RUNS = ("position_fref0_pulse", "direct_force_fref_const_pulse", "impedance_fref0_pulse",
        "admittance_fref_varying")
STOP = 1.0
TOLERANCE = 1e-9


@pytest.mark.parametrize("name", RUNS)
def test_libcosim_matches_orchestrator_jacobi(ssp_package, ssp_dir, name):
    lc = cosim_libcosim.run(ssp_dir / f"{name}.ssd", stop_time=STOP)
    orch = monolithic.run_orchestrator(ssp_package, name, stop_time=STOP,
                                       record=list(cosim_libcosim.DEFAULT_RECORD))
    assert len(lc) == 1000
    np.testing.assert_allclose(lc["time"], orch["time"][1:], rtol=0, atol=1e-12)
    diff = monolithic.compare(lc, orch)
    assert len(diff) == 6 + 6 + 6 + 5
    worst = sorted(diff.items(), key=lambda kv: -kv[1])[:4]
    assert worst[0][1] < TOLERANCE, f"{name}: libcosim vs orchestrator {worst}"
    # The signals move: a comparison of constants would prove nothing.
    assert np.ptp(lc["contact.F_contact[3]"]) > 1.0


@pytest.mark.slow
def test_libcosim_matches_orchestrator_through_the_pulse(ssp_package, ssp_dir):
    """Through the 2.5 s pulse: the edge at a grid time switches at the same sample.

    libcosim passes ``t_k+1 - t_k`` of its nanosecond clock, and the FMUs end a step at
    ``current_time + step_size`` (``fmus.common.CoopSlave.step_end_time``): exactly the
    next point. When the FMUs snapped to a grid of the step size, the Signals FMU under
    libcosim reached 2.5 s as 2.4999999999997 s and the pulse came 1 ms late (a 10 N
    difference in F_contact[3] for one step).
    """
    name, stop = "admittance_fref0_pulse", 2.7
    lc = cosim_libcosim.run(ssp_dir / f"{name}.ssd", stop_time=stop,
                            record=[*cosim_libcosim.DEFAULT_RECORD, "disturbance.y[3]"])
    orch = monolithic.run_orchestrator(ssp_package, name, stop_time=stop,
                                       record=[*cosim_libcosim.DEFAULT_RECORD,
                                               "disturbance.y[3]"])
    assert lc["disturbance.y[3]"].sum() == orch["disturbance.y[3]"].sum() == 500.0
    diff = monolithic.compare(lc, orch)
    worst = sorted(diff.items(), key=lambda kv: -kv[1])[:4]
    assert worst[0][1] < TOLERANCE, f"{name}: libcosim vs orchestrator {worst}"


def test_libcosim_applies_string_parameters_and_overrides(ssp_dir):
    """The disturbance set's String ``kind[3] = "pulse"`` and a Real override both apply."""
    lc = cosim_libcosim.run(ssp_dir / "position_fref0_pulse.ssd", stop_time=2.6,
                            record=["disturbance.y[3]", "contact.F_sensor[1]"],
                            overrides=monolithic.NOISE_OFF)
    t = lc["time"]
    on = (t >= 2.5 - 1e-9) & (t < 2.55 - 1e-9)
    assert on.sum() == 50
    assert np.all(lc["disturbance.y[3]"][on] == 10.0)
    assert np.all(lc["disturbance.y[3]"][~on] == 0.0)
    noisy = cosim_libcosim.run(ssp_dir / "position_fref0_pulse.ssd", stop_time=0.2,
                               record=["contact.F_sensor[1]"])
    # Position control has no force feedback: the difference is the sensor noise alone,
    # standard deviation 0.2 N on Fx (BeamContact default), and zero with the override.
    noise = noisy["contact.F_sensor[1]"] - lc["contact.F_sensor[1]"][:200]
    assert 0.15 < np.std(noise) < 0.25


def test_libcosim_errors_name_the_culprit(ssp_dir, tmp_path):
    with pytest.raises(cosim_libcosim.LibcosimError, match="no such SSD file"):
        cosim_libcosim.run(tmp_path / "missing.ssd", stop_time=0.01)
    with pytest.raises(cosim_libcosim.LibcosimError, match="'contact.nothing\\*' matches no"):
        cosim_libcosim.run(ssp_dir / "position_fref0.ssd", stop_time=0.01,
                           record=["contact.nothing*"])
    with pytest.raises(cosim_libcosim.LibcosimError, match="component 'controller', not in"):
        cosim_libcosim.run(ssp_dir / "position_fref0.ssd", stop_time=0.01,
                           overrides={"controller": {"D[1]": 1.0}})
