"""CsvObserver's writer process: the same bytes as the in-process writer, failures reported."""

from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest

from orchestrator.errors import SspError
from orchestrator.record import PROCESS_MIN_VALUES, CsvObserver, format_rows, read_csv

COLUMNS = ["time", "a.y", "b.q[1]", "c.z"]
#: Awkward float64 values: shortest repr, signed zero, subnormal, extremes, non-finite.
AWKWARD = [0.1 + 0.2, 1 / 3, -0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
           math.inf, -math.inf, 1e16, 123456789.0, -2.5e-300, math.pi]


def rows(n: int) -> np.ndarray:
    """``n`` rows cycling through :data:`AWKWARD`, time ``k/1000`` first."""
    data = np.empty((n, len(COLUMNS)))
    data[:, 0] = np.arange(n) / 1000.0
    flat = np.resize(np.array(AWKWARD), n * (len(COLUMNS) - 1))
    data[:, 1:] = flat.reshape(n, -1)
    return data


def write(path, data, **options) -> CsvObserver:
    observer = CsvObserver(path, **options)
    observer.start(COLUMNS, len(data))
    buffer = np.zeros(len(COLUMNS))
    for row in data:
        buffer[:] = row  # one reused buffer, as the master hands it
        observer.observe(buffer)
    observer.finish()
    return observer


def test_format_rows_is_repr_joined():
    text = format_rows([0.5, -0.0, 1e-300, 0.1 + 0.2], 2)
    assert text == "0.5,-0.0\n1e-300,0.30000000000000004\n"


@pytest.mark.parametrize("block", [1, 7, 250])
def test_process_writer_gives_the_inline_bytes(tmp_path, block):
    data = rows(1003)
    write(tmp_path / "inline.csv", data, writer="inline", block=block)
    observer = write(tmp_path / "process.csv", data, writer="process", block=block)
    assert (tmp_path / "process.csv").read_bytes() == (tmp_path / "inline.csv").read_bytes()
    assert observer.rows_written == 1003
    expected = "time,a.y,b.q[1],c.z\n0.0,0.30000000000000004,0.3333333333333333,-0.0\n"
    assert (tmp_path / "process.csv").read_text().startswith(expected)


def test_process_writer_round_trip_is_exact_nan_included(tmp_path):
    data = rows(10)
    data[3, 2] = math.nan
    write(tmp_path / "p.csv", data, writer="process")
    back = read_csv(tmp_path / "p.csv").view(np.float64).reshape(10, -1)
    assert np.array_equal(back, data, equal_nan=True)
    assert np.signbit(back[0, 3])  # -0.0 keeps its sign


@pytest.mark.parametrize("writer", ["inline", "process"])
def test_integer_and_boolean_columns_are_written_as_integers(tmp_path, writer):
    path = tmp_path / "typed.csv"
    observer = CsvObserver(path, writer=writer, block=2,
                           types=["Real", "Integer", "Boolean", "Real"])
    observer.start(COLUMNS, 3)
    for row in [[0.0, 7.0, 1.0, 2.0], [0.5, -2147483648.0, 0.0, 2.5],
                [1.0, 2147483647.0, 1.0, -0.0]]:
        observer.observe(np.array(row))
    observer.finish()
    assert path.read_text().splitlines()[1:] == [
        "0.0,7,1,2.0", "0.5,-2147483648,0,2.5", "1.0,2147483647,1,-0.0"]
    np.testing.assert_array_equal(read_csv(path)["a.y"], [7, -2147483648, 2147483647])


def test_auto_uses_a_process_only_for_large_files(tmp_path):
    small = CsvObserver(tmp_path / "s.csv")
    small.start(COLUMNS, 10)
    assert small._process is None
    small.finish()
    large = CsvObserver(tmp_path / "l.csv")
    large.start(COLUMNS, PROCESS_MIN_VALUES // len(COLUMNS) + 1)
    large.observe(rows(1)[0])  # the first row replaces the file and starts the writer
    assert large._process is not None
    large.finish()
    assert large._process is None
    assert (tmp_path / "l.csv").read_text() == "time,a.y,b.q[1],c.z\n0.0,0.30000000000000004," \
        "0.3333333333333333,-0.0\n"


@pytest.mark.parametrize("writer", ["process", "inline"])
def test_a_run_without_a_row_leaves_the_file_as_it_was(tmp_path, writer):
    # A run that fails at initialization: an earlier run's results stay; a file the run
    # created goes again. finish() twice is harmless.
    kept = tmp_path / "kept.csv"
    kept.write_text("time,x\n0.0,1.0\n")
    for path in (kept, tmp_path / "new.csv"):
        observer = CsvObserver(path, writer=writer)
        observer.start(COLUMNS, 10)
        observer.finish()
        observer.finish()
    assert kept.read_text() == "time,x\n0.0,1.0\n"
    assert not (tmp_path / "new.csv").exists()


def test_a_writer_process_that_dies_is_an_ssp_error_naming_the_file(tmp_path):
    observer = CsvObserver(tmp_path / "dead.csv", writer="process", block=2)
    observer.start(COLUMNS, 100)
    observer.observe(rows(1)[0])
    observer._process.kill()
    observer._process.wait()
    with pytest.raises(SspError, match=r"writing the results file .*dead\.csv failed: the "
                                       r"writer process was killed by SIGKILL; the file "
                                       r"holds no row"):
        for row in rows(100):
            observer.observe(row)
        observer.finish()
    observer.finish()  # nothing left to release


def test_a_killed_writer_leaves_the_complete_rows_and_says_how_many(tmp_path):
    path = tmp_path / "killed.csv"
    observer = CsvObserver(path, writer="process", block=2)
    observer.start(COLUMNS, 100)
    for row in rows(4):  # two blocks
        observer.observe(row)
    deadline = time.monotonic() + 30
    while path.read_text().count("\n") < 5 and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(observer._process.pid, signal.SIGSTOP)
    for row in rows(6)[4:]:  # a block it will not write
        observer.observe(row)
    observer._process.kill()
    observer._process.wait()
    with path.open("a") as file:  # as if it was killed in the middle of a row
        file.write("0.004,1.5")
    with pytest.raises(SspError) as err:
        for row in rows(10)[6:]:
            observer.observe(row)
        observer.finish()
    assert str(err.value).endswith(
        "failed: the writer process was killed by SIGKILL; the file holds 4 complete rows, "
        "the last at t = 0.003 s (6 were handed to the writer)")
    assert path.read_text().endswith("\n")
    np.testing.assert_array_equal(read_csv(path)["time"], rows(4)[:, 0])


def test_a_writer_killed_before_the_first_row_leaves_an_earlier_file_alone(tmp_path):
    path = tmp_path / "earlier.csv"
    path.write_text("time,x\n0.0,1.0\nno newline at the end")
    observer = CsvObserver(path, writer="process")
    observer.start(COLUMNS, 100)
    observer._process.kill()
    observer._process.wait()
    observer.finish()
    assert path.read_text() == "time,x\n0.0,1.0\nno newline at the end"


def test_the_salvage_of_a_large_file_reads_it_in_blocks(tmp_path):
    # Rows across the 1 MiB blocks, a last one cut in the middle.
    path = tmp_path / "large.csv"
    rows_text = "".join(f"{k / 1000!r},{'7' * (k % 50)}\n" for k in range(200_000))
    path.write_text("time,a\n" + rows_text + "200.0,77")
    observer = CsvObserver(path)
    observer._begun = True  # as after the first row
    observer.rows_written = 200_000
    assert observer._salvage() == "the file holds 200000 complete rows, the last at t = " \
                                  "199.999 s"
    assert path.read_text() == "time,a\n" + rows_text


def test_unknown_writer_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="writer must be one of"):
        CsvObserver(tmp_path / "x.csv", writer="thread")


_FULL_DISK = """
import resource, signal, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from orchestrator.errors import SspError
from orchestrator.record import CsvObserver
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit: EFBIG, not a signal
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[3]), int(sys.argv[3])))
observer = CsvObserver(sys.argv[2], writer=sys.argv[4], block=10)
observer.start(["time", "a", "b"], 1000)
try:
    for k in range(1000):
        observer.observe(np.array([k / 1000, 1 / 3, 2 / 3]))
    observer.finish()
except SspError as exc:
    print(exc)
"""


@pytest.mark.parametrize("writer", ["process", "inline"])
def test_a_full_disk_leaves_the_last_complete_row_and_says_which(tmp_path, writer):
    import subprocess
    import sys
    from pathlib import Path

    repo = str(Path(__file__).resolve().parents[2])
    path = tmp_path / "full.csv"
    # 4000 bytes: the header and 10 blocks of 10 rows of ~46 bytes fit, part of the 9th not.
    out = subprocess.run([sys.executable, "-c", _FULL_DISK, repo, str(path), "4000", writer],
                         capture_output=True, text=True, timeout=60)
    text = path.read_text()
    assert text.endswith("\n") and len(text) <= 4000
    back = read_csv(path)
    assert back["time"].tolist() == [k / 1000 for k in range(len(back))]
    n = len(back)
    assert n % 10 == 0 and n > 0  # whole blocks: each is written and flushed at once
    assert f"after {n} rows, the last at t = {(n - 1) / 1000!r} s (the file ends with the " \
           "last complete row)" in out.stdout, (out.stdout, out.stderr)
    assert "File too large" in out.stdout
