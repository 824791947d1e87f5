"""SSP units: SI base-unit exponents with factor and offset, and conversions between them.

An SSP unit (``ssc:Unit`` with ``ssc:BaseUnit kg m s A K mol cd rad factor offset``,
SSP 1.0 section 5.3.3, the same model as FMI 2.0 ``UnitDefinitions``) says that a value
``v`` in that unit is ``factor*v + offset`` in SI base units. Two units are compatible
when their eight exponents agree; the value ``v_a`` in unit ``a`` is then
``v_b = (factor_a*v_a + offset_a - offset_b) / factor_b`` in unit ``b``.

Transformations compose as SSP says (``ssc:LinearTransformation`` documentation): the
unit conversion comes first, the linear transformation is applied to the converted
value, ``end = factor_lt * convert(start) + offset_lt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class Unit:
    """One SSP/FMI unit definition.

    Attributes
    ----------
    name : str
        Unit name as written in the files (``mm``, ``N.m``).
    exponents : tuple of int
        Exponents of ``kg m s A K mol cd rad``, in that order.
    factor, offset : float
        ``SI value = factor * value + offset``.
    base : bool
        False for an FMU unit defined without a ``BaseUnit`` (FMI 2.0 allows it): a name
        only, whose relation to any other unit is unknown.
    """

    name: str
    exponents: tuple[int, int, int, int, int, int, int, int] = (0,) * 8
    factor: float = 1.0
    offset: float = 0.0
    base: bool = True

    def same_as(self, other: Unit) -> bool:
        """The same quantity and scale as ``other`` (the names may differ), to the digits
        files write: ``deg`` as 0.0174532925199433 or as pi/180 to 17 digits is one unit."""
        return self.exponents == other.exponents and all(
            math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
            for a, b in ((self.factor, other.factor), (self.offset, other.offset)))

    def describe(self) -> str:
        """``SI value = 1 x value + 273.15 (K)``, each number to all its digits; ``no
        BaseUnit`` for a name only."""
        if not self.base:
            return "no BaseUnit"
        factor, offset = (repr(x).removesuffix(".0") for x in (self.factor, self.offset))
        return f"SI value = {factor} x value + {offset} ({self.dimension()})"

    def dimension(self) -> str:
        """The exponents as text, e.g. ``kg.m.s-2``; ``1`` for a dimensionless unit."""
        terms = [b if e == 1 else f"{b}{e}" for b, e in zip(BASE_UNITS, self.exponents,
                                                            strict=True) if e]
        return ".".join(terms) or "1"


class UnitError(ValueError):
    """Two units cannot be converted into one another, or a unit is unknown."""


def unit_from_attributes(name: str, attributes: dict[str, str]) -> Unit:
    """Build a :class:`Unit` from the attributes of a ``BaseUnit`` element.

    Parameters
    ----------
    name : str
        The unit's name.
    attributes : dict of str to str
        ``BaseUnit`` attributes; absent exponents are 0, factor 1, offset 0.

    Returns
    -------
    Unit

    Raises
    ------
    UnitError
        If an exponent is not an integer or factor/offset not a finite number (or factor 0).
    """
    try:
        exponents = tuple(int(attributes.get(b, "0")) for b in BASE_UNITS)
        factor = float(attributes.get("factor", "1"))
        offset = float(attributes.get("offset", "0"))
    except ValueError as exc:
        raise UnitError(f"unit {name!r}: bad BaseUnit attribute ({exc})") from None
    if not (math.isfinite(factor) and math.isfinite(offset)):
        raise UnitError(f"unit {name!r}: BaseUnit factor {factor} and offset {offset} must "
                        "be finite numbers")
    if factor == 0.0:
        raise UnitError(f"unit {name!r}: BaseUnit factor is 0")
    return Unit(name, exponents, factor, offset)  # type: ignore[arg-type]


def conversion(source: Unit, target: Unit) -> tuple[float, float]:
    """Affine map ``v_target = a * v_source + b`` between two compatible units.

    Parameters
    ----------
    source, target : Unit
        The units of the value before and after.

    Returns
    -------
    tuple of float
        ``(a, b)``; ``(1.0, 0.0)`` for identical definitions.

    Raises
    ------
    UnitError
        If the base-unit exponents differ (e.g. ``m`` and ``s``), or one of two differently
        named units has no ``BaseUnit`` (``mm`` defined by name only is not known to be
        1e-3 ``m``).
    """
    if not (source.base and target.base) and source.name != target.name:
        bare = source if not source.base else target
        raise UnitError(f"unit {bare.name!r} is defined without a BaseUnit, so how "
                        f"{source.name!r} converts to {target.name!r} is unknown (define "
                        "both in the SSD <Units>)")
    if source.exponents != target.exponents:
        raise UnitError(f"unit {source.name!r} ({source.dimension()}) cannot be converted to "
                        f"{target.name!r} ({target.dimension()})")
    a = source.factor / target.factor
    b = (source.offset - target.offset) / target.factor
    return a, b


def compose(first: tuple[float, float], then: tuple[float, float]) -> tuple[float, float]:
    """Compose two affine maps: ``then(first(v))``.

    Parameters
    ----------
    first, then : tuple of float
        ``(factor, offset)`` pairs; ``first`` is applied first.

    Returns
    -------
    tuple of float
        ``(then_f * first_f, then_f * first_o + then_o)``.
    """
    return then[0] * first[0], then[0] * first[1] + then[1]
