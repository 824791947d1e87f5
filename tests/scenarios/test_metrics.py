"""The figures of merit of scenarios.metrics against closed-form signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scenarios.metrics import pulse_effect, rise_time, summarize, tracking_lag

H = 1e-3
T = np.arange(0.0, 4.0 + H / 2, H)


@pytest.mark.parametrize("target", [2.0, -0.05])
@pytest.mark.parametrize("tau", [0.002, 0.175])
def test_rise_time_of_a_first_order_step_is_tau_ln_9(target, tau):
    # y = F (1 - exp(-t / tau)): 10 % at tau ln(10/9), 90 % at tau ln 10. Linear
    # interpolation between samples leaves an error of order h^2 / tau.
    y = target * (1.0 - np.exp(-T / tau))
    assert rise_time(T, y, target) == pytest.approx(tau * math.log(9.0), abs=H * H / tau)


def test_rise_time_is_nan_without_a_target_or_when_it_is_not_reached():
    y = 1.0 - np.exp(-T / 0.1)
    assert math.isnan(rise_time(T, y, 0.0))
    assert math.isnan(rise_time(T, 0.5 * y, 1.0))


def test_pulse_effect_of_an_exponential_decay():
    # The extra deviation jumps to P at the pulse and decays with tau: removed below 5 %
    # of P at tau ln 20, below 1 % at tau ln 100 (to one sample).
    start, P, tau = 2.5, 1.8e-3, 0.1
    extra = np.where(T >= start, P * np.exp(-(T - start) / tau), 0.0)
    twin = np.zeros((len(T), 3))
    dev = twin.copy()
    dev[:, 2] = extra
    peak, removal = pulse_effect(T, dev, twin, start)
    assert peak == pytest.approx(P)
    assert removal == pytest.approx(tau * math.log(20.0), abs=H)
    assert pulse_effect(T, dev, twin, start, fraction=0.01)[1] == \
        pytest.approx(tau * math.log(100.0), abs=H)


def test_pulse_effect_waits_for_the_last_excursion_above_the_bar():
    # A second swing above the bar (an oscillation) counts: removed after it.
    start = 1.0
    extra = np.zeros(len(T))
    extra[(T >= 1.0) & (T < 1.1)] = 1.0
    extra[(T >= 1.5) & (T < 1.6)] = 0.2
    dev = np.column_stack([extra, np.zeros(len(T)), np.zeros(len(T))])
    peak, removal = pulse_effect(T, dev, np.zeros_like(dev), start)
    assert peak == 1.0
    assert removal == pytest.approx(0.6, abs=H)


def test_tracking_lag_of_a_delayed_copy():
    ref = np.sin(2 * np.pi * 0.5 * T) + (T > 1.0)
    delay = 137
    y = np.concatenate([np.zeros(delay), ref[:-delay]])
    lag, rms = tracking_lag(T, y, ref)
    assert lag == pytest.approx(delay * H)
    assert rms == 0.0


def _result(columns: dict[str, np.ndarray]) -> np.ndarray:
    names = ["time", *columns]
    data = np.column_stack([T, *columns.values()])
    return np.ascontiguousarray(data).view([(n, float) for n in names]).reshape(len(T))


def test_summarize_rms_peak_and_steady_state_error():
    # F_contact[1] = 3 sin(w t): RMS 3 / sqrt(2) over whole periods, peak 3; F_ref[2] = 2
    # and F_contact[2] = 2 - 0.25 at the end: steady-state error 0.25.
    w = 2 * np.pi * 2.0
    cols = {f"contact.F_contact[{i}]": np.zeros(len(T)) for i in range(1, 7)}
    cols["contact.F_contact[1]"] = 3.0 * np.sin(w * T)
    cols["contact.F_contact[2]"] = np.where(T > 3.0, 1.75, 0.0)
    cols.update({f"contact.dX[{i}]": np.zeros(len(T)) for i in range(1, 7)})
    cols.update({f"fref.y[{i}]": np.zeros(len(T)) for i in range(1, 7)})
    cols["fref.y[2]"] = np.full(len(T), 2.0)
    out = summarize(_result(cols))
    assert out["rms_F[1]"] == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-3)
    assert out["peak_F[1]"] == pytest.approx(3.0, rel=1e-4)
    assert out["ss_err[2]"] == pytest.approx(0.25)
    assert out["ss_err[1]"] == pytest.approx(0.0, abs=0.05)  # a whole period's mean
    assert math.isnan(out["rise[2]"])  # no reference twin given


def test_summary_csv_names_each_figure_with_its_unit(tmp_path):
    # One run without twins: the header carries the units (N for forces, N.m for
    # torques, s for times, m for deviations) and the figures without a twin are blank.
    import csv

    from scenarios.summary import write_summary

    cols = {f"contact.F_contact[{i}]": np.full(len(T), float(i)) for i in range(1, 7)}
    cols.update({f"contact.dX[{i}]": np.zeros(len(T)) for i in range(1, 7)})
    cols["contact.dX[3]"] = np.full(len(T), 2e-3)
    path = write_summary({"position_fref0_pulse": _result(cols)}, tmp_path / "summary.csv")
    with open(path, newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert row["experiment"] == "position_fref0_pulse"
    assert row["rms_F[2] (N)"] == "2" and row["peak_F[5] (N.m)"] == "5"
    assert row["ss_err[4] (N.m)"] == "-4"
    assert row["peak_dev (m)"] == "0.002"
    assert row["rise[1] (s)"] == "" and row["pulse_removal (s)"] == ""
    assert set(row) >= {"lag[6] (s)", "track_rms[3] (N)", "pulse_peak (m)"}
