"""Mock slaves for the master's tests, defined by lambdas (libcosim's mock_slave style).

A :class:`MockSlave` holds its variables in a dict. ``step(v, t, h)`` advances it,
``compute(v)`` refreshes the outputs from the current inputs (it runs on every get,
so outputs with direct feedthrough see the inputs just set). ``feedthrough`` declares,
per output, the inputs it depends on directly (default: none).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from orchestrator.build import ModelInfo, Variable
from orchestrator.config import ComponentConfig, Connection, Experiment, SystemConfig, VariableRef


class MockSlave:
    """A slave of Real variables driven by Python callables; counts its calls."""

    def __init__(self, name: str, inputs: dict[str, float] | None = None,
                 outputs: dict[str, float] | None = None,
                 parameters: dict[str, float] | None = None,
                 step: Callable | None = None, compute: Callable | None = None,
                 feedthrough: dict[str, tuple[str, ...]] | None = None,
                 fail_at: float | None = None, raise_at: float | None = None,
                 fail_status: int = 3,
                 integers: dict[str, int] | None = None):
        self.name = name
        self.messages: list[str] = []
        self.v: dict[str, float] = {}
        self.calls: list[str] = []
        self.step_times: list[float] = []
        self.freed = 0
        self.terminated = 0
        self._step = step or (lambda v, t, h: None)
        self._compute = compute or (lambda v: None)
        self.fail_at = fail_at
        self.fail_status = fail_status  # what a step from fail_at returns (3: fmi2Error)
        self.raise_at = raise_at
        variables = {}
        feedthrough = feedthrough or {}
        groups = (("parameter", parameters or {}, "Real"), ("input", inputs or {}, "Real"),
                  ("output", outputs or {}, "Real"), ("output", integers or {}, "Integer"))
        for causality, group, kind in groups:
            for var, start in group.items():
                vr = len(variables)
                deps = tuple(feedthrough.get(var, ())) if causality == "output" else None
                variables[var] = Variable(var, vr, kind, causality,
                                          "fixed" if causality == "parameter" else "continuous",
                                          start, deps)
                self.v[var] = start
        self.model = ModelInfo(name, name, "{mock}", variables, source=f"<mock {name}>")
        self._by_vr = {v.value_reference: v.name for v in variables.values()}

    def setup_experiment(self, start_time, stop_time):
        self.calls.append("setup")
        return 0

    def enter_initialization_mode(self):
        self.calls.append("enter")
        return 0

    def exit_initialization_mode(self):
        self.calls.append("exit")
        self._compute(self.v)
        return 0

    def set_values(self, kind, vrs, values):
        self.calls.append("set_values")
        for vr, value in zip(vrs, values, strict=True):
            self.v[self._by_vr[vr]] = value
        return 0

    def setter(self, kind, vrs, buffer):
        names = [self._by_vr[vr] for vr in vrs]

        def set_() -> int:
            for i, name in enumerate(names):
                self.v[name] = float(buffer[i])
            return 0

        return set_

    def getter(self, kind, vrs, buffer):
        names = [self._by_vr[vr] for vr in vrs]

        def get() -> int:
            self._compute(self.v)
            for i, name in enumerate(names):
                buffer[i] = self.v[name]
            return 0

        return get

    def stepper(self):
        def do_step(t: float, h: float, no_set_prior: int = 1) -> int:
            self.step_times.append(t)
            if self.raise_at is not None and t >= self.raise_at - 1e-12:
                raise RuntimeError(f"{self.name} exploded at {t}")
            if self.fail_at is not None and t >= self.fail_at - 1e-12:
                self.messages.append(f"[fmi2Error] {self.name}: refusing to step at t = {t:g}")
                return self.fail_status
            self._step(self.v, t, h)
            return 0

        return do_step

    def terminate(self):
        self.terminated += 1
        return 0

    def free(self):
        self.freed += 1


def system(slaves: dict[str, MockSlave], links: list[tuple[str, str]] | list[tuple],
           name: str = "mock", parameters: dict[str, dict] | None = None) -> SystemConfig:
    """A SystemConfig over mock slaves; a link is ``("a.y", "b.u"[, factor, offset])``."""
    connections = []
    for link in links:
        start, end = (VariableRef(*x.split(".", 1)) for x in link[:2])
        factor = link[2] if len(link) > 2 else 1.0
        offset = link[3] if len(link) > 3 else 0.0
        connections.append(Connection(start, end, factor, offset))
    components = {n: ComponentConfig(n, f"<mock {n}>", dict((parameters or {}).get(n, {})))
                  for n in slaves}
    return SystemConfig(name, components, connections, Experiment())


def as_array(rows) -> np.ndarray:
    """Structured array -> 2-D float array."""
    return np.array(rows.tolist())
