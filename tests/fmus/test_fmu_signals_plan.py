"""Signals caches its channel arguments: a changed parameter or table still shows at once."""

from __future__ import annotations

from fmus.signals.coop_signals import Signals


def vr(slave: Signals, name: str) -> int:
    return next(v.value_reference for v in slave.vars.values() if v.name == name)


def test_constant_channel_follows_a_changed_offset_and_a_restored_state():
    slave = Signals(instance_name="s")
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.set_string([vr(slave, "kind[2]")], ["ramp"])
    slave.set_real([vr(slave, "offset[1]"), vr(slave, "slope[2]")], [1.5, 2.0])
    slave.exit_initialization_mode()
    y = [vr(slave, f"y[{i + 1}]") for i in range(6)]
    assert slave.get_real(y) == [1.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    state = slave._get_fmu_state()
    assert slave.do_step(0.0, 0.25)
    assert slave.get_real(y) == [1.5, 0.5, 0.0, 0.0, 0.0, 0.0]  # ramp 2/s over 0.25 s
    slave.set_real([vr(slave, "offset[1]")], [-3.0])  # tunable: the plan must not hide it
    assert slave.get_real(y)[0] == -3.0
    slave.set_real([vr(slave, "slope[2]"), vr(slave, "offset[2]")], [9.0, 1.0])
    assert slave.get_real(y)[1] == 1.5  # slope is fixed: kept at 2/s; offset[2] = 1 taken
    assert any("parameter slope[2] is fixed: setting it to 9.0 after initialization is "
               "ignored" in m.msg for m in slave.log_queue)
    slave._set_fmu_state(state)
    assert slave.get_real(y) == [1.5, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_table_channel_uses_the_tables_of_the_current_state():
    slave = Signals(instance_name="s")
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.set_string([vr(slave, "kind[1]"), vr(slave, "table[1]")], ["table", "0:0;1:10"])
    slave.exit_initialization_mode()
    y1 = [vr(slave, "y[1]")]
    assert slave.do_step(0.0, 0.5)
    assert slave.get_real(y1) == [5.0]
    state = slave._get_fmu_state()
    slave.tables = [(state["tables"][0][0], state["tables"][0][1] * 2.0)] + [None] * 5
    slave._dirty = True
    assert slave.get_real(y1) == [10.0]
