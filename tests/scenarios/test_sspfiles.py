"""The SSP files of the experiments: complete, schema-valid, portable, and deterministic."""

from __future__ import annotations

import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from lxml import etree

from orchestrator.errors import SspWarning
from orchestrator.loader import load
from scenarios import experiments as ex
from scenarios import sspfiles

SCHEMA_DIR = Path(__import__("fmpy").__file__).parent / "ssp" / "schema"
NS = {"ssd": sspfiles.SSD_NS, "ssc": sspfiles.SSC_NS, "ssv": sspfiles.SSV_NS}

EXPECTED_RUNS = {
    "position_fref0", "position_fref0_pulse",
    *(f"{s}_{v}" for s in ("direct_force", "admittance")
      for v in ("fref0", "fref0_pulse", "fref_const", "fref_const_pulse", "fref_varying")),
    "impedance_fref0", "impedance_fref0_pulse",
}


def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def test_fourteen_runs_of_figures_5_5_to_5_18():
    names = {e.name for e in ex.all_experiments()}
    assert names == EXPECTED_RUNS
    assert sorted(ex.FIGURES[n] for n in names) == sorted(f"5.{k}" for k in range(5, 19))


def test_package_holds_every_ssd_and_the_default(ssp_package):
    with zipfile.ZipFile(ssp_package) as zf:
        entries = set(zf.namelist())
    assert {f"{n}.ssd" for n in EXPECTED_RUNS} | {"SystemStructure.ssd"} <= entries
    default = zipfile.ZipFile(ssp_package).read("SystemStructure.ssd")
    assert b'name="admittance_fref0_pulse"' in default


def test_every_ssd_and_ssv_validates_against_the_ssp_schemas(ssp_dir):
    ssd_schema = _schema("SystemStructureDescription.xsd")
    ssv_schema = _schema("SystemStructureParameterValues.xsd")
    files = sorted(ssp_dir.glob("*.ssd")) + sorted((ssp_dir / "resources").glob("*.ssv"))
    assert len(files) == 15 + 11
    for f in files:
        schema = ssd_schema if f.suffix == ".ssd" else ssv_schema
        doc = etree.parse(str(f))
        assert schema.validate(doc), f"{f.name}: {schema.error_log}"


@pytest.mark.parametrize("name", sorted(EXPECTED_RUNS))
def test_ssd_is_flat_named_and_has_an_experiment(ssp_dir, name):
    exp = ex.experiment(name)
    doc = etree.parse(str(ssp_dir / f"{name}.ssd"))
    systems = doc.findall(".//ssd:System", NS)
    assert len(systems) == 1, "flat: one System, no nested systems"
    comps = {c.get("name") for c in doc.findall(".//ssd:Component", NS)}
    expected = {"trajectory", "irb6", "irb2000", "contact", "disturbance"}
    if exp.controller:
        expected |= {"controller", "fref"}
    assert comps == expected
    de = doc.find("ssd:DefaultExperiment", NS)
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) == ex.STOP_TIME


def test_connectors_carry_the_units_of_the_fmus(ssp_dir):
    doc = etree.parse(str(ssp_dir / "direct_force_fref0.ssd"))
    declared = {u.get("name") for u in doc.findall("ssd:Units/ssc:Unit", NS)}
    md = read_model_description(str(ssp_dir / "resources" / "DirectForce.fmu"))
    units = {v.name: v.unit for v in md.modelVariables}
    controller = doc.find(".//ssd:Component[@name='controller']", NS)
    for conn in controller.findall("ssd:Connectors/ssd:Connector", NS):
        real = conn.find("ssc:Real", NS)
        if real is None:
            assert conn.get("name") == "reset"  # the one Boolean input
            continue
        assert real.get("unit") == units[conn.get("name")]
        if real.get("unit"):
            assert real.get("unit") in declared
    # Mixed-unit vectors keep one unit per element (N for forces, N.m for torques).
    by_name = {c.get("name"): c.find("ssc:Real", NS).get("unit")
               for c in controller.findall("ssd:Connectors/ssd:Connector", NS)
               if c.find("ssc:Real", NS) is not None}
    assert by_name["F_sensor[3]"] == "N" and by_name["F_sensor[4]"] == "N.m"
    assert by_name["q[1]"] == "rad" and by_name["qd_ref[1]"] == "rad/s"


@pytest.mark.parametrize("name", ["position_fref0", "admittance_fref_varying"])
def test_orchestrator_loads_every_component_connection_and_binding(ssp_package, name):
    config = load(ssp_package, ssd=f"{name}.ssd")
    try:
        # q6_ref 5, two poses 3 + 4 each, F_dist 6; then q_nom/qd_nom 12 into the plant, or
        # into the controller plus q_ref/qd_ref 12, q 6, F_sensor 6, F_ref 6.
        shared = 5 + 3 + 4 + 3 + 4 + 6
        n_conn = shared + (12 if name.startswith("position") else 12 + 12 + 6 + 6 + 6)
        assert len(config.connections) == n_conn
        assert config.experiment.step_size == ex.STEP_SIZE
        assert config.experiment.stop_time == ex.STOP_TIME
        # --jobs 2 places the components as scenarios.experiments balanced them.
        scheme = ex.experiment(name).scheme
        assert config.placements == {2: ex.placement(2, scheme)}
        assert set(config.placements[2]) == set(config.components)
        q0 = config.components["irb2000"].parameters
        assert set(q0) == {f"q0[{i}]" for i in range(1, 7)}
        if name == "admittance_fref_varying":
            ref = config.components["fref"].parameters
            assert ref["kind[3]"] == "table"
            assert ref["table[3]"].startswith("0:0;1:0;1.001:3;")
            assert config.components["controller"].parameters["D[1]"] == 700.0
    finally:
        config.close()


def test_every_binding_of_every_ssd_reaches_a_variable(ssp_package):
    # A name of a binding that matches nothing is only a warning (SSP 1.0 says ignore
    # it): here it would be a parameter of the thesis silently left at its default.
    for e in ex.all_experiments():
        with warnings.catch_warnings():
            warnings.simplefilter("error", SspWarning)
            config = load(ssp_package, ssd=e.ssd)
        try:
            assert config.warnings == [], e.name
        finally:
            config.close()


def test_packing_twice_gives_identical_bytes(fmu_dir, tmp_path):
    a = sspfiles.pack(fmu_dir, tmp_path / "a")
    b = sspfiles.pack(fmu_dir, tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()


def test_pack_names_a_missing_fmu(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"FMU \w+ not built"):
        sspfiles.pack(tmp_path, tmp_path / "out")


def test_scenarios_run_without_or_with_unknown_names_says_what_exists(tmp_path, capsys):
    from scenarios.__main__ import main

    package = tmp_path / "p.ssp"
    package.write_bytes(b"")  # only checked to exist: the names are refused first
    assert main(["run", "--ssp", str(package), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "`run` needs experiment names (known: position_fref0," in err
    assert main(["run", "bogus", "--ssp", str(package), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown experiment 'bogus'; known: position_fref0")


def test_experiment_titles_say_the_scheme_reference_and_pulse_in_words():
    from scenarios.experiments import experiment

    assert experiment("admittance_fref0_pulse").title == (
        "Admittance control, F_ref = 0, 10 N pulse on Fz at 2.5 s (thesis Fig. 5.12)")
    assert experiment("position_fref0").title.startswith(
        "Position control (no force feedback) (thesis Fig.")
    assert "F_ref = (1, 2, 3) N, (0.2, 0.1, 0.05) N.m" in experiment(
        "direct_force_fref_const").title
    assert not experiment("direct_force_fref_varying").pulse


def test_scenarios_run_with_an_overridden_beam_stiffness(ssp_package, tmp_path, capsys):
    from orchestrator.record import read_csv
    from scenarios.__main__ import main

    out = tmp_path / "out"
    # Twice the beam's 4 N/mm (thesis 5.6) in z, in the FMU's N/m.
    assert main(["run", "position_fref0", "--ssp", str(ssp_package), "--out", str(out),
                 "--set", "contact.K[3]=8000"]) == 0, capsys.readouterr().err
    result = read_csv(out / "position_fref0.csv")
    np.testing.assert_allclose(result["contact.F_contact[3]"], 8000.0 * result["contact.dX[3]"],
                               rtol=1e-12, atol=1e-12)
    assert np.abs(result["contact.F_contact[3]"]).max() > 1.0  # the beam is loaded
    assert main(["run", "position_fref0", "--ssp", str(ssp_package), "--out", str(out),
                 "--set", "contact.K[9]=1"]) == 1  # an error, as the orchestrator's
    assert "override contact.K[9]=1: contact (resources/BeamContact.fmu) has no variable " \
           "'K[9]'" in capsys.readouterr().err
    # Checked for every chosen experiment before any runs: position control has no
    # controller, so nothing is written.
    fresh = tmp_path / "fresh"
    assert main(["run", "direct_force_fref0", "position_fref0", "--ssp", str(ssp_package),
                 "--out", str(fresh), "--set", "controller.Kc[1]=0.001"]) == 1
    err = capsys.readouterr().err
    assert "position_fref0: override controller.Kc[1]=0.001: 'controller.Kc[1]': no element " \
           "or system connector of that name" in err
    assert not list(fresh.glob("*.csv"))


def test_scenarios_run_stops_on_sigint_with_status_130(ssp_package, tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "scenarios", "run", "admittance_fref0",
                             "--ssp", str(ssp_package), "--out", str(out)],
                            cwd=Path(__file__).resolve().parents[2], stderr=subprocess.PIPE,
                            text=True)
    csv = out / "admittance_fref0.csv"
    deadline = time.monotonic() + 60
    while (not csv.exists() or csv.stat().st_size < 20000) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted: run stopped (SIGINT) at t = " in err and "Traceback" not in err
