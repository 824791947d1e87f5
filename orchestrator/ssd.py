"""Parse SSD, SSV and SSM files into plain records that remember where they came from.

Every file is read with a hardened lxml parser (no entity expansion, no DTD, no network,
no huge trees; a document with a ``<!DOCTYPE`` is refused outright) and first validated
against the SSP 1.0 XSD schemas that fmpy ships (``fmpy/ssp/schema``). SSP 2.0 keeps the
SSP1 namespaces, so a ``2.x`` document is validated with its version (which the 1.0
schemas restrict to ``1.x``) read as ``1.0``: one that uses only the elements of SSP 1.0
runs, and the types SSP 2.0 adds for FMI 3.0 (``ssc:Float64``, ``ssv:Int32`` ...) are
reported by name as not supported.
Inline ``ssv:ParameterSet`` and ``ssm:ParameterMapping`` content, which the SSD schema
accepts as "any" (an XSD 1.0 limitation), is validated against its own schema as well.

Why not ``fmpy.ssp.ssd``: it keeps no line numbers, parses with lxml defaults, skips
units, DefaultExperiment annotations and inline mappings, and raises a bare
``Exception`` on the first schema error. This module keeps ``sourceline`` on every
record so that the validator can say ``file:line <Element>``.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from lxml import etree

from .config import Location
from .errors import SystemStructureError
from .units import Unit, UnitError, unit_from_attributes

SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
NS = {"ssc": SSC, "ssd": SSD, "ssv": SSV, "ssm": SSM}

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"
_SCHEMA_FILES = {
    "ssd": "SystemStructureDescription.xsd",
    "ssv": "SystemStructureParameterValues.xsd",
    "ssm": "SystemStructureParameterMapping.xsd",
}
_ROOTS = {"ssd": f"{{{SSD}}}SystemStructureDescription", "ssv": f"{{{SSV}}}ParameterSet",
          "ssm": f"{{{SSM}}}ParameterMapping"}
_VERSION = re.compile(r"[12][.][0-9]+(-.*)?$")
_schemas: dict[str, etree.XMLSchema] = {}

FMU_TYPE = "application/x-fmu-sharedlibrary"
#: Component type of a reference to another SSD file (SSP 1.0, TComponent ``type``).
SSD_TYPE = "application/x-ssp-definition"
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def safe_parser() -> etree.XMLParser:
    """The lxml parser of every SSP file: entities, DTDs and network access disabled."""
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                           huge_tree=False, dtd_validation=False, remove_pis=True)


# ----------------------------------------------------------------------------- records

@dataclass
class LinearMap:
    """``target = factor * source + offset`` (``ssc:LinearTransformation``)."""

    factor: float = 1.0
    offset: float = 0.0


@dataclass
class ValueMap:
    """``ssc:Boolean/Integer/EnumerationMappingTransformation``: source value -> target value.

    ``kind`` is ``Boolean``, ``Integer`` or ``Enumeration``; keys and values are typed
    (bool, int, or str item names).
    """

    kind: str
    entries: dict[bool | int | str, bool | int | str]


Transformation = LinearMap | ValueMap


@dataclass
class ConnectorDef:
    """``ssd:Connector``: ``type`` is None when the connector declares none."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    location: Location


@dataclass
class ParameterValue:
    """One ``ssv:Parameter``: ``value`` typed (float, int, bool, str; Enumeration -> str)."""

    name: str
    type: str
    value: bool | int | float | str
    unit: str | None
    location: Location


@dataclass
class MappingEntry:
    """One ``ssm:MappingEntry``."""

    source: str
    target: str
    transformation: Transformation | None
    suppress_unit_conversion: bool
    location: Location


@dataclass
class ParameterSet:
    """An ``ssv:ParameterSet`` (inline or from a ``.ssv`` file) with its own units."""

    parameters: list[ParameterValue]
    units: dict[str, Unit]
    location: Location


@dataclass
class ParameterBindingDef:
    """``ssd:ParameterBinding``: exactly one of ``values`` / ``source`` is set once read.

    ``mapping`` is the inline mapping; ``mapping_source`` the URI of an ``.ssm``.
    """

    prefix: str
    source: str | None
    source_base: str
    values: ParameterSet | None
    mapping: list[MappingEntry] | None
    mapping_source: str | None
    location: Location


@dataclass
class ComponentDef:
    """``ssd:Component``."""

    name: str
    type: str
    source: str
    implementation: str
    connectors: dict[str, ConnectorDef]
    bindings: list[ParameterBindingDef]
    location: Location


@dataclass
class ConnectionDef:
    """``ssd:Connection``; an absent element (None) is the enclosing system itself."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    transformation: Transformation | None
    suppress_unit_conversion: bool
    location: Location


@dataclass
class SystemDef:
    """``ssd:System``; ``elements`` keeps document order, components and subsystems mixed."""

    name: str
    connectors: dict[str, ConnectorDef]
    bindings: list[ParameterBindingDef]
    elements: list[ComponentDef | SystemDef]
    connections: list[ConnectionDef]
    location: Location


@dataclass
class DefaultExperimentDef:
    """``ssd:DefaultExperiment``; ``step_size`` from an annotation (see :func:`read_ssd`)."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    location: Location | None = None


@dataclass
class SsdDocument:
    """One parsed ``.ssd`` file."""

    file: str
    name: str
    version: str
    system: SystemDef
    units: dict[str, Unit]
    experiment: DefaultExperimentDef
    problems: list[str] = field(default_factory=list)
    #: What was tolerated (an empty list element other tools write), for SspWarnings.
    warnings: list[str] = field(default_factory=list)
    #: The placements of the top-level System's annotation (:func:`_placements`): number
    #: of processes -> component -> (process, where it is written).
    placements: dict[int, dict[str, tuple[int, Location]]] = field(default_factory=dict)


# ----------------------------------------------------------------------------- XML layer

def _schema(kind: str) -> etree.XMLSchema:
    if kind not in _schemas:
        doc = etree.parse(str(SCHEMA_DIR / _SCHEMA_FILES[kind]), safe_parser())
        _schemas[kind] = etree.XMLSchema(doc)
    return _schemas[kind]


def parse_xml(path: Path, display: str) -> etree._ElementTree:
    """Parse one file with :func:`safe_parser`.

    Parameters
    ----------
    path : Path
        File to read.
    display : str
        Its name in messages (path relative to the package).

    Returns
    -------
    lxml.etree._ElementTree

    Raises
    ------
    SystemStructureError
        If the file is missing, not well-formed XML, or declares a DOCTYPE (refused:
        DTDs carry external entities and entity bombs).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SystemStructureError([f"{display}: cannot read the file ({exc.strerror})"]) from None
    try:
        tree = etree.ElementTree(etree.fromstring(data, safe_parser()))
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else "?"
        raise SystemStructureError([f"{display}:{line}: not well-formed XML: {exc.msg}"]) from None
    docinfo = tree.docinfo
    if docinfo.doctype or docinfo.internalDTD is not None or docinfo.externalDTD is not None:
        raise SystemStructureError([f"{display}:1: DOCTYPE declarations are not allowed in "
                                    f"SSP files (external entities are refused)"])
    return tree


def schema_problems(root: etree._Element, kind: str, display: str) -> list[str]:
    """Validate an element against the SSP schema of ``kind`` (``ssd``, ``ssv``, ``ssm``).

    Parameters
    ----------
    root : lxml.etree._Element
        Root element of the document (or an inline ParameterSet/ParameterMapping).
    kind : str
        Which schema.
    display : str
        File name for messages.

    Returns
    -------
    list of str
        ``file:line: schema: message`` for each violation; empty when valid.
    """
    if root.tag != _ROOTS[kind]:
        return [f"{display}:{root.sourceline}: schema: root element is {root.tag!r}, "
                f"expected {_ROOTS[kind]!r}"]
    problems = []
    version = root.get("version")
    checked = root
    if version is not None:
        if not _VERSION.match(version):
            problems.append(f"{display}:{root.sourceline}: schema: version {version!r} is "
                            f"neither SSP 1.x nor 2.x")
        if not version.startswith("1."):
            checked = copy.deepcopy(root)
            checked.set("version", "1.0")
    schema = _schema(kind)
    if not schema.validate(etree.ElementTree(checked)):
        for entry in schema.error_log:
            newer = _SSP2_TYPE.match(entry.message)
            if newer:
                prefix = "ssc" if newer["ns"] == "Common" else "ssv"
                problems.append(f"{display}:{entry.line}: <{prefix}:{newer['type']}>: "
                                f"{newer['type']} is a type of SSP 2.0 (for FMI 3.0), not "
                                f"supported: the types are those of SSP 1.0 and FMI 2.0 "
                                f"(Real, Integer, Boolean, String, Enumeration)")
            elif _SSP2_DIMENSION.match(entry.message):
                problems.append(f"{display}:{entry.line}: <ssc:Dimension>: arrays "
                                f"(ssc:Dimension) are SSP 2.0 (for FMI 3.0), not supported: "
                                f"connectors and parameters are scalars in SSP 1.0")
            else:
                problems.append(f"{display}:{entry.line}: schema: {entry.message}"
                                f"{_order_hint(checked, entry)}")
    return problems


#: The order of the children of the SSD elements whose order other tools get wrong.
_ORDERS = {
    "System": "Connectors, ElementGeometry, ParameterBindings, Elements, Connections, "
              "SignalDictionaries, SystemGeometry, GraphicalElements, Annotations",
    "Component": "Connectors, ElementGeometry, ParameterBindings, Annotations",
    "SystemStructureDescription": "System, Enumerations, Units, DefaultExperiment, "
                                  "Annotations",
}


def _order_hint(root: etree._Element, entry) -> str:
    """For an element "not expected" in an ``ssd:System``, ``ssd:Component`` or the root:
    the order the schema wants its children in (an element before it may be the one out
    of place, an ``ssd:Annotations`` before ``ssd:Elements``, say)."""
    if "This element is not expected" not in entry.message:
        return ""
    match = re.match(r"Element '(\{[^}]*\}\w+)'", entry.message)
    if match is None:
        return ""
    for elem in root.iter(match[1]):
        parent = elem.getparent()
        if elem.sourceline == entry.line and parent is not None:
            order = _ORDERS.get(etree.QName(parent).localname)
            if order and etree.QName(parent).namespace == SSD:
                return (f" (in <ssd:{etree.QName(parent).localname}> the elements go in "
                        f"this order: {order}; the one before it may be out of place)")
    return ""


#: A schema error about the array dimension SSP 2.0 adds (ssc:Dimension, after FMI 3.0).
_SSP2_DIMENSION = re.compile(
    r"Element '\{http://ssp-standard\.org/SSP1/SystemStructure\w*\}Dimension'")
#: A schema error about an element of a type SSP 2.0 adds (its GTypeChoice, after FMI 3.0).
_SSP2_TYPE = re.compile(
    r"Element '\{http://ssp-standard\.org/SSP1/SystemStructure(?P<ns>Common|ParameterValues)"
    r"\}(?P<type>Float32|Float64|U?Int(?:8|16|32|64)|Clock)'")


def _loc(display: str, elem: etree._Element, what: str | None = None) -> Location:
    return Location(display, elem.sourceline, what or etree.QName(elem).localname)


def _finite(elem: etree._Element, attr: str, display: str, problems: list[str],
            default: float | None = None) -> float | None:
    """Attribute ``attr`` of ``elem`` as a finite float (``default`` when absent); a value
    that is no finite number is a problem naming the file, line, element and attribute
    (the schemas' ``xs:double`` admits NaN and INF, which no time, step or factor can be)."""
    text = elem.get(attr)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        problems.append(f"{_loc(display, elem)}: {attr} = {text!r} is not a finite number")
        return default
    return value


def _bool(text: str | None, default: bool = False) -> bool:
    if text is None:
        return default
    return text.strip() in ("true", "1")


# ----------------------------------------------------------------------------- elements

def _transformation(parent: etree._Element, display: str,
                    problems: list[str]) -> Transformation | None:
    lt = parent.find("ssc:LinearTransformation", NS)
    if lt is not None:
        return LinearMap(_finite(lt, "factor", display, problems, 1.0),
                         _finite(lt, "offset", display, problems, 0.0))
    for kind, cast in (("Boolean", _bool), ("Integer", int), ("Enumeration", str)):
        elem = parent.find(f"ssc:{kind}MappingTransformation", NS)
        if elem is not None:
            entries: dict = {}
            for e in elem.findall("ssc:MapEntry", NS):
                key, value = cast(e.get("source")), cast(e.get("target"))
                if entries.get(key, value) != value:
                    problems.append(f"{_loc(display, e)}: MapEntry source {key!r} is mapped "
                                    f"twice, to {entries[key]!r} and to {value!r}")
                entries[key] = value
            return ValueMap(kind, entries)
    return None


def _units(parent: etree._Element | None, display: str, problems: list[str]) -> dict[str, Unit]:
    units: dict[str, Unit] = {}
    if parent is None:
        return units
    for elem in parent.findall("ssc:Unit", NS):
        name = elem.get("name")
        base = elem.find("ssc:BaseUnit", NS)
        if name in units:
            problems.append(f"{display}:{elem.sourceline} <Unit>: unit {name!r} defined twice")
        try:
            units[name] = unit_from_attributes(name, dict(base.attrib) if base is not None else {})
        except UnitError as exc:
            problems.append(f"{display}:{elem.sourceline} <Unit>: {exc}")
    return units


def _connectors(elem: etree._Element, display: str, problems: list[str]) -> dict[str, ConnectorDef]:
    result: dict[str, ConnectorDef] = {}
    holder = elem.find("ssd:Connectors", NS)
    if holder is None:
        return result
    for c in holder.findall("ssd:Connector", NS):
        ctype, unit = None, None
        for t in TYPES:
            te = c.find(f"ssc:{t}", NS)
            if te is not None:
                ctype, unit = t, te.get("unit")
        name = c.get("name")
        loc = _loc(display, c)
        if name in result:
            problems.append(f"{loc}: connector {name!r} declared twice")
        result[name] = ConnectorDef(name, c.get("kind"), ctype, unit, loc)
    return result


def parameter_set_from_element(root: etree._Element, display: str,
                               problems: list[str]) -> ParameterSet:
    """Read an ``ssv:ParameterSet`` element (already schema-valid).

    Parameters
    ----------
    root : lxml.etree._Element
        The ``ssv:ParameterSet``.
    display : str
        File name for locations.
    problems : list of str
        Problems found (duplicate names, bad units) are appended here.

    Returns
    -------
    ParameterSet
    """
    params = []
    seen: set[str] = set()
    holder = root.find("ssv:Parameters", NS)
    for p in holder.findall("ssv:Parameter", NS) if holder is not None else []:
        loc = _loc(display, p)
        name = p.get("name")
        if name in seen:
            problems.append(f"{loc}: parameter {name!r} appears twice in one parameter set")
        seen.add(name)
        for t in TYPES:
            te = p.find(f"ssv:{t}", NS)
            if te is None:
                continue
            raw = te.get("value")
            value: bool | int | float | str
            if t == "Real":
                value = _finite(te, "value", display, problems, math.nan)
            elif t == "Integer":
                value = int(raw)
            elif t == "Boolean":
                value = _bool(raw)
            else:
                value = raw
            params.append(ParameterValue(name, t, value, te.get("unit"), loc))
    units = _units(root.find("ssv:Units", NS), display, problems)
    return ParameterSet(params, units, _loc(display, root))


def mapping_from_element(root: etree._Element, display: str,
                         problems: list[str]) -> list[MappingEntry]:
    """Read an ``ssm:ParameterMapping`` element (already schema-valid) into entries."""
    return [MappingEntry(e.get("source"), e.get("target"),
                         _transformation(e, display, problems),
                         _bool(e.get("suppressUnitConversion")), _loc(display, e))
            for e in root.findall("ssm:MappingEntry", NS)]


#: The MIME types of SSV and SSM files (SSP 1.0, ParameterBinding and ParameterMapping
#: ``type``, their defaults): the only formats of parameter values and mappings read.
SSV_TYPE = "application/x-ssp-parameter-set"
SSM_TYPE = "application/x-ssp-parameter-mapping"


def _bindings(elem: etree._Element, display: str, problems: list[str]) -> list[ParameterBindingDef]:
    result = []
    holder = elem.find("ssd:ParameterBindings", NS)
    if holder is None:
        return result
    for b in holder.findall("ssd:ParameterBinding", NS):
        loc = _loc(display, b)
        btype = b.get("type", SSV_TYPE)
        m = b.find("ssd:ParameterMapping", NS)
        mtype = m.get("type", SSM_TYPE) if m is not None else SSM_TYPE
        if btype != SSV_TYPE or mtype != SSM_TYPE:  # another format: nothing to read here
            what, given, known = (("parameter binding", btype, SSV_TYPE) if btype != SSV_TYPE
                                  else ("parameter mapping", mtype, SSM_TYPE))
            problems.append(f"{_loc(display, b if btype != SSV_TYPE else m)}: unsupported "
                            f"{what} type {given!r} (only {known!r})")
            continue
        values = None
        inline = b.find("ssd:ParameterValues", NS)
        source = b.get("source")
        if inline is not None:
            pset = inline.find("ssv:ParameterSet", NS)
            if pset is None:
                problems.append(f"{loc}: <ParameterValues> holds no ssv:ParameterSet")
            else:
                found = schema_problems(pset, "ssv", display)
                problems.extend(found)
                if not found:
                    values = parameter_set_from_element(pset, display, problems)
            if source:
                problems.append(f"{loc}: both a source {source!r} and inline ParameterValues")
        elif not source:
            problems.append(f"{loc}: neither a source nor inline ParameterValues")
        mapping, mapping_source = None, None
        if m is not None:
            mapping_source = m.get("source")
            inline_map = m.find("ssm:ParameterMapping", NS)
            if inline_map is not None:
                found = schema_problems(inline_map, "ssm", display)
                problems.extend(found)
                if not found:
                    mapping = mapping_from_element(inline_map, display, problems)
            elif not mapping_source:
                problems.append(f"{_loc(display, m)}: neither a source nor an inline "
                                f"ssm:ParameterMapping")
        result.append(ParameterBindingDef(b.get("prefix", ""), source,
                                          b.get("sourceBase", "SSD"), values, mapping,
                                          mapping_source, loc))
    return result


def _system(elem: etree._Element, display: str, problems: list[str]) -> SystemDef:
    elements: list[ComponentDef | SystemDef] = []
    names: dict[str, int] = {}
    holder = elem.find("ssd:Elements", NS)
    for child in holder if holder is not None else []:
        if not isinstance(child.tag, str):
            continue
        tag = etree.QName(child).localname
        if tag == "Component":
            element: ComponentDef | SystemDef = ComponentDef(
                child.get("name"), child.get("type", FMU_TYPE), child.get("source"),
                child.get("implementation", "any"), _connectors(child, display, problems),
                _bindings(child, display, problems), _loc(display, child))
        elif tag == "System":
            element = _system(child, display, problems)
        else:
            problems.append(f"{_loc(display, child)}: element {tag} is not supported")
            continue
        if element.name in names:
            problems.append(f"{element.location}: element name {element.name!r} is used "
                            f"twice in system {elem.get('name')!r} (first at line "
                            f"{names[element.name]})")
            continue
        names[element.name] = child.sourceline
        elements.append(element)
    connections = []
    holder = elem.find("ssd:Connections", NS)
    for c in holder.findall("ssd:Connection", NS) if holder is not None else []:
        connections.append(ConnectionDef(
            c.get("startElement") or None, c.get("startConnector"),
            c.get("endElement") or None, c.get("endConnector"),
            _transformation(c, display, problems),
            _bool(c.get("suppressUnitConversion")), _loc(display, c)))
    return SystemDef(elem.get("name"), _connectors(elem, display, problems),
                     _bindings(elem, display, problems), elements, connections,
                     _loc(display, elem))


#: The annotation of the Open Simulation Platform (libcosim): its step size is the
#: ``baseStepSize`` of ``osp:Algorithm/osp:FixedStepAlgorithm``.
OSP_ANNOTATION = "com.opensimulationplatform"


def _step_size(elem: etree._Element | None, display: str, problems: list[str],
               ignored: list[str]) -> float | None:
    """The step size in ``elem``'s Annotations: the ``baseStepSize`` of an OSP
    ``FixedStepAlgorithm`` (type ``com.opensimulationplatform``), else the ``stepSize`` of
    the first ``FixedStepMaster`` element (OMSimulator's and ours) of any annotation.

    Another element's ``stepSize`` means what its annotation type says (a plot's grid, a
    solver's step: SSP 1.0, ``ssc:Annotation/@type``): it is not read, and a warning into
    ``ignored`` names it; so does one for step sizes given more than once, differently."""
    if elem is None:
        return None
    annotations = elem.find("ssc:Annotations", NS)
    if annotations is None:
        annotations = elem.find("ssd:Annotations", NS)
    if annotations is None:
        return None
    found: list[tuple[int, float | None, etree._Element]] = []  # (rank, value, node)
    for annotation in annotations.iterchildren("{*}Annotation"):
        osp = annotation.get("type") == OSP_ANNOTATION
        for node in annotation.iter():
            if not isinstance(node.tag, str):
                continue
            local = etree.QName(node).localname
            if osp and local == "FixedStepAlgorithm" and node.get("baseStepSize") is not None:
                found.append((0, _finite(node, "baseStepSize", display, problems), node))
            elif node.get("stepSize") is None:
                continue
            elif local == "FixedStepMaster":
                found.append((1, _finite(node, "stepSize", display, problems), node))
            else:
                ignored.append(f"{_loc(display, node)}: its stepSize, in an annotation of "
                               f"type {annotation.get('type')!r}, is not read as the step "
                               "size (only a FixedStepMaster's stepSize and OSP's "
                               "FixedStepAlgorithm baseStepSize are)")
    if not found:
        return None
    rank, value, node = min(found, key=lambda f: f[0])  # the first of the best rank
    others = [f for f in found if f[2] is not node and f[1] != value]
    if others:
        listed = ", ".join(f"{v!r} s at line {n.sourceline}" for _, v, n in others)
        ignored.append(f"{_loc(display, node)}: the step size {value!r} s is taken; the "
                       f"other step sizes given here are not ({listed})")
    return value


#: The orchestrator's own annotation (``ssc:Annotation type=...``) of a top-level System:
#: where its components run with ``jobs`` processes (``orchestrator run --jobs N``), as
#: ``<Placement jobs="2"><Component name="controller" process="1"/>...</Placement>`` in
#: any namespace. Other tools ignore it, as SSP says of annotations they do not know.
PLACEMENT_ANNOTATION = "org.cooperative-robots.orchestrator"


def _placements(elem: etree._Element | None, display: str, problems: list[str],
                ) -> dict[int, dict[str, tuple[int, Location]]]:
    """The ``Placement`` elements of :data:`PLACEMENT_ANNOTATION` in ``elem``'s
    Annotations; malformed ones are problems naming the line."""
    found: dict[int, dict[str, tuple[int, Location]]] = {}
    for annotation in _own_annotations(elem):
        for node in annotation.iter("{*}Placement"):
            jobs = _whole(node, "jobs", display, problems)
            if jobs is None:
                continue
            if jobs < 2 or jobs in found:
                problems.append(f"{_loc(display, node)}: jobs = {jobs}: "
                                + ("a placement is for 2 processes or more" if jobs < 2
                                   else "placed twice"))
                continue
            placement = found[jobs] = {}
            for child in node.iter("{*}Component"):
                name, process = child.get("name"), _whole(child, "process", display, problems)
                if process is None:
                    continue
                if not name or name in placement or not 0 <= process < jobs:
                    why = ("no name" if not name else f"{name!r} is placed twice"
                           if name in placement else
                           f"process {process} is not in 0..{jobs - 1}")
                    problems.append(f"{_loc(display, child)}: placement for {jobs} "
                                    f"processes: {why}")
                    continue
                placement[name] = (process, _loc(display, child))
    return found


def _own_annotations(elem: etree._Element | None) -> list[etree._Element]:
    """The ``ssc:Annotation`` elements of type :data:`PLACEMENT_ANNOTATION` in the
    ``ssd:Annotations`` of ``elem`` (a System)."""
    annotations = None if elem is None else elem.find("ssd:Annotations", NS)
    if annotations is None:
        return []
    return [a for a in annotations.iterchildren(f"{{{SSC}}}Annotation")
            if a.get("type") == PLACEMENT_ANNOTATION]


def _whole(elem: etree._Element, attr: str, display: str, problems: list[str]) -> int | None:
    text = elem.get(attr)
    try:
        return int(text)
    except (TypeError, ValueError):
        problems.append(f"{_loc(display, elem)}: {attr} = {text!r} is not a whole number")
        return None


def read_ssd(path: Path, display: str) -> SsdDocument:
    """Read, schema-validate and parse one ``.ssd`` file.

    The step size comes from an ``ssc:Annotation`` of the ``DefaultExperiment``, else
    of the top-level ``System`` (:func:`_step_size`): the ``baseStepSize`` of the
    ``osp:FixedStepAlgorithm`` that libcosim reads (type ``com.opensimulationplatform``),
    or the ``stepSize`` of the first ``FixedStepMaster`` element (e.g.
    ``<ssc:Annotation type="org.example"><x:FixedStepMaster stepSize="0.01"/>``, the
    shape OMSimulator writes); None otherwise. Other ``stepSize`` attributes are
    warnings, not read.

    Parameters
    ----------
    path : Path
        The SSD file.
    display : str
        Its name in messages.

    Returns
    -------
    SsdDocument
        With ``problems`` listing non-schema problems found while parsing (duplicate
        names, bad units, malformed inline content); the validator reports them.

    Raises
    ------
    SystemStructureError
        If the file is unreadable, not well-formed, has a DOCTYPE, or violates the
        schema (every schema violation is listed with its line).
    """
    tree = parse_xml(path, display)
    root = tree.getroot()
    tolerated = _drop_empty_lists(root, display)
    problems = schema_problems(root, "ssd", display)
    if problems:
        raise SystemStructureError(problems, display)
    problems = []
    system_elem = root.find("ssd:System", NS)
    system = _system(system_elem, display, problems)
    units = _units(root.find("ssd:Units", NS), display, problems)
    exp = root.find("ssd:DefaultExperiment", NS)
    experiment = DefaultExperimentDef()
    if exp is not None:
        experiment = DefaultExperimentDef(
            _finite(exp, "startTime", display, problems),
            _finite(exp, "stopTime", display, problems),
            _step_size(exp, display, problems, tolerated), _loc(display, exp))
    # The system's annotation gives the step only when the experiment's does not (its
    # malformed step is then no problem); its foreign stepSize attributes are warned of.
    unused = experiment.step_size is not None
    system_step = _step_size(system_elem, display, [] if unused else problems, tolerated)
    if not unused:
        experiment.step_size = system_step
    for dictionaries in system_elem.iter(f"{{{SSD}}}SignalDictionaries"):
        # Inert without a SignalDictionaryReference, which is refused (_system).
        tolerated.append(f"{display}:{dictionaries.sourceline}: <ssd:SignalDictionaries> "
                         "are not supported and are ignored (no element may refer to them)")
    for nested in system_elem.iter(f"{{{SSD}}}System"):
        if nested is not system_elem and _own_annotations(nested):
            tolerated.append(f"{display}:{nested.sourceline}: the placement annotation of "
                             f"the nested system {nested.get('name')!r} is ignored: a "
                             "placement belongs to the top-level System, naming the "
                             "components with dotted names (sub.g)")
    return SsdDocument(display, root.get("name"), root.get("version"), system, units,
                       experiment, problems, tolerated,
                       _placements(system_elem, display, problems))


#: List elements the SSP 1.0 schema wants one child in at least, which libcosim's and
#: OMSimulator's files sometimes hold empty; an empty one means nothing, so it is dropped.
_LISTS = {f"{{{SSD}}}{name}" for name in ("Connections", "Connectors", "Elements",
                                          "ParameterBindings", "Annotations")}


def _drop_empty_lists(root: etree._Element, display: str) -> list[str]:
    """Remove the empty list elements of :data:`_LISTS` (no child element, whatever text,
    comments or processing instructions they hold); one warning each."""
    found = [e for e in root.iter(*_LISTS) if not any(isinstance(c.tag, str) for c in e)]
    dropped = []
    for elem in found:
        dropped.append(f"{display}:{elem.sourceline}: an empty "
                       f"<ssd:{etree.QName(elem).localname}> "
                       f"(the SSP 1.0 schema wants at least one element in it) is ignored")
        elem.getparent().remove(elem)
    return dropped


def read_ssv(path: Path, display: str) -> ParameterSet:
    """Read and schema-validate an external ``.ssv`` file.

    Raises
    ------
    SystemStructureError
        If unreadable, not well-formed, with a DOCTYPE, schema-invalid, or with
        duplicate parameters or bad units.
    """
    root = parse_xml(path, display).getroot()
    problems = schema_problems(root, "ssv", display)
    if problems:
        raise SystemStructureError(problems, display)
    pset = parameter_set_from_element(root, display, problems)
    if problems:
        raise SystemStructureError(problems, display)
    return pset


def read_ssm(path: Path, display: str) -> list[MappingEntry]:
    """Read and schema-validate an external ``.ssm`` file.

    Raises
    ------
    SystemStructureError
        If unreadable, not well-formed, with a DOCTYPE or schema-invalid.
    """
    root = parse_xml(path, display).getroot()
    problems = schema_problems(root, "ssm", display)
    if problems:
        raise SystemStructureError(problems, display)
    entries = mapping_from_element(root, display, problems)
    if problems:
        raise SystemStructureError(problems, display)
    return entries
