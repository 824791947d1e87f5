"""The gather of a component's inputs from the value buffer (master and worker processes).

A connection's value goes from its source's slot in the value buffer of its type to the
destination's slot in the input buffer: ``np.take`` of the source slots, then the
connection's linear transformation (``factor * value + offset``, SSP
LinearTransformation and unit conversion) and its value map (SSP MappingTransformation),
where it has them. The master builds these for its own components; with workers
(:mod:`orchestrator.parallel`) each worker builds those of its components from the same
:class:`GatherSpec`, on its view of the shared buffers.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import NamedTuple

import numpy as np

from orchestrator.native import NativeGather

__all__ = ["GatherSpec", "gather_call", "sequence"]


class GatherSpec(NamedTuple):
    """What one gather copies: source slots, and the transformation of each connection.

    ``factor``/``offset`` are None when every connection is the identity, ``tables``
    (``(input index, {value: value})``) None when none is mapped.
    """

    src: tuple[int, ...]
    factor: tuple[float, ...] | None
    offset: tuple[float, ...] | None
    tables: tuple[tuple[int, dict[int, int]], ...] | None


def gather_call(values: np.ndarray, out: np.ndarray, spec: GatherSpec) -> Callable[[], None]:
    """A call filling ``out`` (the inputs) from ``values`` (the value buffer) by ``spec``."""
    index = np.array(spec.src, dtype=np.intp)
    # float64 whatever the connection holds (an int factor, a numpy float32): the values
    # numpy's promotion gave, and the C step reads doubles.
    factor = None if spec.factor is None else np.array(spec.factor, dtype=np.float64)
    offset = None if spec.offset is None else np.array(spec.offset, dtype=np.float64)
    # The ndarray method, not np.take: the same copy without a Python-level dispatch.
    calls = [partial(values.take, index, out=out, mode="clip")]
    if factor is not None:
        calls.append(partial(_affine, out, factor, offset))
    if spec.tables:
        calls.append(partial(_remap, out, list(spec.tables)))
    call = sequence(calls)
    if not spec.tables:  # a value map is a dict look-up: the Python loop only
        try:  # the same gather in the C step (orchestrator.native), where it applies
            call.native = NativeGather(values, index, out, factor, offset)
        except (KeyError, TypeError):  # another dtype: the Python loop only
            pass
    return call


def sequence(calls: list[Callable]) -> Callable | None:
    """One callable running ``calls`` in order, their results ignored (None when there is
    none): gathers, whose ``np.take`` returns its output array, not a status."""
    if not calls:
        return None
    if len(calls) == 1:
        return calls[0]

    def each() -> None:
        for call in calls:
            call()

    return each


def _affine(buffer: np.ndarray, factor: np.ndarray, offset: np.ndarray) -> None:
    np.multiply(buffer, factor, out=buffer)
    np.add(buffer, offset, out=buffer)


def _remap(buffer: np.ndarray, tables: list[tuple[int, dict[int, int]]]) -> None:
    """Apply the value maps of mapped connections (SSP MappingTransformations) in place:
    ``buffer[i]`` becomes ``table[buffer[i]]`` where the table has that value."""
    for i, table in tables:
        value = int(buffer[i])
        buffer[i] = table.get(value, value)
