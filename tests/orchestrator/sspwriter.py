"""Write SSD/SSV/SSM text and pack ``.ssp`` archives for the orchestrator tests.

Every XML element starts on its own line, so a test can find the line number of an
element with :func:`line_of` and compare it with the ``file:line`` of a message.
Builders return strings and compose by nesting; nothing here validates anything.
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

NAMESPACES = (
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"')


def _attrs(**kwargs) -> str:
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in kwargs.items() if v is not None)


def connector(name: str, kind: str, type_: str | None = "Real", unit: str | None = None) -> str:
    """``<ssd:Connector>``; ``type_=None`` writes no type element."""
    body = "" if type_ is None else f"<ssc:{type_}{_attrs(unit=unit)}/>"
    return f"<ssd:Connector{_attrs(name=name, kind=kind)}>{body}</ssd:Connector>\n"


def connectors(*items: str) -> str:
    """``<ssd:Connectors>`` around :func:`connector` strings."""
    return "<ssd:Connectors>\n" + "".join(items) + "</ssd:Connectors>\n" if items else ""


def parameter(name: str, type_: str, value, unit: str | None = None) -> str:
    """``<ssv:Parameter>`` with one typed value."""
    if isinstance(value, bool):
        value = "true" if value else "false"
    return (f"<ssv:Parameter{_attrs(name=name)}>\n"
            f"<ssv:{type_}{_attrs(value=value, unit=unit)}/>\n</ssv:Parameter>\n")


def units(*items: tuple[str, dict]) -> str:
    """``<ssc:Unit>`` entries from ``(name, BaseUnit attributes)`` pairs (no wrapper)."""
    return "".join(f"<ssc:Unit{_attrs(name=n)}>\n<ssc:BaseUnit{_attrs(**a)}/>\n</ssc:Unit>\n"
                   for n, a in items)


def parameter_set(*params: str, name: str = "params", version: str = "1.0",
                  unit_defs: str = "", root: bool = False) -> str:
    """``<ssv:ParameterSet>``; ``root=True`` adds the XML declaration and namespaces."""
    head = '<?xml version="1.0" encoding="UTF-8"?>\n' if root else ""
    ns = f" {NAMESPACES}" if root else ""
    unit_block = f"<ssv:Units>\n{unit_defs}</ssv:Units>\n" if unit_defs else ""
    return (f"{head}<ssv:ParameterSet{ns}{_attrs(version=version, name=name)}>\n"
            f"<ssv:Parameters>\n{''.join(params)}</ssv:Parameters>\n{unit_block}"
            f"</ssv:ParameterSet>\n")


def mapping_entry(source: str, target: str, transformation: str = "",
                  suppress: bool | None = None) -> str:
    """``<ssm:MappingEntry>`` with an optional transformation element string."""
    sup = None if suppress is None else str(suppress).lower()
    return (f"<ssm:MappingEntry{_attrs(source=source, target=target, suppressUnitConversion=sup)}>"
            f"\n{transformation}</ssm:MappingEntry>\n")


def linear(factor: float | None = None, offset: float | None = None) -> str:
    """``<ssc:LinearTransformation>``."""
    return f"<ssc:LinearTransformation{_attrs(factor=factor, offset=offset)}/>\n"


def value_map(kind: str, pairs: list[tuple]) -> str:
    """``<ssc:{kind}MappingTransformation>`` (Boolean, Integer, Enumeration)."""
    def text(v):
        return str(v).lower() if isinstance(v, bool) else str(v)
    entries = "".join(f"<ssc:MapEntry{_attrs(source=text(s), target=text(t))}/>\n"
                      for s, t in pairs)
    return f"<ssc:{kind}MappingTransformation>\n{entries}</ssc:{kind}MappingTransformation>\n"


def parameter_mapping(*entries: str, version: str = "1.0", root: bool = False) -> str:
    """``<ssm:ParameterMapping>``; ``root=True`` adds the declaration and namespaces."""
    head = '<?xml version="1.0" encoding="UTF-8"?>\n' if root else ""
    ns = f" {NAMESPACES}" if root else ""
    return (f"{head}<ssm:ParameterMapping{ns}{_attrs(version=version)}>\n{''.join(entries)}"
            f"</ssm:ParameterMapping>\n")


def binding(values: str | None = None, source: str | None = None, prefix: str | None = None,
            mapping: str | None = None, mapping_source: str | None = None) -> str:
    """``<ssd:ParameterBinding>`` with inline ``values`` (a ParameterSet) or a ``source``."""
    body = f"<ssd:ParameterValues>\n{values}</ssd:ParameterValues>\n" if values else ""
    if mapping is not None or mapping_source is not None:
        body += (f"<ssd:ParameterMapping{_attrs(source=mapping_source)}>\n{mapping or ''}"
                 f"</ssd:ParameterMapping>\n")
    return (f"<ssd:ParameterBinding{_attrs(source=source, prefix=prefix)}>\n{body}"
            f"</ssd:ParameterBinding>\n")


def bindings(*items: str) -> str:
    """``<ssd:ParameterBindings>`` around :func:`binding` strings."""
    return "<ssd:ParameterBindings>\n" + "".join(items) + "</ssd:ParameterBindings>\n" \
        if items else ""


def component(name: str, source: str, *conns: str, params: str = "",
              implementation: str | None = None, type_: str | None = None) -> str:
    """``<ssd:Component>`` with connectors (strings from :func:`connector`) and bindings."""
    attrs = _attrs(name=name, source=source, type=type_, implementation=implementation)
    return f"<ssd:Component{attrs}>\n{connectors(*conns)}{params}</ssd:Component>\n"


def connection(start: str, end: str, transformation: str = "",
               suppress: bool | None = None) -> str:
    """``<ssd:Connection>`` from ``"elem.conn"`` to ``"elem.conn"``; a bare ``"conn"`` is
    the system's own connector (no element attribute). Splits at the last dot."""
    def split(text):
        return text.rsplit(".", 1) if "." in text else (None, text)
    se, sc = split(start)
    ee, ec = split(end)
    sup = None if suppress is None else str(suppress).lower()
    attrs = _attrs(startElement=se, startConnector=sc, endElement=ee, endConnector=ec,
                   suppressUnitConversion=sup)
    if transformation:
        return f"<ssd:Connection{attrs}>\n{transformation}</ssd:Connection>\n"
    return f"<ssd:Connection{attrs}/>\n"


def system(name: str, elements: list[str], conns: list[str] | None = None,
           system_connectors: list[str] | None = None, params: str = "",
           annotations: str = "") -> str:
    """``<ssd:System>`` holding element strings, connections, connectors and bindings."""
    body = connectors(*(system_connectors or []))
    body += params
    if elements:
        body += "<ssd:Elements>\n" + "".join(elements) + "</ssd:Elements>\n"
    if conns:
        body += "<ssd:Connections>\n" + "".join(conns) + "</ssd:Connections>\n"
    body += annotations
    return f"<ssd:System{_attrs(name=name)}>\n{body}</ssd:System>\n"


def ssd(system_xml: str, name: str = "test", version: str = "1.0", unit_defs: str = "",
        start: float | None = None, stop: float | None = None,
        step_annotation: float | None = None, doctype: str = "") -> str:
    """A whole ``.ssd`` document."""
    units_block = f"<ssd:Units>\n{unit_defs}</ssd:Units>\n" if unit_defs else ""
    exp = ""
    if start is not None or stop is not None or step_annotation is not None:
        ann = ""
        if step_annotation is not None:
            ann = ('<ssd:Annotations>\n<ssc:Annotation type="org.example.master">\n'
                   f'<FixedStepMaster stepSize="{step_annotation}"/>\n'
                   '</ssc:Annotation>\n</ssd:Annotations>\n')
        exp = (f"<ssd:DefaultExperiment{_attrs(startTime=start, stopTime=stop)}>\n{ann}"
               f"</ssd:DefaultExperiment>\n")
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n{doctype}'
            f"<ssd:SystemStructureDescription {NAMESPACES}{_attrs(version=version, name=name)}>\n"
            f"{system_xml}{units_block}{exp}</ssd:SystemStructureDescription>\n")


def write_dir(root: Path, files: dict[str, str | bytes | Path]) -> Path:
    """Write a package folder: name -> text, bytes, or a file to copy."""
    root.mkdir(parents=True, exist_ok=True)
    for name, content in files.items():
        target = root / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, Path):
            shutil.copy(content, target)
        elif isinstance(content, bytes):
            target.write_bytes(content)
        else:
            target.write_text(content, encoding="utf-8")
    return root


def write_ssp(path: Path, files: dict[str, str | bytes | Path]) -> Path:
    """Pack an ``.ssp`` archive: name -> text, bytes, or a file to copy."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, content in files.items():
            if isinstance(content, Path):
                zf.write(content, name)
            else:
                zf.writestr(name, content)
    return path


def line_of(text: str, needle: str, occurrence: int = 1) -> int:
    """1-based line number of the ``occurrence``-th line of ``text`` containing ``needle``."""
    count = 0
    for number, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            count += 1
            if count == occurrence:
                return number
    raise ValueError(f"{needle!r} not found {occurrence} time(s)")


def copy_zip(src: Path, dst: Path, change) -> Path:
    """Copy the zip ``src`` (an FMU) to ``dst``, each entry's bytes through
    ``change(name, data)``: the bytes to write, or None to leave the entry out."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = change(item.filename, zin.read(item))
            if data is not None:
                zout.writestr(item, data)
    return dst
