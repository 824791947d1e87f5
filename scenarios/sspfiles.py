"""Write the SSD/SSV files of the 14 experiments and pack them into ``cooperative.ssp``.

Layout of the package (SSP 1.0, flat systems so that other tools can read them)::

    SystemStructure.ssd          the default experiment (scenarios.experiments.DEFAULT_EXPERIMENT)
    <scheme>_<variant>.ssd       one per run of Figures 5.5-5.18
    resources/<Model>.fmu        the FMUs, shared by every SSD
    resources/<set>.ssv          the parameter sets, shared by every SSD that binds them

Connectors are declared from each FMU's modelDescription (inputs and outputs, with their
type and unit), so the SSD always matches the FMUs it was packed with.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import zipfile
from pathlib import Path

from fmpy import read_model_description
from lxml import etree

from orchestrator.ssd import PLACEMENT_ANNOTATION
from scenarios import parameters, wiring
from scenarios.experiments import (
    DEFAULT_EXPERIMENT,
    STEP_SIZE,
    STOP_TIME,
    Experiment,
    all_experiments,
    placement,
)

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NSMAP_SSV = {"ssv": SSV_NS, "ssc": SSC_NS}
#: Annotations carrying the communication step of the experiment and the placement of
#: its components for two processes (in the namespace of the first).
ANNOTATION_TYPE = "org.cooperative-robots.experiment"
ANNOTATION_NS = "urn:cooperative-robots:experiment"
NSMAP_SSD = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "coop": ANNOTATION_NS}
#: Fixed timestamp of every zip entry, so that packing twice gives identical bytes.
ZIP_DATE = (2005, 3, 1, 0, 0, 0)


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


class FmuInterface:
    """Inputs/outputs (name -> (kind, type, unit)) and unit definitions of one FMU."""

    def __init__(self, fmu: Path):
        md = read_model_description(str(fmu), validate=False)
        self.model = md.modelName
        self.connectors: dict[str, tuple[str, str, str | None]] = {}
        for v in md.modelVariables:
            if v.causality in ("input", "output"):
                unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
                self.connectors[v.name] = (v.causality, v.type, unit)
        self.units = {u.name: u.baseUnit for u in md.unitDefinitions}


def _unit_element(name: str, base) -> etree._Element:
    u = etree.Element(_q(SSC_NS, "Unit"), name=name)
    attrs = {}
    if base is not None:
        for key in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
            value = getattr(base, key, 0)
            if value:
                attrs[key] = str(value)
        if getattr(base, "factor", 1.0) != 1.0:
            attrs["factor"] = repr(float(base.factor))
        if getattr(base, "offset", 0.0) != 0.0:
            attrs["offset"] = repr(float(base.offset))
    etree.SubElement(u, _q(SSC_NS, "BaseUnit"), **attrs)
    return u


def write_ssd(exp: Experiment, interfaces: dict[str, FmuInterface], path: Path,
              system_name: str | None = None) -> None:
    """Write the SSD of one run to ``path``."""
    comps = wiring.components(exp)
    root = etree.Element(_q(SSD_NS, "SystemStructureDescription"), nsmap=NSMAP_SSD,
                         version="1.0", name=system_name or exp.name)
    system = etree.SubElement(root, _q(SSD_NS, "System"), name="cooperative",
                              description=f"thesis Figure {exp.figure}: {exp.name}")
    elements = etree.SubElement(system, _q(SSD_NS, "Elements"))
    used_units: set[str] = set()
    for comp, model in comps.items():
        itf = interfaces[model]
        c = etree.SubElement(elements, _q(SSD_NS, "Component"), name=comp,
                             type="application/x-fmu-sharedlibrary",
                             source=f"resources/{model}.fmu")
        conns = etree.SubElement(c, _q(SSD_NS, "Connectors"))
        for var, (kind, vtype, unit) in itf.connectors.items():
            conn = etree.SubElement(conns, _q(SSD_NS, "Connector"), name=var, kind=kind)
            t = etree.SubElement(conn, _q(SSC_NS, vtype))
            if unit and vtype == "Real":
                t.set("unit", unit)
                used_units.add(unit)
        sets = parameters.parameter_sets(exp, comp)
        if sets:
            bindings = etree.SubElement(c, _q(SSD_NS, "ParameterBindings"))
            for name in sets:
                etree.SubElement(bindings, _q(SSD_NS, "ParameterBinding"),
                                 source=f"resources/{name}.ssv")
    connections = etree.SubElement(system, _q(SSD_NS, "Connections"))
    for (sc, sv), (ec, ev) in wiring.connections(exp):
        etree.SubElement(connections, _q(SSD_NS, "Connection"), startElement=sc,
                         startConnector=sv, endElement=ec, endConnector=ev)
    # Where the orchestrator runs each component with --jobs 2 (its own annotation; other
    # tools ignore it): the balanced placement of scenarios.experiments.
    placed_two = placement(2, exp.scheme)
    if placed_two:
        ann = etree.SubElement(etree.SubElement(system, _q(SSD_NS, "Annotations")),
                               _q(SSC_NS, "Annotation"), type=PLACEMENT_ANNOTATION)
        placed = etree.SubElement(ann, _q(ANNOTATION_NS, "Placement"), jobs="2")
        for name, process in placed_two.items():
            etree.SubElement(placed, _q(ANNOTATION_NS, "Component"), name=name,
                             process=str(process))
    if used_units:
        units = etree.SubElement(root, _q(SSD_NS, "Units"))
        all_units = {}
        for itf in interfaces.values():
            all_units.update(itf.units)
        for name in sorted(used_units):
            units.append(_unit_element(name, all_units.get(name)))
    # The step size has no attribute in SSP 1.0: it goes into an annotation of the
    # DefaultExperiment, where the orchestrator looks for a ``stepSize`` attribute.
    experiment = etree.SubElement(root, _q(SSD_NS, "DefaultExperiment"), startTime="0.0",
                                  stopTime=repr(STOP_TIME))
    annotations = etree.SubElement(experiment, _q(SSD_NS, "Annotations"))
    ann = etree.SubElement(annotations, _q(SSC_NS, "Annotation"), type=ANNOTATION_TYPE)
    etree.SubElement(ann, _q(ANNOTATION_NS, "FixedStepMaster"), stepSize=repr(STEP_SIZE))
    path.write_bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                    pretty_print=True))


def write_ssv(name: str, values: dict[str, object], path: Path) -> None:
    """Write one parameter set: ``values`` maps FMU variable names to bool/int/float/str."""
    root = etree.Element(_q(SSV_NS, "ParameterSet"), nsmap=NSMAP_SSV, version="1.0",
                         name=name)
    params = etree.SubElement(root, _q(SSV_NS, "Parameters"))
    for var, value in values.items():
        p = etree.SubElement(params, _q(SSV_NS, "Parameter"), name=var)
        if isinstance(value, bool):
            etree.SubElement(p, _q(SSV_NS, "Boolean"), value=str(value).lower())
        elif isinstance(value, int):
            etree.SubElement(p, _q(SSV_NS, "Integer"), value=str(value))
        elif isinstance(value, float):
            etree.SubElement(p, _q(SSV_NS, "Real"), value=repr(value))
        elif isinstance(value, str):
            etree.SubElement(p, _q(SSV_NS, "String"), value=value)
        else:
            raise TypeError(f"parameter set {name}: {var} = {value!r} is not bool/int/float/str")
    path.write_bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                    pretty_print=True))


def write_package_dir(fmu_dir: Path, out_dir: Path) -> Path:
    """Write the unpacked package (SSDs, SSVs, FMUs) into ``out_dir`` and return it."""
    fmu_dir, out_dir = Path(fmu_dir), Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    (out_dir / "resources").mkdir(parents=True)
    models = sorted({m for e in all_experiments() for m in wiring.components(e).values()})
    interfaces = {}
    for model in models:
        fmu = fmu_dir / f"{model}.fmu"
        if not fmu.is_file():
            raise FileNotFoundError(f"{fmu}: FMU {model} not built (run `make build`)")
        shutil.copyfile(fmu, out_dir / "resources" / fmu.name)
        interfaces[model] = FmuInterface(fmu)
    for name, values in parameters.all_sets().items():
        write_ssv(name, values, out_dir / "resources" / f"{name}.ssv")
    for exp in all_experiments():
        write_ssd(exp, interfaces, out_dir / exp.ssd)
        if exp.name == DEFAULT_EXPERIMENT:
            write_ssd(exp, interfaces, out_dir / "SystemStructure.ssd")
    return out_dir


def zip_dir(src: Path, archive: Path) -> Path:
    """Zip ``src`` deterministically (sorted entries, fixed timestamps).

    FMUs are stored, not deflated: they are zip archives already (deflating them again
    saved 1 % and cost every importer its decompression).
    """
    archive.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(p for p in src.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(f.relative_to(src).as_posix(), ZIP_DATE)
            info.compress_type = (zipfile.ZIP_STORED if f.suffix == ".fmu"
                                  else zipfile.ZIP_DEFLATED)
            info.external_attr = 0o644 << 16
            zf.writestr(info, f.read_bytes())
    return archive


def pack(fmu_dir: Path, out: Path) -> Path:
    """Build ``out/cooperative.ssp`` (and its unpacked form ``out/cooperative/``)."""
    out = Path(out)
    unpacked = write_package_dir(fmu_dir, out / "cooperative")
    return zip_dir(unpacked, out / "cooperative.ssp")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scenarios.sspfiles",
                                 description="Write and pack the SSP files of the 14 experiments.")
    ap.add_argument("--fmus", type=Path, default=Path("build/fmus"),
                    help="folder of the built FMUs (default: build/fmus)")
    ap.add_argument("--out", type=Path, default=Path("build/ssp"),
                    help="output folder (default: build/ssp)")
    args = ap.parse_args(argv)
    try:
        path = pack(args.fmus, args.out)
    except (FileNotFoundError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
