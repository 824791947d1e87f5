"""``python -m scenarios``: what a user extending the study runs (order, trajectory, errors)."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.record import read_csv
from robotics.trajectory import DEFAULT_TABLE, load_table
from scenarios import plots
from scenarios.__main__ import main, trajectory_parameters


def test_a_run_with_f_ref_gets_its_response_panels_whatever_the_order(ssp_package, tmp_path,
                                                                      monkeypatch):
    panels = {}
    plot_run = plots.plot_run

    def counting(result, title, path, pulse=None, ref_twin=None):
        panels[path.stem] = ref_twin is not None
        return plot_run(result, title, path, pulse, ref_twin)
    monkeypatch.setattr("scenarios.__main__.plot_run", counting)
    # The run with F_ref named before its F_ref = 0 twin: the twin runs first.
    assert main(["run", "direct_force_fref_const", "direct_force_fref0", "--ssp",
                 str(ssp_package), "--out", str(tmp_path), "--stop-time", "0.2"]) == 0
    assert panels == {"direct_force_fref0": False, "direct_force_fref_const": True}
    assert read_csv(tmp_path / "direct_force_fref0.csv")["time"][-1] == pytest.approx(0.2)


def test_trajectory_sets_the_table_and_both_robots_initial_joints(tmp_path):
    table = tmp_path / "t.csv"
    default = load_table()
    table.write_bytes(DEFAULT_TABLE.read_bytes())
    values = trajectory_parameters(table)
    assert values["trajectory.table_file"] == str(table.resolve())
    assert [values[f"irb6.q0[{i}]"] for i in range(1, 6)] == default[1][0].tolist()
    assert [values[f"irb2000.q0[{i}]"] for i in range(1, 7)] == default[2][0].tolist()
    assert len(values) == 12


def test_another_trajectory_runs_from_its_own_first_row(ssp_package, tmp_path):
    # The default table shifted by 0.05 rad on the IRB 6's first joint: without q0 from
    # its first row the robots would start at the default pose and jump at once.
    time, q6, q_nom, qd_nom = load_table()
    q6 = q6.copy()
    q6[:, 0] += 0.05
    header = (["time"] + [f"q6_ref[{i}]" for i in range(1, 6)]
              + [f"q_nom[{i}]" for i in range(1, 7)] + [f"qd_nom[{i}]" for i in range(1, 7)])
    rows = np.column_stack([time, q6, q_nom, qd_nom])
    table = tmp_path / "shifted.csv"
    np.savetxt(table, rows, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    assert main(["run", "position_fref0", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--trajectory", str(table), "--stop-time", "0.05"]) == 0
    result = read_csv(tmp_path / "position_fref0.csv")
    assert result["irb6.q[1]"][0] == q6[0, 0]


def test_an_error_names_the_experiment_and_exits_one(ssp_package, tmp_path, capsys):
    code = main(["run", "position_fref0", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--set", "trajectory.table_file=no_such.csv", "--stop-time", "0.05"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("error: experiment position_fref0: component 'trajectory': "
                          "fmi2ExitInitializationMode"), err
    assert "no_such.csv' does not exist" in err


def test_a_run_without_its_f_ref_twin_says_how_to_get_the_response_panels(ssp_package,
                                                                          tmp_path, capsys):
    assert main(["run", "direct_force_fref_const", "--ssp", str(ssp_package), "--out",
                 str(tmp_path), "--stop-time", "0.01"]) == 0
    err = capsys.readouterr().err
    assert ("note: the plot of direct_force_fref_const has no panels of the response to "
            "F_ref: that needs the same run with F_ref = 0, direct_force_fref0; add it to "
            "the command") in err


def test_a_run_of_no_step_writes_its_row_and_no_plot(ssp_package, tmp_path, capsys):
    assert main(["run", "position_fref0", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--stop-time", "0"]) == 0
    out, err = capsys.readouterr()
    assert "no step" in out and "(no plot)" in out
    assert "warning: " in err and "no step, the results are the initial row only" in err
    assert "SspWarning" not in err  # printed as the CLI's messages, not by Python
    assert (tmp_path / "position_fref0.csv").is_file()
    assert not (tmp_path / "position_fref0.png").exists()


@pytest.mark.parametrize("command", ["demo", "all", "pack"])
def test_names_given_to_a_command_that_takes_none_are_an_error(ssp_package, tmp_path,
                                                               capsys, command):
    out = tmp_path / "not_made"
    assert main([command, "admittance_fref0", "--ssp", str(ssp_package), "--out",
                 str(out)]) == 2
    assert f"`{command}` takes no experiment names (got admittance_fref0)" in \
        capsys.readouterr().err
    assert not out.exists()  # refused before anything is written


def test_a_demo_of_no_step_announces_no_plot_and_leaves_no_old_one(ssp_package, tmp_path,
                                                                   capsys):
    stale = tmp_path / "admittance_fref0_pulse.png"
    stale.write_bytes(b"an earlier run's plot")
    assert main(["demo", "--ssp", str(ssp_package), "--out", str(tmp_path), "--stop-time",
                 "0", "--no-animation"]) == 0
    assert "plot:" not in capsys.readouterr().out and not stale.exists()


def test_the_plot_title_says_what_the_run_changed(tmp_path):
    from scenarios.__main__ import run_changes

    assert run_changes(None, None, "jacobi", {}) == ""
    table = tmp_path / "t.csv"
    table.write_bytes(DEFAULT_TABLE.read_bytes())
    values = {**trajectory_parameters(table), "irb6.q0[1]": 0.25,
              "controller.D[1]": "350", "contact.K[1]": 8000.0}
    assert run_changes(0.002, 10.0, "gauss-seidel",
                       {"parameter_sets": ["my/gains.ssv"], "parameters": values}) \
        == ("step 0.002 s, stop 10.0 s, gauss-seidel, my/gains.ssv, irb6.q0[1]=0.25, "
            "controller.D[1]=350, contact.K[1]=8000.0, trajectory t.csv")
    assert run_changes(0.0010000004, None, "jacobi", {}) == "step 0.0010000004 s"


def test_run_writes_its_own_summary_and_leaves_that_of_all_alone(ssp_package, tmp_path,
                                                                 capsys):
    """`run` writes summary_run.csv (summary.csv is `all`'s); a figure measured against a
    twin needs the twin in the same command, else it is blank, with a note."""
    import csv

    def rows(name="summary_run.csv"):
        with open(tmp_path / name, newline="") as f:
            return {r["experiment"]: r for r in csv.DictReader(f)}

    (tmp_path / "summary.csv").write_text("experiment,figure\nall's,5.5\n")
    common = ["--ssp", str(ssp_package), "--out", str(tmp_path), "--stop-time", "2.7"]
    assert main(["run", "position_fref0_pulse", "position_fref0", *common]) == 0
    both = rows()
    assert list(both) == ["position_fref0_pulse", "position_fref0"]
    assert both["position_fref0"]["changed"] == "stop 2.7 s"
    peak = "pulse_peak (m)"
    assert both["position_fref0_pulse"][peak] != ""  # measured against its twin
    capsys.readouterr()
    assert main(["run", "position_fref0_pulse", *common, "--set", "contact.K[1]=8000"]) == 0
    assert "compare it with position_fref0 are blank" in capsys.readouterr().err
    alone = rows()
    assert list(alone) == ["position_fref0_pulse"] and alone["position_fref0_pulse"][peak] == ""
    assert alone["position_fref0_pulse"]["changed"] == "stop 2.7 s, contact.K[1]=8000"
    assert (tmp_path / "summary.csv").read_text() == "experiment,figure\nall's,5.5\n"


def test_an_out_that_is_a_file_is_named(ssp_package, tmp_path, capsys):
    out = tmp_path / "afile"
    out.write_text("x")
    assert main(["run", "position_fref0", "--ssp", str(ssp_package), "--out", str(out)]) == 2
    assert f"--out {out} is a file, not a folder" in capsys.readouterr().err
