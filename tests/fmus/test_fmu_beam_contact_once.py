"""BeamContact evaluates once per step: the outputs set in advance equal a full evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from fmus.beam_contact.coop_beam_contact import BeamContact


def make() -> BeamContact:
    slave = BeamContact(instance_name="contact")
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def vrs(slave: BeamContact, causality: str) -> list[int]:
    return [v.value_reference for v in slave.vars.values() if v.causality.name == causality]


def full_evaluation(slave: BeamContact, outputs: list[int]) -> np.ndarray:
    """The outputs by a forced evaluation of the current state (the two-evaluation path)."""
    slave._dirty = True
    return np.array(slave.get_real(outputs))


@pytest.mark.parametrize("pattern", ["new inputs every step", "inputs held every third step",
                                     "step size alternating by one ulp"])
def test_outputs_after_a_step_equal_a_full_evaluation_bitwise(pattern):
    slave = make()
    inputs, outputs = vrs(slave, "input"), vrs(slave, "output")
    start = np.array(slave.get_real(inputs))
    rng = np.random.default_rng(7)
    h = 1e-3
    assert slave.D == [100.0, 100.0, 100.0]  # damped: the rate term is exercised
    for k in range(60):
        if not (pattern == "inputs held every third step" and k % 3 == 0):
            slave.set_real(inputs, (start + rng.normal(0.0, 1e-3, len(start))).tolist())
        step = np.nextafter(h, 1.0) if pattern.startswith("step size") and k % 2 else h
        assert slave.do_step(k * h, step)
        after = np.array(slave.get_real(outputs))
        assert after.tobytes() == full_evaluation(slave, outputs).tobytes(), k


def test_one_evaluation_per_step_with_new_inputs():
    slave = make()
    inputs, outputs = vrs(slave, "input"), vrs(slave, "output")
    start = np.array(slave.get_real(inputs))
    calls = []
    evaluate = slave.evaluate
    slave.evaluate = lambda: (calls.append(1), evaluate())
    for k in range(10):
        slave.set_real(inputs, (start + 1e-4 * k).tolist())
        slave.do_step(k * 1e-3, 1e-3)
        slave.get_real(outputs)
    # the first step has no rate yet (h_prev = 0): its outputs are evaluated again
    assert len(calls) == 10 + 1
