"""BeamContact as a Python slave class: wrenches at known displacements, damping, JR3 model."""

import math

import numpy as np
import pytest

from fmus.beam_contact.coop_beam_contact import T_SENSOR_TCP, BeamContact
from fmus.common import InvalidParameterError
from robotics.frames import quat_from_rot, rot_from_quat, rot_x, rot_z, transform

K, D, MASS, G = 4000.0, 100.0, 5.564, 9.81  # thesis 5.4 (4 N/mm, 0.1 N.s/mm), 5.2
COG = np.array([0.0108151, 0.0, 0.1363124])
OFFSETS = np.array([39.3229, -39.6195, 0.0, 6.31882, 4.38885, -0.44342])


def _quiet(py_slave, **params):
    base = {f"noise_std[{i}]": 0.0 for i in range(1, 7)}
    return py_slave(BeamContact, base | params)


def _tcp_pose(s):
    """Beam-end pose in the IRB 2000 base frame = default TCP input (dX = 0 by default)."""
    return transform(rot_from_quat(s.vector("quat2000", 4)), s.vector("p2000", 3))


def _set_tcp(s, T):
    s.set_vector("p2000", T[:3, 3])
    s.set_vector("quat2000", quat_from_rot(T[:3, :3]))


def test_sensor_frame_is_the_tcp_moved_281mm_back_along_z():
    # Table 2.1: the TCP row is a translation of 281 mm along z, no rotation.
    assert np.allclose(T_SENSOR_TCP, transform(np.eye(3), [0.0, 0.0, 0.281]), atol=1e-12)


def test_default_inputs_are_consistent_so_dx_is_zero(py_slave):
    s = _quiet(py_slave)
    assert np.allclose(s.vector("dX", 6), 0.0, atol=1e-12)
    assert np.allclose(s.vector("F_contact", 6), 0.0, atol=1e-8)


def test_translation_along_tcp_x_gives_spring_force_and_sensor_moment(py_slave):
    s = _quiet(py_slave)
    T_end = _tcp_pose(s)
    d = 0.002  # gripper 2 mm away from the beam end along its own x
    _set_tcp(s, T_end @ transform(np.eye(3), [d, 0.0, 0.0]))
    dX = s.vector("dX", 6)
    assert np.allclose(dX, [-d, 0, 0, 0, 0, 0], atol=1e-12)
    F = s.vector("F_contact", 6)
    assert np.allclose(F, [-K * d, 0, 0, 0, 0, 0], atol=1e-8)  # -8 N, the beam pulls back
    # JR3: same force; moment about the sensor origin 0.281 m behind the TCP on z:
    # M = p x F = [0, 0, 0.281] x [-8, 0, 0] = [0, -2.248, 0] N.m; + gravity + offsets.
    R = T_end[:3, :3]  # TCP (= sensor) orientation in the base frame
    Fg = R.T @ np.array([0.0, 0.0, -MASS * G])
    Mg = np.cross(COG, Fg)
    expected = np.concatenate([[-K * d, 0, 0], [0, 0.281 * -K * d, 0]]) + np.r_[Fg, Mg] + OFFSETS
    assert np.allclose(s.vector("F_sensor", 6), expected, atol=1e-9)


def test_rotation_about_tcp_z_gives_restoring_moment(py_slave):
    s = _quiet(py_slave)
    a = 0.01
    _set_tcp(s, _tcp_pose(s) @ transform(rot_z(a), [0.0, 0.0, 0.0]))
    assert np.allclose(s.vector("dX", 6), [0, 0, 0, 0, 0, -a], atol=1e-12)
    assert s.get("F_contact[6]")[0] == pytest.approx(-1000.0 * a, abs=1e-9)  # 1e6 N.mm/rad


def test_damping_uses_backward_difference_over_the_last_step(py_slave):
    s = _quiet(py_slave)
    T_end = _tcp_pose(s)
    h, v = 0.01, 0.05  # gripper moving away along its x at 0.05 m/s
    for k in range(4):
        _set_tcp(s, T_end @ transform(np.eye(3), [v * k * h, 0.0, 0.0]))
        Fx = s.get("F_contact[1]")[0]
        rate = 0.0 if k == 0 else -v
        assert Fx == pytest.approx(K * (-v * k * h) + D * rate, abs=1e-8)
        s.slave.do_step(k * h, h)


def test_disturbance_is_added_to_the_contact_wrench(py_slave):
    s = _quiet(py_slave)
    s.set({"F_dist[3]": 10.0, "F_dist[4]": 0.5})
    assert np.allclose(s.vector("F_contact", 6), [0, 0, 10.0, 0.5, 0, 0], atol=1e-8)


def test_feedthrough_output_follows_input_without_a_step(py_slave):
    s = _quiet(py_slave)
    before = s.get("F_sensor[3]")[0]
    s.set({"F_dist[3]": 7.0})
    assert s.get("F_sensor[3]")[0] == pytest.approx(before + 7.0, abs=1e-9)


def test_gravity_when_tool_hangs_straight_down(py_slave):
    # Sensor z pointing down in the base frame: JR3 reads Fz = +m g, My = -cog_x m g.
    # Stiffness zero and offsets zero, so only gravity remains.
    zero = {f"offsets[{i}]": 0.0 for i in range(1, 7)} | {f"K[{i}]": 0.0 for i in range(1, 4)}
    s = _quiet(py_slave, **zero, **{f"K_rot[{i}]": 0.0 for i in range(1, 4)})
    s.set_vector("quat2000", quat_from_rot(rot_x(math.pi)))
    F = s.vector("F_sensor", 6)
    assert F[2] == pytest.approx(MASS * G, abs=1e-9)
    assert F[4] == pytest.approx(-COG[0] * MASS * G, abs=1e-9)
    assert F[[0, 1, 3, 5]] == pytest.approx([0.0] * 4, abs=1e-9)


def test_saturation_at_the_jr3_range_warns(py_slave):
    s = _quiet(py_slave)
    _set_tcp(s, _tcp_pose(s) @ transform(np.eye(3), [0.2, 0.0, 0.0]))  # 800 N
    F = s.vector("F_sensor", 6)
    assert F[0] == -400.0
    assert s.get("F_contact[1]")[0] == pytest.approx(-800.0, abs=1e-8)  # true wrench unclipped
    s.slave.do_step(0.0, 0.01)
    assert any("F_sensor[1] (Fx)" in m and "exceeds the range +-400" in m for m in s.messages())


def test_torques_saturate_at_the_jr3_torque_range(py_slave):
    """A turn of 0.05 rad about the TCP z axis: -50 N.m on Mz (1e6 N.mm/rad), past the
    JR3's 40 N.m; the reading stops at -40 N.m, the channels within range are untouched."""
    s = _quiet(py_slave)
    _set_tcp(s, _tcp_pose(s) @ transform(rot_z(0.05), [0.0, 0.0, 0.0]))
    F = s.vector("F_sensor", 6)
    assert F[5] == -40.0
    assert s.get("F_contact[6]")[0] == pytest.approx(-50.0, abs=1e-9)  # true wrench unclipped
    raw = s.slave.raw_reading  # contact + gravity + offsets, before the range
    assert raw[5] < -40.0 and list(F[:5]) == raw[:5]
    assert np.all(np.abs(F[:3]) < 400.0) and np.all(np.abs(F[3:5]) < 40.0)
    s.slave.do_step(0.0, 0.01)
    assert any("F_sensor[6] (Mz)" in m and "exceeds the range +-40" in m for m in s.messages())


def test_noise_is_seeded_and_has_the_requested_std(py_slave):
    def series(seed):
        s = py_slave(BeamContact, {"seed": seed})
        out = []
        for k in range(2000):
            out.append(s.vector("F_sensor", 6))
            s.slave.do_step(k * 0.01, 0.01)
        return np.array(out)

    a, b, c = series(1), series(1), series(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    std = a.std(axis=0)
    assert np.allclose(std, [0.2, 0.2, 0.2, 0.01, 0.01, 0.01], rtol=0.1)


def test_noise_is_the_generator_stream_in_order_and_restored_with_the_state(py_slave):
    # The noise of step k is draws 6k..6k+5 of default_rng(seed) times noise_std, whatever
    # block the FMU draws them in; a state saved mid-block and restored replays it bitwise.
    std = np.array([0.2, 0.2, 0.2, 0.01, 0.01, 0.01])
    quiet = _quiet(py_slave).vector("F_sensor", 6)
    s = py_slave(BeamContact, {"seed": 11})
    n = 300  # more than two blocks of the FMU's draws
    got = []
    for k in range(n):
        got.append(s.vector("F_sensor", 6))
        if k == 100:
            state, replay_from = s.slave._get_fmu_state(), k
        assert s.slave.do_step(k * 1e-3, 1e-3)
    expected = np.random.default_rng(11).standard_normal((n, 6)) * std
    np.testing.assert_allclose(np.array(got) - quiet, expected, rtol=0, atol=1e-12)
    s.slave._set_fmu_state(state)
    replay = []
    for k in range(replay_from, n):
        replay.append(s.vector("F_sensor", 6))
        assert s.slave.do_step(k * 1e-3, 1e-3)
    assert np.array(replay).tobytes() == np.array(got[replay_from:]).tobytes()
    # The state restored into another instance (another seed, another generator) plays
    # the same stream; the saved state is no live generator and stays reusable.
    other = py_slave(BeamContact, {"seed": 5})
    other.slave._set_fmu_state(state)
    assert not isinstance(state["rng"], np.random.Generator)
    again = []
    for k in range(replay_from, n):
        again.append(other.vector("F_sensor", 6))
        assert other.slave.do_step(k * 1e-3, 1e-3)
    assert np.array(again).tobytes() == np.array(got[replay_from:]).tobytes()
    s.slave._set_fmu_state(state)
    assert np.array_equal(s.vector("F_sensor", 6), got[replay_from])


def test_zero_quaternion_refuses_the_step_naming_the_input(py_slave):
    s = _quiet(py_slave)
    s.set_vector("quat2000", [0.0, 0.0, 0.0, 0.0])
    assert math.isnan(s.get("F_sensor[1]")[0])
    assert s.slave.do_step(0.0, 0.01) is False
    assert any("input quat2000" in m and "zero norm" in m for m in s.messages())


@pytest.mark.parametrize(("params", "match"),
                         [({"K[2]": -1.0}, r"K\[2\] = -1.0 must not be negative"),
                          ({"mass": 0.0}, "mass = 0.0 must be positive"),
                          ({"noise_std[6]": -0.1}, r"noise_std\[6\]")])
def test_bad_parameters_name_them(py_slave, params, match):
    with pytest.raises(InvalidParameterError, match=match):
        py_slave(BeamContact, params)
