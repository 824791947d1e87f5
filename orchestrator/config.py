"""The plain configuration that the loader returns and the execution is built from.

Description, algorithm and observation are separate (libcosim's split): the parser
and validator turn an SSP package into a :class:`SystemConfig`; nothing here knows
about SSP XML or about FMI calls. Systems are already flattened: every component is
an FMU instance, every connection joins two FMU variables, and parameter values are
final (the SSP precedence rules, mappings and unit conversions have been applied).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Location:
    """Where an element was declared, for error messages: ``file:line <element name="...">``."""

    file: str
    line: int | None = None
    element: str = ""

    def __str__(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}"
        return f"{where} <{self.element}>" if self.element else where


@dataclass(frozen=True)
class VariableRef:
    """A variable of one component instance: ``component.variable``."""

    component: str
    variable: str

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class Connection:
    """``end := factor * start + offset`` once per communication step.

    ``factor`` and ``offset`` combine the SSP LinearTransformation and the unit
    conversion between the two connectors' units (1 and 0 when there is neither).
    """

    start: VariableRef
    end: VariableRef
    factor: float = 1.0
    offset: float = 0.0
    location: Location | None = None
    #: Integer, Boolean (0/1) and Enumeration connections: the SSP MappingTransformations
    #: composed, source value -> value set; values it lacks pass unchanged. None: no map.
    mapping: dict[int, int] | None = None


@dataclass
class ComponentConfig:
    """One FMU instance.

    ``fmu`` is the absolute path of the FMU file (inside the extracted package);
    ``parameters`` maps FMU variable names to their final values (Python bool, int,
    float or str, of the variable's FMI type); ``overridden`` names those of them the
    user's overrides give (``--set``, ``--parameter-set``).
    """

    name: str
    fmu: Path
    parameters: dict[str, bool | int | float | str] = field(default_factory=dict)
    location: Location | None = None
    overridden: frozenset[str] = frozenset()


@dataclass
class Experiment:
    """Start and stop time in s; ``step_size`` is None when nothing fixed it."""

    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None


@dataclass
class SystemConfig:
    """A flattened, validated system, ready to be built.

    ``resources`` keeps the files the config points at alive (the loader puts the
    opened package there: for an ``.ssp`` archive, its temporary extraction folder);
    ``close()`` releases them. Without it the folder goes when the config is collected.
    """

    name: str
    components: dict[str, ComponentConfig]
    connections: list[Connection]
    experiment: Experiment
    source: str = ""
    resources: object | None = field(default=None, repr=False, compare=False)
    #: What the package asks for that the run ignores, as the SSP standard says (parameter
    #: names of its bindings that match no variable), one text each.
    warnings: list[str] = field(default_factory=list)
    #: Where the SSD places the components for a number of processes (its annotation
    #: :data:`orchestrator.ssd.PLACEMENT_ANNOTATION`): jobs -> component -> process.
    placements: dict[int, dict[str, int]] = field(default_factory=dict)

    def close(self) -> None:
        """Release ``resources`` (remove a temporary extraction folder)."""
        close = getattr(self.resources, "close", None)
        if close is not None:
            close()
        self.resources = None
