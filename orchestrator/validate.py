"""Validate a parsed SSD against its FMUs and flatten it into a :class:`SystemConfig`.

Every problem is collected before one :class:`SystemStructureError` is raised, so the
user sees them all at once, in file order. Each message names the file and line, the
element, and the component and variable, e.g.::

    SystemStructure.ssd:42 <Connection>: controller.F_ref[1]: connected from fref.y[1]
    and from disturbance.y[1] (an input takes one source)

Flattening (nested systems): a component ``c`` inside subsystem ``sub`` becomes
``sub.c``; the top-level system's own name is not part of component names. A connection
chain that passes through system connectors (at any depth) becomes one connection
between the two FMU variables at its ends, its affine maps composed hop by hop. Along
a chain the value keeps the unit of the last connector that declared one; at each hop
whose end declares a different unit the value is converted (unless that connection has
``suppressUnitConversion="true"``), then the hop's LinearTransformation is applied
(``ssc:LinearTransformation`` documentation: unit conversion first).

A component connector without a unit takes the unit of its FMU variable; one that
names another unit than its variable is converted at the FMU (into an input from the
connector's unit, out of an output to it; ``suppressUnitConversion`` acts on the
connection only, not on this). A unit name
is looked up in the SSD ``Units``, then in the FMU's ``UnitDefinitions``; two
different names that cannot be looked up are a problem, as are units whose base-unit
exponents differ, a name that two of these define differently, and a conversion from or
to a name an FMU defines without a ``BaseUnit`` (FMI 2.0 allows it: it says nothing
about SI).

Chains that start at a system connector not fed by any FMU output (e.g. a top-level
``parameter`` connector) carry no signal at run time; they only route parameter values
(:mod:`orchestrator.parameters`), and may end at an FMU ``input`` or ``parameter``.
"""

from __future__ import annotations

import hashlib
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from urllib.parse import quote

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ModelVariable

from .config import ComponentConfig, Connection, Location, SystemConfig, VariableRef
from .errors import SystemStructureError
from .package import C_IDENTIFIER, Package
from .ssd import (
    FMU_TYPE,
    SSD_TYPE,
    ComponentDef,
    ConnectionDef,
    ConnectorDef,
    LinearMap,
    ParameterBindingDef,
    SsdDocument,
    SystemDef,
    ValueMap,
    read_ssd,
)
from .units import Unit, UnitError, compose, conversion, unit_from_attributes

#: Model descriptions read so far, by the SHA-256 of their modelDescription.xml: a package
#: is extracted into a new folder for every run, and the same FMUs' descriptions are then
#: parsed again for nothing (about 3 ms each). At most :data:`_MD_CACHE_SIZE` are kept.
_md_cache: dict[bytes, ModelDescription] = {}
_MD_CACHE_SIZE = 64
_md_keys: dict[tuple, bytes] = {}
#: A larger modelDescription.xml is not hashed (a zip bomb would be inflated for it).
_MD_HASHED_BYTES = 16 << 20

SOURCE_CAUSALITIES = ("output", "parameter", "calculatedParameter")
_KIND_CAUSALITY = {"input": "input", "output": "output", "parameter": "parameter",
                   "calculatedParameter": "calculatedParameter"}


def model_description(fmu: Path) -> ModelDescription:
    """``fmpy.read_model_description``, cached per content of the modelDescription.xml.

    Parameters
    ----------
    fmu : Path
        The ``.fmu`` file.

    Returns
    -------
    fmpy.model_description.ModelDescription
        Shared by every FMU with the same modelDescription.xml: not to be changed.

    Raises
    ------
    Exception
        Whatever fmpy raises for an unreadable or invalid model description.
    """
    key = _md_key(fmu)
    md = _md_cache.get(key) if key is not None else None
    if md is None:
        md = read_model_description(str(fmu))
        if key is not None:
            if len(_md_cache) >= _MD_CACHE_SIZE:
                del _md_cache[next(iter(_md_cache))]
            _md_cache[key] = md
    return md


def validated_model_description(fmu: Path) -> ModelDescription | None:
    """The model description :func:`model_description` read and validated already for
    an FMU with the same modelDescription.xml, else None."""
    key = _md_key(fmu)
    return None if key is None else _md_cache.get(key)


def _md_key(fmu: Path) -> bytes | None:
    """SHA-256 of the FMU's modelDescription.xml, remembered per path, size and
    modification time (opening the archive costs about as much as parsing); None when it
    cannot be read as a zip entry (fmpy then reads it and says why in its own words)."""
    try:
        st = fmu.stat()
        # ctime too: a rewrite keeping size and mtime (an unzip of fixed-date entries over
        # the old files) still changes it, and nothing can set it back.
        where = (str(fmu.resolve()), st.st_size, st.st_mtime_ns, st.st_ino, st.st_ctime_ns)
    except OSError:
        return None
    key = _md_keys.get(where)
    if key is None:
        try:
            with zipfile.ZipFile(fmu) as archive:
                entry = archive.getinfo("modelDescription.xml")
                if entry.file_size > _MD_HASHED_BYTES:  # not cached: fmpy reads it, or
                    return None                         # says why it cannot
                digest = hashlib.sha256()
                with archive.open(entry) as stream:  # stops at file_size, whatever it holds
                    for chunk in iter(lambda: stream.read(1 << 20), b""):
                        digest.update(chunk)
                key = digest.digest()
        except Exception:  # noqa: BLE001 - any unreadable archive: fmpy's message tells why
            return None
        if len(_md_keys) >= _MD_CACHE_SIZE:
            del _md_keys[next(iter(_md_keys))]
        _md_keys[where] = key
    return key


# Endpoint keys: ("c", component full name, connector) or ("s", system path, connector).
Key = tuple


@dataclass
class FlatComponent:
    """A component of the flattened system with its FMU facts (None when unusable)."""

    name: str
    definition: ComponentDef
    depth: int
    fmu: Path | None = None
    md: ModelDescription | None = None
    variables: dict[str, ModelVariable] = field(default_factory=dict)
    units: dict[str, Unit] = field(default_factory=dict)


@dataclass
class Edge:
    """One SSD connection between two endpoint keys."""

    start: Key
    end: Key
    start_connector: ConnectorDef | None
    end_connector: ConnectorDef | None
    definition: ConnectionDef


@dataclass
class Flat:
    """The flattened structure shared by the validator and the parameter resolver."""

    doc: SsdDocument
    package: Package
    components: dict[str, FlatComponent] = field(default_factory=dict)
    systems: dict[tuple, SystemDef] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)
    problems: list[tuple[int, str]] = field(default_factory=list)
    #: What the package asks for that is ignored, as the standard says (reported, not
    #: refused): parameter names of its bindings that match no variable.
    warnings: list[str] = field(default_factory=list)
    #: Component connectors whose unit cannot be converted to their FMU variable's, with
    #: the problem; those connected are said once, at the connector (not again at each
    #: connection through them), in ``bad_connector_units``.
    connector_unit_problems: dict[Key, tuple[Location, str]] = field(default_factory=dict)
    bad_connector_units: set[Key] = field(default_factory=set)
    #: ``(component, variable)`` whose value the user's overrides give (--set, an .ssv
    #: of --parameter-set), set by :func:`orchestrator.parameters.resolve_parameters`.
    overridden: set[tuple[str, str]] = field(default_factory=set)
    ssd_references: int = 0
    ssd_limit_reported: bool = False
    ssd_components: int = 0
    _out_index: dict[Key, list[Edge]] = field(default_factory=dict, repr=False)
    _index_size: int = field(default=-1, repr=False)
    _fed_twice: dict[Key, list[Edge]] = field(default_factory=dict, repr=False)
    _fed_size: int = field(default=-1, repr=False)

    def problem(self, location: Location | None, text: str) -> None:
        """Record one problem, ordered by its line."""
        line = location.line if location is not None and location.line else 0
        where = f"{location}: " if location is not None else ""
        self.problems.append((line, f"{where}{text}"))

    def out_edges(self, key: Key) -> list[Edge]:
        """Connections that start at ``key``, in document order."""
        if self._index_size != len(self.edges):
            self._out_index = {}
            for e in self.edges:
                self._out_index.setdefault(e.start, []).append(e)
            self._index_size = len(self.edges)
        return self._out_index.get(key, [])

    def fed_twice(self) -> dict[Key, list[Edge]]:
        """System connectors that two or more connections end at, with those edges.

        Such a connector has no one value; :func:`trace` does not go through it (a chain
        of them fanning out and in again would be walked once per path, exponentially)
        and :func:`connections` reports it."""
        if self._fed_size != len(self.edges):
            ends: dict[Key, list[Edge]] = {}
            for e in self.edges:
                if e.end[0] == "s":
                    ends.setdefault(e.end, []).append(e)
            self._fed_twice = {k: v for k, v in ends.items() if len(v) > 1}
            self._fed_size = len(self.edges)
        return self._fed_twice

    def unit(self, name: str, component: FlatComponent | None = None,
             extra: dict[str, Unit] | None = None) -> Unit | None:
        """Look a unit name up: ``extra`` (e.g. SSV units), the SSD units, the FMU's.

        Raises
        ------
        UnitError
            When two of them define the name differently (one name for two units: which
            one the value is in is unknown). An FMU unit without a ``BaseUnit`` conflicts
            with nothing: the others tell what it is.
        """
        tables = ((extra or {}, "the parameter set"), (self.doc.units, "the SSD <Units>"),
                  (component.units if component else {},
                   f"the UnitDefinitions of {component.name}'s FMU" if component else ""))
        return _one_definition(name, [(table[name], where) for table, where in tables
                                      if name in table])

    def variable(self, key: Key) -> tuple[FlatComponent, ModelVariable] | None:
        """The FMU variable of a component key, None if unknown or unusable."""
        if key[0] != "c":
            return None
        comp = self.components.get(key[1])
        if comp is None or comp.md is None:
            return None
        var = comp.variables.get(key[2])
        return None if var is None else (comp, var)


def variable_unit(var: ModelVariable) -> str | None:
    """Unit of an FMU variable, from the variable or its declared type."""
    if var.unit:
        return var.unit
    if var.declaredType is not None and var.declaredType.unit:
        return var.declaredType.unit
    return None


def fmi_type(var: ModelVariable) -> str:
    """The FMI 2.0 type of a variable (``Real``, ``Integer``, ``Boolean``, ``String``,
    ``Enumeration``)."""
    return var.type


# ----------------------------------------------------------------------------- flatten

def _load_component(flat: Flat, comp: FlatComponent) -> None:
    d = comp.definition
    who = f"component {comp.name}"
    if d.type != FMU_TYPE:
        flat.problem(d.location, f"{who}: unsupported component type {d.type!r} (only "
                                 f"{FMU_TYPE} FMUs and {SSD_TYPE} SSD files of the "
                                 f"package can be run)")
        return
    if d.implementation == "ModelExchange":
        flat.problem(d.location, f"{who}: implementation 'ModelExchange' is not supported "
                                 f"(this orchestrator runs co-simulation FMUs)")
        return
    try:
        path = flat.package.resolve(d.source)
    except ValueError as exc:
        flat.problem(d.location, f"{who}: {exc}")
        return
    try:
        found = path.is_file()
    except OSError as exc:  # a name too long for the file system, say
        flat.problem(d.location, f"{who}: FMU file {d.source!r}: {exc.strerror}")
        return
    if not found:
        flat.problem(d.location, f"{who}: FMU file {d.source!r} not found in the package"
                                 f"{flat.package.missing_hint(d.source)}")
        return
    try:
        md = model_description(path)
    except Exception as exc:  # noqa: BLE001 - fmpy raises bare Exception for bad XML
        kind = {".ssd": f" (an SSD file: an SSD component needs type={SSD_TYPE!r})",
                ".ssp": " (an SSP package: nested packages are not supported; give its "
                        f"SSD file with type={SSD_TYPE!r})"}.get(path.suffix.lower(), "")
        flat.problem(d.location, f"{who}: cannot read the modelDescription.xml of "
                                 f"{d.source!r}: {exc}{kind}")
        return
    if md.fmiVersion != "2.0":
        flat.problem(d.location, f"{who}: {d.source!r} is an FMI {md.fmiVersion} FMU; only "
                                 f"FMI 2.0 is supported")
        return
    if md.coSimulation is None:
        flat.problem(d.location, f"{who}: FMU {d.source!r} does not support co-simulation "
                                 f"(no <CoSimulation> in its modelDescription.xml)")
        return
    identifier = md.coSimulation.modelIdentifier
    if not C_IDENTIFIER.fullmatch(identifier or ""):
        flat.problem(d.location, f"{who}: FMU {d.source!r}: modelIdentifier {identifier!r} "
                                 "is not a C identifier (FMI 2.0, section 2.2.1)")
        return
    comp.fmu, comp.md = path, md
    comp.variables = {v.name: v for v in md.modelVariables}
    for u in md.unitDefinitions:
        b = u.baseUnit
        if b is None:  # a name only (FMI 2.0, 2.2.2): it converts to nothing else
            comp.units[u.name] = Unit(u.name, base=False)
            continue
        attrs = {k: str(getattr(b, k)) for k in
                 ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")}
        try:
            comp.units[u.name] = unit_from_attributes(u.name, attrs)
        except UnitError as exc:
            flat.problem(d.location, f"{who}: modelDescription.xml of {d.source!r}, "
                                     f"<UnitDefinitions>: {exc}")
    for c in d.connectors.values():
        var = comp.variables.get(c.name)
        if var is None:
            flat.problem(c.location, f"{comp.name}.{c.name}: unknown FMU variable (no "
                                     f"variable {c.name!r} in {d.source!r})")
            continue
        if c.type is not None and c.type != fmi_type(var):
            flat.problem(c.location, f"{comp.name}.{c.name}: connector type {c.type} does not "
                                     f"match the FMU variable type {fmi_type(var)}")
        want = _KIND_CAUSALITY.get(c.kind)
        if want != var.causality:
            flat.problem(c.location, f"{comp.name}.{c.name}: connector kind {c.kind!r} does "
                                     f"not match the FMU variable causality "
                                     f"{var.causality!r}")
        # Its unit: a problem once, here, when a connection goes through it (see
        # _connector_units), else a warning.
        key = ("c", comp.name, c.name)
        _, problem = _fmu_boundary(flat, key, c, into_fmu=var.causality in ("input",
                                                                            "parameter"))
        if problem:
            flat.connector_unit_problems[key] = (c.location,
                                                 f"{comp.name}.{c.name}: {problem}")


def _key(flat: Flat, path: tuple, system: SystemDef, element: str | None, connector: str,
         conn: ConnectionDef, side: str, by_name: dict) -> tuple[Key, ConnectorDef] | None:
    if element is None:
        c = system.connectors.get(connector)
        if c is None:
            flat.problem(conn.location, f"{side} connector {connector!r}: unknown connector "
                                        f"of system {system.name!r}")
            return None
        return ("s", path, connector), c
    child = by_name.get(element)
    full = ".".join((*path, element))
    if child is None:
        flat.problem(conn.location, f"{side} {full}.{connector}: unknown component "
                                    f"{element!r} in system {system.name!r}")
        return None
    c = child.connectors.get(connector)
    if c is None:
        comp = flat.components.get(full)
        var = comp.variables.get(connector) if comp is not None else None
        hint = "" if var is None else (
            f" (its FMU has a variable {connector!r}, {var.causality}: SSP connects only the "
            f"connectors a component declares; add <ssd:Connector name={connector!r} "
            f"kind={var.causality!r}>)" if var.causality in _KIND_CAUSALITY.values() else
            f" (its FMU has a variable {connector!r}, but of causality {var.causality!r}, "
            "which no connector reaches)")
        flat.problem(conn.location, f"{side} {full}.{connector}: unknown connector "
                                    f"{connector!r} of {element!r}{hint}")
        return None
    if isinstance(child, SystemDef):
        return ("s", (*path, element), connector), c
    return ("c", full, connector), c


def _walk(flat: Flat, system: SystemDef, path: tuple) -> None:
    flat.systems[path] = system
    for element in system.elements:
        if isinstance(element, SystemDef):
            _walk(flat, element, (*path, element.name))
        else:
            full = ".".join((*path, element.name))
            if full in flat.components:
                # "x.y" beside a system "x" holding "y": one flat name for two components.
                flat.problem(element.location, f"component {full}: the flattened name is "
                                               f"also that of the component declared at "
                                               f"{flat.components[full].definition.location}")
                continue
            comp = FlatComponent(full, element, len(path) + 1)
            flat.components[full] = comp
            _load_component(flat, comp)
    by_name: dict = {}
    for element in system.elements:  # the first of a name, as the parser reported twice
        by_name.setdefault(element.name, element)
    for conn in system.connections:
        start = _key(flat, path, system, conn.start_element, conn.start_connector, conn,
                     "start", by_name)
        end = _key(flat, path, system, conn.end_element, conn.end_connector, conn, "end",
                   by_name)
        if start is not None and end is not None:
            roles = (_role(conn.start_element, start[1]), _role(conn.end_element, end[1]))
            if roles in _BACKWARDS:
                start, end = end, start  # written from its target: the data flows back
            flat.edges.append(Edge(start[0], end[0], start[1], end[1], conn))


#: Which end of a connection a connector kind is, on an element of the system (a component
#: or a nested system) and on the system itself, seen from inside it. An element's
#: parameter may be either (it feeds an input, or a system connector sets it).
_ELEMENT_ROLE = {"output": "source", "calculatedParameter": "source", "input": "sink"}
_OWN_ROLE = {"input": "source", "parameter": "source", "output": "sink",
             "calculatedParameter": "sink"}


#: Role pairs (start, end) of a connection written from its target to its source; None is
#: an element's parameter, which may be either end.
_BACKWARDS = {("sink", "source"), ("sink", None), (None, "source")}


def _role(element: str | None, connector: ConnectorDef) -> str | None:
    """``"source"`` or ``"sink"`` of the data flow at this end of a connection, by the
    connector's kind (``inout`` and unknown kinds: None). SSP 1.0 (``ssd:Connection``):
    start and end do not denote the direction of the data flow, the kinds do; so a
    connection written from an input to an output is taken the other way round."""
    return (_OWN_ROLE if element is None else _ELEMENT_ROLE).get(connector.kind)


def flatten(doc: SsdDocument, package: Package) -> Flat:
    """Collect the components (with their model descriptions) and connections.

    Parameters
    ----------
    doc : SsdDocument
        The parsed SSD.
    package : Package
        The opened package (resolves ``source`` URIs).

    Returns
    -------
    Flat
        With ``problems`` holding what was found so far.
    """
    flat = Flat(doc, package)
    for p in doc.problems:
        flat.problems.append((_line_of(p), p))
    flat.warnings.extend(doc.warnings)
    _expand(flat, doc.system, (doc.file,), ())
    _walk(flat, doc.system, ())
    _connector_units(flat)
    _once_per_process(flat)
    _unique_flat_names(flat)
    for jobs, placed in doc.placements.items():
        for name, (_, location) in placed.items():
            if name not in flat.components:
                flat.problem(location, f"placement for {jobs} processes: no component "
                                       f"{name!r} (components: {', '.join(flat.components)})")
    return flat


def _connector_units(flat: Flat) -> None:
    """A connector unit that does not convert to its FMU variable's is a problem when a
    connection goes through it, else a warning: a value bound or set for the variable
    is in the variable's own unit, and the connector's is then unused."""
    connected = {k for e in flat.edges for k in (e.start, e.end)}
    for key, (location, text) in flat.connector_unit_problems.items():
        if key in connected:
            flat.problem(location, text)
            flat.bad_connector_units.add(key)
        else:
            flat.warnings.append(f"{location}: {text} (unused: the connector is not "
                                 "connected)")


#: At most this many SSD components are expanded per system structure, and nested this
#: deep: a few small files referencing each other twice over would otherwise grow the
#: system exponentially.
MAX_SSD_REFERENCES = 1000
MAX_SSD_DEPTH = 32
#: ... and the SSD components together bring in at most this many components (two small
#: files, one with 300 references to the other's 300 FMUs, make 90,000).
MAX_SSD_COMPONENTS = 10_000


def _own_components(system: SystemDef) -> int:
    """Components of ``system`` and its nested systems, SSD references not counted."""
    return sum(_own_components(e) if isinstance(e, SystemDef) else e.type != SSD_TYPE
               for e in system.elements)


def _expand(flat: Flat, system: SystemDef, chain: tuple[str, ...], path: tuple) -> None:
    """Replace, in place, every component of type ``application/x-ssp-definition`` (an
    SSD of the same package) by the system that SSD describes, named as the component;
    ``chain`` holds the SSD files being expanded (a reference back to one is a cycle),
    ``path`` the names of the systems around ``system`` (for flattened names)."""
    for i, element in enumerate(system.elements):
        if isinstance(element, SystemDef):
            _expand(flat, element, chain, (*path, element.name))
        elif element.type == SSD_TYPE:
            sub = _referenced_system(flat, element, chain, path)
            if sub is None:  # reported: an empty system keeps connections to it quiet
                sub = SystemDef(element.name, element.connectors, [], [], [],
                                element.location)
            system.elements[i] = sub


def _referenced_system(flat: Flat, comp: ComponentDef, chain: tuple[str, ...],
                       systems: tuple) -> SystemDef | None:
    """The system of the SSD ``comp`` references, as an element of its parent: the SSD's
    own bindings first, then the component's (which rank above them); its relative
    sources rebased from the SSD's folder; its units added to the document's."""
    full = ".".join((*systems, comp.name))
    who = f"component {full}"
    flat.ssd_references += 1
    if flat.ssd_components > MAX_SSD_COMPONENTS:
        return None  # reported
    if flat.ssd_references > MAX_SSD_REFERENCES or len(chain) > MAX_SSD_DEPTH:
        if not flat.ssd_limit_reported:
            flat.problem(comp.location, f"{who}: more than {MAX_SSD_REFERENCES} SSD "
                                        f"components, or nested more than {MAX_SSD_DEPTH} "
                                        f"deep")
            flat.ssd_limit_reported = True
        return None
    if "#" in comp.source or "?" in comp.source:
        flat.problem(comp.location, f"{who}: {comp.source!r}: a fragment identifier (a "
                                    f"system chosen by id) is not supported")
        return None
    try:
        path = flat.package.resolve(comp.source)
    except ValueError as exc:
        flat.problem(comp.location, f"{who}: {exc}")
        return None
    display = path.relative_to(flat.package.root).as_posix()
    if display in chain:
        flat.problem(comp.location, f"{who}: {display} references itself through "
                                    f"{' -> '.join(chain)} (a cycle of SSD files)")
        return None
    try:
        found = path.is_file()
    except OSError as exc:  # a name too long for the file system, say
        flat.problem(comp.location, f"{who}: SSD file {comp.source!r}: {exc.strerror}")
        return None
    if not found:
        flat.problem(comp.location, f"{who}: SSD file {comp.source!r} not found in the "
                                    f"package")
        return None
    try:
        doc = read_ssd(path, display)
    except SystemStructureError as exc:
        for p in exc.problems:
            flat.problems.append((_line_of(p), p))
        return None
    for p in doc.problems:
        flat.problems.append((_line_of(p), p))
    flat.warnings.extend(doc.warnings)
    for name, unit in doc.units.items():
        known = flat.doc.units.setdefault(name, unit)
        if known != unit:
            flat.problem(comp.location, f"{who}: unit {name!r} of {display} differs from "
                                        f"the one of the same name in {flat.doc.file}")
    flat.ssd_components += _own_components(doc.system)
    if flat.ssd_components > MAX_SSD_COMPONENTS:
        if not flat.ssd_limit_reported:
            flat.problem(comp.location, f"{who}: the SSD components bring in more than "
                                        f"{MAX_SSD_COMPONENTS} components")
            flat.ssd_limit_reported = True
        return None
    inner = _rebase(flat, doc.system, path.parent, display)
    for c in comp.connectors.values():
        theirs = inner.connectors.get(c.name)
        if theirs is None:
            flat.problem(c.location, f"{full}.{c.name}: the system of {display} has "
                                     f"no connector {c.name!r}")
        elif theirs.kind != c.kind or (c.type and theirs.type and c.type != theirs.type):
            flat.problem(c.location, f"{full}.{c.name}: declared {c.kind} {c.type or ''}"
                                     f", but the system of {display} has it as "
                                     f"{theirs.kind} {theirs.type or ''}".rstrip())
    # The component's connectors are its interface (all of the system's if it declares
    # none), with the referenced system's definitions.
    interface = {n: d for n, d in inner.connectors.items()
                 if not comp.connectors or n in comp.connectors}
    sub = SystemDef(comp.name, interface, [*inner.bindings, *comp.bindings],
                    inner.elements, inner.connections, comp.location)
    _expand(flat, sub, (*chain, display), (*systems, comp.name))
    return sub


def _rebase(flat: Flat, system: SystemDef, base: Path, display: str) -> SystemDef:
    """``system`` with its relative sources (components, parameter and mapping files)
    made relative to the package root, from ``base``, the folder of its SSD."""
    if base == flat.package.root:
        return system

    def moved(uri: str | None, loc: Location) -> str | None:
        if not uri:
            return uri
        cut = min((i for i in (uri.find("#"), uri.find("?")) if i >= 0), default=len(uri))
        try:  # a fragment or query stays, for the checks that refuse them
            return quote(flat.package.resolve(uri[:cut], base).relative_to(
                flat.package.root).as_posix()) + uri[cut:]
        except ValueError as exc:
            flat.problem(loc, str(exc))
            return uri

    def bindings(items: list[ParameterBindingDef]) -> list[ParameterBindingDef]:
        return [replace(b, source=moved(b.source, b.location),
                        mapping_source=moved(b.mapping_source, b.location)) for b in items]

    elements = [_rebase(flat, e, base, display) if isinstance(e, SystemDef)
                else replace(e, source=moved(e.source, e.location),
                             bindings=bindings(e.bindings)) for e in system.elements]
    return replace(system, elements=elements, bindings=bindings(system.bindings))


def _once_per_process(flat: Flat) -> None:
    """Two components of one FMU that declares ``canBeInstantiatedOnlyOncePerProcess``
    (FMI 2.0, 4.3.1) cannot both run in this process."""
    first: dict[tuple[str, str], FlatComponent] = {}
    for comp in flat.components.values():
        cs = comp.md.coSimulation if comp.md is not None else None
        if cs is None or not cs.canBeInstantiatedOnlyOncePerProcess:
            continue
        key = (cs.modelIdentifier, comp.md.guid)
        if key in first:
            other = first[key]
            flat.problem(comp.definition.location,
                         f"component {comp.name}: FMU {comp.definition.source!r} can be "
                         f"instantiated only once per process (canBeInstantiatedOnlyOnce"
                         f"PerProcess), and component {other.name} "
                         f"({other.definition.location}) instantiates it already")
        else:
            first[key] = comp


def _unique_flat_names(flat: Flat) -> None:
    """Every ``<component>.<variable>`` names one variable: the result columns and the
    parameter names of the command line are these names. They can clash only where a
    variable name holds a dot: ``b.y`` of component ``a`` and ``y`` of component ``a.b``."""
    for comp in flat.components.values():
        for var in comp.variables:
            dot = var.find(".")
            while dot > 0:
                other = flat.components.get(f"{comp.name}.{var[:dot]}")
                if other is not None and var[dot + 1:] in other.variables:
                    flat.problem(other.definition.location,
                                 f"component {other.name}: its variable "
                                 f"{var[dot + 1:]!r} and variable {var!r} of component "
                                 f"{comp.name} ({comp.definition.location}) are both "
                                 f"'{comp.name}.{var}' (rename a component)")
                dot = var.find(".", dot + 1)


def _line_of(message: str) -> int:
    head = message.split(" ", 1)[0].split(":")
    return int(head[1]) if len(head) > 1 and head[1].isdigit() else 0


# ----------------------------------------------------------------------------- chains

def _endpoint_unit(flat: Flat, key: Key, connector: ConnectorDef | None) -> str | None:
    if connector is not None and connector.unit:
        return connector.unit
    found = flat.variable(key)
    return variable_unit(found[1]) if found else None


def _one_definition(name: str, found: list[tuple[Unit, str]]) -> Unit | None:
    """The unit that the definitions ``found``, ``(unit, where it is defined)``, give
    ``name``: those with a BaseUnit must agree (a UnitError names two that do not); a
    name-only one stands when nothing else defines the name."""
    known = [(u, where) for u, where in found if u.base]
    for u, where in known[1:]:
        if not u.same_as(known[0][0]):
            raise UnitError(f"unit {name!r} is defined twice, differently: "
                            f"{known[0][0].describe()} in {known[0][1]}, {u.describe()} in "
                            f"{where}")
    return known[0][0] if known else (found[0][0] if found else None)


def _hop_unit(flat: Flat, name: str, comps: list[FlatComponent | None]) -> Unit | None:
    """The definition of unit ``name`` on a hop between ``comps`` (the SSD's, else the
    FMUs'); UnitError when they define it differently."""
    found = [(flat.unit(name, c), "the SSD <Units>" if c is None or name in flat.doc.units
              else f"the UnitDefinitions of {c.name}'s FMU") for c in comps + [None]]
    return _one_definition(name, [(u, where) for u, where in found if u is not None])


def _same_name_conflict(flat: Flat, unit: str, keys: Sequence[Key]) -> str | None:
    """A problem when the SSD and the FMUs at ``keys`` define ``unit`` differently."""
    try:
        _hop_unit(flat, unit, [flat.components.get(k[1]) for k in keys if k[0] == "c"])
    except UnitError as exc:
        return str(exc)
    return None


def _unit_map(flat: Flat, unit: str, to_unit: str, keys: Sequence[Key],
              ) -> tuple[tuple[float, float], str | None]:
    """Affine conversion ``unit -> to_unit`` (names looked up in the SSD and in the FMUs
    of the component ``keys``), and a problem text or None."""
    comps = [flat.components.get(k[1]) for k in keys if k[0] == "c"]
    try:
        u_from, u_to = _hop_unit(flat, unit, comps), _hop_unit(flat, to_unit, comps)
    except UnitError as exc:
        return (1.0, 0.0), str(exc)
    missing = [n for n, u in ((unit, u_from), (to_unit, u_to)) if u is None]
    if missing:
        return (1.0, 0.0), (f"unit {missing[0]!r} is not defined (neither in the SSD "
                            "<Units> nor in the FMU's UnitDefinitions)")
    try:
        return conversion(u_from, u_to), None
    except UnitError as exc:
        return (1.0, 0.0), f"incompatible units: {exc}"


def _fmu_boundary(flat: Flat, key: Key, connector: ConnectorDef | None, into_fmu: bool,
                  ) -> tuple[tuple[float, float], str | None]:
    """Conversion between a component connector's declared unit and its FMU variable's.

    A connector may name another unit than the variable it stands for (``deg`` for a
    variable in ``rad``): the value is converted where it enters the FMU (connector ->
    variable) or leaves it (variable -> connector). The identity (no problem) when either
    declares no unit or both name the same one."""
    found = flat.variable(key)
    own = variable_unit(found[1]) if found else None
    declared = connector.unit if connector is not None else None
    if own is None or declared is None or own == declared:
        return (1.0, 0.0), None
    affine, problem = (_unit_map(flat, declared, own, [key]) if into_fmu
                       else _unit_map(flat, own, declared, [key]))
    if problem:
        problem = (f"connector unit {declared!r} and the FMU variable's unit {own!r}: "
                   f"{problem}")
    return affine, problem


def _hop(flat: Flat, edge: Edge, unit: str | None,
         ) -> tuple[tuple[float, float], str | None, str | None]:
    """Affine map and resulting unit of one hop; third item is a problem text or None.

    The map ends in the unit of the end's connector; at an FMU variable, in the
    variable's own unit (:func:`_fmu_boundary`)."""
    end_unit = _endpoint_unit(flat, edge.end, edge.end_connector)
    affine = (1.0, 0.0)
    conn = edge.definition
    if end_unit is not None and unit is not None and not conn.suppress_unit_conversion:
        if end_unit != unit:
            affine, problem = _unit_map(flat, unit, end_unit, [edge.start, edge.end])
        else:  # one name: no conversion, unless the two sides define it differently
            problem = _same_name_conflict(flat, unit, [edge.start, edge.end])
        if problem and edge.end not in flat.bad_connector_units:  # else said there
            return affine, end_unit, problem
    t = conn.transformation
    if isinstance(t, LinearMap):
        affine = compose(affine, (t.factor, t.offset))
    if edge.end[0] == "c":
        into, problem = _fmu_boundary(flat, edge.end, edge.end_connector, into_fmu=True)
        if problem and edge.end not in flat.bad_connector_units:
            return affine, end_unit, problem
        affine = compose(affine, into)
    return affine, end_unit if end_unit is not None else unit, None


def endpoint_name(key: Key) -> str:
    """``component.variable`` or ``system.path.connector`` of an endpoint key."""
    if key[0] == "c":
        return f"{key[1]}.{key[2]}"
    return ".".join((*key[1], key[2])) if key[1] else key[2]


def trace(flat: Flat, start: Key, start_unit: str | None,
          start_map: tuple[float, float] = (1.0, 0.0), value_type: str | None = None,
          ) -> list[tuple[Key, tuple[float, float], Edge, list[str], tuple, str | None]]:
    """Follow connections from ``start`` through system connectors to FMU variables.

    Parameters
    ----------
    flat : Flat
        The flattened structure.
    start : Key
        Endpoint to start at.
    start_unit : str or None
        Unit of the value at ``start``.
    start_map : (factor, offset), optional
        Affine map applied to the value before the first hop (an FMU output's conversion
        to its connector's unit).
    value_type : str, optional
        FMI type of the value (``Real`` ...): a system connector on the way that declares
        another type is a problem.

    Returns
    -------
    list of tuple
        ``(end key, (factor, offset), last edge, problems, value maps, unit)`` per
        component endpoint reached; problems of unit conversions along the way; the
        ``ssc:*MappingTransformation`` of the hops with their locations, in order; the
        unit the map takes the value at ``start`` to be in: ``start_unit``, else the
        first unit a connector on the way declares (a value without a unit takes the
        first one it meets).
    """
    results = []
    stack = [(start, start_unit, start_map, [], frozenset([start]), (), start_unit)]
    while stack:
        key, unit, affine, problems, seen, maps, first_unit = stack.pop()
        for edge in flat.out_edges(key):
            hop, new_unit, problem = _hop(flat, edge, unit)
            # Until a unit is met the value has none: the first one declared is its unit.
            first = first_unit if first_unit is not None else new_unit
            declared = edge.end_connector.type if edge.end_connector is not None else None
            if (problem is None and value_type and declared and edge.end[0] == "s"
                    and declared != value_type
                    and not (value_type == "Enumeration" and declared == "Integer")):
                problem = f"system connector declared {declared} carries {value_type} values"
            probs = problems + ([f"{edge.definition.location}: {endpoint_name(edge.start)} -> "
                                 f"{endpoint_name(edge.end)}: {problem}"] if problem else [])
            total = compose(affine, hop)
            t = edge.definition.transformation
            hop_maps = (*maps, (t, edge.definition.location)) if isinstance(t, ValueMap) \
                else maps
            if edge.end[0] == "c":
                results.append((edge.end, total, edge, probs, hop_maps, first))
            elif edge.end in flat.fed_twice():
                continue  # no one value there (reported by connections)
            elif edge.end in seen:  # (a cycle a value enters has a connector fed twice)
                flat.problem(edge.definition.location,
                             f"{endpoint_name(edge.end)}: connections form a cycle through system "
                             f"connectors")
            else:
                stack.append((edge.end, new_unit, total, probs, seen | {edge.end}, hop_maps,
                              first))
    results.sort(key=lambda r: r[2].definition.location.line or 0)
    return results


def _check_types(flat: Flat, edge: Edge, source: ModelVariable, target: ModelVariable,
                 start_name: str, end_name: str, affine: tuple[float, float]) -> bool:
    """Types of a connection's ends and its LinearTransformations; False on a problem."""
    loc = edge.definition.location
    if fmi_type(source) != fmi_type(target):
        flat.problem(loc, f"{end_name}: type mismatch: {fmi_type(target)} input connected "
                          f"from {fmi_type(source)} {start_name}")
        return False
    if fmi_type(target) != "Real" and affine != (1.0, 0.0):
        flat.problem(loc, f"{end_name}: LinearTransformation on a {fmi_type(target)} "
                          f"connection (only Real values can be scaled)")
        return False
    return True


#: The ``ssc:*MappingTransformation`` each FMI type of a connection takes (SSP 1.0,
#: SystemStructureCommon.xsd): Integer maps apply to Integer and Enumeration values,
#: Enumeration maps (item names) to Enumeration values.
_MAPS_FOR = {"Boolean": ("Boolean",), "Integer": ("Integer",),
             "Enumeration": ("Integer", "Enumeration")}


def _value_table(flat: Flat, maps: tuple[tuple[ValueMap, Location], ...],
                 source: ModelVariable, target: ModelVariable, end_name: str,
                 loc: Location) -> dict[int, int] | None:
    """The connection's value maps composed into one table, source raw value -> target
    raw value (the FMI integers; Booleans as 0/1); values it lacks pass unchanged.

    An Enumeration connection is tabulated over the source type's items: an item passes
    by value, as FMI enumerations do, unless an Enumeration map names it (then the name
    it maps to gives the value) or an Integer map has its value; each result must be an
    item of the target type, and every map entry must name an item (or value) of the
    source or target type. None (and a problem, at the map's hop) when a map does not fit.
    """
    kind = fmi_type(target)
    for m, where in maps:
        if m.kind not in _MAPS_FOR.get(kind, ()):
            fits = " and ".join(k for k, takes in _MAPS_FOR.items() if m.kind in takes)
            flat.problem(where, f"{end_name}: {m.kind}MappingTransformation on {kind} values "
                                f"(it applies to {fits} connections)")
            return None
    if kind != "Enumeration":
        table: dict = {}
        for m, _ in maps:  # compose: every key seen so far, then the new keys
            table = {k: m.entries.get(v, v) for k, v in table.items()}
            for k, v in m.entries.items():
                table.setdefault(k, v)
        return {int(k): int(v) for k, v in table.items() if k != v}
    if source.declaredType is None or target.declaredType is None:
        flat.problem(loc, f"{end_name}: an Enumeration without its declared type")
        return None
    src_type, dst_type = source.declaredType, target.declaredType
    src = {i.name: int(i.value) for i in src_type.items}
    dst = {i.name: int(i.value) for i in dst_type.items}
    names = {**{v: n for n, v in dst.items()}, **{v: n for n, v in src.items()}}
    for m, where in maps:
        known = set(src) | set(dst) if m.kind == "Enumeration" else set(names)
        unknown = [key for key in m.entries if key not in known]
        if unknown:
            types = src_type.name if src_type.name == dst_type.name else \
                f"{src_type.name} or {dst_type.name}"
            listed = ", ".join(map(repr, unknown))
            flat.problem(where, f"{end_name}: MapEntry source{'s' * (len(unknown) > 1)} "
                                f"{listed} {'are' if len(unknown) > 1 else 'is'} no item "
                                f"of {types}")
            return None
    table = {}
    dst_names = {v: n for n, v in dst.items()}
    renamed = []  # items no map took whose value names another item of the target type
    for name, value in src.items():
        current = value
        mapped = False  # a map entry took the item (its name on arrival is the map's)
        for m, where in maps:
            if m.kind == "Integer":
                mapped = mapped or current in m.entries
                current = int(m.entries.get(current, current))
            elif names.get(current) in m.entries:
                mapped = True
                label = m.entries[names[current]]
                current = dst.get(label, src.get(label))
                if current is None:
                    flat.problem(where, f"{end_name}: the mapping takes item {name} of "
                                        f"{src_type.name} to {label!r}, which is no item "
                                        f"of {dst_type.name}")
                    return None
        if current not in dst.values():
            flat.problem(loc, f"{end_name}: item {name} of {src_type.name} (value {value}) "
                              f"arrives as {current}, which is no item of {dst_type.name}")
            return None
        if current != value:
            table[value] = current
        elif not mapped and dst_names.get(current) != name:
            renamed.append(f"{name} ({value}) arrives as {dst_names[current]}")
    if renamed:
        flat.warnings.append(
            f"{loc}: {end_name}: Enumeration values pass by value from {src_type.name} to "
            f"{dst_type.name}, whose items differ: {', '.join(renamed)} (an "
            "EnumerationMappingTransformation maps items by name)")
    return table


def connections(flat: Flat) -> list[Connection]:
    """Resolve every FMU-output-fed chain into a flat :class:`Connection`, checking it.

    Problems (source not an output/parameter, target not an input, types, units, an
    input with two sources) are recorded in ``flat.problems``.
    """
    result: list[Connection] = []
    sources: dict[Key, tuple[str, Location]] = {}
    for key, edges in flat.fed_twice().items():
        for edge in edges[1:]:
            flat.problem(edge.definition.location,
                         f"{endpoint_name(key)}: connected from "
                         f"{endpoint_name(edges[0].start)} and from "
                         f"{endpoint_name(edge.start)} (a connector takes one source)")
    starts = list(dict.fromkeys(e.start for e in flat.edges if e.start[0] == "c"))
    for start in starts:
        found = flat.variable(start)
        start_name = endpoint_name(start)
        first = flat.out_edges(start)[0]
        if found is None:
            continue
        comp, var = found
        if var.causality not in SOURCE_CAUSALITIES:
            for edge in flat.out_edges(start):
                flat.problem(edge.definition.location,
                             f"{start_name}: connection source is a {var.causality!r} "
                             f"variable (it must be an output or a parameter)")
            continue
        unit = _endpoint_unit(flat, start, first.start_connector)
        out_map, problem = _fmu_boundary(flat, start, first.start_connector, into_fmu=False)
        if problem:
            if start not in flat.bad_connector_units:
                flat.problem(first.definition.location, f"{start_name}: {problem}")
            continue
        for end, (factor, offset), edge, problems, maps, _ in trace(
                flat, start, unit, out_map, fmi_type(var)):
            end_name = endpoint_name(end)
            for p in problems:
                flat.problems.append((_line_of(p), p))
            target = flat.variable(end)
            if target is None:
                continue
            if target[1].causality == "parameter":
                # SSP 1.0 allows it (ssd:Connection: calculatedParameter or parameter to
                # parameter); it would need the FMUs initialized in the order of the
                # connections, which this orchestrator does not do.
                flat.problem(edge.definition.location,
                             f"{end_name}: connection from {start_name} to a parameter: "
                             f"connections to parameters are not supported (give its value "
                             f"in a ParameterBinding)")
                continue
            if target[1].causality != "input":
                flat.problem(edge.definition.location,
                             f"{end_name}: connection target is a {target[1].causality!r} "
                             f"variable (it must be an input); connected from {start_name}")
                continue
            loc = edge.definition.location
            if end in sources:
                other, _ = sources[end]
                flat.problem(loc, f"{end_name}: connected from {other} and from "
                                  f"{start_name} (an input takes one source)")
                continue
            sources[end] = (start_name, loc)
            if not _check_types(flat, edge, var, target[1], start_name, end_name,
                                (factor, offset)):
                continue
            table = {}
            if maps or fmi_type(target[1]) == "Enumeration":
                table = _value_table(flat, maps, var, target[1], end_name, loc)
            if table is None:
                continue
            result.append(Connection(VariableRef(comp.name, start[2]),
                                     VariableRef(end[1], end[2]), factor, offset, loc,
                                     table or None))
    return result


def parameter_routes(flat: Flat) -> list[str]:
    """Check chains from system connectors not fed by an FMU (parameter routes).

    Returns
    -------
    list of str
        Problems: a route ending at an FMU variable that is neither input nor parameter.
    """
    problems = []
    fed = {e.end for e in flat.edges}
    starts = dict.fromkeys(e.start for e in flat.edges if e.start[0] == "s" and e.start not in fed)
    for start in starts:
        for end, _affine, last, _probs, _maps, _unit in trace(flat, start, None):
            found = flat.variable(end)
            if found and found[1].causality not in ("input", "parameter"):
                problems.append(f"{last.definition.location}: {endpoint_name(end)}: connected from "
                                f"system connector {endpoint_name(start)} but is a "
                                f"{found[1].causality!r} variable (an input or parameter "
                                f"is expected)")
    return problems


def build_config(flat: Flat, conns: list[Connection],
                 parameters: dict[str, dict[str, bool | int | float | str]],
                 experiment) -> SystemConfig:
    """Assemble the :class:`SystemConfig` once every check has passed."""
    components = {
        name: ComponentConfig(name, comp.fmu, dict(parameters.get(name, {})),
                              comp.definition.location,
                              frozenset(v for c, v in flat.overridden if c == name))
        for name, comp in flat.components.items()}
    placements = {jobs: {name: k for name, (k, _) in placed.items()}
                  for jobs, placed in flat.doc.placements.items()}
    return SystemConfig(flat.doc.name, components, conns, experiment, flat.package.source,
                        warnings=list(flat.warnings), placements=placements)
