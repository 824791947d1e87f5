"""Trajectory FMU: plays back the reference table of both robots (thesis 5.1, Figure 5.2).

Equations and variables: ``fmus/trajectory/README.md``. Table format and reader:
:func:`robotics.trajectory.load_table`.
"""

from __future__ import annotations

import bisect
import os
from pathlib import Path

import numpy as np
from pythonfmu import DefaultExperiment

import fmus

# Before the other imports of the project: its packages may come from another FMU (see
# fmus/__init__.py); the data is read from this FMU's own bundle.
_ROOT = fmus.own_bundle(__file__)

from fmus.common import CoopSlave, InvalidParameterError  # noqa: E402
from robotics.errors import RoboticsError  # noqa: E402

#: The default table bundled in this FMU (``resources/robotics/data``), never through the
#: package ``robotics``, which may come from another FMU's (possibly deleted) folder.
DEFAULT_TABLE = fmus.default_table(_ROOT)


class Trajectory(CoopSlave):
    """Linear interpolation of ``time -> q6_ref[1..5], q_nom[1..6], qd_nom[1..6]``."""

    description = ("Reference trajectory: IRB 6 joint references and IRB 2000 nominal joint "
                   "positions and velocities, linearly interpolated (thesis 5.1)")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_string_parameter(
            "table_file", "",
            "CSV trajectory table (columns time, q6_ref[1..5], q_nom[1..6], qd_nom[1..6]); "
            "empty: the bundled robotics/data/default_trajectory.csv")
        self.add_output("q6_ref", "rad", "IRB 6 joint position reference", size=5)
        self.add_output("q_nom", "rad", "IRB 2000 nominal joint position", size=6)
        self.add_output("qd_nom", "rad/s", "IRB 2000 nominal joint velocity", size=6)
        self.time = 0.0
        self.table: tuple[np.ndarray, np.ndarray] | None = None
        self.add_state("time")
        self.add_state("table", shared=True)  # replaced at initialization, never changed
        self._lists_of = None
        self._times: list[float] = []
        self._rows: list[list[float]] = []

    def table_path(self) -> Path:
        """The file to load: ``table_file``, else the default bundled in this instance's
        FMU: a later instance of this module (pythonfmu reuses it from ``sys.modules``)
        may come from another extraction than the one that imported it."""
        if self.table_file:
            return Path(self.table_file)
        own = fmus.default_table(Path(self.resources)) if self.resources else None
        return own if own is not None and own.is_file() else DEFAULT_TABLE

    def initialize(self) -> None:
        """Load the table; a missing or malformed file fails naming the file and line."""
        from robotics.trajectory import load_table

        path = self.table_path()
        if not path.is_file():
            where = "" if path.is_absolute() else \
                f" (a relative path is taken from the working directory, {os.getcwd()!r})"
            raise InvalidParameterError(
                f"Trajectory: parameter table_file: file {str(path)!r} does not exist{where}")
        try:
            time, q6, q_nom, qd_nom = load_table(path)
        except (RoboticsError, OSError, ValueError) as exc:
            raise InvalidParameterError(f"Trajectory: parameter table_file: {exc}") from None
        table = (np.array(time, dtype=float),
                 np.hstack([np.asarray(q6, float), np.asarray(q_nom, float),
                            np.asarray(qd_nom, float)]))
        for array in table:  # shared by the saved FMU states (add_state)
            array.setflags(write=False)
        self.table = table
        self.time = self.start_time

    def evaluate(self) -> None:
        """Interpolate every column at ``time``; held constant outside the table."""
        if self._lists_of is not self.table:  # plain-float copy of the table, per table
            self._times, self._rows = self.table[0].tolist(), self.table[1].tolist()
            self._lists_of = self.table
        times, rows, t = self._times, self._rows, self.time
        if len(times) == 1 or t <= times[0]:
            row = rows[0]
        elif t >= times[-1]:
            row = rows[-1]
        else:
            i = bisect.bisect_right(times, t) - 1
            w = (t - times[i]) / (times[i + 1] - times[i])
            row = [a + w * (b - a) for a, b in zip(rows[i], rows[i + 1], strict=True)]
        self.q6_ref[:] = row[:5]
        self.q_nom[:] = row[5:11]
        self.qd_nom[:] = row[11:17]

    def advance(self, current_time: float, step_size: float) -> None:
        """Outputs are the table at the end of the step."""
        self.time = self.step_end_time(current_time, step_size)
