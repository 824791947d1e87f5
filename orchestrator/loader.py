"""Load an SSP package into a validated :class:`SystemConfig`: open -> parse -> validate.

Experiment rule (documented for ``orchestrator run``): start time is the SSD
``DefaultExperiment startTime``, else 0 s; stop time is its ``stopTime``, else None;
step size is the ``stepSize`` of a ``FixedStepMaster`` (or OSP's ``baseStepSize``) in
an annotation of the ``DefaultExperiment`` (else of the top-level ``System``), else the
smallest ``DefaultExperiment stepSize`` of the FMUs, else None. The command line
overrides all three.

The returned configuration points at FMU files inside the package. For an ``.ssp``
archive they live in a temporary extraction folder kept alive by the configuration
(``config.resources``) until ``config.close()`` or garbage collection, unless the
caller passes ``workdir`` (then the caller owns that folder).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

from .build import parse_start
from .config import Experiment, SystemConfig
from .errors import SspWarning, SystemStructureError
from .package import Limits, Package, open_package
from .parameters import override_set, resolve_parameters
from .ssd import ParameterSet, read_ssd, read_ssv
from .validate import (
    build_config,
    connections,
    flatten,
    model_description,
    parameter_routes,
    variable_unit,
)


def _experiment(doc, flat) -> Experiment:
    """The SSD's experiment; without an SSD step size, the smallest FMU DefaultExperiment
    stepSize that is a positive number of s (an FMU's other values are passed over: an
    explicit step size may still be given)."""
    exp = doc.experiment
    step = exp.step_size
    if step is None:
        steps = []
        for comp in flat.components.values():
            de = comp.md.defaultExperiment if comp.md is not None else None
            if de is not None and de.stepSize is not None:
                value = float(de.stepSize)
                if math.isfinite(value) and value > 0.0:
                    steps.append(value)
        step = min(steps) if steps else None
    start = exp.start_time if exp.start_time is not None else 0.0
    return Experiment(start, exp.stop_time, step)


def _problems(flat, extra: list[str]) -> list[str]:
    ordered = sorted(flat.problems, key=lambda p: p[0])
    seen: set[str] = set()
    result = []
    for text in [t for _, t in ordered] + extra:
        if text not in seen:
            seen.add(text)
            result.append(text)
    return result


def read_overrides(parameter_sets: Sequence[str | os.PathLike] = (),
                   parameters: Mapping[str, object] | None = None,
                   ) -> tuple[list[ParameterSet], list[str]]:
    """The user's parameter overrides (:mod:`orchestrator.parameters`): each ``.ssv`` file
    read and schema-checked (named as given), then the single ``parameters`` values.

    Returns
    -------
    (parameter sets, problems)
        The problems of unreadable or invalid files, for :func:`load_package` to report
        together with the rest.
    """
    sets, problems = [], []
    for file in parameter_sets:
        try:
            sets.append(read_ssv(Path(file), os.fspath(file)))
        except SystemStructureError as exc:
            problems.extend(exc.problems)
    if parameters:
        sets.append(override_set(dict(parameters)))
    return sets, problems


def load_package(package: Package, ssd: str | None = None,
                 overrides: Sequence[ParameterSet] = (),
                 override_problems: Sequence[str] = ()) -> SystemConfig:
    """Parse and validate one SSD of an already opened package.

    Parameters
    ----------
    package : Package
        The opened package; the caller keeps it open while the config is used.
    ssd : str, optional
        SSD file name at the package root; ``SystemStructure.ssd`` by default.
    overrides : sequence of ParameterSet
        The user's parameter overrides (:func:`read_overrides`), above every binding
        of the package.
    override_problems : sequence of str
        Problems :func:`read_overrides` found, reported with the others.

    Returns
    -------
    SystemConfig
        Flattened and validated; ``resources`` is not set.

    Raises
    ------
    PackageError
        If there is no such SSD.
    SystemStructureError
        With every problem found (schema, structure, FMUs, parameters, units).
    """
    path = package.ssd_path(ssd)
    try:
        doc = read_ssd(path, path.name)
    except SystemStructureError as exc:  # name the package too, as below
        raise SystemStructureError(exc.problems, f"{package.source} ({path.name})") from None
    flat = flatten(doc, package)
    conns = connections(flat)
    routes = parameter_routes(flat)
    fed = {(c.end.component, c.end.variable): str(c.start) for c in conns}
    values, param_problems, own = resolve_parameters(flat, list(overrides), fed)
    problems = _problems(flat, routes + param_problems)
    wrong = [*override_problems, *own]
    if problems or wrong:
        what = ("the system structure and the parameter overrides" if problems and wrong
                else "the system structure" if problems else "the parameter overrides")
        raise SystemStructureError(problems + wrong, f"{package.source} ({path.name})", what)
    experiment = _experiment(doc, flat)
    config = build_config(flat, conns, values, experiment)
    for text in config.warnings[:MAX_WARNINGS]:
        warnings.warn(text, SspWarning, stacklevel=2)
    if len(config.warnings) > MAX_WARNINGS:
        warnings.warn(f"... and {len(config.warnings) - MAX_WARNINGS} more (all in "
                      f"SystemConfig.warnings)", SspWarning, stacklevel=2)
    return config


#: SspWarnings issued per load; the rest are counted (a package may bind thousands of
#: names that match nothing).
MAX_WARNINGS = 20


def load(path: str | os.PathLike, ssd: str | None = None,
         workdir: str | os.PathLike | None = None, limits: Limits | None = None,
         parameter_sets: Sequence[str | os.PathLike] = (),
         parameters: Mapping[str, object] | None = None) -> SystemConfig:
    """Open, parse and validate an SSP package.

    Parameters
    ----------
    path : str or PathLike
        ``.ssp`` archive, unpacked package folder, or a ``.ssd`` file.
    ssd : str, optional
        SSD file name inside the package (``SystemStructure.ssd`` by default).
    workdir : str or PathLike, optional
        Folder to extract an archive into (the caller owns and removes it).
    limits : Limits, optional
        Zip-bomb limits of the extraction.
    parameter_sets : sequence of path
        ``.ssv`` files outside the package whose values override the package's
        bindings, later files over earlier ones; names relative to the top-level
        system (``controller.Kc[1]``).
    parameters : mapping of str to value, optional
        Single values overriding everything else, ``{"controller.Kc[1]": 0.002}``, in
        the unit of what they name (the FMU variable's, or a system connector's); text
        is read as the variable's type.

    Returns
    -------
    SystemConfig
        Fully validated: connections with combined factor/offset, final parameters,
        experiment filled per the module's rule. ``config.resources`` keeps a
        temporary extraction alive; ``config.close()`` removes it.

    Raises
    ------
    PackageError
        Unusable or unsafe package, or no such SSD.
    SystemStructureError
        Every problem of the system structure, together.
    """
    overrides, problems = read_overrides(parameter_sets, parameters)
    package = open_package(path, workdir=workdir, limits=limits)
    try:
        config = load_package(package, ssd, overrides, problems)
    except BaseException:
        package.close()
        raise
    config.resources = package
    return config


def info(path: str | os.PathLike, ssd: str | None = None,
         parameter_sets: Sequence[str | os.PathLike] = (),
         parameters: Mapping[str, object] | None = None) -> dict:
    """Describe a package for ``orchestrator info``: SSDs, components, connections,
    parameters and experiment of the selected SSD.

    Parameters
    ----------
    path : str or PathLike
        As for :func:`load`.
    ssd, parameter_sets, parameters
        As for :func:`load`.

    Returns
    -------
    dict
        ``{"source", "ssd_files", "name", "experiment": {...}, "components":
        {name: {"fmu", "parameters", "defaults", "units", "order", "overridden",
        "same", "bound", "outputs"}},
        "connections": [str, ...]}``;
        FMU paths relative to the package; ``parameters``: the values the bindings and
        overrides give, ``defaults``: the start values of the FMU's other parameters,
        ``units``: the FMU unit of each of these that has one (not "1"), ``order``:
        their names in the FMU's order, ``overridden``: for each value the overrides
        changed, the one the package alone gives (its binding, else the FMU's start
        value), ``same``: the names an override gives the value the package gives
        already, ``bound``: the names the package's own bindings give a value,
        ``outputs``: the unit of each output, the columns a run records ("" for none).

    Raises
    ------
    PackageError, SystemStructureError
        As for :func:`load`.
    """
    overrides, problems = read_overrides(parameter_sets, parameters)
    with open_package(path) as package:
        config = load_package(package, ssd, overrides, problems)
        alone = None
        if overrides:  # what the package gives without them (its warnings said once)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SspWarning)
                alone = load_package(package, ssd)
        components = {}
        for name, c in config.components.items():
            variables = model_description(c.fmu).modelVariables
            listed = [v for v in variables
                      if v.name in c.parameters or v.causality == "parameter"]
            units = {v.name: variable_unit(v) for v in listed}
            starts = {v.name: parse_start("Integer" if v.type == "Enumeration" else v.type,
                                          v.start) for v in listed}
            given = {} if alone is None else alone.components[name].parameters
            components[name] = {
                "fmu": c.fmu.relative_to(package.root).as_posix(),
                "parameters": {v.name: c.parameters[v.name] for v in listed
                               if v.name in c.parameters},
                "defaults": {k: v for k, v in starts.items() if k not in c.parameters},
                "units": {k: u for k, u in units.items() if u and u != "1"},
                "order": [v.name for v in listed],
                "overridden": {} if alone is None else {
                    k: given.get(k, starts[k]) for k, v in c.parameters.items()
                    if k in starts and not _same(v, given.get(k, starts[k]))},
                "same": sorted(k for k in c.overridden if k in starts
                               and _same(c.parameters[k], given.get(k, starts[k]))),
                "bound": sorted(c.parameters if alone is None else given),
                "outputs": {v.name: variable_unit(v) or "" for v in variables
                            if v.causality == "output"}}
        conns = []
        for c in config.connections:
            text = f"{c.start} -> {c.end}"
            if (c.factor, c.offset) != (1.0, 0.0):
                text += f" (x {c.factor:.12g} + {c.offset:.12g})"
            if c.mapping:
                pairs = ", ".join(f"{k} -> {v}" for k, v in c.mapping.items())
                text += f" (values mapped: {pairs})"
            conns.append(text)
        return {
            "source": package.source,
            "ssd_files": list(package.ssd_files),
            "name": config.name,
            "experiment": {"start_time": config.experiment.start_time,
                           "stop_time": config.experiment.stop_time,
                           "step_size": config.experiment.step_size},
            "components": components,
            "connections": conns,
        }


def _outputs_text(outputs: dict[str, str]) -> str:
    """Outputs and their units, the elements of a vector in runs of one unit:
    ``q[1..6] rad, F_sensor[1..3] N, F_sensor[4..6] N.m, quat[1..4]``."""
    runs: list[list] = []  # [base, first index, last index, unit]; index None: a scalar
    for name, unit in outputs.items():
        base, bracket, rest = name.partition("[")
        index = int(rest[:-1]) if bracket and rest[:-1].isdigit() and rest.endswith("]") \
            else None
        last = runs[-1] if runs else None
        if (index is not None and last is not None and last[0] == base
                and last[2] == index - 1 and last[3] == unit):
            last[2] = index
        else:
            runs.append([base if index is not None else name, index, index, unit])
    parts = []
    for base, first, last, unit in runs:
        label = base if first is None else (f"{base}[{first}]" if first == last
                                            else f"{base}[{first}..{last}]")
        parts.append(f"{label} {unit}" if unit else label)
    return ", ".join(parts)


def _same(a, b) -> bool:
    """Equal values, two NaNs included."""
    return a == b or (a != a and b != b)


def format_info(description: dict) -> str:
    """Plain-text rendering of :func:`info` for the terminal."""
    exp = description["experiment"]
    lines = [f"{description['source']}: system {description['name']!r}",
             f"SSD files: {', '.join(description['ssd_files'])}",
             f"experiment: start {exp['start_time']:g} s, stop "
             f"{'-' if exp['stop_time'] is None else format(exp['stop_time'], 'g') + ' s'}, "
             f"step {'-' if exp['step_size'] is None else format(exp['step_size'], 'g') + ' s'}",
             f"components ({len(description['components'])}):"]
    for name, c in description["components"].items():
        lines.append(f"  {name}: {c['fmu']}")
        units, bound, defaults = c.get("units", {}), c["parameters"], c.get("defaults", {})
        overridden, packaged = c.get("overridden", {}), set(c.get("bound", ()))
        same = set(c.get("same", ()))
        for var in c.get("order", [*bound, *defaults]):
            value = bound[var] if var in bound else defaults[var]
            note = ("  (FMU start value)" if var not in bound else
                    "  (override; the package gives the same)"
                    if var in same and var in packaged else
                    "  (override; the FMU start value is the same)" if var in same else
                    f"  (override; the package gives {overridden[var]!r})"
                    if var in overridden and var in packaged else
                    f"  (override; the FMU start value is {overridden[var]!r})"
                    if var in overridden else "")
            lines.append(f"    {var} = {value!r}" + (f" {units[var]}" if var in units else "")
                         + note)
        if c.get("outputs"):
            lines.append(f"    outputs: {_outputs_text(c['outputs'])}")
    lines.append(f"connections ({len(description['connections'])}):")
    lines.extend(f"  {c}" for c in description["connections"])
    return "\n".join(lines)
