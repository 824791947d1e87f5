"""Trajectory: interpolation against hand values, bundled default, bad table files."""

import numpy as np
import pytest

from fmus.common import InvalidParameterError
from fmus.trajectory.coop_trajectory import Trajectory
from robotics.trajectory import TABLE_COLUMNS, load_table


def _write(path, rows):
    path.write_text(",".join(TABLE_COLUMNS) + "\n"
                    + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    return path


def test_linear_interpolation_and_hold(py_slave, tmp_path):
    # Two rows: at t = 0 every column is 0, at t = 1 column j (1-based) is j.
    path = _write(tmp_path / "two.csv", [[0.0] + [0.0] * 17, [1.0] + list(range(1, 18))])
    s = py_slave(Trajectory, {"table_file": str(path)})
    h = 0.25
    for k in range(6):
        t = k * h
        w = min(t, 1.0)
        assert np.allclose(s.vector("q6_ref", 5), w * np.arange(1, 6), atol=1e-15)
        assert np.allclose(s.vector("q_nom", 6), w * np.arange(6, 12), atol=1e-15)
        assert np.allclose(s.vector("qd_nom", 6), w * np.arange(12, 18), atol=1e-15)
        s.slave.do_step(t, h)


def test_bundled_default_starts_at_its_first_row(open_fmu):
    fmu = open_fmu("Trajectory").init()
    _, q6, q_nom, qd_nom = load_table()
    assert fmu.vector("q6_ref", 5) == list(q6[0])
    assert fmu.vector("q_nom", 6) == list(q_nom[0])


def test_malformed_file_names_file_and_line(py_slave, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(",".join(TABLE_COLUMNS) + "\n" + ",".join(["0"] * 18) + "\n1,2,3\n")
    with pytest.raises(InvalidParameterError, match=r"bad\.csv: line 3"):
        py_slave(Trajectory, {"table_file": str(path)})


def test_missing_file_names_it(py_slave, tmp_path):
    with pytest.raises(InvalidParameterError, match=r"nope\.csv' does not exist"):
        py_slave(Trajectory, {"table_file": str(tmp_path / "nope.csv")})


def test_a_saved_state_shares_the_read_only_table_and_restores_into_another_instance(
        py_slave, tmp_path):
    # The table is replaced at initialization, never changed: a saved state keeps a
    # reference (a deep copy cost 164 KiB and the table's re-listing per state), and a
    # state restored into an instance of another table plays the saved one.
    one = _write(tmp_path / "one.csv", [[0.0] + [0.0] * 17, [1.0] + [1.0] * 17])
    two = _write(tmp_path / "two.csv", [[0.0] + [0.0] * 17, [1.0] + [2.0] * 17])
    a = py_slave(Trajectory, {"table_file": str(one)})
    b = py_slave(Trajectory, {"table_file": str(two)})
    a.slave.do_step(0.0, 0.5)
    state = a.slave._get_fmu_state()
    assert state["table"] is a.slave.table
    assert not any(array.flags.writeable for array in a.slave.table)
    b.slave._set_fmu_state(state)
    assert list(b.vector("q_nom", 6)) == [0.5] * 6
    b.slave.do_step(0.5, 0.25)
    assert list(b.vector("q_nom", 6)) == [0.75] * 6
    assert list(a.vector("q_nom", 6)) == [0.5] * 6  # the saved instance goes on unchanged
