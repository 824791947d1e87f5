"""The monolithic oracle: orchestrator = plain Python loop, and Jacobi converges at first order.

* Same step, same ordering: the orchestrator's Jacobi run of the SSP package and
  :func:`scenarios.monolithic.simulate` (``ordering="jacobi"``) agree to 1e-9 on every
  recorded signal, for every scheme, with the default sensor noise on (the seeded noise
  is part of what must agree). Stop time 1 s instead of 6 s to keep the suite fast.
* Convergence: the difference between the orchestrator's Jacobi co-simulation at step h
  and the fine monolithic solution (``ordering="immediate"``, h = 0.05 ms) halves when h
  halves (first order). Window 0.3 s, noise off, beam damper off (see
  ``test_contact_damper_reaches_the_outputs``: in co-simulation the FMU's damper never
  reaches its outputs, so the co-simulation converges to the undamped model).
  Steps (4, 2, 1, 0.5) ms for position and admittance control; (2, 1, 0.5, 0.25) ms for
  direct force and impedance control, whose Jacobi loop is unstable at 4 ms (one step of
  delay in the force loop: stable for h < 0.105 T = 3.2 ms with T = 30 ms, see
  ``robotics.forcectl.DEFAULT_STEP``).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scenarios import monolithic
from scenarios.experiments import Experiment, experiment

#: One run per scheme, covering every variant kind (pulse, constant and varying F_ref).
EQUALITY_RUNS = ("position_fref0_pulse", "direct_force_fref_const_pulse",
                 "impedance_fref0_pulse", "admittance_fref_varying")
EQUALITY_STOP = 1.0
CONVERGENCE_STOP = 0.3
#: Noise off and the beam damper off (the model the Jacobi co-simulation converges to).
UNDAMPED = {"contact": {**monolithic.NOISE_OFF["contact"],
                        **{f"D[{i}]": 0.0 for i in (1, 2, 3)}}}
CONVERGENCE = {
    "position_fref0": (4e-3, 2e-3, 1e-3, 5e-4),
    "admittance_fref0_pulse": (4e-3, 2e-3, 1e-3, 5e-4),
    "direct_force_fref0": (2e-3, 1e-3, 5e-4, 2.5e-4),
    "impedance_fref0": (2e-3, 1e-3, 5e-4, 2.5e-4),
}


@pytest.mark.parametrize("name", EQUALITY_RUNS)
def test_orchestrator_jacobi_equals_monolithic_jacobi(ssp_package, name):
    cosim = monolithic.run_orchestrator(ssp_package, name, stop_time=EQUALITY_STOP)
    mono = monolithic.simulate(name, stop_time=EQUALITY_STOP, ordering="jacobi")
    assert len(cosim) == len(mono) == 1001
    np.testing.assert_array_equal(cosim["time"], mono["time"])
    recorded = [c for c in cosim.dtype.names if c != "time"]
    diff = monolithic.compare(cosim, mono)
    assert sorted(diff) == sorted(recorded), "monolithic loop lacks recorded columns"
    for needed in ("contact.F_contact[3]", "contact.F_sensor[6]", "irb2000.q[6]",
                   "irb6.q[5]"):
        assert needed in diff
    worst = sorted(diff.items(), key=lambda kv: -kv[1])[:5]
    assert worst[0][1] < 1e-9, f"{name}: largest differences {worst}"
    # The run is not trivial: the contact wrench moves by newtons.
    assert np.ptp(cosim["contact.F_contact[3]"]) > 1.0


def _observed_orders(errors: list[float]) -> list[float]:
    return [math.log2(a / b) for a, b in zip(errors[:-1], errors[1:], strict=True)]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CONVERGENCE))
def test_jacobi_cosimulation_converges_at_first_order(ssp_package, name):
    steps = CONVERGENCE[name]
    fine = monolithic.simulate(name, step_size=monolithic.FINE_STEP,
                               stop_time=CONVERGENCE_STOP, ordering="immediate",
                               overrides=UNDAMPED)
    errors: dict[str, list[float]] = {"contact.F_contact": [], "irb2000.q[": []}
    for h in steps:
        cosim = monolithic.run_orchestrator(ssp_package, name, step_size=h,
                                            stop_time=CONVERGENCE_STOP, overrides=UNDAMPED,
                                            record=["contact.F_contact[*]", "irb2000.q[*]"])
        for pattern, errs in errors.items():
            errs.append(max(monolithic.compare(cosim, fine, (pattern,)).values()))
    figures = {p: (np.round(e, 8).tolist(), np.round(_observed_orders(e), 3).tolist())
               for p, e in errors.items()}
    message = f"{name}: steps {steps} s: (max error, observed orders) {figures}"
    for errs in errors.values():
        assert all(a > b for a, b in zip(errs[:-1], errs[1:], strict=True)), message
        for order in _observed_orders(errs):
            assert 0.7 <= order <= 1.3, message
    assert errors["contact.F_contact"][-1] < 0.5, message


DAMPED = {"contact": {**monolithic.NOISE_OFF["contact"],
                      **{f"D[{i}]": 100.0 for i in (1, 2, 3)}}}


def test_contact_damper_reaches_the_outputs(ssp_package):
    """With the thesis' damper (0.1 N.s/mm) the published wrench carries D dX_dot."""
    name = "position_fref0"
    damped = monolithic.run_orchestrator(ssp_package, name, stop_time=0.2, overrides=DAMPED,
                                         record=["contact.F_contact[*]"])
    undamped = monolithic.run_orchestrator(ssp_package, name, stop_time=0.2,
                                           overrides=UNDAMPED, record=["contact.F_contact[*]"])
    assert max(monolithic.compare(damped, undamped).values()) > 1e-3
    exact = monolithic.simulate(name, stop_time=0.2, overrides=DAMPED)
    worst = max(monolithic.compare(damped, exact, ("contact.",)).values())
    assert worst <= 1e-9, f"orchestrator vs monolithic, damped beam: {worst:.3g}"


def test_thesis_damper_makes_direct_force_cosimulation_diverge(ssp_package):
    """Why the experiments run the beam undamped (scenarios.parameters, set ``beam``):
    the loop damper -> direct force P-gain -> joint servo has the gain Kc D / T = 1.7 > 1
    through one communication step, so the run diverges; undamped it stays at ~10 N."""
    name = "direct_force_fref0"
    peaks = {}
    for label, overrides in (("damped", DAMPED), ("undamped", UNDAMPED)):
        r = monolithic.run_orchestrator(ssp_package, name, stop_time=1.0, overrides=overrides,
                                        record=["contact.F_contact[*]"])
        peaks[label] = max(float(np.max(np.abs(r[f"contact.F_contact[{i}]"]))) for i in (1, 2, 3))
    assert peaks["damped"] > 10 * peaks["undamped"], peaks
    assert peaks["undamped"] < 30.0, peaks


def test_jacobi_delays_the_contact_by_one_step():
    """Position control has no feedback: Jacobi publishes the wrench of t_k at t_k+1."""
    name = "position_fref0"
    jac = monolithic.simulate(name, stop_time=0.1, ordering="jacobi", overrides=UNDAMPED)
    imm = monolithic.simulate(name, stop_time=0.1, ordering="immediate", overrides=UNDAMPED)
    for i in range(1, 7):
        col = f"contact.F_contact[{i}]"
        np.testing.assert_allclose(jac[col][1:], imm[col][:-1], rtol=0, atol=1e-12)
    # The plants see the same references in both orderings (trajectory -> plant directly).
    np.testing.assert_allclose(jac["irb2000.q[2]"], imm["irb2000.q[2]"], rtol=0, atol=1e-15)


def test_time_grid_and_sources():
    h = 1e-3
    r = monolithic.simulate("admittance_fref0_pulse", step_size=h, stop_time=2.6,
                            overrides=monolithic.NOISE_OFF, every=10)
    # Rows every 10 steps; time is k*h from an integer counter.
    np.testing.assert_array_equal(r["time"], np.arange(0, 2601, 10) * h)
    pulse = r["disturbance.y[3]"]
    on = (r["time"] >= 2.5 - 1e-12) & (r["time"] < 2.55 - 1e-12)
    assert np.all(pulse[on] == 10.0) and np.all(pulse[~on] == 0.0)
    assert np.all(r["fref.y[1]"] == 0.0)


def test_fref_varying_profile():
    """The varying reference: 0 until 1 s, FREF_CONST until 2.5 s, then ramping down."""
    r = monolithic.simulate("direct_force_fref_varying", stop_time=3.0, every=500,
                            overrides=monolithic.NOISE_OFF)
    t = r["time"]
    fz = r["fref.y[3]"]
    assert fz[np.isclose(t, 0.5)][0] == 0.0
    assert fz[np.isclose(t, 2.0)][0] == pytest.approx(3.0)
    # Halfway down the ramp 2.5 s -> 3.5 s from 1 to -0.5 of 3 N: at 3.0 s, 0.25 * 3 N.
    assert fz[np.isclose(t, 3.0)][0] == pytest.approx(0.75)


def test_bad_arguments():
    with pytest.raises(ValueError, match="ordering must be one of"):
        monolithic.simulate("position_fref0", stop_time=0.01, ordering="seidel")
    with pytest.raises(ValueError, match="step_size must be > 0"):
        monolithic.simulate("position_fref0", step_size=0.0, stop_time=0.01)
    with pytest.raises(KeyError, match="has no component 'controller'"):
        monolithic.component_parameters(Experiment("position", "fref0"),
                                        {"controller": {"D[1]": 1.0}})
    with pytest.raises(KeyError, match="unknown experiment 'admittance_fref9'"):
        experiment("admittance_fref9")


def test_unsupported_controller_options_are_refused():
    with pytest.raises(ValueError, match="Admittance: .*T_filter = 0.01"):
        monolithic.build_blocks(experiment("admittance_fref0"),
                                {"controller": {"T_filter": 0.01}})
    with pytest.raises(ValueError, match=r"active\[2\] = False"):
        monolithic.build_blocks(experiment("direct_force_fref0"),
                                {"controller": {"active[2]": False}})


@pytest.mark.parametrize("name", EQUALITY_RUNS)
def test_the_c_step_gives_the_python_loops_bits(ssp_package, name, monkeypatch):
    """Each scheme's run steps with the Jacobi step in C (orchestrator.native), and it
    gives the same bits as the Python loop (whose agreement with the monolithic oracle
    is the test above)."""
    from orchestrator import master as master_module

    built = []
    original = master_module.Master._native_step

    def spy(self, ports, **options):
        built.append(original(self, ports, **options))
        return built[-1]
    monkeypatch.setattr(master_module.Master, "_native_step", spy)
    fast = monolithic.run_orchestrator(ssp_package, name, stop_time=0.3)
    assert built[-1] is not None, f"{name}: the C step was not used"
    monkeypatch.setattr(master_module.Master, "_native_step", lambda self, ports, **options: None)
    slow = monolithic.run_orchestrator(ssp_package, name, stop_time=0.3)
    assert fast.dtype.names == slow.dtype.names and len(fast) == 301
    for column in fast.dtype.names:
        np.testing.assert_array_equal(fast[column], slow[column], err_msg=column)


@pytest.mark.parametrize("name", EQUALITY_RUNS)
def test_the_compiled_kernels_give_the_python_bits(ssp_package, name, monkeypatch):
    """The FMUs of a run (in this process they share its ``robotics``) call the compiled
    kernels (robotics/_kernels.c), and the run gives the bits of the same run with the
    Python code."""
    import importlib

    modules = [importlib.import_module(f"robotics.{m}") for m in ("irb2000", "irb6", "frames",
                                                                   "plant", "wrench")]
    real = modules[0]._C
    if real is None:
        pytest.skip("robotics._kernels is not built (tests/test_compiled.py fails)")
    calls: dict[str, int] = {}

    class Counting:
        def __getattr__(self, attr):
            function = getattr(real, attr)

            def counted(*args):
                calls[attr] = calls.get(attr, 0) + 1
                return function(*args)
            return counted
    for module in modules:
        monkeypatch.setattr(module, "_C", Counting())
    fast = monolithic.run_orchestrator(ssp_package, name, stop_time=0.3)
    # Every step: both plants' kinematics, steps and stops, the TCP quaternions.
    for kernel in ("rows_at", "irb6_rows", "first_order_step", "saturate", "quat_from_rows",
                   "beam_displacement"):
        assert calls.get(kernel, 0) >= 300, (kernel, calls)
    if not name.startswith("position"):  # the controller's IK and joint rates
        assert calls.get("joint_references", 0) > 200, calls
    for module in modules:
        monkeypatch.setattr(module, "_C", None)
    slow = monolithic.run_orchestrator(ssp_package, name, stop_time=0.3)
    assert fast.dtype.names == slow.dtype.names and len(fast) == 301
    for column in fast.dtype.names:
        np.testing.assert_array_equal(fast[column], slow[column], err_msg=column)


def test_the_fmus_carry_their_compiled_kernels(ssp_package, tmp_path):
    """Run outside the repository, the FMUs import ``robotics`` from their own resources,
    and with it the compiled kernels the build bundled beside it."""
    code = ("import sys\nfrom orchestrator.run import run\n"
            f"run({str(ssp_package)!r}, 'admittance_fref0_pulse.ssd', stop_time=0.01)\n"
            "k = sys.modules['robotics.irb2000']\n"
            "print(k.__file__)\nprint(k._C.__file__ if k._C is not None else None)\n"
            "from orchestrator.process import exit_process\nexit_process(0)\n")
    env = {key: v for key, v in os.environ.items()
           if key not in ("PYTHONPATH", "ROBOTICS_PURE_PYTHON")}
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    module, kernels = done.stdout.split()
    assert "resources" in Path(module).parts, module  # the FMU's own copy
    assert kernels != "None" and Path(kernels).parent == Path(module).parent, kernels
