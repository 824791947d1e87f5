"""Resolve SSP ParameterBindings into final FMU parameter values.

The rules come from the normative documentation of ``ssd:ParameterBindings`` in the SSP
1.0 schema (``SystemStructureDescription.xsd``, shipped by fmpy):

* Names in a parameter source are relative to the element holding the binding. For a
  system, ``C.P`` names variable ``P`` of element ``C``, and a bare ``S`` names the
  system connector ``S`` (whose value then reaches the FMU variables that connector
  is connected to).
* ``prefix`` is prepended to every name of the source before name resolution and
  mapping (so a component's parameter set can be bound at system level with
  ``prefix="C."``).
* A ``ParameterMapping`` (inline or ``.ssm``) renames source names (``source`` ->
  ``target``) and transforms values; unit conversion comes before a
  LinearTransformation. Names without a mapping entry are used as they are.
* Within one element, later bindings override earlier ones; across levels, bindings
  at a higher level of the hierarchy override lower ones (system over subsystem over
  component).

A name of the package's bindings that matches no variable or connector is ignored, as the
standard says, and reported as a warning (``SystemConfig.warnings``): a parameter set may
serve several systems. A value of the wrong type, or a binding to a variable that may not
be set before initialization (FMI 2.0: variability ``constant``, or initial
``calculated``) is a validation problem; so is any name of the user's overrides that
matches nothing (most likely a typing error there).

Values are typed for the FMU variable: Real -> float, Integer and Enumeration -> int
(an SSV Enumeration names the item; the FMU's enumeration type gives its value),
Boolean -> bool, String -> str. A Real value with a unit is converted to the FMU
variable's unit.

Overrides (``orchestrator run --parameter-set FILE.ssv --set NAME=VALUE``): parameter sets
given by the user, outside the package, are applied as bindings of the top-level system
that rank above every binding of the package, later ones over earlier ones: first the
``.ssv`` files in order, then the single values of :func:`override_set`. Their names
are relative to the top-level system (``controller.Kc[1]``, ``sub.gain.k``), and they
are checked exactly like the package's bindings.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass

from fmpy.model_description import ModelVariable

from .config import Location
from .errors import SystemStructureError
from .ssd import (
    ComponentDef,
    LinearMap,
    MappingEntry,
    ParameterBindingDef,
    ParameterSet,
    ParameterValue,
    SystemDef,
    ValueMap,
    read_ssm,
    read_ssv,
)
from .units import UnitError, conversion
from .validate import (
    _MAPS_FOR,
    Flat,
    FlatComponent,
    Key,
    endpoint_name,
    fmi_type,
    trace,
    variable_unit,
)

Value = bool | int | float | str


@dataclass
class _Assignment:
    depth: int
    order: int
    value: Value
    location: Location
    description: str


def settable(var: ModelVariable) -> bool:
    """Whether FMI 2.0 allows setting ``var`` before initialization.

    Parameters
    ----------
    var : fmpy.model_description.ModelVariable

    Returns
    -------
    bool
        True for variability other than ``constant`` with causality ``parameter`` or
        ``input``, or with initial ``exact`` / ``approx`` (SSP 1.0, ParameterBinding).
    """
    if var.variability == "constant" or var.causality in ("independent",
                                                          "calculatedParameter"):
        return False
    return var.causality in ("parameter", "input") or var.initial in ("exact", "approx")


def _load(flat: Flat, binding: ParameterBindingDef, problems: list[str],
          ) -> tuple[ParameterSet | None, list[MappingEntry] | None]:
    values, mapping = binding.values, binding.mapping
    loc = binding.location
    for attr, reader in (("source", read_ssv), ("mapping_source", read_ssm)):
        uri = getattr(binding, attr)
        if not uri:
            continue
        if binding.source_base != "SSD":
            problems.append(f"{loc}: sourceBase {binding.source_base!r} is not supported "
                            f"(only 'SSD')")
            return None, None
        try:
            path = flat.package.resolve(uri)
        except ValueError as exc:
            problems.append(f"{loc}: {exc}")
            return None, None
        display = path.relative_to(flat.package.root).as_posix()
        if not path.is_file():
            problems.append(f"{loc}: {'parameter' if attr == 'source' else 'mapping'} file "
                            f"{uri!r} not found in the package"
                            f"{flat.package.missing_hint(uri)}")
            return None, None
        try:
            result = reader(path, display)
        except SystemStructureError as exc:
            problems.extend(exc.problems)
            return None, None
        if attr == "source":
            values = result
        else:
            mapping = result
    return values, mapping


def _mapped(t: ValueMap, var: ModelVariable, value: Value, before: bool) -> Value:
    """``value`` through the value map ``t`` for a parameter of ``var``'s type; raises
    ValueError with a reason.

    As on connections (SSP 1.0, SystemStructureCommon.xsd): a Boolean map applies to
    Boolean values, an Integer map to Integer and Enumeration values (an item by its
    value), an Enumeration map to Enumeration items by name. ``before``: the call made
    before the value is typed for the variable (an Enumeration map renames the item the
    parameter set names), else after it (the other maps, on the typed value).
    """
    kind = fmi_type(var)
    if t.kind not in _MAPS_FOR.get(kind, ()):
        fits = " and ".join(k for k, takes in _MAPS_FOR.items() if t.kind in takes)
        raise ValueError(f"{t.kind}MappingTransformation on {_a(kind)} parameter (it "
                         f"applies to {fits} values)")
    if before != (t.kind == "Enumeration"):
        return value
    result = t.entries.get(value, value)
    if kind == "Enumeration" and not before and var.declaredType is not None:
        items = {int(i.value) for i in var.declaredType.items}
        if result not in items:
            raise ValueError(f"the mapping takes {value!r} to {result!r}, the value of no "
                             f"item of {var.declaredType.name}")
    return result


def _did_you_mean(flat: Flat, name: str) -> str:
    """A hint for an override's ``name`` that matches nothing at the top level: it is a
    variable of some components (a component-relative name, as in a component's .ssv),
    or it is close to the full name of a variable or a top-level system connector (a
    typo), else the list of components."""
    owners = [c.name for c in flat.components.values() if name in c.variables]
    if owners:
        shown = " or ".join(f"{o}.{name}" for o in owners[:3])
        return f" (names are relative to the top-level system: {shown}?)"
    candidates = [f"{c}.{v}" for c, comp in flat.components.items() for v in comp.variables]
    candidates += list(flat.doc.system.connectors)
    close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.8)
    if close:
        return f" (did you mean {close[0]}?)"
    return f" (components: {', '.join(flat.components)})"


class _NoMatch(str):
    """The reason :func:`_targets` gives for a name that reaches no FMU variable: it
    matches nothing, or a system connector that no connection leads on to an FMU (a
    warning for a package's binding, not a problem)."""


_NO_MATCH = _NoMatch("no element or system connector of that name")


def _targets(flat: Flat, path: tuple, system: SystemDef, name: str,
             ) -> list[tuple[FlatComponent, str, tuple[float, float], str, str | None]] | str:
    """FMU variables a system-relative ``name`` designates, or a reason it designates none.

    Each target is ``(component, variable, affine map from routing, description, unit)``;
    ``unit`` is the one the routing's affine map converts from to the FMU variable's: the
    unit of the system connector the value enters by, else the first unit declared on
    the way (None for a direct name). A unit problem on the way is the reason.
    """
    if name in system.connectors:
        key: Key = ("s", path, name)
        found = []
        for end, affine, _edge, problems, maps, unit in trace(
                flat, key, system.connectors[name].unit):
            comp = flat.components.get(end[1])
            if maps:
                return (f"{_a(maps[0][0].kind)}MappingTransformation on the way from system "
                        f"connector {name!r} to {endpoint_name(end)} (not supported for parameter "
                        f"values)")
            if problems:
                return problems[0]
            if comp is not None:
                found.append((comp, end[2], affine, f"system connector {name!r}", unit))
        if not found:
            return _NoMatch(f"system connector {name!r} is connected to no FMU variable")
        return found
    best = None
    for element in system.elements:
        if name.startswith(element.name + ".") and (best is None
                                                    or len(element.name) > len(best.name)):
            best = element
    if best is None:
        return _NO_MATCH
    rest = name[len(best.name) + 1:]
    if isinstance(best, SystemDef):
        return _targets(flat, (*path, best.name), best, rest)
    full = ".".join((*path, best.name))
    return [(flat.components[full], rest, (1.0, 0.0), "", None)]


def _convert(flat: Flat, comp: FlatComponent, var: ModelVariable, pv_value: Value,
             pv_type: str, unit: str | None, pset: ParameterSet, suppress: bool,
             to_unit: str | None = None) -> Value:
    """Type ``pv_value`` for ``var`` and convert its unit to ``to_unit`` (default the
    variable's own); raises ValueError with a reason.

    ``pv_type`` None: a value of :func:`override_set`, typed here for ``var``."""
    target = fmi_type(var)
    if pv_type is None:
        pv_type, pv_value = _coerce(target, pv_value)
    if target == "Enumeration" and pv_type in ("Enumeration", "Integer"):
        items = var.declaredType.items if var.declaredType is not None else []
        listing = ", ".join(f"{i.name} = {i.value}" for i in items)
        if isinstance(pv_value, str):  # an item name (SSV Enumeration, text override)
            for item in items:
                if item.name == pv_value:
                    return int(item.value)
            try:
                pv_value = int(pv_value)
            except ValueError:
                raise ValueError(f"enumeration item {pv_value!r} is not one of: "
                                 f"{listing}") from None
        if items and pv_value not in {int(i.value) for i in items}:
            raise ValueError(f"{pv_value} is the value of no item of the enumeration "
                             f"({listing})")
        return pv_value
    if pv_type != target:
        raise ValueError(f"type mismatch: {pv_type} value for {_a(target)} variable")
    if target != "Real":
        return pv_value
    value = float(pv_value)
    to_unit = to_unit or variable_unit(var)
    if unit and not suppress:
        try:
            if unit == to_unit:  # no conversion, but one name must be one unit
                flat.unit(unit, comp, pset.units)
                return value
            return _converted(flat, comp, value, unit, to_unit, pset)
        except UnitError as exc:
            raise ValueError(str(exc)) from None
    return value


def _converted(flat: Flat, comp, value: float, unit: str, to_unit: str | None,
               pset: ParameterSet) -> float:
    """``value`` in ``unit`` converted to ``to_unit`` (see :func:`_convert`)."""
    u_from = flat.unit(unit, comp, pset.units)
    if not to_unit:
        # Nothing to convert to: a defined unit that scales (N.mm) is refused, else
        # 200 N.mm would silently pass for 200 N.m, and so is a name nothing defines,
        # whose scale is unknown; one of factor 1 and offset 0, or the undefined "1"
        # (dimensionless, as other tools write it), is taken as is.
        if u_from is None and unit != "1":
            raise ValueError(f"unit {unit!r} is not defined (neither in the parameter set, "
                             "the SSD <Units> nor the FMU's UnitDefinitions), and the "
                             "variable declares no unit to convert it to: give the value "
                             "in the FMU's own unit without a unit attribute")
        if u_from is not None and (u_from.factor, u_from.offset) != (1.0, 0.0):
            raise ValueError(f"the value is in {unit!r} ({u_from.describe()}), but the "
                             "variable declares no unit to convert it to: give the value in "
                             "the FMU's own "
                             "unit without a unit attribute, or declare the unit on the "
                             "component's connector")
        return value
    u_to = flat.unit(to_unit, comp, pset.units)
    missing = [n for n, u in ((unit, u_from), (to_unit, u_to)) if u is None]
    if missing:
        raise ValueError(f"unit {missing[0]!r} is not defined (neither in the parameter "
                         f"set, the SSD <Units> nor the FMU's UnitDefinitions)")
    try:
        a, b = conversion(u_from, u_to)
    except UnitError as exc:
        raise ValueError(f"incompatible units: {exc}") from None
    value = a * value + b
    return value


#: Range of an fmi2Integer (a C int).
INT_RANGE = (-2 ** 31, 2 ** 31 - 1)


def _a(word: str) -> str:
    return f"an {word}" if word[0] in "AEIOU" else f"a {word}"


def _coerce(target: str, value: object) -> tuple[str, Value]:
    """An override's value (a Python value, or text from the command line) as
    a value of FMI type ``target``: ``(type, value)``; raises ValueError with a reason.
    An Enumeration given as text stays text: :func:`_convert` looks its item up."""
    text = value.strip() if isinstance(value, str) else None
    if target == "String":
        return target, str(value)
    if target == "Boolean":
        if isinstance(value, bool):
            return target, value
        if isinstance(value, int) and value in (0, 1):
            return target, bool(value)
        if text is not None and text.lower() in ("true", "false", "1", "0"):
            return target, text.lower() in ("true", "1")
        raise ValueError(f"{value!r} is not a Boolean (true, false, 1 or 0)")
    if isinstance(value, bool):
        raise ValueError(f"a Boolean value for {_a(target)} variable")
    if target == "Real":
        try:
            number = float(value)
        except (TypeError, ValueError):
            hint = ""
            if text and len(text.split()) == 2:  # "0.7 N.s/mm": a number and a unit
                hint = ("; a value given here is in the variable's unit, one with its own "
                        "unit goes in an .ssv file (<ssv:Real value=... unit=...>)")
            raise ValueError(f"{value!r} is not a number (Real variable){hint}") from None
        if not math.isfinite(number):
            raise ValueError(f"{value!r} is not a finite number")
        return target, number
    if target == "Enumeration" and text is not None:
        return target, text
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    try:
        integer = int(text) if text is not None else value if isinstance(value, int) else None
    except ValueError:
        integer = None
    if integer is None:
        raise ValueError(f"{value!r} is not an integer ({target} variable)")
    if not INT_RANGE[0] <= integer <= INT_RANGE[1]:
        raise ValueError(f"{integer} is outside the range of a 32-bit fmi2Integer")
    return target, integer


def override_set(values: dict[str, object]) -> ParameterSet:
    """A parameter set of single values, ``{"controller.Kc[1]": 0.002, ...}``: names
    relative to the top-level system, values typed for the FMU variable they reach
    (text as on the command line, or Python values), in the unit of what they name: the
    FMU variable's own, or a system connector's."""
    params = []
    for name, value in values.items():
        if hasattr(value, "item") and not isinstance(value, str):
            value = value.item()  # a numpy scalar: its Python value, shown as such
        shown = value if isinstance(value, str) else repr(value)
        params.append(ParameterValue(name, None, value, None,
                                     Location(f"override {name}={shown}")))
    return ParameterSet(params, {}, Location("overrides"))


def _check_mapping(flat: Flat, mapping: Sequence, names: set[str]) -> None:
    """Warn about MappingEntries that do nothing or undo one another: a source that names
    no parameter of the set (a misspelling: the value goes in unmapped under its own
    name), and two of one target (the later value wins)."""
    targets: dict[str, object] = {}
    for e in mapping:
        if e.source not in names:
            flat.warnings.append(f"{e.location}: MappingEntry source {e.source!r} names no "
                                 "parameter of the parameter set it maps: the entry is "
                                 "ignored")
        elif e.target in targets:
            flat.warnings.append(f"{e.location}: MappingEntry target {e.target!r} is also "
                                 f"the target of the entry at {targets[e.target]}: the "
                                 "later value wins")
        else:
            targets[e.target] = e.location


def _bind(flat: Flat, element: ComponentDef | SystemDef, path: tuple, depth: int,
          assignments: dict[tuple[str, str], _Assignment], counter: list[int],
          problems: list[str], bindings: list[ParameterBindingDef] | None = None) -> None:
    for binding in element.bindings if bindings is None else bindings:
        pset, mapping = _load(flat, binding, problems)
        if pset is None:
            continue
        # A MappingEntry names one source and one target; a source may feed several.
        entries: dict[str, list] = {}
        for e in mapping or []:
            entries.setdefault(e.source, []).append(e)
        _check_mapping(flat, mapping or [], {binding.prefix + v.name for v in pset.parameters})
        # One pass per parameter value and MappingEntry of its name (one without any).
        for pv, entry in ((v, e) for v in pset.parameters
                          for e in entries.get(binding.prefix + v.name) or [None]):
            name = binding.prefix + pv.name
            value: Value = pv.value
            suppress = False
            if entry is not None:
                name = entry.target
                suppress = entry.suppress_unit_conversion
            t = entry.transformation if entry is not None else None
            where = pv.location
            if isinstance(element, ComponentDef):
                full = ".".join(path)
                comp = flat.components[full]
                targets: list | str = [(comp, name, (1.0, 0.0), "", None)]
            else:
                targets = _targets(flat, path, element, name)
            if isinstance(targets, str):
                scope = ".".join(path) or element.name
                if depth < 0:  # an override: names are the user's, not a binding's
                    problems.append(f"{where}: {name!r}: {targets} in system {scope!r}"
                                    f"{_did_you_mean(flat, name)}")
                elif isinstance(targets, _NoMatch):
                    reason = ("matches no element or system connector"
                              if targets is _NO_MATCH else f"reaches no FMU: {targets}")
                    flat.warnings.append(f"{where}: parameter {name!r} bound at {scope!r} "
                                         f"{reason}: the binding of it is ignored")
                else:
                    problems.append(f"{where}: parameter {name!r} bound at {scope!r}: "
                                    f"{targets}")
                continue
            for comp, var_name, route, via, via_unit in targets:
                if comp.md is None:
                    continue
                var = comp.variables.get(var_name)
                label = f"{comp.name}.{var_name}"
                if var is None:
                    if depth < 0:
                        elements = [v for v in comp.variables if v.startswith(var_name + "[")]
                        hint = (f" (it has {elements[0]} ... {elements[-1]})" if elements
                                else "")
                        problems.append(f"{where}: {comp.name} ({comp.definition.source}) "
                                        f"has no variable {var_name!r}{hint}")
                    else:
                        flat.warnings.append(f"{where}: {label}: {comp.definition.source!r} "
                                             f"has no variable {var_name!r}: the binding "
                                             f"of it is ignored")
                    continue
                if not settable(var):
                    problems.append(f"{where}: {label}: parameter binding to a "
                                    f"{var.causality!r} variable with initial "
                                    f"{var.initial!r} and variability {var.variability!r}, "
                                    f"which cannot be set before initialization")
                    continue
                # A direct name is in the FMU variable's unit; for a variable without one,
                # in the unit its component connector declares (as its connections are).
                connector = comp.definition.connectors.get(var_name)
                to_unit = via_unit or variable_unit(var) or (
                    connector.unit if connector is not None else None)
                try:
                    mapped = value
                    if isinstance(t, ValueMap):
                        mapped = _mapped(t, var, value, before=True)
                    final = _convert(flat, comp, var, mapped, pv.type, pv.unit, pset,
                                     suppress, to_unit)
                    if isinstance(t, ValueMap):
                        final = _mapped(t, var, final, before=False)
                except ValueError as exc:
                    problems.append(f"{where}: {label}: {exc}")
                    continue
                if isinstance(t, LinearMap) or route != (1.0, 0.0):
                    if fmi_type(var) != "Real":
                        problems.append(f"{where}: {label}: a LinearTransformation applies "
                                        f"to Real values only")
                        continue
                    f, o = (t.factor, t.offset) if isinstance(t, LinearMap) else (1.0, 0.0)
                    final = route[0] * (f * final + o) + route[1]
                counter[0] += 1
                key = (comp.name, var_name)
                new = _Assignment(depth, counter[0], final, where, via)
                old = assignments.get(key)
                if old is None or depth < old.depth or (depth == old.depth
                                                        and new.order > old.order):
                    assignments[key] = new


def _walk(flat: Flat, system: SystemDef, path: tuple, depth: int,
          assignments: dict, counter: list[int], problems: list[str]) -> None:
    _bind(flat, system, path, depth, assignments, counter, problems)
    for element in system.elements:
        child = (*path, element.name)
        if isinstance(element, SystemDef):
            _walk(flat, element, child, depth + 1, assignments, counter, problems)
        else:
            _bind(flat, element, child, depth + 1, assignments, counter, problems)


def resolve_parameters(flat: Flat, overrides: list[ParameterSet] | tuple = (),
                       connected: dict[tuple[str, str], str] | None = None,
                       ) -> tuple[dict[str, dict[str, Value]], list[str], list[str]]:
    """Final parameter values of every component, by the SSP precedence rules.

    Parameters
    ----------
    flat : Flat
        The flattened system (components with model descriptions).
    overrides : list of ParameterSet
        The user's parameter sets, above every binding of the package, later over
        earlier (module docstring).
    connected : dict, optional
        ``(component, input)`` -> the source a connection feeds it from: an override of
        such an input is a problem (the connection sets it at initialization), a binding
        of the package a warning in ``flat.warnings``.

    Returns
    -------
    values : dict of str to dict of str to value
        Component name -> FMU variable name -> final typed value.
    problems : list of str
        Every problem of the package's bindings (unknown names, types, units,
        unreadable sources).
    override_problems : list of str
        Every problem of ``overrides`` (aliases bound by both: with the overrides).
    """
    assignments: dict[tuple[str, str], _Assignment] = {}
    problems: list[str] = []
    counter = [0]
    _walk(flat, flat.doc.system, (), 0, assignments, counter, problems)
    top = flat.doc.system
    override_problems: list[str] = []
    for pset in overrides:
        binding = ParameterBindingDef("", None, "SSD", pset, None, None, pset.location)
        _bind(flat, top, (), -1, assignments, counter, override_problems, [binding])
    flat.overridden = {key for key, a in assignments.items() if a.depth < 0}
    for (comp, var), a in assignments.items():
        outside = _outside_range(flat.components[comp].variables.get(var), a.value)
        if outside:
            flat.warnings.append(f"{a.location}: {comp}.{var} = {a.value!r} {outside}")
    for (comp, var), a in assignments.items():
        if (comp, var) not in (connected or {}):
            continue
        if a.depth < 0:
            override_problems.append(f"{a.location}: {comp}.{var} is an input connected from "
                                     f"{connected[(comp, var)]}, which sets it")
        else:
            flat.warnings.append(f"{a.location}: {comp}.{var} is an input connected from "
                                 f"{connected[(comp, var)]}, which sets it at "
                                 "initialization: the value bound here is not used")
    for depth, text in _alias_conflicts(flat, assignments):
        (override_problems if depth < 0 else problems).append(text)
    values: dict[str, dict[str, Value]] = {}
    for (comp, var), a in sorted(assignments.items(), key=lambda kv: kv[1].order):
        values.setdefault(comp, {})[var] = a.value
    return values, problems, override_problems


def _outside_range(var: ModelVariable | None, value: Value) -> str:
    """Why ``value`` is outside the ``min``/``max`` the FMU declares for ``var`` (or its
    declared type), else "". FMI 2.0 (2.2.7): the range the FMU is designed to work in;
    the FMU may refuse a value outside it, at initialization at the latest."""
    if var is None or isinstance(value, (bool, str)) or fmi_type(var) not in ("Real",
                                                                                "Integer"):
        return ""
    bounds = []
    for attr in ("min", "max"):
        text = getattr(var, attr, None)
        if text is None and var.declaredType is not None:
            text = getattr(var.declaredType, attr, None)
        try:
            bounds.append(None if text is None else float(text))
        except ValueError:
            bounds.append(None)
    low, high = bounds
    if low is not None and value < low:
        return f"is below the min = {low!r} its FMU declares"
    if high is not None and value > high:
        return f"is above the max = {high!r} its FMU declares"
    return ""


def _same(a: Value, b: Value) -> bool:
    """Equal values; Reals within rounding (a value converted from mm and one given in m)."""
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def _alias_conflicts(flat: Flat, assignments: dict[tuple[str, str], _Assignment],
                     ) -> list[tuple[int, str]]:
    """Two variables of one FMU with the same type and valueReference are aliases (FMI 2.0,
    2.2.7): they hold one value. Bindings at one rank (the same level of the hierarchy,
    or the overrides) giving them different values contradict each other, as the later
    would silently win; a binding of higher rank wins over its aliases' lower ones, as
    over its own (their values become its value). Returns ``(rank, problem)`` pairs."""
    groups: dict[tuple[str, str, int], list[tuple[str, _Assignment]]] = {}
    for (comp, var), a in sorted(assignments.items(), key=lambda kv: kv[1].order):
        variable = flat.components[comp].variables.get(var)
        if variable is not None:
            kind = "Integer" if variable.type == "Enumeration" else variable.type
            groups.setdefault((comp, kind, variable.valueReference), []).append((var, a))
    problems = []
    for (comp, kind, vr), members in groups.items():
        top = min(a.depth for _, a in members)
        ranked = [(var, a) for var, a in members if a.depth == top]
        first_var, first = ranked[0]
        for var, a in ranked[1:]:
            if not _same(first.value, a.value):
                problems.append((top, f"{a.location}: {comp}.{var} = {a.value!r} contradicts "
                                      f"{comp}.{first_var} = {first.value!r} "
                                      f"({first.location}): both are the {kind} with "
                                      f"valueReference {vr} (aliases)"))
        for _, a in members:
            if a.depth > top:
                a.value = first.value
    return problems
