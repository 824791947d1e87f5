"""Tests of the master/slave references, the table and the command line (thesis 3, 5.1)."""

import json
import math
import os

import numpy as np
import pytest

from robotics import cell, irb6, irb2000
from robotics.frames import rot_z
from robotics.trajectory import (
    DEFAULT_CONFIG,
    DEFAULT_TABLE,
    TABLE_COLUMNS,
    ReferenceLimitError,
    TableError,
    TrajectoryConfig,
    TrajectoryError,
    check_joint,
    generate,
    load_table,
    main,
    slave_pose,
    write_table,
)


@pytest.fixture(scope="module")
def default():
    return generate(DEFAULT_CONFIG)


def test_slave_pose_by_hand():
    # IRB 6 at q = 0: tool x along world x, z up. Beam end 1.0 m further along world x, turned
    # by the grasp rotation R of 5.1; then into the IRB 2000 base (at [1.15, -2.15, 0], pi/4).
    q6 = np.zeros(5)
    T6 = irb6.fk(q6)
    p_end = T6[:3, 3] + np.array([1.0, 0.0, 0.0])
    R_end = T6[:3, :3] @ cell.GRASP_ROTATION
    Rb = rot_z(math.pi / 4)
    T = slave_pose(q6)
    np.testing.assert_allclose(T[:3, 3], Rb.T @ (p_end - np.array([1.15, -2.15, 0.0])),
                               atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], Rb.T @ R_end, atol=1e-12)


def test_default_trajectory_shape_and_timing(default):
    t = default.time
    np.testing.assert_allclose(np.diff(t), 0.005, atol=1e-12)
    assert t[0] == 0.0
    assert t[-1] >= 6.0  # lasts through the experiments of 5.6 (disturbance at 2.5 s)
    assert 4.0 < default.profile.duration < 6.0
    assert default.q6.shape == (t.size, 5)
    assert default.q_nom.shape == default.qd_nom.shape == (t.size, 6)
    # Moving at the disturbance time, at rest at the end.
    k = round(2.5 / 0.005)
    assert default.resampled.v[k] > 0.1
    np.testing.assert_allclose(default.qd_nom[-1], 0.0, atol=1e-6)


def test_default_master_follows_the_waypoints(default):
    start = irb6.fk(default.q6[0])[:3, 3]
    end = irb6.fk(default.q6[-1])[:3, 3]
    np.testing.assert_allclose(start, DEFAULT_CONFIG.waypoints[0], atol=1e-9)
    np.testing.assert_allclose(end, DEFAULT_CONFIG.waypoints[-1], atol=1e-9)


def test_default_slave_holds_the_beam_end(default):
    # Independent of the pipeline: IRB 2000 forward kinematics in world against the beam end
    # 1.0 m along the IRB 6 tool x axis, with the grasp rotation, at every 20th sample.
    for k in range(0, default.time.size, 20):
        T6 = irb6.fk(default.q6[k])
        T2 = cell.T_WORLD_IRB2000 @ irb2000.fk(default.q_nom[k])
        np.testing.assert_allclose(T2[:3, 3], T6[:3, 3] + T6[:3, 0], atol=1e-9)
        np.testing.assert_allclose(T2[:3, :3], T6[:3, :3] @ cell.GRASP_ROTATION, atol=1e-9)


def test_default_references_within_limits_and_continuous(default):
    check_joint(default.time, default.q_nom, robot="IRB2000")
    check_joint(default.time, default.q6, robot="IRB6")
    # Nearest-solution IK: no branch jumps between samples of 5 ms.
    assert np.max(np.abs(np.diff(default.q_nom, axis=0))) < 0.02
    # Velocity references agree with differences of the positions (filter lag 10 ms).
    fd = np.gradient(default.q_nom, 0.005, axis=0)
    lagged = np.vstack([fd[:2], fd[:-2]])  # about 2 samples of lag
    assert np.max(np.abs(default.qd_nom - lagged)) < 0.15


def test_check_joint_names_joint_sample_and_time():
    t = np.arange(4) * 0.005
    q = np.zeros((4, 6))
    q[2, 4] = math.radians(130.0)  # joint 5 beyond 120 deg
    with pytest.raises(ReferenceLimitError,
                       match=r"IRB2000: joint 5 = 130.0000 deg at sample 2 \(t = 0.010 s\)"):
        check_joint(t, q)
    q6 = np.zeros((4, 5))
    q6[3, 1], q6[3, 2] = math.radians(30.0), math.radians(-20.0)  # |q2 - q3| = 50 deg
    with pytest.raises(ReferenceLimitError, match=r"IRB6: joint 2 - joint 3 .* at sample 3"):
        check_joint(t, q6, robot="IRB6")
    with pytest.raises(TrajectoryError, match="robot = 'KUKA'"):
        check_joint(t, q, robot="KUKA")


def test_generate_reports_a_slave_limit_violation():
    # The same path with tight IRB 2000 limits on joint 2 (mechanical stops, thesis 5.1).
    lower, upper = irb2000.JOINT_LIMITS
    traj = generate(DEFAULT_CONFIG)
    tight = (lower, np.where(np.arange(6) == 1, math.radians(0.0), upper))
    with pytest.raises(ReferenceLimitError, match=r"IRB2000: joint 2 = .* at sample \d+ \(t ="):
        check_joint(traj.time, traj.q_nom, limits=tight)


def test_table_round_trip(tmp_path, default):
    path = write_table(tmp_path / "t.csv", default.time, default.q6, default.q_nom,
                       default.qd_nom)
    assert path.read_text().splitlines()[0] == ",".join(TABLE_COLUMNS)
    t, q6, q_nom, qd_nom = load_table(path)
    np.testing.assert_allclose(t, default.time, atol=1e-12)
    np.testing.assert_allclose(q6, default.q6, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(q_nom, default.q_nom, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(qd_nom, default.qd_nom, rtol=1e-8, atol=1e-9)


def test_bundled_default_table_is_current(default):
    t, q6, q_nom, qd_nom = load_table(DEFAULT_TABLE)
    assert DEFAULT_TABLE.stat().st_size < 2_000_000
    np.testing.assert_allclose(t, default.time, atol=1e-9)
    np.testing.assert_allclose(q6, default.q6, atol=1e-7)
    np.testing.assert_allclose(q_nom, default.q_nom, atol=1e-7)
    np.testing.assert_allclose(qd_nom, default.qd_nom, atol=1e-7)


def test_bundled_velocity_references_are_derjoints_filter_of_the_joints():
    """qd_nom is q_nom through s / (0.01 s + 1) (thesis derjoints), computed here by
    scipy's lsim (first-order hold) from the state that starts on the first difference."""
    from scipy import signal

    t, _, q_nom, qd_nom = load_table(DEFAULT_TABLE)
    tau = 0.01
    system = signal.StateSpace([[-1.0 / tau]], [[1.0 / tau]], [[-1.0 / tau]], [[1.0 / tau]])
    h = t[1] - t[0]
    assert np.max(np.abs(qd_nom)) > 1.0  # rad/s: the references do move
    for j in range(q_nom.shape[1]):
        x0 = q_nom[0, j] - tau * (q_nom[1, j] - q_nom[0, j]) / h
        _, y, _ = signal.lsim(system, q_nom[:, j], t - t[0], X0=[x0])
        # 1e-5 rad/s of 1.45 at most: the table is made on a finer grid than its samples,
        # so the filter of its own samples differs slightly at the path's corners.
        np.testing.assert_allclose(qd_nom[:, j], y, rtol=0, atol=1e-5)


def _table(tmp_path, body: str):
    path = tmp_path / "bad.csv"
    path.write_text(",".join(TABLE_COLUMNS) + "\n" + body)
    return path


def test_load_table_errors_name_file_and_line(tmp_path):
    row = ",".join(["0"] * 18)
    row2 = ",".join(["0.005"] + ["0"] * 17)
    with pytest.raises(TableError, match=r"bad.csv: line 3: 17 values, expected 18"):
        load_table(_table(tmp_path, row + "\n" + ",".join(["1"] * 17) + "\n"))
    with pytest.raises(TableError, match=r"bad.csv: line 3: 'x' is not a number"):
        load_table(_table(tmp_path, row + "\n" + row2.replace("0.005,0", "0.005,x", 1) + "\n"))
    with pytest.raises(TableError, match=r"bad.csv: line 3: time 0.0 s does not increase"):
        load_table(_table(tmp_path, row + "\n" + row + "\n"))
    with pytest.raises(TableError, match=r"bad.csv: line 2: non-finite"):
        load_table(_table(tmp_path, row.replace("0", "nan", 1) + "\n" + row2 + "\n"))
    with pytest.raises(TableError, match=r"needs at least two rows"):
        load_table(_table(tmp_path, row + "\n"))
    bad_header = tmp_path / "h.csv"
    bad_header.write_text("time,q[1]\n0,0\n")
    with pytest.raises(TableError, match=r"h.csv: line 1: header must be"):
        load_table(bad_header)
    with pytest.raises(TableError, match=r"missing.csv: cannot read"):
        load_table(tmp_path / "missing.csv")


def test_load_table_reads_a_changed_file_again_and_returns_copies(tmp_path):
    row = ",".join(["0"] * 18)
    path = _table(tmp_path, row + "\n" + ",".join(["0.005"] + ["1"] * 17) + "\n")
    t, q6, _, _ = load_table(path)
    q6[:] = 99.0  # the caller's arrays are its own: the next read is unchanged
    np.testing.assert_array_equal(load_table(path)[1], np.ones((1, 5)) * [[0], [1]])
    before = path.stat()
    # The same size and modification time (as cp -p or a coarse clock leave them).
    path.write_text(",".join(TABLE_COLUMNS) + "\n" + row + "\n"
                    + ",".join(["0.005"] + ["2"] * 17) + "\n")
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert path.stat().st_size == before.st_size
    t, q6, _, _ = load_table(path)
    assert t.tolist() == [0.0, 0.005]
    assert q6[1].tolist() == [2.0] * 5


def test_config_from_dict_and_unknown_keys():
    cfg = TrajectoryConfig.from_dict({"method": "optimal", "limits": {"v_max": 0.2}})
    assert cfg.method == "optimal"
    assert cfg.limits.v_max == 0.2 and cfg.limits.a_max == 2.0
    assert cfg.waypoints == DEFAULT_CONFIG.waypoints
    with pytest.raises(TrajectoryError, match="cfg.json: unrecognized key 'speed'"):
        TrajectoryConfig.from_dict({"speed": 1.0}, source="cfg.json")
    with pytest.raises(TrajectoryError, match="limits must be an object with keys among"):
        TrajectoryConfig.from_dict({"limits": [1.0]})
    with pytest.raises(TrajectoryError, match=r"cfg.json: limits: unrecognized key 'vmax' "
                                              r"\(the keys are a_max, a_min, qd_max"):
        TrajectoryConfig.from_dict({"limits": {"vmax": 1.0}}, source="cfg.json")
    with pytest.raises(TrajectoryError, match=r"limits: v_max = 'fast' is not a number or a "
                                              r"list of numbers"):
        TrajectoryConfig.from_dict({"limits": {"v_max": "fast"}})


def test_interpolated_orientation_config():
    # Wrist joints interpolated along the path (thesis future work 7.2).
    cfg = TrajectoryConfig.from_dict({
        "waypoints": [list(p) for p in DEFAULT_CONFIG.waypoints[:3]],
        "zones": 0.05, "j4": [0.0, 0.1, 0.0], "j5": [0.0, 0.2, 0.4], "min_duration": 0.0,
    })
    traj = generate(cfg)
    np.testing.assert_allclose(traj.q6[0, 3:], [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(traj.q6[-1, 3:], [0.0, 0.4], atol=1e-9)
    assert np.max(traj.q6[:, 4]) == pytest.approx(0.4, abs=1e-6)


def test_cli_writes_table_and_plots(tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({
        "waypoints": [[0.45, -0.70, 1.20], [0.40, -0.85, 1.25], [0.55, -0.80, 1.15]],
        "zones": 0.05, "method": "optimal", "min_duration": 2.0,
    }))
    out = tmp_path / "traj.csv"
    assert main([str(cfg), "--out", str(out), "--plots", str(tmp_path / "plots")]) == 0
    t, *_ = load_table(out)
    assert t[-1] == pytest.approx(2.0)
    names = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert names == ["cartesian_path.png", "joint_references.png", "thesis_test_profiles.png",
                     "velocity_profiles.png"]


def test_cli_bad_config_is_a_clear_error(tmp_path, capsys):
    cfg = tmp_path / "c.json"
    cfg.write_text('{"waypoints": [[0, 0, 0]]}')
    assert main([str(cfg), "--out", str(tmp_path / "x.csv")]) == 2
    assert "at least two waypoints, got 1" in capsys.readouterr().err
    cfg.write_text("{bad json")
    assert main([str(cfg), "--out", str(tmp_path / "x.csv")]) == 2
    assert "c.json: line 1: invalid JSON" in capsys.readouterr().err


def test_cli_print_config_alone_prints_the_defaults_and_writes_nothing(tmp_path, capsys,
                                                                       monkeypatch):
    from robotics.trajectory import DEFAULT_CONFIG, main

    monkeypatch.chdir(tmp_path)
    assert main(["--print-config"]) == 0
    assert json.loads(capsys.readouterr().out) == DEFAULT_CONFIG.to_dict()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit) as stop:
        main([])
    assert stop.value.code == 2
    assert "--out is required" in capsys.readouterr().err


def test_load_table_parses_the_same_text_once_whatever_its_path(tmp_path, monkeypatch):
    # Each FMU reads the default table from its own bundled copy: one parse per process.
    import robotics.trajectory as trajectory

    calls = []
    parse = trajectory._parse_table
    monkeypatch.setattr(trajectory, "_parse_table", lambda p, t: calls.append(p) or parse(p, t))
    text = DEFAULT_TABLE.read_bytes()
    copies = [tmp_path / f"copy{i}.csv" for i in range(3)]
    for copy in copies:
        copy.write_bytes(text)
    tables = [load_table(copy) for copy in copies]
    assert len(calls) <= 1
    for table in tables[1:]:
        for a, b in zip(tables[0], table, strict=True):
            np.testing.assert_array_equal(a, b)
