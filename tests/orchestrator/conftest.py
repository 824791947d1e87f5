"""Session fixtures of the orchestrator tests: small purpose-built pythonfmu FMUs.

The FMUs are built once per test session, in a subprocess (building imports the slave
module; doing it in the test process would leave it in ``sys.modules``), into a
temporary folder. pythonfmu leaves ``ModelStructure`` dependencies unset (which FMI 2.0
reads as "depends on everything") and declares no units, so every built FMU is
post-processed by :func:`patch_model_description`.

Slave module names are unique (``orch_<name>``): two pythonfmu FMUs whose slave modules
share a name, loaded in one process, silently run the first one's code.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from lxml import etree

TESTFMUS = Path(__file__).parent / "testfmus"

#: FMU name -> (slave script, output -> inputs it depends on at the same instant).
TEST_FMUS: dict[str, tuple[str, dict[str, list[str]]]] = {
    "Gain": ("orch_gain.py", {"y": ["u"]}),
    "PassThrough": ("orch_passthrough.py", {"y": ["u"]}),
    "Integrator": ("orch_integrator.py", {"x": []}),
    "Source": ("orch_source.py", {"y": []}),
    "Delay": ("orch_delay.py", {"y": []}),
    "Fail": ("orch_fail.py", {"y": ["u"]}),
    "Typed": ("orch_typed.py", {"r_out": ["r_in"], "i_out": ["i_in"], "b_out": ["b_in"],
                                "s_out": ["s_in"]}),
}

_BUILD_SCRIPT = """
import sys
from pythonfmu.builder import FmuBuilder
dest = sys.argv[1]
for script in sys.argv[2:]:
    FmuBuilder.build_FMU(script, dest=dest)
"""


def build_test_fmus(dest: Path, names: list[str] | None = None) -> dict[str, Path]:
    """Build the test FMUs into ``dest`` and patch their model descriptions.

    Parameters
    ----------
    dest : Path
        Output folder (created if needed).
    names : list of str, optional
        Subset of :data:`TEST_FMUS` to build; all of them by default.

    Returns
    -------
    dict of str to Path
        FMU name -> path of the built ``<name>.fmu``.

    Raises
    ------
    RuntimeError
        If pythonfmu fails to build one of them (its stderr is in the message).
    """
    names = list(TEST_FMUS) if names is None else names
    dest.mkdir(parents=True, exist_ok=True)
    scripts = [str(TESTFMUS / TEST_FMUS[n][0]) for n in names]
    done = subprocess.run([sys.executable, "-c", _BUILD_SCRIPT, str(dest), *scripts],
                          capture_output=True, text=True, cwd=dest)
    if done.returncode != 0:
        raise RuntimeError(f"pythonfmu build of {names} failed:\n{done.stderr}")
    paths = {}
    for name in names:
        path = dest / f"{name}.fmu"
        patch_model_description(path, dependencies=TEST_FMUS[name][1])
        paths[name] = path
    return paths


def patch_model_description(fmu: Path, dependencies: dict[str, list[str]] | None = None,
                            units: dict[str, str] | None = None,
                            remove_cosimulation: bool = False,
                            default_experiment: dict[str, str] | None = None,
                            cosimulation: dict[str, str] | None = None,
                            base_units: dict[str, dict[str, str]] | None = None) -> None:
    """Rewrite ``modelDescription.xml`` inside an FMU, in place.

    Parameters
    ----------
    fmu : Path
        The ``.fmu`` file to edit.
    dependencies : dict of str to list of str, optional
        Output name -> names of the variables it depends on directly. Written as
        ``<Unknown index=".." dependencies=".."/>`` under ``ModelStructure/Outputs`` and
        ``ModelStructure/InitialUnknowns`` (an empty list writes ``dependencies=""``: no
        dependency). Outputs not named keep pythonfmu's entry (no attribute: depends on all).
    units : dict of str to str, optional
        Real variable name -> unit name; adds ``unit=`` and the ``UnitDefinitions``
        (units without base-unit exponents: the FMU side only names them, unless
        ``base_units`` gives them).
    remove_cosimulation : bool
        Drop the ``<CoSimulation>`` element (an FMU that offers no co-simulation).
    default_experiment : dict of str to str, optional
        Attributes of a ``<DefaultExperiment>`` to write (replacing any present), e.g.
        ``{"stepSize": "0.01"}``.
    cosimulation : dict of str to str, optional
        Attributes to set on ``<CoSimulation>``, e.g.
        ``{"canHandleVariableCommunicationStepSize": "false"}``.
    base_units : dict of str to dict, optional
        Unit name -> attributes of its ``<BaseUnit>`` in ``UnitDefinitions``, e.g.
        ``{"degC": {"K": "1", "offset": "273.15"}}``.

    Raises
    ------
    KeyError
        If a named variable is not in the model description.
    """
    with zipfile.ZipFile(fmu) as archive:
        entries = {info: archive.read(info.filename) for info in archive.infolist()}
    md_info = next(i for i in entries if i.filename == "modelDescription.xml")
    root = etree.fromstring(entries[md_info])
    variables = root.find("ModelVariables")
    index = {sv.get("name"): i + 1 for i, sv in enumerate(variables)}
    if dependencies:
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        initial = structure.find("InitialUnknowns")
        if initial is None:
            initial = etree.SubElement(structure, "InitialUnknowns")
        for output, inputs in dependencies.items():
            deps = " ".join(str(index[v]) for v in inputs)
            for unknown in outputs:
                if unknown.get("index") == str(index[output]):
                    unknown.set("dependencies", deps)
            etree.SubElement(initial, "Unknown", index=str(index[output]), dependencies=deps)
    if units:
        unit_defs = root.find("UnitDefinitions")
        if unit_defs is None:
            unit_defs = etree.Element("UnitDefinitions")
            root.find("CoSimulation").addnext(unit_defs)
        known = {u.get("name") for u in unit_defs}
        for name, unit in units.items():
            variables[index[name] - 1].find("Real").set("unit", unit)
            if unit not in known:
                u = etree.SubElement(unit_defs, "Unit", name=unit)
                if unit in (base_units or {}):
                    etree.SubElement(u, "BaseUnit", base_units[unit])
                known.add(unit)
    if default_experiment is not None:
        old = root.find("DefaultExperiment")
        if old is not None:
            root.remove(old)
        root.find("ModelVariables").addprevious(
            etree.Element("DefaultExperiment", default_experiment))
    for name, value in (cosimulation or {}).items():
        root.find("CoSimulation").set(name, value)
    if remove_cosimulation:
        root.remove(root.find("CoSimulation"))
    entries[md_info] = etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                      pretty_print=True)
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for info, data in entries.items():
            archive.writestr(info, data)
    shutil.move(tmp, fmu)


@pytest.fixture
def patch_md():
    """:func:`patch_model_description`, as a fixture: importing it ``from conftest`` picks
    up another folder's conftest when pytest is given several test folders."""
    return patch_model_description


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory) -> dict[str, Path]:
    """Name -> path of every FMU of :data:`TEST_FMUS`, built once per session.

    Treat the files as read-only; copy one before patching it.
    """
    return build_test_fmus(tmp_path_factory.mktemp("testfmus"))


@pytest.fixture
def make_package(tmp_path, test_fmus):
    """Factory writing a package: ``make_package(files, fmus=(...), ssp=True)``.

    ``files`` maps package paths to text/bytes/Path; every name in ``fmus`` is copied
    to ``resources/<name>.fmu``. Returns the ``.ssp`` path (or the folder when
    ``ssp=False``).
    """
    import sspwriter

    counter = [0]

    def make(files: dict, fmus=(), ssp: bool = True) -> Path:
        counter[0] += 1
        content = dict(files)
        for name in fmus:
            content[f"resources/{name}.fmu"] = test_fmus[name]
        if ssp:
            return sspwriter.write_ssp(tmp_path / f"package{counter[0]}.ssp", content)
        return sspwriter.write_dir(tmp_path / f"package{counter[0]}", content)

    return make


TESTFMUS_C = Path(__file__).parent / "testfmus_c"


def build_c_fmu(dest: Path) -> Path:
    """Compile ``testfmus_c/ccounter.c`` against fmpy's FMI 2.0 headers into
    ``dest/CCounter.fmu``; skips the test when there is no C compiler or platform folder."""
    import sysconfig

    import fmpy

    cc = shutil.which((sysconfig.get_config_var("CC") or "cc").split()[0]) or shutil.which("cc")
    if cc is None or sys.platform not in ("linux", "darwin"):
        pytest.skip("no C compiler here for the C test FMU")
    headers = Path(fmpy.__file__).parent / "c-code"
    dest.mkdir(parents=True, exist_ok=True)
    library = dest / "CCounter.so"
    extra = ["-undefined", "dynamic_lookup"] if sys.platform == "darwin" else []
    proc = subprocess.run([cc, "-shared", "-fPIC", "-O1", "-Wall", f"-I{headers}",
                           str(TESTFMUS_C / "ccounter.c"), "-o", str(library), "-lm",
                           "-pthread", *extra],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"cannot compile the C test FMU:\n{proc.stdout}{proc.stderr}")
    fmu = dest / "CCounter.fmu"
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(TESTFMUS_C / "modelDescription.xml", "modelDescription.xml")
        archive.write(library, f"binaries/{fmpy.platform}/CCounter{suffix}")
    return fmu


@pytest.fixture(scope="session")
def c_fmu(tmp_path_factory) -> Path:
    """The C test FMU CCounter (:func:`build_c_fmu`), built once per session."""
    return build_c_fmu(tmp_path_factory.mktemp("testfmus_c"))


@pytest.fixture
def plans(monkeypatch):
    """Every C step the masters of the test built (None: the Python loop)."""
    from orchestrator import master as master_module

    built = []
    original = master_module.Master._native_step

    def spy(self, ports, **options):
        result = original(self, ports, **options)
        built.append(result)
        return result
    monkeypatch.setattr(master_module.Master, "_native_step", spy)
    return built
