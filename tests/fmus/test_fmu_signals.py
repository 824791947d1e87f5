"""Signals: the slave class in Python, then the built FMU through fmpy."""

import math

import pytest
from fmpy.fmi1 import FMICallException

from fmus.common import InvalidParameterError
from fmus.signals.coop_signals import Signals


def _slave(**params):
    s = Signals(instance_name="py")
    names = {v.name: vr for vr, v in s.vars.items()}
    for name, value in params.items():
        vr = names[name]
        if isinstance(value, str):
            s.set_string([vr], [value])
        else:
            s.set_real([vr], [value])
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s, names


def _y(s, names):
    return s.get_real([names[f"y[{i}]"] for i in range(1, 7)])


def test_every_waveform_against_its_formula():
    s, names = _slave(**{
        "kind[1]": "constant", "offset[1]": 1.5,
        "kind[2]": "step", "start[2]": 0.1, "amplitude[2]": 2.0, "offset[2]": -1.0,
        "kind[3]": "pulse", "start[3]": 2.5, "duration[3]": 0.05, "amplitude[3]": 10.0,
        "kind[4]": "ramp", "start[4]": 1.0, "slope[4]": 0.5,
        "kind[5]": "sine", "amplitude[5]": 2.0, "freq[5]": 0.5, "phase[5]": 0.25,
        "kind[6]": "table", "table[6]": "0:0;1:4;3:0",
    })
    h = 0.01
    for k in range(300):
        t = k * h
        y = _y(s, names)
        expected = [
            1.5,
            1.0 if t >= 0.1 else -1.0,
            10.0 if 2.5 <= t < 2.55 else 0.0,
            0.5 * max(t - 1.0, 0.0),
            2.0 * math.sin(2 * math.pi * 0.5 * t + 0.25),
            4.0 * t if t <= 1.0 else 4.0 - 2.0 * (t - 1.0),
        ]
        assert y == pytest.approx(expected, abs=1e-12), f"t = {t}"
        # As a master on the grid t_k = k h passes it: the step ends exactly at t_k+1.
        assert s.do_step(t, (k + 1) * h - t)
        assert s.time == (k + 1) * h


def test_steps_end_on_the_masters_grid_a_short_last_step_included():
    # A master on the grid t_k = t0 + k h passes t_k+1 - t_k, and cuts the last step short
    # at a stop time between two grid points: the FMU's time is the master's each time.
    s, names = _slave(**{"kind[1]": "step", "start[1]": 0.7, "amplitude[1]": 1.0})
    for t, t_next in [(0.0, 0.3), (0.3, 0.6), (0.6, 0.7)]:
        assert s.do_step(t, t_next - t)
        assert s.time == t_next
    assert _y(s, names)[0] == 1.0  # the edge at 0.7 s is in the row of 0.7 s
    s, names = _slave(**{"kind[1]": "ramp", "start[1]": 0.5, "slope[1]": 1.0})
    t0, h = 0.5, 0.001
    for k in range(2500):
        t, t_next = t0 + k * h, t0 + (k + 1) * h
        assert s.do_step(t, t_next - t)
        assert s.time == t_next, f"step {k}"


def test_outputs_readable_in_initialization_mode_at_start_time():
    s = Signals(instance_name="py")
    names = {v.name: vr for vr, v in s.vars.items()}
    s.setup_experiment(2.0)
    s.enter_initialization_mode()
    s.set_string([names["kind[1]"]], ["ramp"])
    s.set_real([names["slope[1]"]], [3.0])
    assert s.get_real([names["y[1]"]]) == [6.0]


@pytest.mark.parametrize(
    ("params", "match"),
    [({"kind[2]": "square"}, r"kind\[2\] = 'square' is not one of"),
     ({"duration[4]": -0.1}, r"duration\[4\] = -0.1 s is negative"),
     ({"kind[3]": "table", "table[3]": "0:1;0:2"}, r"table\[3\]: entry 2"),
     ({"amplitude[5]": float("nan")}, r"amplitude\[5\] = nan is not finite")],
)
def test_bad_parameters_name_the_variable(params, match):
    with pytest.raises(InvalidParameterError, match=match):
        _slave(**params)


def test_fmu_pulse_through_fmpy(open_fmu):
    fmu = open_fmu("Signals").init({"kind[3]": "pulse", "start[3]": 2.5, "duration[3]": 0.05,
                                    "amplitude[3]": 10.0})
    values = []
    for k in range(300):
        values.append(fmu.get("y[3]")[0])
        fmu.fmu.doStep(k * 0.01, 0.01)
    on = [k for k, v in enumerate(values) if v == 10.0]
    assert on == [250, 251, 252, 253, 254]


def test_fmu_bad_kind_fails_initialization_naming_it(open_fmu):
    fmu = open_fmu("Signals")
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set({"kind[1]": "noise"})
    with pytest.raises(FMICallException) as info:
        fmu.fmu.exitInitializationMode()
    assert info.value.status == 4  # fmi2Fatal: pythonfmu maps every exception to it
    assert any("kind[1] = 'noise'" in m for _, m in fmu.messages)
