"""The compiled kernels (robotics/_kernels.c) against the Python code they replace.

The module must return the bits of the Python functions (the same operations in the same
order), and hand back to them whatever they treat otherwise: an input that is not a finite
float, an unreachable pose, a pose with no solution within the limits, a zero quaternion.
The independent expectations (hand derivations, finite differences, the numpy references,
analytic responses) are checked on both paths by the tests of irb2000, irb6, frames, plant
and forcectl (the ``both_kernels`` fixture of tests/conftest.py).
"""

from __future__ import annotations

import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from robotics import forcectl, frames, irb6, plant, wrench
from robotics import irb2000 as k
from robotics.compiled import module as compiled_module
from robotics.errors import RoboticsError, UnreachablePoseError

C = k._C
LOWER, UPPER = k._DEFAULT_LIMIT_LISTS
pytestmark = pytest.mark.skipif(C is None, reason="robotics._kernels is not built")
USERS = (k, irb6, frames, plant, wrench)


def bits(values) -> list[bytes]:
    return [struct.pack("<d", float(v)) for v in values]


def python(function, *args, **kwargs):
    """``function(*args)`` with the compiled module switched off, or the exception."""
    for module in USERS:
        module._C = None
    try:
        return function(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - compared as such
        return exc
    finally:
        for module in USERS:
            module._C = C


def compiled(function, *args, **kwargs):
    try:
        return function(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001
        return exc


def agree(function, *args):
    """``function(*args)`` gives the same bits, or the same exception, on both paths."""
    assert_same(python(function, *args), compiled(function, *args), args)


def assert_same(ref, got, what):
    if isinstance(ref, Exception) or isinstance(got, Exception):
        assert type(ref) is type(got) and str(ref) == str(got), (what, ref, got)
        return
    assert type(ref) is type(got) and flat_bits(ref) == flat_bits(got), (what, ref, got)


def flat_bits(value) -> list:
    """The bits of every float in nested lists and tuples, with their nesting."""
    if isinstance(value, (list, tuple)):
        return [type(value).__name__, *(flat_bits(v) for v in value)]
    return bits([value])[0]


def configurations(n: int, seed: int) -> list[list[float]]:
    """Random joints within the limits, with the special cases mixed in: the wrist
    singularity (q5 = 0 and a hair from it), the arm stretched (the elbow's two solutions
    coincide), joint 1 beyond a turn."""
    rng = np.random.default_rng(seed)
    out = rng.uniform(LOWER, UPPER, size=(n, 6))
    out[::5, 4] = rng.choice([0.0, 1e-11, -1e-11, 1e-9, math.pi], size=out[::5].shape[0])
    out[1::7, 2] = out[1::7, 1] - k._BETA3  # theta3 - theta2 = -beta3: stretched
    out[2::11, 0] = rng.uniform(-12.0, 12.0, size=out[2::11].shape[0])
    return out.tolist()


def test_the_compiled_kernels_are_installed():
    # pyproject.toml builds them (optional: an install without a C compiler runs the
    # Python code); this machine has one, so a missing module is a broken install.
    assert compiled_module() is not None, ("robotics._kernels is missing or was compiled "
                                           "from another _kernels.c: pip install -e . (make) "
                                           "builds it")
    assert all(module._C is C for module in USERS)


@pytest.mark.parametrize("seed", [1, 2])
def test_fk_rows_and_joint_rates_give_the_python_bits(seed):
    rng = np.random.default_rng(100 + seed)
    for q in configurations(3000, seed):
        for point in ("TCP", "S", "6"):
            agree(k.fk_rows, q, point)
        agree(k.joint_rates, q, rng.normal(size=6).tolist())


@pytest.mark.parametrize("seed", [3, 4])
def test_ik_gives_the_python_solution_and_errors(seed):
    """Near configurations from a hair to turns away, with the default limits, none and
    limits tight enough that the fit clips onto them or finds no solution."""
    rng = np.random.default_rng(200 + seed)
    tight = ([*LOWER[:3], -1.0, -0.5, -1.0], [*UPPER[:3], 1.0, 0.5, 1.0])
    raised = 0
    for q in configurations(2000, seed):
        rows = k.fk_rows(q)
        pose = k._check_rows(list(rows))
        for spread in (1e-4, 0.3, 2.0, 8.0):
            near = (np.asarray(q) + rng.normal(scale=spread, size=6)).tolist()
            for limits in (k.JOINT_LIMITS, None, tight):
                ref = python(k.ik_rows, rows, near, limits)
                assert_same(ref, compiled(k.ik_rows, rows, near, limits), (q, near, limits))
                # The module declines exactly where the Python code raises (no solution
                # within the limits), and answers every other case itself.
                lower, upper = (None, None) if limits is None else k._limit_lists(limits)
                answer = C.nearest(pose, near, lower, upper)
                assert (answer is None) == isinstance(ref, UnreachablePoseError), (q, near)
                raised += answer is None
    assert 0 < raised < 2000 * 4, raised  # both kinds of case were met


@pytest.mark.parametrize("joint", range(6))
@pytest.mark.parametrize("side", [0, 1])
def test_a_solution_a_hair_beyond_a_limit_is_clipped_onto_it(joint, side):
    """Within the fit's slack (1e-9 rad) beyond a limit the solution is accepted and
    clipped onto the limit, beyond it refused: the same on both paths."""
    rng = np.random.default_rng(joint + 10 * side)
    for hair in (2e-10, 5e-10, 3e-9):
        q = rng.uniform(np.asarray(LOWER) + 0.2, np.asarray(UPPER) - 0.2).tolist()
        q[4] = 0.7  # away from the wrist singularity
        limit = [LOWER, UPPER][side][joint]
        q[joint] = limit + (hair if side else -hair)
        rows = k.fk_rows(q)
        ref = python(k.ik_rows, rows, q)
        assert_same(ref, compiled(k.ik_rows, rows, q), (joint, side, hair))
        if hair < k._LIMIT_SLACK and not isinstance(ref, Exception):
            assert ref[joint] == limit


def test_the_controller_chain_gives_the_python_bits():
    """forcectl.joint_references_floats: the module answers the whole chain (modified pose,
    IK, joint rates) unless the Jacobian's structural bound fails the singularity test,
    whose SVD and error stay Python's; the wrist-singular configurations make both."""
    rng = np.random.default_rng(7)
    lower, upper = k._DEFAULT_LIMIT_LISTS
    declined = 0
    for q_nom in configurations(500, 9):
        q = (np.asarray(q_nom) + rng.normal(scale=1e-3, size=6)).tolist()
        x_mod = rng.normal(scale=2e-3, size=6).tolist()
        rate = rng.normal(scale=1e-2, size=6).tolist()
        qd = rng.normal(size=6).tolist()
        ref = python(forcectl.joint_references_floats, q_nom, qd, q, x_mod, rate)
        got = compiled(forcectl.joint_references_floats, q_nom, qd, q, x_mod, rate)
        if isinstance(ref, Exception):
            assert_same(ref, got, q_nom)
        else:
            assert_same(ref[0], got[0], q_nom)
            assert_same(ref[1], got[1], q_nom)
        declined += C.joint_references(qd, q, x_mod, rate, k.fk_rows(q_nom),
                                       forcectl.SINGULAR_TOL, lower, upper) is None
    assert 0 < declined < 200, declined  # a fifth of the configurations are wrist-singular


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_value_that_is_not_finite_is_answered_by_python(bad):
    q = [0.1, 0.2, 0.3, 0.4, 0.5, bad]
    assert C.rows_at(*q, 0.0) is None
    assert C.joint_rates(*q, *[0.0] * 6) is None
    agree(k.fk_rows, q)  # a NaN, or math's ValueError
    pose = k._check_rows(list(k.fk_rows([0.1] * 6)))
    assert C.nearest(pose, q, None, None) is None


def test_other_argument_types_are_answered_by_python():
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    # A float subclass (numpy's float64), an int, a sequence of another length.
    assert C.rows_at(*q[:5], np.float64(0.6), 0.0) is None
    assert C.rows_at(*q[:5], 1, 0.0) is None
    pose = k._check_rows(list(k.fk_rows(q)))
    assert C.nearest(pose, q[:5], None, None) is None
    assert C.nearest(pose, np.array(q), None, None) is None
    assert C.nearest(pose, q, LOWER, None) is None
    assert bits(k.fk_rows(np.array(q))) == bits(k.fk_rows(q))
    assert bits(k.ik(k.fk(q), np.array(q))) == bits(k.ik_rows(k.fk_rows(q), q))


def test_an_unreachable_pose_is_reported_by_python():
    rows = list(k.fk_rows([0.0] * 6))
    rows[3] += 5.0  # far beyond the arm's reach
    pose = k._check_rows(rows)
    assert C.nearest(pose, [0.0] * 6, LOWER, UPPER) is None
    with pytest.raises(UnreachablePoseError, match="beyond the arm's reach"):
        k.ik_rows(rows, [0.0] * 6)


def test_an_unconfigured_module_refuses_to_run():
    # A fresh import of the module outside robotics.irb2000 is not configured: it raises
    # instead of computing with zero constants.
    code = ("import importlib.util, sys\n"
            "spec = importlib.util.find_spec('robotics._kernels')\n"
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
            "for call in (lambda: m.rows_at(*[0.0] * 7), lambda: m.irb6_rows([0.0] * 5, 0.0, 0)):\n"
            "    try:\n        call()\n    except RuntimeError as e:\n        print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "configure_irb2000() not called" in out and "configure_irb6() not called" in out


def test_the_environment_switches_the_module_off():
    env = dict(os.environ, ROBOTICS_PURE_PYTHON="1")
    code = ("from robotics import frames, irb6, irb2000, plant, wrench\n"
            "print([m._C for m in (frames, irb6, irb2000, plant, wrench)])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env).stdout
    assert out.strip() == "[None, None, None, None, None]"


# ------------------------------------------------------------------ IRB 6, frames, plant


def irb6_configurations(n: int, seed: int) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    lower = np.array([-3.0, -0.7, -0.45, -1.6, -8.0])  # some beyond the limits
    return rng.uniform(lower, -lower, size=(n, 5)).tolist()


def test_irb6_fk_rows_gives_the_python_bits_and_errors():
    for q in irb6_configurations(3000, 11):
        for tool, check in ((0.0, False), (0.12, True), (0.3, False)):
            agree(irb6.fk_rows, q, tool, check)
    # A joint beyond its limit, or the parallelogram beyond its: the module declines and
    # Python names it.
    inside = [0.1, 0.2, 0.1, 0.3, 0.4]
    for q in ([3.0, 0.2, 0.1, 0.3, 0.4], [0.1, 0.6, -0.2, 0.3, 0.4]):
        assert C.irb6_rows(q, irb6.FLANGE, True) is None
        assert C.irb6_rows(q, irb6.FLANGE, False) is not None
    assert bits(C.irb6_rows(inside, irb6.FLANGE, True)) == bits(python(irb6.fk_rows, inside))
    for other in ((0.1, 0.2, 0.1, 0.3, 0.4), np.array(inside), [*inside[:4], math.nan]):
        assert C.irb6_rows(other, irb6.FLANGE, False) is None
        agree(irb6.fk_rows, other, 0.0, False)


def test_quaternions_and_rows_give_the_python_bits():
    rng = np.random.default_rng(12)
    for _ in range(5000):
        quat = rng.normal(size=4)
        quat[rng.integers(4)] *= rng.choice([1.0, 1e-9, 0.0])  # near the branch boundaries
        rows = python(frames.rows_from_quat, quat.tolist())
        assert_same(rows, compiled(frames.rows_from_quat, quat.tolist()), quat)
        agree(frames.quat_from_rows, rows)
        agree(frames.quat_from_rows, (np.asarray(rows) + rng.normal(scale=1e-3, size=9)).tolist())
    # 180 deg about each axis (w = 0: the branches of the largest diagonal term).
    for axis in np.eye(3):
        agree(frames.quat_from_rows, python(frames.rows_from_quat, [0.0, *axis.tolist()]))


def test_what_frames_hand_back_to_python():
    zero = [0.0, 0.0, 0.0, 0.0]
    assert C.rows_from_quat(zero) is None
    with pytest.raises(RoboticsError, match="zero norm"):
        frames.rows_from_quat(zero)
    assert C.rows_from_quat([1, 0, 0, 0]) is None  # ints: Python's map(float)
    assert bits(frames.rows_from_quat([1, 0, 0, 0])) == bits(frames.rows_from_quat([1.0, 0, 0, 0]))
    # Far from a rotation the same bits still (no branch divides by zero: see _kernels.c).
    for odd in ([-1.0 / 3.0, 0.0, 0.0, 0.0, -1.0 / 3.0, 0.0, 0.0, 0.0, -1.0 / 3.0], [0.0] * 9,
                [1e308] * 9, [-1e308, 0, 0, 0, 1e308, 0, 0, 0, -1e308]):
        agree(frames.quat_from_rows, [float(v) for v in odd])
    assert C.quat_from_rows([math.nan] + [0.0] * 8) is None


def test_the_plant_step_and_the_stops_give_the_python_bits():
    rng = np.random.default_rng(13)
    for n in (5, 6):
        for _ in range(3000):
            q, r, v = (rng.normal(size=n).tolist() for _ in range(3))
            T = rng.uniform(1e-3, 0.1, size=n).tolist()
            h = float(rng.choice([1e-3, 1e-3 + 2e-19, 4e-3]))
            factors = plant.first_order_factors(T, h)
            assert_same(python(plant.first_order_step_floats, q, r, v, T, h, factors)[0],
                        compiled(plant.first_order_step_floats, q, r, v, T, h, factors)[0], q)
            assert_same(python(plant.first_order_step_floats, q, r, v, T, h)[1],
                        compiled(plant.first_order_step_floats, q, r, v, T, h)[1], q)
            lower = (-rng.uniform(0.0, 1.5, size=n)).tolist()
            upper = rng.uniform(0.0, 1.5, size=n).tolist()
            upper[-1] = math.inf
            ref = python(plant.saturate_floats, q, v, lower, upper)
            got = compiled(plant.saturate_floats, q, v, lower, upper)
            assert bits(ref[0]) == bits(got[0]) and bits(ref[1]) == bits(got[1]), (q, v)
            assert ref[2] == got[2] and all(type(x) is bool for x in got[2])


def test_what_the_plant_hands_back_to_python():
    q = [0.1, 0.2, 0.3]
    assert C.first_order_step(q, q, q, [0.1, 0.0, 0.1], [0.5] * 3) is None  # a zero T divides
    assert C.first_order_step(q, q, q, [0.1] * 2, [0.5] * 3) is None  # lengths differ
    assert C.first_order_step(q, q, (0, 0, 0), [0.1] * 3, [0.5] * 3) is None  # ints
    assert C.saturate(q, q[:2], q, q) is None
    for args in ((q, q, q, [0.1, 0.0, 0.1], 1e-3), (q, q, q, [0.1] * 2, 1e-3)):
        agree(plant.first_order_step_floats, *args)
    # A NaN joint is kept as Python keeps it (no stop, no exception).
    nan = [math.nan, 0.2, 2.0]
    ref = python(plant.saturate_floats, nan, [1.0] * 3, [-1.0] * 3, [1.0] * 3)
    got = compiled(plant.saturate_floats, nan, [1.0] * 3, [-1.0] * 3, [1.0] * 3)
    assert bits(ref[0]) == bits(got[0]) and bits(ref[1]) == bits(got[1]) and ref[2] == got[2]


def test_the_beam_displacement_gives_the_python_bits():
    rng = np.random.default_rng(14)
    for _ in range(3000):
        p6, p2000, base_p = (rng.normal(size=3).tolist() for _ in range(3))
        quat6, quat2000 = (rng.normal(size=4).tolist() for _ in range(2))
        yaw, length = float(rng.uniform(-4.0, 4.0)), float(rng.uniform(0.1, 2.0))
        ref = python(wrench.beam_displacement_floats, p6, quat6, p2000, quat2000, base_p, yaw,
                     length)
        got = compiled(wrench.beam_displacement_floats, p6, quat6, p2000, quat2000, base_p, yaw,
                       length)
        assert bits(ref[0]) == bits(got[0]) and bits(ref[1]) == bits(got[1]), (p6, quat6)
    # The TCP turned exactly as the beam end (the IRB 6 tool at rest, the TCP at the grasp
    # rotation, whose quaternion's rows are exact): the small-angle branch of the rotation
    # vector; and a zero quaternion (Python names it).
    args = ([0.1, 0.2, 0.3], [1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, -0.5, -0.5, 0.5],
            [0.0, 0.0, 0.0], 0.0, 1.0)
    agree(wrench.beam_displacement_floats, *args)
    assert compiled(wrench.beam_displacement_floats, *args)[0][3:] == [0.0, 0.0, 0.0]
    zero = (args[0], [0.0] * 4, *args[2:])
    assert C.beam_displacement(*zero, wrench._GRASP_ROWS) is None
    agree(wrench.beam_displacement_floats, *zero)
    assert isinstance(python(wrench.beam_displacement_floats, *zero), RoboticsError)


def test_values_python_raises_on_are_answered_by_python():
    """Finite inputs so large that Python's math raises inside the function (round of an
    infinity, sin of an angle that overflowed, ceil of an infinite limit): the module hands
    them back instead of computing on with infinities and NaNs."""
    q = [0.1, 0.2, 0.3, 0.5, 0.6, 0.4]
    cases = [(forcectl.joint_references_floats, q, [0.0] * 6, q, [0.0, 0.0, 0.0, 1e155, 0.0, 0.0],
              [0.0] * 6)]
    singular = k.fk_rows([0.1, 0.2, 0.3, 0.0, 0.0, 0.4])  # theta5 = 0: near4 + near6 overflows
    huge = [0.1, 0.2, 0.3, 1e308, 0.0, 1e308]
    cases += [(k.ik_rows, singular, huge, None), (k.ik_rows, singular, huge, k.JOINT_LIMITS),
              (k.ik_rows, k.fk_rows([0.1] * 6), [0.1] * 6, ([-math.inf] * 6, [0.05] * 6))]
    for function, *args in cases:
        assert isinstance(python(function, *args), (ValueError, OverflowError)), args
        agree(function, *args)


def test_a_failed_configuration_changes_nothing():
    code = ("from robotics import irb2000 as k, irb6\n"
            "before = k.fk_rows([0.1] * 6), irb6.fk_rows([0.1] * 5)\n"
            "for call in (lambda: k._C.configure_irb2000({'A2': 99.0}, abs),\n"
            "             lambda: k._C.configure_irb6({'L1': 99.0, 'L3': 1.0, 'L4': 1.0,\n"
            "                                          'BASE_HEIGHT': 1.0, 'J23_LIMIT': 1.0})):\n"
            "    try:\n        call()\n    except (KeyError, ValueError) as e:\n"
            "        print(type(e).__name__)\n"
            "print(before == (k.fk_rows([0.1] * 6), irb6.fk_rows([0.1] * 5)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["KeyError", "ValueError", "True"], out
