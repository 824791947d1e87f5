"""Gravity, contact and sensor wrenches (thesis 5.2-5.4)."""

import math

import numpy as np
import pytest

from robotics import irb6, irb2000, wrench
from robotics.cell import GRASP_ROTATION, T_WORLD_IRB2000
from robotics.errors import RoboticsError
from robotics.frames import (
    inv_transform,
    quat_from_rot,
    rot_from_rotvec,
    rot_x,
    rot_y,
    rot_z,
    transform,
    velocity_transmission,
    wrench_transmission,
)

W = 5.564 * 9.81  # thesis 5.2: 54.58 N

pytestmark = pytest.mark.usefixtures("both_kernels")  # compiled and Python, see conftest


def random_rotation(rng):
    return rot_from_rotvec(rng.normal(size=3) * 1.5)


def random_transform(rng):
    return transform(random_rotation(rng), rng.normal(size=3))


def test_constants_in_si():
    assert wrench.EE_MASS * wrench.G == pytest.approx(54.58, abs=0.01)
    np.testing.assert_allclose(wrench.EE_COG * 1000, [10.8151, 0, 136.3124])
    np.testing.assert_allclose(
        wrench.SENSOR_OFFSETS[3:] * 1000, [6318.82, 4388.85, -443.42], rtol=1e-12
    )
    assert wrench.CONTACT_K == 4.0 * 1000  # 4 N/mm
    assert wrench.CONTACT_D == pytest.approx(0.1 * 1000)  # 0.1 N.s/mm
    assert wrench.CONTACT_K_ROT == pytest.approx(1e6 / 1000)  # 1e6 N.mm/rad
    assert (wrench.JR3_FORCE_RANGE, wrench.JR3_TORQUE_RANGE) == (400.0, 40.0)


def test_gravity_tool_hanging_below_sensor():
    # Sensor z points down: the tool weight pulls along +z of the sensor; the 10.8151 mm
    # COG offset along x gives My = -0.0108151 * W.
    w = wrench.gravity_wrench_sensor(rot_x(math.pi))
    np.testing.assert_allclose(w, [0, 0, W, 0, -0.0108151 * W, 0], atol=1e-12)


def test_gravity_sensor_z_up():
    w = wrench.gravity_wrench_sensor(np.eye(3))
    np.testing.assert_allclose(w, [0, 0, -W, 0, 0.0108151 * W, 0], atol=1e-12)


def test_gravity_sensor_x_up():
    # Sensor x up (sensor = base turned -90 deg about y): weight along -x of the sensor,
    # moment cog x F = [0.0108, 0, 0.1363] x [-W, 0, 0] = [0, -0.1363124 W, 0].
    w = wrench.gravity_wrench_sensor(rot_y(-math.pi / 2))
    np.testing.assert_allclose(w, [-W, 0, 0, 0, -0.1363124 * W, 0], atol=1e-12)


def test_gravity_torque_is_cog_cross_force_and_force_is_weight():
    rng = np.random.default_rng(1)
    cog = np.array([0.02, -0.03, 0.15])
    for _ in range(50):
        R = random_rotation(rng)
        w = wrench.gravity_wrench_sensor(R, mass=3.0, cog=cog, g=9.81)
        np.testing.assert_allclose(R @ w[:3], [0, 0, -3.0 * 9.81], atol=1e-12)
        np.testing.assert_allclose(w[3:], np.cross(cog, w[:3]), atol=1e-12)


def test_pure_gravity_reading_compensates_to_zero():
    rng = np.random.default_rng(2)
    for _ in range(50):
        R = random_rotation(rng)
        reading = wrench.gravity_wrench_sensor(R) + wrench.SENSOR_OFFSETS
        np.testing.assert_allclose(wrench.compensate_gravity(reading, R), 0.0, atol=1e-12)


def test_compensation_keeps_external_wrench():
    R = rot_z(0.3) @ rot_y(1.1)
    external = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    offsets = np.array([1, 2, 3, 0.4, 0.5, 0.6])
    reading = external + offsets + wrench.gravity_wrench_sensor(R, 2.0, [0.0, 0.01, 0.1])
    np.testing.assert_allclose(
        wrench.compensate_gravity(reading, R, 2.0, [0.0, 0.01, 0.1], offsets), external, atol=1e-12
    )


def test_beam_end_pose_hand_computed():
    T = wrench.beam_end_pose(np.eye(4))
    np.testing.assert_allclose(T[:3, 3], [1.0, 0, 0])
    np.testing.assert_allclose(T[:3, :3], GRASP_ROTATION)
    # IRB 6 tool at [0.5, 0, 1] with x pointing along world y: beam end at [0.5, 1, 1].
    T = wrench.beam_end_pose(transform(rot_z(math.pi / 2), [0.5, 0, 1]), beam_length=1.0)
    np.testing.assert_allclose(T[:3, 3], [0.5, 1.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(T[:3, :3], rot_z(math.pi / 2) @ GRASP_ROTATION, atol=1e-15)


def test_contact_wrench_zero_at_nominal_grasp():
    rng = np.random.default_rng(3)
    T6 = random_transform(rng)
    T_be = wrench.beam_end_pose(T6)
    dX = wrench.contact_displacement(T_be, T_be)
    np.testing.assert_allclose(dX, 0.0, atol=1e-15)
    w = wrench.contact_wrench(inv_transform(T_be) @ T_be, np.zeros(6))
    np.testing.assert_allclose(w, 0.0, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_gripper_displaced_along_axis_is_pulled_back(axis):
    d = 0.002
    T_be = transform(rot_z(0.4) @ rot_x(0.2), [1.0, -0.5, 0.8])
    offset = np.zeros(3)
    offset[axis] = d
    T_tcp = T_be @ transform(np.eye(3), offset)  # gripper moved +d along its own axis
    dX = wrench.contact_displacement(T_be, T_tcp)
    expected = np.zeros(6)
    expected[axis] = -d
    np.testing.assert_allclose(dX, expected, atol=1e-15)
    w = wrench.contact_wrench(inv_transform(T_tcp) @ T_be, np.zeros(6))
    force = np.zeros(6)
    force[axis] = -4000.0 * d  # 4 N/mm * 2 mm = 8 N, pulling back
    np.testing.assert_allclose(w, force, atol=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_gripper_turned_about_axis_is_turned_back(axis):
    a = 0.01
    rotation = (rot_x, rot_y, rot_z)[axis]
    T_be = transform(rot_y(0.7), [0.3, 0.2, 1.0])
    T_tcp = T_be @ transform(rotation(a), np.zeros(3))
    dX = wrench.contact_displacement(T_be, T_tcp)
    expected = np.zeros(6)
    expected[3 + axis] = -a
    np.testing.assert_allclose(dX, expected, atol=1e-15)
    w = wrench.contact_wrench(inv_transform(T_tcp) @ T_be, np.zeros(6))
    moment = np.zeros(6)
    moment[3 + axis] = -1000.0 * a  # 1e6 N.mm/rad * 0.01 rad = 10 N.m
    np.testing.assert_allclose(w, moment, atol=1e-9)


def test_contact_damping_and_per_axis_gains():
    w = wrench.contact_wrench(np.eye(4), [0.01, -0.02, 0.03, 5.0, 5.0, 5.0])
    np.testing.assert_allclose(w, [1.0, -2.0, 3.0, 0, 0, 0], atol=1e-12)  # 100 N.s/m
    dX = [0.001, 0.001, 0.001, 0.01, 0.01, 0.01]
    w = wrench.spring_damper_wrench(dX, np.zeros(6), K=[1, 2, 3], D=0.0, K_rot=[4, 5, 6])
    np.testing.assert_allclose(w, [0.001, 0.002, 0.003, 0.04, 0.05, 0.06])
    w = wrench.spring_damper_wrench(np.zeros(6), [0, 0, 0, 1, 2, 3], D_rot=0.5)
    np.testing.assert_allclose(w, [0, 0, 0, 0.5, 1.0, 1.5])


def test_contact_displacement_rate_matches_finite_difference_sign():
    # Beam end moving away along the TCP x axis at 0.01 m/s: dx grows, the damping force
    # (evaluated with the finite-difference rate) pulls the gripper along +x.
    T_tcp = transform(rot_z(0.3), [0.1, 0.2, 0.3])
    h = 1e-3
    dX0 = wrench.contact_displacement(T_tcp @ transform(np.eye(3), [0, 0, 0]), T_tcp)
    dX1 = wrench.contact_displacement(T_tcp @ transform(np.eye(3), [0.01 * h, 0, 0]), T_tcp)
    rate = (dX1 - dX0) / h
    np.testing.assert_allclose(rate, [0.01, 0, 0, 0, 0, 0], atol=1e-12)
    assert wrench.spring_damper_wrench(dX0, rate)[0] == pytest.approx(1.0)


def test_to_sensor_frame_is_force_transmission_with_power_balance():
    rng = np.random.default_rng(4)
    for _ in range(30):
        T_s_tcp = random_transform(rng)
        w_c = rng.normal(size=6)
        twist_c = rng.normal(size=6)  # rigid-body twist at the TCP, TCP frame
        w_s = wrench.to_sensor_frame(w_c, T_s_tcp)
        twist_s = velocity_transmission(inv_transform(T_s_tcp)) @ twist_c
        assert float(w_s @ twist_s) == pytest.approx(float(w_c @ twist_c), rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(w_s, wrench_transmission(T_s_tcp) @ w_c, atol=1e-12)
        np.testing.assert_allclose(wrench.to_contact_frame(w_s, T_s_tcp), w_c, atol=1e-12)


def test_to_sensor_frame_pure_force_lever_arm():
    # A 10 N force along the TCP x axis, TCP 0.391 m along the sensor z axis, frames
    # parallel: moment about the sensor origin = [0, 0, 0.391] x [10, 0, 0] = [0, 3.91, 0].
    w = wrench.to_sensor_frame([10, 0, 0, 0, 0, 0], transform(np.eye(3), [0, 0, 0.391]))
    np.testing.assert_allclose(w, [10, 0, 0, 0, 3.91, 0], atol=1e-12)


def test_saturate_to_jr3_range():
    w = wrench.saturate([500, -450, 10, 50, -41, 1])
    np.testing.assert_allclose(w, [400, -400, 10, 40, -40, 1])
    with pytest.raises(RoboticsError, match=r"force_range \(0.0\) and torque_range"):
        wrench.saturate(np.zeros(6), force_range=0.0)


def test_sensor_reading_composes_and_compensates():
    T_s_tcp = transform(rot_z(-0.6), [0.0, 0.0, 0.391])
    R = rot_x(2.0) @ rot_z(0.5)
    contact = np.array([3.0, -1.0, 2.0, 0.2, -0.1, 0.05])
    reading = wrench.sensor_reading(contact, T_s_tcp, R)
    compensated = wrench.compensate_gravity(reading, R)
    np.testing.assert_allclose(
        wrench.to_contact_frame(compensated, T_s_tcp), contact, atol=1e-12
    )
    big = wrench.sensor_reading([1000, 0, 0, 0, 0, 0], T_s_tcp, R)
    assert abs(big[0]) <= 400 and abs(big[4]) <= 40
    unclipped = wrench.sensor_reading([1000, 0, 0, 0, 0, 0], T_s_tcp, R, clip=False)
    assert abs(unclipped[4]) > 40


def test_bad_input_names_the_argument():
    with pytest.raises(RoboticsError, match=r"reading must have shape \(6,\)"):
        wrench.compensate_gravity(np.zeros(5), np.eye(3))
    with pytest.raises(RoboticsError, match=r"R_base_sensor must have shape \(3, 3\)"):
        wrench.gravity_wrench_sensor(np.eye(4))
    with pytest.raises(RoboticsError, match=r"cog must have shape \(3,\)"):
        wrench.gravity_wrench_sensor(np.eye(3), cog=[0, 0])
    with pytest.raises(RoboticsError, match="T_tcp_beamend must be a finite 4x4 transform"):
        wrench.contact_wrench(np.eye(3), np.zeros(6))
    with pytest.raises(RoboticsError, match="dX_dot must be finite"):
        wrench.contact_wrench(np.eye(4), [0, 0, math.nan, 0, 0, 0])
    with pytest.raises(RoboticsError, match="T_world_tool6 must be a finite 4x4"):
        wrench.beam_end_pose(np.zeros((3, 4)))


def test_chain_with_both_robots_zero_at_nominal_and_recovered_through_the_sensor():
    # IRB 6 pose -> beam end -> IRB 2000 inverse kinematics: the nominal grasp has no
    # contact wrench; a joint 1 error of the IRB 2000 gives one that the compensated,
    # re-transmitted JR3 reading returns exactly.
    T_world_be = wrench.beam_end_pose(irb6.fk([-45 * math.pi / 180, 0.1, 0.1, 0.0, 0.0]))
    T_base_be = inv_transform(T_WORLD_IRB2000) @ T_world_be
    q = irb2000.ik_all(T_base_be)[0]
    T_base_tcp = irb2000.fk(q)
    np.testing.assert_allclose(wrench.contact_displacement(T_base_be, T_base_tcp), 0, atol=1e-9)
    q_err = q + np.array([1e-3, 0, 0, 0, 0, 0])
    T_base_tcp = irb2000.fk(q_err)
    T_base_sensor = irb2000.fk_sensor(q_err)
    contact = wrench.contact_wrench(inv_transform(T_base_tcp) @ T_base_be, np.zeros(6))
    assert np.linalg.norm(contact[:3]) > 1.0  # about 1.5 m lever arm * 1 mrad * 4000 N/m
    T_sensor_tcp = inv_transform(T_base_sensor) @ T_base_tcp
    reading = wrench.sensor_reading(contact, T_sensor_tcp, T_base_sensor[:3, :3])
    recovered = wrench.to_contact_frame(
        wrench.compensate_gravity(reading, T_base_sensor[:3, :3]), T_sensor_tcp
    )
    np.testing.assert_allclose(recovered, contact, atol=1e-9)


def test_beam_displacement_floats_is_the_numpy_route():
    """The BeamContact FMU's dX from the robots' poses = contact_displacement of the beam
    end (beam_end_pose of the IRB 6 tool, brought into the IRB 2000 base frame) and the
    TCP there, computed with numpy matrices."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        q6 = rng.uniform(-0.3, 0.3, size=5)
        q2000 = rng.uniform(-0.5, 0.5, size=6)
        T6 = irb6.fk(q6, check=False)
        T_tcp = irb2000.fk(q2000)
        yaw, base_p = float(rng.uniform(-1.0, 1.0)), rng.normal(size=3)
        length = float(rng.uniform(0.5, 1.5))
        T_world_base = transform(rot_z(yaw), base_p)
        expected = wrench.contact_displacement(
            inv_transform(T_world_base) @ wrench.beam_end_pose(T6, length), T_tcp)
        dX, rot = wrench.beam_displacement_floats(
            T6[:3, 3].tolist(), quat_from_rot(T6[:3, :3]).tolist(), T_tcp[:3, 3].tolist(),
            quat_from_rot(T_tcp[:3, :3]).tolist(), base_p.tolist(), yaw, length)
        np.testing.assert_allclose(dX, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.reshape(rot, (3, 3)), T_tcp[:3, :3], rtol=0, atol=1e-14)
