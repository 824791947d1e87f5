"""Command line: run/validate/info, exit codes, errors without traceback, help text."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest
import sspwriter as w
from test_run import IN, OUT, integrator_chain, package

from orchestrator.cli import build_parser, main, run_speed
from orchestrator.record import read_csv


def test_help_documents_every_run_option_with_units_and_defaults(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["run", "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for option in ("--ssd", "--start-time", "--stop-time", "--step-size", "--algorithm",
                   "--loop", "--output", "--record", "--no-progress", "--quiet"):
        assert option in text
    assert "step size in s (default: the SSD's annotation, a FixedStepMaster stepSize or " \
           "libcosim's baseStepSize, else the smallest FMU DefaultExperiment" in text
    assert "stop time in s (default: SSD DefaultExperiment stopTime)" in text
    assert "(default: jacobi)" in text and "(default: results.csv)" in text
    assert "experiment rule" in text
    parser = build_parser()
    assert parser.parse_args(["run", "x.ssp"]).output == "results.csv"


def test_run_writes_the_csv_and_exits_zero(tmp_path, test_fmus, capsys):
    ssp = integrator_chain(tmp_path, test_fmus)
    out = tmp_path / "r.csv"
    code = main(["run", str(ssp), "--step-size", "0.1", "--stop-time", "0.5",
                 "--algorithm", "gauss-seidel", "--output", str(out), "--record", "i*.x"])
    assert code == 0
    rows = read_csv(out)
    assert rows.dtype.names == ("time", "i1.x", "i2.x")
    np.testing.assert_allclose(rows["i2.x"], [0.01 * k * (k + 1) / 2 for k in range(6)],
                               atol=1e-14)
    said = capsys.readouterr().out
    assert f"wrote {out} (gauss-seidel, 0.5 s in " in said and "x real time, the steps" in said


def test_the_summary_line_gives_the_run_and_the_steps_speed():
    # 8 s of model time in 1 s, its steps in 0.5 s; the seconds alone when no step ran.
    assert run_speed(1.0, {"step": 0.5, "simulated": 8.0}) == \
        "8 s in 1.00 s = 8.0x real time, the steps alone 0.50 s = 16.0x"
    assert run_speed(1.0, {"step": 0.5, "simulated": 0.0}) == "1.00 s"
    assert run_speed(1.0, {}) == "1.00 s"


def test_missing_file_is_one_message_without_traceback(tmp_path, capsys):
    code = main(["run", str(tmp_path / "nope.ssp"), "--step-size", "0.1"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("orchestrator run: error: ") and "nope.ssp" in err
    assert "Traceback" not in err


def test_bad_usage_exits_two(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["run", "x.ssp", "--step-size", "-1"])
    assert exit_.value.code == 2
    assert "must be > 0, got -1" in capsys.readouterr().err


def test_failing_fmu_exit_one_names_it_and_keeps_rows(tmp_path, test_fmus, capsys):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    out = tmp_path / "f.csv"
    code = main(["run", str(ssp), "--step-size", "0.1", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert "component 'f': fmi2DoStep returned" in err and "in the step from t = 0.5 s" in err
    assert "deliberate failure" in err and "Traceback" not in err
    assert read_csv(out)["time"][-1] == pytest.approx(0.5)


def test_run_prints_the_fmus_warnings_and_counts_them(tmp_path, test_fmus, capsys,
                                                       monkeypatch):
    monkeypatch.setattr("orchestrator.cli.MAX_PRINTED_MESSAGES", 3)
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.45), ("mode", "Integer", 3)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    out = tmp_path / "w.csv"
    assert main(["run", str(ssp), "--step-size", "0.1", "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "5 FMU warnings)" in captured.out  # the steps at 0.5 ... 0.9 s
    assert captured.err.splitlines() == [
        "orchestrator run: [fmi2Warning] f: Fail: warning at t = 0.5 s (logStatusWarning)",
        "orchestrator run: [fmi2Warning] f: Fail: warning at t = 0.6 s (logStatusWarning)",
        "orchestrator run: [fmi2Warning] f: Fail: warning at t = 0.7 s (logStatusWarning)",
        "orchestrator run: ... and 2 more FMU warnings"]


def test_a_flood_of_warnings_keeps_the_first_and_last_and_counts_them_all(tmp_path,
                                                                          test_fmus, capsys):
    """2500 warnings (one a step from t = 0.5 s, steps of 1 ms to 3 s) against the 1000 a
    log keeps: the first printed is the first there was, the count is 2500, and the run's
    log has the first 500, a line counting the 1500 not kept, and the last 500."""
    from orchestrator.build import MAX_LOG_MESSAGES
    from orchestrator.run import run

    assert MAX_LOG_MESSAGES == 1000
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 3)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    assert main(["run", str(ssp), "--step-size", "0.001", "--stop-time", "3.0",
                 "-o", str(tmp_path / "w.csv"), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "2500 FMU warnings)" in captured.out
    err = captured.err.splitlines()
    assert err[0] == "orchestrator run: [fmi2Warning] f: Fail: warning at t = 0.5 s " \
                     "(logStatusWarning)"
    assert err[-1] == "orchestrator run: ... and 2480 more FMU warnings"
    log: list[str] = []
    run(ssp, step_size=0.001, stop_time=3.0, log=log)
    assert len(log) == 1001
    assert log[499].startswith("[fmi2Warning] f: Fail: warning at t = 0.999 s")
    assert log[500] == ("[dropped] f: 1500 messages not kept (fmi2Warning 1500); the first "
                        "500 and the last 500 are")
    assert log[501].startswith("[fmi2Warning] f: Fail: warning at t = 2.5 s")
    assert log[-1].startswith("[fmi2Warning] f: Fail: warning at t = 2.999 s")


def test_the_results_file_may_not_replace_the_package_or_its_files(tmp_path, test_fmus,
                                                                   capsys):
    ssp = integrator_chain(tmp_path, test_fmus)
    before = ssp.read_bytes()
    assert main(["run", str(ssp), "--step-size", "0.1", "-o", str(ssp)]) == 1
    assert "is the package" in capsys.readouterr().err
    assert ssp.read_bytes() == before
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(folder)
    fmu = next((folder / "resources").glob("*.fmu"))
    fmu_bytes = fmu.read_bytes()
    assert main(["run", str(folder), "--step-size", "0.1", "-o", str(fmu)]) == 1
    assert "one of its files: give another --output" in capsys.readouterr().err
    assert fmu.read_bytes() == fmu_bytes
    # Another name of the same file (a hard link) is the same file, also for a package
    # given as its .ssd; an earlier run's CSV in the folder with a second name is not
    # the package.
    ssd = folder / "SystemStructure.ssd"
    for victim, source in ((ssp, ssp), (fmu, folder), (fmu, ssd)):
        link = tmp_path / f"link_{victim.name}_{source.name}.csv"
        os.link(victim, link)
        assert main(["run", str(source), "--step-size", "0.1", "-o", str(link)]) == 1
        assert "is the package" in capsys.readouterr().err
    assert ssp.read_bytes() == before and fmu.read_bytes() == fmu_bytes
    old_csv = folder / "old.csv"
    assert main(["run", str(folder), "--step-size", "0.1", "-o", str(old_csv)]) == 0
    os.link(old_csv, tmp_path / "snapshot.csv")
    assert main(["run", str(folder), "--step-size", "0.1", "-o", str(old_csv)]) == 0
    for _ in range(2):  # an earlier run's results in the folder may be replaced
        assert main(["run", str(folder), "--step-size", "0.1", "-o",
                     str(folder / "new.csv")]) == 0


def test_run_prints_a_failed_terminate(tmp_path, test_fmus, capsys):
    comps = [("src", "Source", [OUT], []), ("f", "Fail", [IN, OUT], [("mode", "Integer", 4)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    assert main(["run", str(ssp), "--step-size", "0.5", "-o", str(tmp_path / "t.csv")]) == 0
    captured = capsys.readouterr()
    assert "1 FMU warning)" in captured.out
    assert captured.err.startswith("orchestrator run: [teardown] component 'f': "
                                   "fmi2Terminate returned fmi2Fatal; FMU log: ")
    assert "deliberate failure of fmi2Terminate" in captured.err


def test_info_into_a_pipe_closed_early_ends_quietly(tmp_path, test_fmus):
    # `orchestrator info X | head -1`: the reader closes the pipe; no BrokenPipeError
    # traceback, the exit status of a process ended by SIGPIPE.
    ssp = integrator_chain(tmp_path, test_fmus)
    for unbuffered in ("1", None):  # the error shows when it writes, or at the flush
        env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
        if unbuffered:
            env["PYTHONUNBUFFERED"] = unbuffered
        info = subprocess.Popen([sys.executable, "-m", "orchestrator", "info", str(ssp)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
        info.stdout.close()  # before it writes
        err = info.stderr.read().decode()
        assert info.wait(timeout=120) == 128 + signal.SIGPIPE, (unbuffered, err)
        assert err == ""


def test_validate_warns_about_unconnected_inputs(tmp_path, test_fmus, capsys):
    comps = [("g", "Gain", [IN, OUT], [])]
    ssp = package(tmp_path, test_fmus, comps, [])
    assert main(["validate", str(ssp)]) == 0
    captured = capsys.readouterr()
    assert "warning: input g.u is not connected: it keeps its start value 0.0" in captured.err
    assert "valid (1 components, 0 connections)" in captured.out
    assert captured.err.startswith("orchestrator validate: warning: input g.u")
    assert main(["validate", str(ssp), "--ssd", "SystemStructure.ssd"]) == 0
    assert f"{ssp} (SystemStructure.ssd): valid (1 components" in capsys.readouterr().out
    # A value given on purpose is no warning, and it is the value said.
    assert main(["validate", str(ssp), "--set", "g.u=2.5"]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err
    assert "note: input g.u is not connected: it keeps the value 2.5 the bindings give it" \
        in captured.err


def test_validate_checks_the_experiment_and_the_binaries_a_run_needs(tmp_path, test_fmus,
                                                                     capsys):
    # What would make `run` fail without running anything: the package's own experiment,
    # and an FMU with no binary for this platform (a warning: it may run elsewhere). A
    # package without a stop time is valid: a run gives it (--stop-time).
    import fmpy

    def validate(files):
        code = main(["validate", str(w.write_ssp(tmp_path / "v.ssp", files))])
        return code, capsys.readouterr().err

    system = w.system("top", [w.component("g", "resources/Gain.fmu",
                                          w.connector("u", "input"),
                                          w.connector("y", "output"))])
    fmu = {"resources/Gain.fmu": test_fmus["Gain"]}
    code, err = validate({"SystemStructure.ssd": w.ssd(system, start=5.0, stop=1.0), **fmu})
    assert code == 1 and "stop time 1.0 s is before start time 5.0 s" in err, err
    code, err = validate({"SystemStructure.ssd": w.ssd(system, stop=1.0, step_annotation=0),
                          **fmu})
    assert code == 1 and "step size must be a positive number of s, got 0.0" in err, err
    assert validate({"SystemStructure.ssd": w.ssd(system), **fmu})[0] == 0
    # Too many steps is a run's problem (it may give --stop-time): a warning here.
    code, err = validate({"SystemStructure.ssd": w.ssd(system, stop=3.2e7,
                                                       step_annotation=1e-3), **fmu})
    assert code == 0 and ("warning: the package's experiment, 3.2e+07 s at a step of "
                          "0.001 s, is more than 1e+10 steps: a run needs --stop-time or "
                          "--step-size") in err, err
    bare = w.copy_zip(test_fmus["Gain"], tmp_path / "Gain.fmu", lambda name, data:
                      None if name.startswith(f"binaries/{fmpy.platform}/") else data)
    code, err = validate({"SystemStructure.ssd": w.ssd(system, stop=1.0),
                          "resources/Gain.fmu": bare})
    assert code == 0, err
    assert (f"orchestrator validate: warning: component 'g': Gain.fmu has no binary for this "
            f"platform (binaries/{fmpy.platform}/Gain{fmpy.sharedLibraryExtension}): it "
            "cannot run here") in err
    # A run says the same, not fmpy's missing library in a temporary folder.
    code = main(["run", str(tmp_path / "v.ssp"), "-o", str(tmp_path / "v.csv"),
                 "--step-size", "0.1"])
    err = capsys.readouterr().err
    assert code == 1 and ("component 'g': cannot load the FMU library of Gain.fmu:"
                          f" it has no binary for this platform (binaries/{fmpy.platform}/"
                          f"Gain{fmpy.sharedLibraryExtension}): it cannot run here") in err, err


def test_a_missing_binary_is_found_in_an_fmu_folder_too(tmp_path, test_fmus):
    import fmpy

    from orchestrator.build import missing_binary, read_model_info

    model = read_model_info(test_fmus["Gain"])
    folder = tmp_path / "Gain"
    with zipfile.ZipFile(test_fmus["Gain"]) as archive:
        archive.extractall(folder)
    assert missing_binary(folder, model) is None
    assert missing_binary(test_fmus["Gain"], model) is None
    (folder / "binaries" / fmpy.platform / f"Gain{fmpy.sharedLibraryExtension}").unlink()
    assert missing_binary(folder, model) == (
        f"Gain has no binary for this platform (binaries/{fmpy.platform}/Gain"
        f"{fmpy.sharedLibraryExtension}): it cannot run here")


@pytest.mark.parametrize("command", ["run", "validate", "info"])
def test_an_ignored_binding_is_one_warning_line(tmp_path, test_fmus, capsys, command):
    comps = [("g", "Gain", [IN, OUT], [("k", "Real", 2.0), ("gian", "Real", 3.0)])]
    ssp = package(tmp_path, test_fmus, comps, [])
    args = ["--output", str(tmp_path / "r.csv"), "--step-size", "0.5"] if command == "run" \
        else []
    assert main([command, str(ssp), *args]) == 0
    err = capsys.readouterr().err
    assert (f"orchestrator {command}: warning: SystemStructure.ssd:") in err
    assert ("g.gian: 'resources/Gain.fmu' has no variable 'gian': the binding of it is "
            "ignored\n") in err
    assert "SspWarning" not in err and "warnings.warn" not in err


def test_validate_reports_an_algebraic_loop(tmp_path, test_fmus, capsys):
    comps = [("a", "Gain", [IN, OUT], []), ("b", "Gain", [IN, OUT], [])]
    ssp = package(tmp_path, test_fmus, comps, [("a.y", "b.u"), ("b.y", "a.u")])
    assert main(["validate", str(ssp)]) == 1
    assert "a.u -> a.y -> b.u -> b.y -> a.u" in capsys.readouterr().err
    assert main(["validate", str(ssp), "--loop", "iterate"]) == 0


def test_info_lists_components_connections_parameters(tmp_path, test_fmus, capsys):
    ssp = integrator_chain(tmp_path, test_fmus)
    assert main(["info", str(ssp)]) == 0
    out = capsys.readouterr().out
    assert "src: resources/Source.fmu" in out and "b = 1.0" in out
    assert "src.y -> i1.u" in out and "i1.x -> i2.u" in out
    assert "override" not in out


def test_info_marks_the_values_overrides_change(tmp_path, test_fmus, capsys):
    ssp = integrator_chain(tmp_path, test_fmus)  # binds src.b = 1
    set_file = tmp_path / "set.ssv"
    set_file.write_text(w.parameter_set(w.parameter("src.a", "Real", 0.25), root=True))
    assert main(["info", str(ssp), "--parameter-set", str(set_file), "--set", "src.b=2.5",
                 "--set", "i1.x0=0.0"]) == 0
    out = capsys.readouterr().out
    assert "    b = 2.5  (override; the package gives 1.0)\n" in out
    assert "    a = 0.25  (override; the FMU start value is 0.0)\n" in out  # not bound
    # What the package gives anyway: marked, so that the user sees it took.
    assert "    x0 = 0.0  (override; the FMU start value is the same)\n" in out
    assert main(["info", str(ssp), "--set", "src.b=1.0"]) == 0
    assert "    b = 1.0  (override; the package gives the same)\n" in capsys.readouterr().out


def test_python_dash_m_no_traceback_and_no_progress_bar_off_a_terminal(tmp_path, test_fmus):
    ssp = integrator_chain(tmp_path, test_fmus)
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ssp),
                           "--step-size", "0.01", "-o", str(tmp_path / "m.csv")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # no tqdm bar: stderr is a pipe
    bad = tmp_path / "bad.ssp"
    bad.write_bytes(b"not a zip")
    done = subprocess.run([sys.executable, "-m", "orchestrator", "validate", str(bad)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 1
    assert done.stderr.startswith("orchestrator validate: error: ")
    assert "Traceback" not in done.stderr


def test_a_second_ctrl_c_inside_a_python_fmu_is_an_interrupt_not_an_error(tmp_path,
                                                                          test_fmus):
    # Each step of f sleeps 50 ms: the first SIGINT asks the run to stop at the end of
    # its chunk of 50 steps, the second lands inside f's Python (pythonfmu turns the
    # KeyboardInterrupt into fmi2Fatal). Either way it is the user's stop: exit 130.
    comps = [("src", "Source", [OUT], []),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.0), ("mode", "Integer", 5)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u")])
    process = subprocess.Popen(
        [sys.executable, "-m", "orchestrator", "run", str(ssp), "--step-size", "0.1",
         "--stop-time", "1000", "-o", str(tmp_path / "slow.csv"), "--no-progress"],
        cwd=tmp_path, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        time.sleep(2.0)  # started and stepping
        process.send_signal(signal.SIGINT)
        time.sleep(0.3)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert "orchestrator run: error" not in err and "orchestrator run: interrupted" in err


def test_progress_bar_only_on_a_terminal(tmp_path, test_fmus, monkeypatch):
    import io

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True
    ssp = integrator_chain(tmp_path, test_fmus)
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["run", str(ssp), "--step-size", "0.001", "-o", str(tmp_path / "t.csv"),
                 "-q"]) == 0
    assert "1000/1000" in terminal.getvalue() and "step" in terminal.getvalue()
    quiet = Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    assert main(["run", str(ssp), "--step-size", "0.001", "-o", str(tmp_path / "t.csv"),
                 "-q", "--no-progress"]) == 0
    assert quiet.getvalue() == ""


@pytest.mark.parametrize("folder", ["a+b", "caf\u00e9", "x#1"])
def test_a_pythonfmu_fmu_under_a_path_pythonfmu_cannot_decode_is_an_error(tmp_path, test_fmus,
                                                                         folder):
    # fmpy percent-encodes the resource URI; pythonfmu 0.7 decodes only %20 and crashed
    # the process (SIGSEGV in fmi2Instantiate) for any other escape in the FMUs' path.
    ssp = integrator_chain(tmp_path, test_fmus)
    tmp = tmp_path / folder
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ssp),
                           "--step-size", "0.01", "-o", str(tmp_path / "m.csv")],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert done.returncode == 1, done.stderr
    assert "component 'src': " in done.stderr
    assert "needs percent escapes other than %20" in done.stderr
    assert "Traceback" not in done.stderr
    spaced = tmp_path / "with space"  # %20 is decoded: runs
    spaced.mkdir()
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ssp),
                           "--step-size", "0.01", "-o", str(tmp_path / "m.csv")],
                          capture_output=True, text=True, cwd=tmp_path,
                          env=dict(os.environ, TMPDIR=str(spaced)))
    assert done.returncode == 0, done.stderr


def test_an_fmus_chatter_neither_pushes_out_its_first_warnings_nor_counts_as_them():
    """fmi2OK lines (debug logging) go to the log's tail only: the head keeps the first
    warnings, and a [dropped] line counts warnings and errors only."""
    from orchestrator.build import MessageLog
    from orchestrator.cli import _fmu_warnings, _warning_count

    log = MessageLog("c", keep=4)
    for k in range(10):
        log.append(f"[fmi2OK] c: chatter {k}")
    assert list(log) == [f"[fmi2OK] c: chatter {k}" for k in (8, 9)]
    assert _warning_count(_fmu_warnings(list(log))) == 0
    for k in range(5):
        log.append(f"[fmi2Warning] c: warning {k}")
        log.append(f"[fmi2OK] c: chatter after {k}")
    kept = list(log)
    assert kept[:2] == ["[fmi2Warning] c: warning 0", "[fmi2Warning] c: warning 1"]
    assert kept[2] == ("[dropped] c: 2 messages not kept (fmi2Warning 2); the first 2 and "
                       "the last 2 are")
    assert kept[3:] == ["[fmi2Warning] c: warning 4", "[fmi2OK] c: chatter after 4"]
    assert _warning_count(_fmu_warnings(kept)) == 5


def test_a_negative_time_in_exponent_form_is_a_value_not_an_option():
    from orchestrator.cli import TIME_OPTIONS, join_negative_numbers

    assert join_negative_numbers(["run", "x.ssp", "--start-time", "-1e3", "--stop-time", "-inf",
                                  "--record", "-x", "--step-size", "-h"], TIME_OPTIONS) == [
        "run", "x.ssp", "--start-time=-1e3", "--stop-time=-inf", "--record", "-x",
        "--step-size", "-h"]
    args = build_parser().parse_args(join_negative_numbers(
        ["run", "x.ssp", "--start-time", "-1e3"], TIME_OPTIONS))
    assert args.start_time == -1000.0
