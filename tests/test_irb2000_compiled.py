"""The compiled IRB 2000 kernels (robotics/_irb2000.c) against the Python code they replace.

The module must return the bits of the Python functions (the same operations in the same
order), and hand back to them whatever they treat otherwise: an input that is not a finite
float, an unreachable pose, a pose with no solution within the limits. The independent
expectations (hand derivations, finite differences, the numpy reference) are checked on
both paths by tests/test_irb2000.py and tests/test_forcectl.py.
"""

from __future__ import annotations

import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from robotics import forcectl
from robotics import irb2000 as k
from robotics.errors import UnreachablePoseError

C = k._C
LOWER, UPPER = k._DEFAULT_LIMIT_LISTS
pytestmark = pytest.mark.skipif(C is None, reason="robotics._irb2000 is not built")


def bits(values) -> list[bytes]:
    return [struct.pack("<d", float(v)) for v in values]


def python(function, *args, **kwargs):
    """``function(*args)`` with the compiled module switched off, or the exception."""
    saved, k._C = k._C, None
    try:
        return function(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - compared as such
        return exc
    finally:
        k._C = saved


def compiled(function, *args, **kwargs):
    try:
        return function(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001
        return exc


def assert_same(ref, got, what):
    if isinstance(ref, Exception) or isinstance(got, Exception):
        assert type(ref) is type(got) and str(ref) == str(got), (what, ref, got)
        return
    if isinstance(ref, tuple) and len(ref) == 2 and isinstance(ref[0], list):  # joint_rates
        assert bits(ref[0]) == bits(got[0]) and bits([ref[1]]) == bits([got[1]]), (what, ref, got)
        return
    assert bits(ref) == bits(got), (what, ref, got)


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
    assert k._C is not None, ("robotics._irb2000 is missing or was compiled from another "
                              "_irb2000.c: pip install -e . (make) builds it")


@pytest.mark.parametrize("seed", [1, 2])
def test_fk_rows_and_joint_rates_give_the_python_bits(seed):
    rng = np.random.default_rng(100 + seed)
    for q in configurations(3000, seed):
        for point in ("TCP", "S", "6"):
            assert_same(python(k.fk_rows, q, point), compiled(k.fk_rows, q, point), (q, point))
        twist = rng.normal(size=6).tolist()
        assert_same(python(k.joint_rates, q, twist), compiled(k.joint_rates, q, twist), q)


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
        declined += C.joint_references(q_nom, qd, q, x_mod, rate, k.fk_rows(q_nom),
                                       forcectl.SINGULAR_TOL, lower, upper) is None
    assert 0 < declined < 200, declined  # a fifth of the configurations are wrist-singular


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_value_that_is_not_finite_is_answered_by_python(bad):
    q = [0.1, 0.2, 0.3, 0.4, 0.5, bad]
    assert C.rows_at(*q, 0.0) is None
    assert C.joint_rates(*q, *[0.0] * 6) is None
    assert_same(python(k.fk_rows, q), compiled(k.fk_rows, q), q)  # a NaN, or math's ValueError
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
            "spec = importlib.util.find_spec('robotics._irb2000')\n"
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
            "try:\n    m.rows_at(*[0.0] * 7)\nexcept RuntimeError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "configure() not called" in out


def test_the_environment_switches_the_module_off():
    env = dict(os.environ, ROBOTICS_PURE_PYTHON="1")
    out = subprocess.run([sys.executable, "-c", "from robotics import irb2000; print(irb2000._C)"],
                         capture_output=True, text=True, check=True, env=env).stdout
    assert out.strip() == "None"
