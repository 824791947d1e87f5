"""Signals FMU: six independent excitation channels (the thesis' Exc_handler, 1.2.2, 5.6).

Equations and variables: ``fmus/signals/README.md``. Waveforms: :mod:`robotics.signals`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pythonfmu import DefaultExperiment

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.common import CoopSlave, InvalidParameterError  # noqa: E402
from robotics.errors import RoboticsError  # noqa: E402
from robotics.signals import KINDS, parse_table, waveform_function  # noqa: E402

N_CHANNELS = 6


class Signals(CoopSlave):
    """Source of six waveforms ``y[i](t)``: constant, step, pulse, ramp, sine or table."""

    description = "Excitation source: six channels of constant/step/pulse/ramp/sine/table"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        n = N_CHANNELS
        self.add_string_parameter(
            "kind", "constant", f"Waveform of the channel: one of {', '.join(KINDS)}", size=n)
        # The levels are tunable (settable between steps, e.g. a new F_ref); the timing
        # and the waveform are fixed.
        self.add_parameter("offset", 0.0, None, "Value before start / constant value "
                           "(tunable)", size=n, tunable=True)
        self.add_parameter("amplitude", 0.0, None, "Step, pulse or sine amplitude (tunable)",
                           size=n, tunable=True)
        self.add_parameter("start", 0.0, "s", "Time the step, pulse, ramp or sine begins",
                           size=n)
        self.add_parameter("duration", 0.0, "s", "Pulse duration", size=n, minimum=0.0)
        self.add_parameter("slope", 0.0, "1/s", "Ramp slope (output unit per second)", size=n)
        self.add_parameter("freq", 0.0, "Hz", "Sine frequency", size=n)
        self.add_parameter("phase", 0.0, "rad", "Sine phase at start", size=n)
        self.add_string_parameter(
            "table", "0:0", "Breakpoints 't0:v0;t1:v1;...' (s:value) of a 'table' channel",
            size=n)
        self.add_output("y", None, "Channel output", size=n)
        self.time = 0.0
        self.tables: list[tuple[np.ndarray, np.ndarray] | None] = [None] * n
        self.add_state("time", "tables")
        self._plan_version = -1
        self._plan_tables = None
        self._plan: tuple[list[float], list[tuple[int, Callable]]] = ([0.0] * n, [])

    def check_parameters(self) -> None:
        """Finite numbers, known kinds, non-negative durations, well-formed tables."""
        super().check_parameters()
        for i in range(N_CHANNELS):
            if self.kind[i] not in KINDS:
                raise InvalidParameterError(
                    f"Signals: parameter kind[{i + 1}] = {self.kind[i]!r} is not one of "
                    f"{', '.join(KINDS)}")
            if self.duration[i] < 0.0:
                raise InvalidParameterError(
                    f"Signals: parameter duration[{i + 1}] = {self.duration[i]} s is negative")
            if self.kind[i] == "table":
                try:
                    parse_table(self.table[i], f"table[{i + 1}]")
                except RoboticsError as exc:
                    raise InvalidParameterError(f"Signals: parameter {exc}") from None

    def initialize(self) -> None:
        """Parse the tables and start the clock at the experiment's start time."""
        self.tables = [
            parse_table(self.table[i], f"table[{i + 1}]") if self.kind[i] == "table" else None
            for i in range(N_CHANNELS)
        ]
        self.time = self.start_time

    def evaluate(self) -> None:
        """``y[i] = waveform_i(time)``.

        The channels are bound once per set of parameter values (and tables): a
        ``constant`` channel's value, the waveform function of each other channel
        (:func:`robotics.signals.waveform_function`); per step only the latter run.
        """
        if (self.parameters_version != self._plan_version
                or self.tables is not self._plan_tables):
            self._plan = self._channel_plan()
            self._plan_version, self._plan_tables = self.parameters_version, self.tables
        values, varying = self._plan
        if varying:
            t = self.time
            values = list(values)
            for i, function in varying:
                values[i] = function(t)
        self.y[:] = values

    def _channel_plan(self) -> tuple[list[float], list[tuple[int, Callable]]]:
        """Values of the constant channels, ``(index, waveform function)`` of the others."""
        values, varying = [0.0] * N_CHANNELS, []
        for i, (kind, off, amp, t0, dur, slope, freq, phase, tab) in enumerate(zip(
                self.kind, self.offset, self.amplitude, self.start, self.duration, self.slope,
                self.freq, self.phase, self.tables, strict=True)):
            function = waveform_function(
                kind, offset=off, amplitude=amp, start=t0, duration=dur, slope=slope,
                freq=freq, phase=phase, times=None if tab is None else tab[0],
                values=None if tab is None else tab[1])
            if kind == "constant":
                values[i] = function(0.0)
            else:
                varying.append((i, function))
        return values, varying

    def advance(self, current_time: float, step_size: float) -> None:
        """Outputs are the waveforms at the end of the step."""
        self.time = self.step_end_time(current_time, step_size)
