"""Observers: they receive the recorded rows and never step.

A row is ``[time, v1, v2, ...]`` (float64) in the master's column order
(``time`` then ``<component>.<variable>``). The master hands the same buffer every
time, so an observer copies what it keeps.

- :class:`MemoryObserver` fills an array preallocated for the known number of rows and
  returns it as a numpy structured array (fields named like the columns).
- :class:`CsvObserver` streams rows to a CSV file in blocks of ``block`` rows, so
  memory stays bounded whatever the number of steps; :meth:`CsvObserver.finish` writes
  the last partial block and waits until everything is on disk, also when the run
  fails (call it in ``finally``). Values are written with ``repr``, the shortest text
  that reads back to the same float64 (an exact round trip).

Formatting ~100 floats with ``repr`` costs some 50 us per row, as much as a fifth of a
whole co-simulation step of the thesis experiments. For large files
(``writer="auto"``, the default, from :data:`PROCESS_MIN_VALUES` values on) the
:class:`CsvObserver` therefore hands each full block, as raw float64 bytes through a
pipe, to a writer process (a plain ``python -I`` child running
:data:`WRITER_SOURCE`, standard library only) that formats and writes it on another
core while the master steps on. The text is the same as the in-process writer's, byte
for byte. A writer process that fails (disk full, killed) is reported with its error
as an :class:`~orchestrator.errors.SspError` at the next block or at
:meth:`CsvObserver.finish`.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from orchestrator.errors import SspError
from orchestrator.process import how_ended, spawn_deaf


def structured_dtype(columns: Sequence[str]) -> np.dtype:
    """float64 structured dtype with one field per column name."""
    return np.dtype([(name, np.float64) for name in columns])


class MemoryObserver:
    """Keep every row in a preallocated array; :meth:`result` gives the structured array."""

    def __init__(self) -> None:
        self._data = np.zeros((0, 1))
        self._dtype = structured_dtype(["time"])
        self._count = 0

    def start(self, columns: Sequence[str], n_rows: int) -> None:
        """Allocate ``n_rows`` rows of ``len(columns)`` float64 values (a column name
        given twice is a ValueError here, before any step)."""
        self._dtype = structured_dtype(columns)
        self._data = np.empty((n_rows, len(self._dtype)))
        self._count = 0

    def observe(self, row: np.ndarray) -> None:
        """Copy one row."""
        self._data[self._count] = row
        self._count += 1

    def finish(self) -> None:
        """Nothing to release."""

    def result(self) -> np.ndarray:
        """The rows observed so far as a structured array (a view, no copy)."""
        data = np.ascontiguousarray(self._data[:self._count])
        return data.view(self._dtype).reshape(self._count)


#: Source of the writer process, standard library only (run with ``python -I -c``; argv:
#: file, number of columns, rows per block). It reads raw native float64 rows from stdin
#: until end of file and appends them to the file, one block at a time. ``format_rows``
#: is also the in-process formatter (the same function object code), so both writers give
#: the same text.
WRITER_SOURCE = """
import os
import sys


def format_rows(values, width, whole=()):
    # Columns at the indices ``whole`` (Integer, Boolean) as integers, the others by repr.
    text = float.__repr__
    if not whole:
        return "".join([",".join(map(text, values[i:i + width])) + "\\n"
                        for i in range(0, len(values), width)])
    lines = []
    for i in range(0, len(values), width):
        fields = list(map(text, values[i:i + width]))
        for j in whole:
            fields[j] = str(int(values[i + j]))
        lines.append(",".join(fields) + "\\n")
    return "".join(lines)


def cut_back(path, size):
    # After a failed write: the file back to its last complete row (best effort).
    try:
        os.truncate(path, size)
    except OSError:
        pass


def failure(exc, rows, last):
    at = "" if last is None else f", the last at t = {last!r} s"
    return (f"{exc.strerror or exc} after {rows} rows{at} (the file ends with the last "
            "complete row)")


def serve(path, width, block, whole):
    # Started before the run's first row, it opens the file when the first block comes:
    # the master has written the header by then (and wrote nothing when no row came).
    row_bytes = 8 * width
    source = sys.stdin.buffer
    rows, last, out, good = 0, None, None, 0
    try:
        while True:
            data = source.read(row_bytes * block)
            if not data:
                break
            if out is None:
                out = open(path, "a", encoding="utf-8", newline="")
                good = out.buffer.tell()
            values = memoryview(data)[:len(data) - len(data) % row_bytes].cast("d").tolist()
            out.write(format_rows(values, width, whole))
            out.flush()
            good = out.buffer.tell()
            rows += len(values) // width
            last = values[-width] if values else last
        if out is not None:
            out.close()
    except OSError as exc:  # a full disk, a file size limit
        try:
            if out is not None:
                out.close()
        except OSError:
            pass
        cut_back(path, good)
        sys.stderr.write(failure(exc, rows, last) + "\\n")
        sys.exit(1)


if __name__ == "__main__":
    # Ctrl-C reaches the whole process group: the master decides when to stop, and this
    # writer ends when its input does, having written every row it was given. The
    # signals are blocked since it started (orchestrator.process.spawn_deaf).
    import signal
    signals = {signal.SIGINT, signal.SIGTERM}
    for sig in signals:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, signals)
    serve(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]),
          [int(j) for j in sys.argv[4].split(",") if j])
"""
_WRITER: dict = {"__name__": "orchestrator_csv_writer"}
exec(compile(WRITER_SOURCE, "<orchestrator.record.WRITER_SOURCE>", "exec"), _WRITER)
#: ``format_rows(values, width, whole=())``: CSV lines of a flat list of floats, ``width``
#: per row, the columns at the indices ``whole`` as integers.
format_rows = _WRITER["format_rows"]
_cut_back, _failure = _WRITER["cut_back"], _WRITER["failure"]
#: ``writer="auto"`` uses a writer process from this many values (rows x columns) on:
#: below it the ~20 ms start of a process costs more than formatting in-process.
PROCESS_MIN_VALUES = 100_000
WRITERS = ("auto", "process", "inline")


class CsvObserver:
    """Stream rows to a CSV file: header ``time,<component>.<variable>,...``.

    Parameters
    ----------
    path : str or Path
        File to write. It is replaced when the first row arrives (the master's
        initialization succeeded): a run that fails before leaves an existing file as
        it was. After a failed write (a full disk) the file ends with its last complete
        row.
    block : int
        Rows buffered before each block is handed on (written and flushed in-process,
        or sent to the writer process).
    writer : {"auto", "process", "inline"}
        Who formats the rows: a writer process (see the module docstring), this
        process, or (``"auto"``) a writer process for files of at least
        :data:`PROCESS_MIN_VALUES` values when ``sys.executable`` is a file.
    types : sequence of str, optional
        The FMI type of each column (``"Real"``, ``"Integer"``, ``"Boolean"``), as
        :attr:`orchestrator.master.Master.column_types` gives them: Integer and Boolean
        columns are written as integers (``7``, ``1``), the others as the shortest text
        that reads back as the same float64. None: every column is Real.

    Raises
    ------
    SspError
        The file cannot be opened; the writer process cannot start or failed (from
        :meth:`observe` and :meth:`finish`).
    ValueError
        Unknown ``writer``.
    """

    def __init__(self, path: str | Path, block: int = 250, writer: str = "auto",
                 types: Sequence[str] | None = None) -> None:
        if writer not in WRITERS:
            raise ValueError(f"writer must be one of {WRITERS}, got {writer!r}")
        self.path = Path(path)
        self._whole = [j for j, kind in enumerate(types or ()) if kind != "Real"]
        self.block = max(1, int(block))
        self.writer = writer
        self._file = None
        self._process: subprocess.Popen | None = None
        self._buffer = np.zeros((0, 1))
        self._count = 0
        self._width = 1
        self.rows_written = 0
        self._columns: Sequence[str] = ()
        self._begun = False
        self._created = False
        self._good = 0  # bytes of the file up to its last complete row
        self._last_time: float | None = None

    def start(self, columns: Sequence[str], n_rows: int) -> None:
        """Check that the file can be written (without replacing it yet)."""
        existed = self.path.exists()
        try:
            open(self.path, "a", encoding="utf-8").close()
        except OSError as exc:
            raise SspError(f"cannot write the results file {self.path}: {exc.strerror}") from exc
        self._created = not existed
        self._columns = list(columns)
        self._width = len(columns)
        self._buffer = np.empty((min(self.block, max(n_rows, 1)), self._width))
        self._count = 0
        if self._use_process(n_rows):
            # Started now, so that it is up when the first block comes (a block is larger
            # than a pipe's buffer: the master would wait for it); it opens the file then.
            try:
                self._process = spawn_deaf(  # a Ctrl-C to the group is the master's
                    [sys.executable, "-I", "-c", WRITER_SOURCE, str(self.path),
                     str(self._width), str(len(self._buffer)),
                     ",".join(map(str, self._whole))],
                    stdin=subprocess.PIPE, stderr=subprocess.PIPE)
            except OSError as exc:
                raise SspError(f"cannot start the writer process of the results file "
                               f"{self.path}: {exc}") from exc

    def _begin(self) -> None:
        """Replace the file by the header (the writer process appends the rows)."""
        self._begun = True
        try:
            self._file = open(self.path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        except OSError as exc:
            raise SspError(f"cannot write the results file {self.path}: {exc.strerror}") from exc
        try:
            self._file.write(",".join(_csv_field(c) for c in self._columns) + "\n")
            self._file.flush()
            self._good = self._file.buffer.tell()
        except OSError as exc:
            self._abandon_file()
            raise SspError(f"writing the results file {self.path} failed: "
                           f"{exc.strerror or exc}") from None
        if self._process is not None:
            self._file.close()
            self._file = None

    def _use_process(self, n_rows: int) -> bool:
        if self.writer == "inline":
            return False
        if self.writer == "process":
            return True
        return (n_rows * self._width >= PROCESS_MIN_VALUES and bool(sys.executable)
                and os.path.isfile(sys.executable))

    def observe(self, row: np.ndarray) -> None:
        """Buffer one row; hand the block on when full."""
        if not self._begun:
            self._begin()
        self._buffer[self._count] = row
        self._count += 1
        if self._count == len(self._buffer):
            self._write()

    def _write(self) -> None:
        count = self._count
        self._count = 0
        if not count:
            return
        if self._process is not None:
            try:
                # Flushed: a block smaller than the pipe's buffer would wait in it for
                # the next one (rows lost should this process crash).
                self._process.stdin.write(memoryview(self._buffer[:count]).cast("B"))
                self._process.stdin.flush()
            except OSError:
                self._stop_process()
            self.rows_written += count
        elif self._file is not None:
            try:
                self._file.write(format_rows(self._buffer[:count].ravel().tolist(),
                                             self._width, self._whole))
                self._file.flush()
                self._good = self._file.buffer.tell()
            except OSError as exc:  # a full disk, a file size limit
                self._abandon_file()
                _cut_back(self.path, self._good)
                raise SspError(f"writing the results file {self.path} failed: "
                               f"{_failure(exc, self.rows_written, self._last_time)}"
                               ) from None
            self.rows_written += count
            self._last_time = float(self._buffer[count - 1, 0])

    def _abandon_file(self) -> None:
        """Close the file after a write error (what could not be written stays lost)."""
        file, self._file = self._file, None
        try:
            file.close()
        except OSError:
            pass

    def _stop_process(self) -> None:
        """Close the pipe, wait for the writer; SspError with its message if it failed."""
        process, self._process = self._process, None
        try:
            process.stdin.close()
        except OSError:
            pass
        error = process.stderr.read().decode("utf-8", "replace").strip()
        process.stderr.close()
        if process.wait() != 0:
            if error:  # its own account: what failed, the rows it wrote
                last = error.splitlines()[-1]
            else:  # killed: the file may end in the middle of a row
                last = f"the writer process {how_ended(process.returncode)}; {self._salvage()}"
            raise SspError(f"writing the results file {self.path} failed: {last}")

    def _salvage(self) -> str:
        """After the writer process died without a word: cut the file back to its last
        complete row and say how many rows it holds, up to what time (read in blocks:
        the file may be larger than memory). A file the run has not begun is left as it
        is (an earlier run's results)."""
        if not self._begun:
            return "no row was written"
        block = 1 << 20
        try:
            with open(self.path, "rb+") as file:
                newlines, end, offset = 0, 0, 0
                while chunk := file.read(block):
                    newlines += chunk.count(b"\n")
                    cut = chunk.rfind(b"\n")
                    if cut >= 0:
                        end = offset + cut + 1  # just after the last newline so far
                    offset += len(chunk)
                file.truncate(end)
                file.seek(max(0, end - block))  # the last row (a row is far shorter)
                last_line = file.read(block).rstrip(b"\n").rsplit(b"\n", 1)[-1]
        except OSError as exc:
            return f"the file could not be read back ({exc.strerror or exc})"
        rows = newlines - 1  # after the header
        if rows <= 0:
            return "the file holds no row"
        last = last_line.split(b",", 1)[0].decode("ascii", "replace")
        sent = (f" ({self.rows_written} were handed to the writer)"
                if self.rows_written != rows else "")
        return f"the file holds {rows} complete rows, the last at t = {last} s{sent}"

    def finish(self) -> None:
        """Write what is buffered, close the file or wait for the writer (idempotent).
        Without a single row, a file the run created is removed again."""
        if not self._begun:
            if self._process is not None:  # it had nothing to write and wrote nothing
                with contextlib.suppress(SspError):
                    self._stop_process()
            if self._created:
                self._created = False
                try:
                    self.path.unlink()
                except OSError:
                    pass
            return
        if self._file is None and self._process is None:
            return
        try:
            self._write()
        finally:
            if self._process is not None:
                self._stop_process()
            if self._file is not None:
                self._file.close()
                self._file = None


def _csv_field(text: str) -> str:
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def read_csv(path: str | Path) -> np.ndarray:
    """Read a results CSV written by :class:`CsvObserver` into a structured array.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    numpy.ndarray
        Structured, float64 fields named by the header.
    """
    import csv

    with open(path, encoding="utf-8", newline="") as handle:
        header = next(csv.reader(handle))
        data = np.loadtxt(handle, delimiter=",", ndmin=2)
    if data.size == 0:
        return np.zeros(0, dtype=structured_dtype(header))
    return np.ascontiguousarray(data).view(structured_dtype(header)).reshape(len(data))
