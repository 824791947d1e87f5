"""Observers: in-memory structured array, streaming CSV, exact round trip."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.errors import SspError
from orchestrator.record import CsvObserver, MemoryObserver, read_csv

COLUMNS = ["time", "a.y", "b.q[1]"]


def feed(observer, rows):
    observer.start(COLUMNS, len(rows))
    buffer = np.zeros(3)
    for row in rows:
        buffer[:] = row  # the master reuses one buffer: observers must copy
        observer.observe(buffer)


def test_memory_observer_returns_structured_array_time_first():
    memory = MemoryObserver()
    feed(memory, [(0.0, 1.0, 2.0), (0.1, 3.0, 4.0)])
    memory.finish()
    result = memory.result()
    assert result.dtype.names == tuple(COLUMNS)
    assert result["time"].tolist() == [0.0, 0.1]
    assert result["b.q[1]"].tolist() == [2.0, 4.0]


def test_memory_observer_partial_result_has_only_observed_rows():
    memory = MemoryObserver()
    memory.start(COLUMNS, 10)
    memory.observe(np.array([0.0, 1.0, 2.0]))
    assert len(memory.result()) == 1


def test_csv_streams_in_blocks_and_flushes_the_rest_on_finish(tmp_path):
    path = tmp_path / "out.csv"
    csv = CsvObserver(path, block=2)
    feed(csv, [(0.0, 1.0, 2.0), (0.1, 3.0, 4.0), (0.2, 5.0, 6.0)])
    # two rows written and flushed as the block filled; the third is still buffered
    assert path.read_text().splitlines() == ["time,a.y,b.q[1]", "0.0,1.0,2.0", "0.1,3.0,4.0"]
    csv.finish()
    csv.finish()
    assert path.read_text().splitlines()[-1] == "0.2,5.0,6.0"
    assert csv.rows_written == 3


def test_csv_round_trip_is_exact(tmp_path):
    path = tmp_path / "exact.csv"
    values = [(0.1 * 3, 1 / 3, -2.5e-300), (1e300, np.pi, -0.0)]
    csv = CsvObserver(path)
    feed(csv, values)
    csv.finish()
    back = read_csv(path)
    assert back.dtype.names == tuple(COLUMNS)
    assert [tuple(r) for r in back.tolist()] == values


def test_csv_quotes_names_with_commas(tmp_path):
    path = tmp_path / "q.csv"
    csv = CsvObserver(path)
    csv.start(["time", 'odd,name"x'], 1)
    csv.observe(np.array([0.0, 1.0]))
    csv.finish()
    assert path.read_text() == 'time,"odd,name""x"\n0.0,1.0\n'


def test_unwritable_csv_is_an_ssp_error(tmp_path):
    csv = CsvObserver(tmp_path / "missing" / "out.csv")
    with pytest.raises(SspError, match=r"cannot write the results file .*out\.csv"):
        csv.start(COLUMNS, 1)
