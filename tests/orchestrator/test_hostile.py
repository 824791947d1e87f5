"""Broken and hostile input met in a review: each gets a clear error, no traceback, no
write outside the output, FMUs freed, the rows so far kept."""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
import sspwriter as w

from orchestrator import build
from orchestrator.errors import PackageError, SspError, SystemStructureError
from orchestrator.loader import load
from orchestrator.package import open_package
from orchestrator.run import MAX_STEPS, ExperimentError, run

REPO = Path(__file__).resolve().parents[2]
SRC = [w.connector("y", "output")]


def source_package(tmp_path: Path, test_fmus, *, start="0", stop="1.0", step="0.1",
                   fmu: bytes | Path | None = None, elements: list[str] | None = None,
                   name: str = "p.ssp", params: str = "") -> Path:
    """A package of one Source FMU ``src`` (``y = a t + b + c sin(w t)``); the experiment's
    ``start``, ``stop`` and ``step`` are written as given."""
    comps = elements if elements is not None else [
        w.component("src", "resources/Source.fmu", *SRC, params=params)]
    text = w.ssd(w.system("top", comps)).replace(
        "</ssd:SystemStructureDescription>",
        f'<ssd:DefaultExperiment startTime="{start}" stopTime="{stop}"><ssd:Annotations>'
        f'<ssc:Annotation type="org.example"><x:FixedStepMaster xmlns:x="urn:x" stepSize="{step}"/>'
        "</ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"
        "</ssd:SystemStructureDescription>")
    files = {"SystemStructure.ssd": text,
             "resources/Source.fmu": fmu if fmu is not None else test_fmus["Source"]}
    return w.write_ssp(tmp_path / name, files)


def patched_fmu(fmu: Path, edit=None, add: dict[str, bytes] | None = None) -> bytes:
    """The bytes of ``fmu`` with ``edit(modelDescription text)`` applied and entries added."""
    out = io.BytesIO()
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml" and edit is not None:
                data = edit(data.decode()).encode()
            zout.writestr(info, data)
        for name, data in (add or {}).items():
            zout.writestr(name, data)
    return out.getvalue()


# ----------------------------------------------------------------------------- times

@pytest.mark.parametrize("attr,value", [("stopTime", "INF"), ("stopTime", "NaN"),
                                        ("startTime", "-INF")])
def test_non_finite_default_experiment_is_named(tmp_path, test_fmus, attr, value):
    bad = source_package(tmp_path, test_fmus, **{attr.removesuffix("Time"): value})
    with pytest.raises(SystemStructureError,
                       match=rf"SystemStructure.ssd:\d+ <DefaultExperiment>: {attr} = "
                             rf"'{value}' is not a finite number"):
        load(bad)


@pytest.mark.parametrize("step", ["abc", ""])
def test_non_numeric_step_size_annotation_is_named(tmp_path, test_fmus, step):
    ssp = source_package(tmp_path, test_fmus, step=step)
    with pytest.raises(SystemStructureError,
                       match=rf"<FixedStepMaster>: stepSize = '{step}' is not a finite number"):
        load(ssp)


@pytest.mark.parametrize("kwargs,message", [
    (dict(stop_time=float("inf")), "stop time must be a finite number"),
    (dict(stop_time=float("nan")), "stop time must be a finite number"),
    (dict(start_time=float("nan")), "start time must be a finite number"),
    (dict(start_time=-1e308, stop_time=1e308), "steps, more than"),
    (dict(step_size=1e-300), "steps, more than"),
    (dict(stop_time=1.0, step_size=0.5 / MAX_STEPS), "steps, more than"),
])
def test_experiment_overrides_that_make_no_sense(tmp_path, test_fmus, kwargs, message):
    ssp = source_package(tmp_path, test_fmus)
    with pytest.raises(ExperimentError, match=message):
        run(ssp, **kwargs)
    assert build.live_instance_count() == 0


def test_cli_reports_a_non_finite_stop_time_without_traceback(tmp_path, test_fmus):
    ssp = source_package(tmp_path, test_fmus)
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ssp),
                           "--stop-time", "inf", "-o", str(tmp_path / "o.csv")],
                          cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert "stop time must be a finite number of s, got inf" in proc.stderr


# ----------------------------------------------------------------------------- SSD/SSV

def test_non_finite_linear_transformation_is_named(tmp_path, test_fmus):
    comps = [w.component("src", "resources/Source.fmu", *SRC),
             w.component("g", "resources/Gain.fmu", w.connector("u", "input"),
                         w.connector("y", "output"))]
    text = w.ssd(w.system("top", comps, [w.connection("src.y", "g.u",
                                                      w.linear(factor="NaN"))]), stop=1.0)
    ssp = w.write_ssp(tmp_path / "lt.ssp", {"SystemStructure.ssd": text,
                                            "resources/Source.fmu": test_fmus["Source"],
                                            "resources/Gain.fmu": test_fmus["Gain"]})
    with pytest.raises(SystemStructureError, match=r"<LinearTransformation>: factor = 'NaN' "
                                                   "is not a finite number"):
        load(ssp)


def test_non_finite_parameter_value_names_the_ssv_file(tmp_path, test_fmus):
    ssv = w.parameter_set(w.parameter("a", "Real", "NaN"), root=True)
    ssp = source_package(tmp_path, test_fmus,
                         params=w.bindings(w.binding(source="resources/p.ssv")))
    with zipfile.ZipFile(ssp, "a") as zf:
        zf.writestr("resources/p.ssv", ssv)
    with pytest.raises(SystemStructureError, match=r"p.ssv:\d+ <Real>: value = 'NaN' is not "
                                                   "a finite number"):
        load(ssp)


def test_two_components_with_one_flat_name_are_refused(tmp_path, test_fmus):
    inner = w.system("x", [w.component("y", "resources/Source.fmu", *SRC)])
    comps = [w.component("x.y", "resources/Source.fmu", *SRC), inner]
    ssp = source_package(tmp_path, test_fmus, elements=comps)
    with pytest.raises(SystemStructureError, match=r"component x.y: the flattened name is "
                                                   r"also that of the component declared at"):
        load(ssp)


def test_an_ssd_file_given_as_the_package_is_the_one_run(tmp_path, test_fmus):
    folder = tmp_path / "pkg"
    w.write_dir(folder, {
        "SystemStructure.ssd": w.ssd(w.system("default", [
            w.component("src", "resources/Source.fmu", *SRC)]), stop=0.2),
        "other.ssd": w.ssd(w.system("other", [
            w.component("other_src", "resources/Source.fmu", *SRC)]), stop=0.2),
        "resources/Source.fmu": test_fmus["Source"]})
    result = run(folder / "other.ssd", step_size=0.1)
    assert result.dtype.names == ("time", "other_src.y")


def test_a_fifo_is_not_opened(tmp_path):
    fifo = tmp_path / "pipe.ssp"
    os.mkfifo(fifo)
    with pytest.raises(PackageError, match="not a regular file or folder"):
        open_package(fifo)


def test_a_source_name_too_long_for_the_file_system(tmp_path, test_fmus):
    comps = [w.component("src", "resources/" + "A" * 300 + ".fmu", *SRC)]
    ssp = source_package(tmp_path, test_fmus, elements=comps)
    with pytest.raises(SystemStructureError, match=r"component src: FMU file 'resources/AAA"):
        load(ssp)


# ----------------------------------------------------------------------------- FMUs

def test_model_identifier_that_is_no_c_name_is_refused_before_extraction(tmp_path,
                                                                         test_fmus):
    target = tmp_path / "escaped"
    fmu = patched_fmu(test_fmus["Source"], lambda md: md.replace(
        'modelIdentifier="Source"', f'modelIdentifier="../../{target}/pwn"'))
    ssp = source_package(tmp_path, test_fmus, fmu=fmu)
    with pytest.raises(SystemStructureError, match=r"modelIdentifier '.*pwn' is not a C "
                                                   r"identifier"):
        run(ssp)
    assert not target.exists()


@pytest.mark.parametrize("factor", ["0", "NaN", "INF"])
def test_unit_with_a_bad_factor_in_an_fmu_is_named(tmp_path, test_fmus, factor):
    unit = f'<Unit name="m"><BaseUnit m="1" factor="{factor}"/></Unit>'

    def edit(md: str) -> str:
        if "<UnitDefinitions>" in md:
            return md.replace("<UnitDefinitions>", "<UnitDefinitions>" + unit, 1)
        return re.sub(r"(<CoSimulation[^>]*/>|</CoSimulation>)",
                      lambda m: m.group(1) + f"<UnitDefinitions>{unit}</UnitDefinitions>",
                      md, count=1)
    fmu = patched_fmu(test_fmus["Source"], edit)
    ssp = source_package(tmp_path, test_fmus, fmu=fmu)
    with pytest.raises(SystemStructureError, match=r"component src: modelDescription.xml of "
                                                   r"'resources/Source.fmu', "
                                                   r"<UnitDefinitions>: unit 'm'"):
        load(ssp)


def test_a_zip_bomb_inside_an_fmu_is_refused(tmp_path, test_fmus):
    # Over 64 MiB at a ratio over 200 (a few MiB of a table that compresses well pass).
    fmu = patched_fmu(test_fmus["Source"], add={"documentation/zeros.bin": bytes(80 << 20)})
    ssp = source_package(tmp_path, test_fmus, fmu=fmu)
    with pytest.raises(PackageError, match=r"entry 'documentation/zeros.bin' has compression "
                                           r"ratio \d+, over the limit"):
        run(ssp)
    assert build.live_instance_count() == 0


def _flag_entry(data: bytes, name: str, *, flag: int = 0, method: int | None = None) -> bytes:
    """Set general-purpose ``flag`` bits and the compression ``method`` of entry ``name`` in
    both its local and its central header."""
    buf = bytearray(data)
    encoded = name.encode()
    for sig, flag_at, method_at, name_at in ((b"PK\x03\x04", 6, 8, 30),
                                              (b"PK\x01\x02", 8, 10, 46)):
        pos = buf.find(sig)
        while pos >= 0:
            if buf[pos + name_at:pos + name_at + len(encoded)] == encoded:
                buf[pos + flag_at] |= flag
                if method is not None:
                    buf[pos + method_at:pos + method_at + 2] = method.to_bytes(2, "little")
            pos = buf.find(sig, pos + 4)
    return bytes(buf)


@pytest.mark.parametrize("kind,message", [
    ("encrypted", "cannot be read: File .* is encrypted"),
    ("method", "cannot be read: .*compression method"),
    ("clash", "cannot be written"),
    ("long", "cannot be written: File name too long"),
])
def test_entries_that_cannot_be_extracted_are_named(tmp_path, kind, message):
    entries = {"SystemStructure.ssd": w.ssd(w.system("root", [])), "resources/a.txt": "x"}
    if kind == "clash":
        entries["resources/a.txt/inner.txt"] = "y"
    if kind == "long":
        entries["resources/" + "L" * 300] = "z"
    path = w.write_ssp(tmp_path / "p.ssp", entries)
    if kind == "encrypted":
        path.write_bytes(_flag_entry(path.read_bytes(), "resources/a.txt", flag=1))
    if kind == "method":
        path.write_bytes(_flag_entry(path.read_bytes(), "resources/a.txt", method=99))
    with pytest.raises(PackageError, match=rf"p.ssp: entry '.*' {message}"):
        open_package(path, workdir=tmp_path / "out")


# ----------------------------------------------------------------------------- output

def test_a_file_size_limit_met_while_writing_keeps_the_rows_before(tmp_path, test_fmus):
    # In a child process with the in-process CSV writer and RLIMIT_FSIZE set once the
    # results file is open (the FMUs are extracted by then; Python ignores SIGXFSZ, so the
    # writes fail with EFBIG).
    ssp = source_package(tmp_path, test_fmus, stop="100", step="1e-3")
    out = tmp_path / "o.csv"
    script = (
        "import resource, sys\n"
        "import orchestrator.record as record\n"
        "record.PROCESS_MIN_VALUES = 1 << 62\n"
        "start = record.CsvObserver.start\n"
        "def limited(self, *args):\n"
        "    start(self, *args)\n"
        "    resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))\n"
        "record.CsvObserver.start = limited\n"
        "from orchestrator.run import run\n"
        "from orchestrator.errors import SspError\n"
        "try:\n"
        f"    run({str(ssp)!r}, output={str(out)!r}, in_memory=False)\n"
        "except SspError as exc:\n"
        "    print(exc)\n"
        "from orchestrator.process import exit_process\n"  # past pythonfmu's exit-time bug
        "exit_process(0)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "writing the results file" in proc.stdout and "File too large after" in proc.stdout
    text = out.read_text()
    lines = text.splitlines()
    assert lines[0] == "time,src.y" and len(lines) > 100
    assert out.stat().st_size <= 20000 and text.endswith("\n")  # no partial row
    assert f"after {len(lines) - 1} rows, the last at t = {lines[-1].split(',')[0]} s" \
        in proc.stdout


def test_a_full_disk_is_an_error_naming_the_results_file(tmp_path, test_fmus):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    ssp = source_package(tmp_path, test_fmus)
    with pytest.raises(SspError, match="writing the results file /dev/full failed"):
        run(ssp, output="/dev/full", in_memory=False)
    assert build.live_instance_count() == 0


@pytest.mark.parametrize("sig,status,group", [(signal.SIGTERM, 143, False),
                                              (signal.SIGINT, 130, False),
                                              (signal.SIGINT, 130, True)])
def test_a_signal_ends_the_run_cleanly(tmp_path, test_fmus, sig, status, group):
    # group: Ctrl-C in a terminal signals the whole process group, the CSV writer
    # process too (a long run like this one streams through it).
    ssp = source_package(tmp_path, test_fmus, stop="1e6", step="1e-3")
    out = tmp_path / "o.csv"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator", "run", str(ssp), "-o",
                             str(out), "--no-progress"], cwd=REPO, stderr=subprocess.PIPE,
                            text=True, start_new_session=group)
    deadline = time.monotonic() + 60
    while (not out.exists() or out.stat().st_size < 20000) and time.monotonic() < deadline:
        time.sleep(0.05)
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert f"interrupted: run stopped ({signal.Signals(sig).name}) at t = " in err
    assert "Traceback" not in err
    lines = out.read_text().splitlines()
    assert len(lines) > 2 and lines[0] == "time,src.y"
    assert all(len(line.split(",")) == 2 for line in lines[1:])  # every row complete


@pytest.mark.parametrize("b,conflict", [(2.0, True), (1.0, False)])
def test_aliased_parameters_bound_to_different_values_are_refused(tmp_path, test_fmus, b,
                                                                  conflict):
    fmu = patched_fmu(test_fmus["Source"], lambda md: md.replace(
        'name="b" valueReference="1"', 'name="b" valueReference="0"'))
    params = w.bindings(w.binding(values=w.parameter_set(
        w.parameter("a", "Real", 1.0), w.parameter("b", "Real", b))))
    ssp = source_package(tmp_path, test_fmus, fmu=fmu, params=params)
    if conflict:
        with pytest.raises(SystemStructureError, match=r"src.b = 2.0 contradicts src.a = 1.0 "
                                                       r".*valueReference 0 \(aliases\)"):
            load(ssp)
    else:
        load(ssp).close()


def test_an_ssd_syntax_error_names_the_package_too(tmp_path, test_fmus):
    ssp = w.write_ssp(tmp_path / "broken.ssp", {"SystemStructure.ssd": "<ssd:System"})
    with pytest.raises(SystemStructureError, match=r"broken.ssp \(SystemStructure.ssd\): "
                                                   r"1 problem"):
        load(ssp)


def test_a_negative_fmu_default_step_is_passed_over(tmp_path, test_fmus):
    def edit(md: str) -> str:  # DefaultExperiment stands just before ModelVariables
        md = re.sub(r"<DefaultExperiment[^>]*/>", "", md)
        return md.replace("<ModelVariables>",
                          '<DefaultExperiment stepSize="-1"/><ModelVariables>', 1)
    fmu = patched_fmu(test_fmus["Source"], edit)
    text = w.ssd(w.system("top", [w.component("src", "resources/Source.fmu", *SRC)]), stop=1.0)
    ssp = w.write_ssp(tmp_path / "p.ssp", {"SystemStructure.ssd": text,
                                           "resources/Source.fmu": fmu})
    with pytest.raises(ExperimentError, match=r"no step size: neither the SSD nor any FMU"):
        run(ssp)
    assert len(run(ssp, step_size=0.5)) == 3  # an explicit step size still runs it
    assert build.live_instance_count() == 0


def test_a_well_compressed_table_in_an_fmu_is_no_bomb(tmp_path, test_fmus):
    table = ("0.0,1.0\n" * 300_000).encode()  # 2.4 MB, compresses about 500 to 1
    fmu = patched_fmu(test_fmus["Source"], add={"resources/table.csv": table})
    ssp = source_package(tmp_path, test_fmus, fmu=fmu)
    assert len(run(ssp)) == 11


def test_unpacking_refuses_a_model_identifier_with_a_path_even_unvalidated(tmp_path,
                                                                           test_fmus):
    target = tmp_path / "escaped"
    fmu = tmp_path / "Source.fmu"
    fmu.write_bytes(patched_fmu(test_fmus["Source"], lambda md: md.replace(
        'modelIdentifier="Source"', f'modelIdentifier="../../{target}/pwn"')))
    model = build.read_model_info(fmu)
    with pytest.raises(PackageError, match=r"Source.fmu: modelIdentifier '.*pwn' is not a C "
                                           r"identifier"):
        build.unpacked_fmu(fmu, model)
    assert not target.exists()


def test_a_package_opened_by_an_upper_case_ssd_file(tmp_path, test_fmus):
    folder = w.write_dir(tmp_path / "pkg", {
        "Model.SSD": w.ssd(w.system("m", [w.component("src", "resources/Source.fmu", *SRC)]),
                           stop=0.2),
        "resources/Source.fmu": test_fmus["Source"]})
    assert run(folder / "Model.SSD", step_size=0.1).dtype.names == ("time", "src.y")


def test_aliased_parameters_equal_within_rounding_are_accepted(tmp_path, test_fmus):
    fmu = patched_fmu(test_fmus["Source"], lambda md: md.replace(
        'name="b" valueReference="1"', 'name="b" valueReference="0"'))
    params = w.bindings(w.binding(values=w.parameter_set(
        w.parameter("a", "Real", 0.001 * 9), w.parameter("b", "Real", 0.009))))
    load(source_package(tmp_path, test_fmus, fmu=fmu, params=params)).close()
