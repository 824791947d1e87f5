"""See the robots: a 3D view of the cooperative task from a result file (thesis 1.3, Figure 5.4).

The thesis checked every trajectory in a 3D viewer of both robots before running it in the
lab (1.3, 5.1) and showed the start position as Figure 5.4. This module is that viewer for
this project. It draws, from recorded joint values and with the same kinematics as the FMUs
(:mod:`robotics.irb6`, :mod:`robotics.irb2000`, :mod:`robotics.wrench`):

* the IRB 6 at the world origin and the IRB 2000 at its base placement
  (:data:`robotics.cell.T_WORLD_IRB2000`), each as a chain of its link points;
* the beam, :data:`robotics.cell.BEAM_LENGTH` long, from the IRB 6 tool along its x axis, so
  a gripper that leaves the beam end (or a beam that would have to stretch) shows as a gap
  between the beam end and the IRB 2000 TCP; the gap is also printed with the time stamp;
* the tool frames of both robots as small RGB triads (x red, y green, z blue);
* the contact force ``contact.F_contact[1..3]`` (recorded in the contact frame = IRB 2000 TCP
  frame) as an arrow at the IRB 2000 TCP, rotated into world, with its scale in the legend;
* joints outside their limits as red links with a label naming the joint and its value.

Inputs
------
A results CSV of the orchestrator (``time`` then ``<component>.<variable>`` columns: needs
``irb6.q[1..5]`` and ``irb2000.q[1..6]``; ``contact.F_contact[1..3]`` is drawn when present),
or a plain reference trajectory table (``time, q6_ref[1..5], q_nom[1..6], ...``, for example
``robotics/data/default_trajectory.csv``; a results file holding only the ``trajectory.``
columns is read the same way). A file without the needed columns raises
:class:`MissingColumnsError` naming every missing column.

Decisions where the thesis is silent
------------------------------------
* Frames are sampled at ``fps`` frames per second of *simulated* time, by linear
  interpolation of the recorded rows, and the GIF frame delay is ``1/fps``: the animation
  plays in real time. GIF delays are whole centiseconds, so ``fps`` must divide 100.
* The camera looks at the cell from the side of the line between the two bases (as the
  thesis moved the Java viewer's camera "such that both robots can be seen clearly"); the
  axes are fitted once to everything drawn over the whole motion, with equal scales.
* In an animation each frame shows the largest force recorded within its frame interval
  (stills show the value at their instant), so the 0.05 s disturbance pulse of 5.6 is not
  lost between two frames. Only the force is drawn; the moments ``F_contact[4..6]`` are not.
* The force arrow scale is chosen so that the largest recorded force is about 0.3 m long,
  rounded down to a 1-2-5 value, unless given.
* The IRB 6 tool length defaults to 0, as the IRB 6 FMU's ``tool_length`` parameter.
* A GIF shares one palette (first frame plus the exact drawing colours) and stores only the
  pixels that changed: a 6 s animation at 800x600 takes about 0.4 MB.
* Link-to-joint mapping for the limit highlight: IRB 6 joint 1 colours the column, joint 2
  the lower arm, joint 3 the upper arm, joints 4 and 5 the wrist, and the joint 2 - joint 3
  limit both arms. IRB 2000 joint 1 colours the column, joint 2 the lower arm, joint 3 the
  elbow offset and upper arm, joints 4 and 5 the wrist, joint 6 the sensor and gripper.

Command line::

    python -m robotics.viz RESULTS.csv --out task.gif [--at 0 2.5 5] [--fps 20] [--mp4]
    python -m robotics.viz --trajectory [TABLE.csv] --out ref.gif
    python -m robotics.viz RESULTS.csv --out task.gif --no-animation --at 0   # Figure 5.4

Stills are written beside the GIF as ``<stem>_t<time>.png``; the MP4 (only when ffmpeg is on
PATH) as ``<stem>.mp4``.

Errors in the input are printed without a traceback and the command exits with status 2.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from robotics import cell, irb6, irb2000, wrench
from robotics.errors import RoboticsError

__all__ = [
    "VizError",
    "MissingColumnsError",
    "Motion",
    "SceneState",
    "Violation",
    "TaskView",
    "read_motion",
    "motion_from_records",
    "motion_from_table",
    "sample_motion",
    "frame_times",
    "irb6_points",
    "irb2000_points",
    "joint_limit_violations",
    "scene_state",
    "render_animation",
    "Rendered",
    "render_stills",
    "main",
]

#: Columns of a results file, per robot.
RESULT_Q6 = tuple(f"irb6.q[{i}]" for i in range(1, 6))
RESULT_Q2000 = tuple(f"irb2000.q[{i}]" for i in range(1, 7))
RESULT_FORCE = tuple(f"contact.F_contact[{i}]" for i in range(1, 4))
#: Columns of a reference trajectory table (``robotics/data/default_trajectory.csv``).
TRAJECTORY_Q6 = tuple(f"q6_ref[{i}]" for i in range(1, 6))
TRAJECTORY_Q2000 = tuple(f"q_nom[{i}]" for i in range(1, 7))

#: Frame rates whose frame delay is a whole number (>= 2) of GIF centiseconds.
GIF_FPS = (1, 2, 4, 5, 10, 20, 25, 50)
DEFAULT_FPS = 20
DEFAULT_SIZE = (800, 600)
#: Camera elevation, degrees (matplotlib ``view_init``).
DEFAULT_ELEVATION = 20.0
#: Camera azimuth, degrees: square to the line from the IRB 6 base to the IRB 2000 base,
#: on the side that puts the IRB 6 on the left (about -152 deg for the lab's placement).
DEFAULT_AZIMUTH = (
    math.degrees(math.atan2(cell.T_WORLD_IRB2000[1, 3], cell.T_WORLD_IRB2000[0, 3])) - 90.0
)
#: Length of the tool triads, m.
TRIAD_LENGTH = 0.15
#: Target length of the largest force arrow when the scale is chosen automatically, m.
FORCE_ARROW_TARGET = 0.3
#: Force scale when nothing is recorded or every force is zero, m/N (1 cm per N).
DEFAULT_FORCE_SCALE = 0.01

#: IRB 6 link -> joint map for the limit highlight: segment ``k`` joins points ``k`` and
#: ``k + 1`` of :func:`irb6_points` (0 base, 1 column, 2 lower arm, 3 upper arm, 4 wrist).
IRB6_JOINT_SEGMENTS = {
    "joint 1": (1,),
    "joint 2": (2,),
    "joint 3": (3,),
    "joint 4": (4,),
    "joint 5": (4,),
    "joint 2 - joint 3": (2, 3),
}
#: IRB 2000 link -> joint map: segment ``k`` joins points ``k`` and ``k + 1`` of
#: :func:`irb2000_points` (0 column, 1 lower arm, 2 elbow offset, 3 upper arm, 4 wrist
#: centre (zero length), 5 flange, 6 sensor, 7 gripper).
IRB2000_JOINT_SEGMENTS = {
    "joint 1": (0,),
    "joint 2": (1,),
    "joint 3": (2, 3),
    "joint 4": (5,),
    "joint 5": (5,),
    "joint 6": (6, 7),
}


class VizError(RoboticsError):
    """A result file or a drawing request the viewer cannot use."""


class MissingColumnsError(VizError):
    """The input file lacks columns the viewer needs.

    Parameters
    ----------
    path : str
        The file.
    missing : sequence of str
        Every missing column name.
    kind : str
        What the file was read as (``"results"`` or ``"trajectory"``).
    """

    def __init__(self, path: str, missing: Sequence[str], kind: str):
        self.path, self.missing, self.kind = path, tuple(missing), kind
        hint = (
            " (a reference trajectory table needs time, q6_ref[1..5], q_nom[1..6])"
            if kind == "results"
            else ""
        )
        super().__init__(f"{path}: missing {kind} columns: {', '.join(self.missing)}{hint}")


@dataclass(frozen=True)
class Motion:
    """Joint values of both robots over time.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Strictly increasing times, s.
    q6 : ndarray, shape (n, 5)
        IRB 6 joint values, rad.
    q2000 : ndarray, shape (n, 6)
        IRB 2000 joint values (absolute angles, Table 2.1), rad.
    force : ndarray, shape (n, 3) or None
        Contact force in the IRB 2000 TCP (contact) frame, N; None when not recorded.
    kind : str
        ``"results"`` or ``"trajectory"``.
    source : str
        File name, shown in the title.
    """

    time: np.ndarray
    q6: np.ndarray
    q2000: np.ndarray
    force: np.ndarray | None
    kind: str
    source: str


@dataclass(frozen=True)
class Violation:
    """One joint outside its limits.

    Attributes
    ----------
    robot : str
        ``"IRB6"`` or ``"IRB2000"``.
    joint : str
        ``"joint 3"`` or ``"joint 2 - joint 3"``.
    value, lower, upper : float
        The value and its limits, rad.
    """

    robot: str
    joint: str
    value: float
    lower: float
    upper: float

    @property
    def label(self) -> str:
        """Short text for the drawing, for example ``"IRB6 joint 2 45.0 deg > 40.0"``."""
        over = self.value > self.upper
        bound = self.upper if over else self.lower
        sign = ">" if over else "<"
        return (
            f"{self.robot} {self.joint} {math.degrees(self.value):.1f} deg "
            f"{sign} {math.degrees(bound):.1f}"
        )


@dataclass(frozen=True)
class SceneState:
    """Everything drawn at one instant, in world coordinates (m).

    Attributes
    ----------
    time : float
        s.
    p6 : ndarray, shape (6, 3)
        IRB 6 link points (:func:`irb6_points`).
    p2000 : ndarray, shape (9, 3)
        IRB 2000 link points (:func:`irb2000_points`).
    T_tool6, T_tcp2000, T_beam_end : ndarray, shape (4, 4)
        IRB 6 tool, IRB 2000 TCP and beam end (desired IRB 2000 TCP) poses in world.
    force : ndarray, shape (3,) or None
        Contact force in world, N.
    violations : tuple of Violation
        Joints outside their limits.
    """

    time: float
    p6: np.ndarray
    p2000: np.ndarray
    T_tool6: np.ndarray
    T_tcp2000: np.ndarray
    T_beam_end: np.ndarray
    force: np.ndarray | None
    violations: tuple[Violation, ...]

    @property
    def gap(self) -> float:
        """Distance between the beam end and the IRB 2000 TCP, m."""
        return float(np.linalg.norm(self.T_beam_end[:3, 3] - self.T_tcp2000[:3, 3]))


# --------------------------------------------------------------------------- input


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Header and numeric body of a CSV file (comma separated, one header line)."""
    try:
        with path.open(encoding="utf-8") as f:
            header_line = f.readline()
            if not header_line.strip():
                raise VizError(f"{path}: empty file, expected a header line starting with 'time'")
            names = [n.strip().strip('"') for n in header_line.strip().split(",")]
            try:
                data = np.loadtxt(f, delimiter=",", ndmin=2)
            except ValueError as e:
                raise VizError(f"{path}: non-numeric data: {e}") from e
    except FileNotFoundError as e:
        raise VizError(f"{path}: no such file") from e
    if data.size == 0:
        raise VizError(f"{path}: no data rows")
    if data.shape[1] != len(names):
        raise VizError(f"{path}: {len(names)} header names but {data.shape[1]} data columns")
    return names, data


def _columns(names: list[str], data: np.ndarray, wanted: Sequence[str]) -> np.ndarray:
    index = {n: i for i, n in enumerate(names)}
    return data[:, [index[w] for w in wanted]]


def read_motion(path, kind: str = "auto") -> Motion:
    """Read joint values of both robots from a results CSV or a reference trajectory table.

    Parameters
    ----------
    path : str or Path
        The CSV file. First column ``time``.
    kind : {"auto", "results", "trajectory"}
        ``"results"`` needs ``irb6.q[1..5]``, ``irb2000.q[1..6]`` (and draws
        ``contact.F_contact[1..3]`` when present); ``"trajectory"`` needs ``q6_ref[1..5]``,
        ``q_nom[1..6]`` (or the same names prefixed ``trajectory.``); ``"auto"`` reads a
        results file when it has ``irb6.q[1]``, a trajectory table otherwise.

    Returns
    -------
    Motion
        Rows with repeated times keep the last one.

    Raises
    ------
    MissingColumnsError
        The file lacks needed columns; the message names all of them.
    VizError
        Unreadable file, unknown ``kind``, time not increasing, non-finite joint values.
    """
    path = Path(path)
    names, data = _read_csv(path)
    return motion_from_table(names, data, str(path), kind)


def motion_from_records(records, source: str = "results", kind: str = "auto") -> Motion:
    """:func:`read_motion` for a structured array (the orchestrator's ``run(...)`` result).

    Parameters
    ----------
    records : numpy structured array
        Fields ``time`` and ``<component>.<variable>`` (or a trajectory table's names).
    source : str
        Name shown in the title and in error messages.
    kind : {"auto", "results", "trajectory"}
        As :func:`read_motion`.

    Returns
    -------
    Motion

    Raises
    ------
    MissingColumnsError, VizError
        As :func:`read_motion`.
    """
    names = list(records.dtype.names or ())
    if not names:
        raise VizError(f"{source}: not a structured array with named fields")
    data = np.column_stack([np.asarray(records[n], dtype=float) for n in names])
    return motion_from_table(names, data, source, kind)


def motion_from_table(names: Sequence[str], data, source: str, kind: str = "auto") -> Motion:
    """:func:`read_motion` for column names and a 2-D array of rows.

    Parameters
    ----------
    names : sequence of str
        Column names, one per column of ``data``.
    data : array_like, shape (n, len(names))
        Rows.
    source : str
        Name shown in the title and in error messages.
    kind : {"auto", "results", "trajectory"}
        As :func:`read_motion`.

    Returns
    -------
    Motion

    Raises
    ------
    MissingColumnsError, VizError
        As :func:`read_motion`.
    """
    if kind not in ("auto", "results", "trajectory"):
        raise VizError(f"kind={kind!r}: expected 'auto', 'results' or 'trajectory'")
    names = list(names)
    data = np.asarray(data, dtype=float)
    have = set(names)
    if "time" not in have:
        raise MissingColumnsError(source, ["time"], "results" if kind == "auto" else kind)
    if kind == "auto":
        looks_like_table = RESULT_Q6[0] not in have and (
            TRAJECTORY_Q6[0] in have or "trajectory." + TRAJECTORY_Q6[0] in have
        )
        kind = "trajectory" if looks_like_table else "results"
    if kind == "results":
        q6_names, q2000_names = RESULT_Q6, RESULT_Q2000
    else:
        prefix = "trajectory." if "trajectory." + TRAJECTORY_Q6[0] in have else ""
        q6_names = tuple(prefix + n for n in TRAJECTORY_Q6)
        q2000_names = tuple(prefix + n for n in TRAJECTORY_Q2000)
    missing = [n for n in (*q6_names, *q2000_names) if n not in have]
    if missing:
        raise MissingColumnsError(source, missing, kind)
    force = None
    if kind == "results" and any(n in have for n in RESULT_FORCE):
        missing = [n for n in RESULT_FORCE if n not in have]
        if missing:
            raise MissingColumnsError(source, missing, kind)
        force = _columns(names, data, RESULT_FORCE)
    t = data[:, names.index("time")]
    q6 = _columns(names, data, q6_names)
    q2000 = _columns(names, data, q2000_names)
    if np.any(np.diff(t) < 0.0):
        k = int(np.argmax(np.diff(t) < 0.0))
        raise VizError(f"{source}: time decreases at data row {k + 2} ({t[k]} -> {t[k + 1]} s)")
    keep = np.append(np.diff(t) > 0.0, True)
    for label, values in (("IRB 6 joint", q6), ("IRB 2000 joint", q2000)):
        bad = ~np.isfinite(values)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise VizError(f"{source}: {label} {col + 1} is not finite at time {t[row]} s")
    return Motion(
        time=t[keep],
        q6=q6[keep],
        q2000=q2000[keep],
        force=None if force is None else force[keep],
        kind=kind,
        source=Path(source).name,
    )


def frame_times(t_start: float, t_stop: float, fps: float) -> np.ndarray:
    """Frame instants ``t_start + k / fps`` up to and including ``t_stop``.

    Parameters
    ----------
    t_start, t_stop : float
        Time span, s, ``t_stop >= t_start``.
    fps : float
        Frames per second of simulated time, > 0.

    Returns
    -------
    ndarray
        At least one instant; computed from an integer counter, never accumulated.

    Raises
    ------
    VizError
        ``fps`` not positive or the span reversed.
    """
    if not fps > 0:
        raise VizError(f"fps={fps}: must be positive")
    if t_stop < t_start:
        raise VizError(f"time span [{t_start}, {t_stop}] s is reversed")
    n = int(math.floor((t_stop - t_start) * fps + 1e-9)) + 1
    return t_start + np.arange(n) / fps


def sample_motion(motion: Motion, times, force_window: float = 0.0) -> Motion:
    """Joint values (and force) at ``times`` by linear interpolation between recorded rows.

    Parameters
    ----------
    motion : Motion
        Recorded motion.
    times : array_like
        Instants, s, inside ``[motion.time[0], motion.time[-1]]``.
    force_window : float
        When positive, the force at ``t`` is the largest (by magnitude) of the interpolated
        value and the recorded rows in ``[t - force_window / 2, t + force_window / 2)``, so a
        pulse shorter than a frame (the 0.05 s disturbance of 5.6) is not lost between frames.

    Returns
    -------
    Motion

    Raises
    ------
    VizError
        A time outside the recorded span (the message names it and the span).
    """
    times = np.atleast_1d(np.asarray(times, dtype=float))
    t0, t1 = float(motion.time[0]), float(motion.time[-1])
    tol = 1e-9 * max(1.0, abs(t1))
    for t in times:
        if not (t0 - tol <= t <= t1 + tol):
            raise VizError(f"time {t:g} s is outside the recorded span [{t0:g}, {t1:g}] s")

    def interp(values):
        if len(motion.time) == 1:
            return np.repeat(values[:1], len(times), axis=0)
        return np.column_stack(
            [np.interp(times, motion.time, values[:, j]) for j in range(values.shape[1])]
        )

    force = None
    if motion.force is not None:
        force = interp(motion.force)
        if force_window > 0.0:
            force = _hold_peaks(motion, times, force, force_window)
    return replace(
        motion, time=times, q6=interp(motion.q6), q2000=interp(motion.q2000), force=force
    )


def _hold_peaks(motion: Motion, times, force: np.ndarray, window: float) -> np.ndarray:
    """Replace each force by the largest recorded one within the window around its time."""
    magnitude = np.linalg.norm(motion.force, axis=1)
    lo = np.searchsorted(motion.time, times - 0.5 * window, side="left")
    hi = np.searchsorted(motion.time, times + 0.5 * window, side="left")
    out = force.copy()
    for k, (a, b) in enumerate(zip(lo, hi, strict=True)):
        if b > a:
            j = a + int(np.argmax(magnitude[a:b]))
            if magnitude[j] > np.linalg.norm(out[k]):
                out[k] = motion.force[j]
    return out


# --------------------------------------------------------------------------- geometry


def irb6_points(q, tool_length: float = 0.0) -> np.ndarray:
    """IRB 6 link points in world (= IRB 6 base), as forward6.m's v1..v5 (thesis Appendix A).

    Parameters
    ----------
    q : array_like, shape (5,)
        Joint values, rad (limits not checked).
    tool_length : float
        Tool length beyond the flange, m.

    Returns
    -------
    ndarray, shape (6, 3)
        Floor point under the base, then v1 (top of the base), v2 (shoulder), v3 (elbow),
        v4 (wrist), v5 (tool centre point = ``irb6.fk(q, tool_length)`` position).
    """
    pts = np.asarray(irb6.link_points(q, tool_length), dtype=float)
    return np.vstack([np.zeros(3), pts])


def irb2000_points(q) -> np.ndarray:
    """IRB 2000 link points in world: base origin, frames 1..6, S, TCP (thesis Table 2.1).

    Parameters
    ----------
    q : array_like, shape (6,)
        Absolute joint values, rad (limits not checked).

    Returns
    -------
    ndarray, shape (9, 3)
        Origins of the base frame and of ``irb2000.fk_frames(q)`` mapped to world by
        :data:`robotics.cell.T_WORLD_IRB2000`.
    """
    return _irb2000_world_points(irb2000.fk_frames(q))


def _irb2000_world_points(frames: Sequence[np.ndarray]) -> np.ndarray:
    pts = np.vstack([np.zeros(3)] + [np.asarray(T)[:3, 3] for T in frames])
    R, p = cell.T_WORLD_IRB2000[:3, :3], cell.T_WORLD_IRB2000[:3, 3]
    return pts @ R.T + p


def _limits_pair(limits) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = limits
    return np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def joint_limit_violations(q6, q2000) -> tuple[Violation, ...]:
    """Every joint of both robots outside its limits (never raises on a violation).

    Parameters
    ----------
    q6 : array_like, shape (5,)
        IRB 6 joints, rad; limits :data:`robotics.irb6.JOINT_LIMITS` and the joint 2 -
        joint 3 limit :data:`robotics.irb6.J23_LIMIT` (forward6.m).
    q2000 : array_like, shape (6,)
        IRB 2000 joints, rad; limits :data:`robotics.irb2000.JOINT_LIMITS`.

    Returns
    -------
    tuple of Violation
        IRB 6 first, in joint order.
    """
    out = []
    for robot, q, limits in (
        ("IRB6", np.asarray(q6, dtype=float), irb6.JOINT_LIMITS),
        ("IRB2000", np.asarray(q2000, dtype=float), irb2000.JOINT_LIMITS),
    ):
        lower, upper = _limits_pair(limits)
        for i, (v, lo, hi) in enumerate(zip(q, lower, upper, strict=True)):
            if v < lo or v > hi:
                out.append(Violation(robot, f"joint {i + 1}", float(v), float(lo), float(hi)))
        if robot == "IRB6":
            lo23, hi23 = _j23_limits()
            d = float(q[1] - q[2])
            if d < lo23 or d > hi23:
                out.append(Violation(robot, "joint 2 - joint 3", d, lo23, hi23))
    return tuple(out)


def _j23_limits() -> tuple[float, float]:
    lim = np.atleast_1d(np.asarray(irb6.J23_LIMIT, dtype=float))
    if lim.size == 1:
        return -abs(float(lim[0])), abs(float(lim[0]))
    return float(lim[0]), float(lim[1])


def scene_state(t: float, q6, q2000, force=None, tool_length: float = 0.0) -> SceneState:
    """Everything drawn at one instant, from the robotics kinematics.

    Parameters
    ----------
    t : float
        Time, s.
    q6, q2000 : array_like
        Joint values of the IRB 6 (5) and the IRB 2000 (6), rad.
    force : array_like, shape (3,), optional
        Contact force in the IRB 2000 TCP frame, N.
    tool_length : float
        IRB 6 tool length, m.

    Returns
    -------
    SceneState
    """
    T_tool6 = np.asarray(irb6.fk(q6, tool_length=tool_length, check=False), dtype=float)
    frames = irb2000.fk_frames(q2000)
    T_tcp = cell.T_WORLD_IRB2000 @ frames[-1]
    f_world = None if force is None else T_tcp[:3, :3] @ np.asarray(force, dtype=float)[:3]
    return SceneState(
        time=float(t),
        p6=irb6_points(q6, tool_length),
        p2000=_irb2000_world_points(frames),
        T_tool6=T_tool6,
        T_tcp2000=T_tcp,
        T_beam_end=np.asarray(wrench.beam_end_pose(T_tool6), dtype=float),
        force=f_world,
        violations=joint_limit_violations(q6, q2000),
    )


def _states(motion: Motion, tool_length: float) -> list[SceneState]:
    return [
        scene_state(
            motion.time[k],
            motion.q6[k],
            motion.q2000[k],
            None if motion.force is None else motion.force[k],
            tool_length,
        )
        for k in range(len(motion.time))
    ]


def _nice_force_scale(f_max: float) -> float:
    """Scale (m/N) making ``f_max`` about FORCE_ARROW_TARGET long, rounded down to 1-2-5."""
    if not f_max > 1e-9:
        return DEFAULT_FORCE_SCALE
    raw = FORCE_ARROW_TARGET / f_max
    exponent = math.floor(math.log10(raw))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10.0**exponent <= raw * (1 + 1e-12):
            return mantissa * 10.0**exponent
    return 10.0**exponent


def _force_scale_text(scale: float) -> str:
    """Legend text for a force scale in m/N, for example ``"0.1 m = 10 N"``."""
    newtons = 0.1 / scale
    return f"contact force, 0.1 m = {newtons:.3g} N"


# --------------------------------------------------------------------------- drawing


def _triad_segments(T: np.ndarray, length: float) -> list[np.ndarray]:
    o = T[:3, 3]
    return [np.vstack([o, o + length * T[:3, i]]) for i in range(3)]


def _arrow_polyline(base: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Shaft and a four-barb head, as one polyline broken by NaN rows."""
    n = float(np.linalg.norm(vec))
    if n < 1e-6:
        return np.full((2, 3), np.nan)
    u = vec / n
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a = np.cross(u, helper)
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    tip = base + vec
    head = min(0.3 * n, 0.06)
    gap = np.full(3, np.nan)
    rows = [base, tip]
    for w in (a, -a, b, -b):
        rows += [gap, tip, tip - head * u + 0.4 * head * w]
    return np.vstack(rows)


def _segments_polyline(points: np.ndarray, segments: Sequence[int]) -> np.ndarray:
    rows = []
    for s in sorted(set(segments)):
        rows += [points[s], points[s + 1], np.full(3, np.nan)]
    return np.vstack(rows) if rows else np.full((2, 3), np.nan)


def _bounds(states: Sequence[SceneState], force_scale: float) -> tuple[np.ndarray, np.ndarray]:
    pts = [np.zeros((1, 3)), cell.T_WORLD_IRB2000[:3, 3][None, :]]
    for s in states:
        pts += [s.p6, s.p2000, s.T_beam_end[:3, 3][None, :]]
        if s.force is not None:
            pts.append((s.T_tcp2000[:3, 3] + force_scale * s.force)[None, :])
    allp = np.vstack(pts)
    allp = allp[np.isfinite(allp).all(axis=1)]  # a diverged (NaN) force is not drawn
    lo, hi = allp.min(axis=0) - 0.25, allp.max(axis=0) + 0.25
    lo[2] = 0.0
    return lo, hi


class TaskView:
    """One reusable matplotlib 3D figure of the cell, updated per frame (Agg, no pyplot).

    The static parts (axes, floor marks, legend, bases) are drawn once; each frame restores
    that background and draws only the moving artists (blitting): about 5 times faster than
    redrawing the whole figure (20-40 ms against 100-200 ms a frame at 800x600).

    Parameters
    ----------
    bounds : tuple of ndarray
        World box ``(lower, upper)`` to show, m; the axes keep equal scales.
    force_scale : float
        Arrow length per newton, m/N.
    title : str
        Figure title.
    size : tuple of int
        Image width and height, pixels.
    show_force : bool
        Draw the force arrow and its legend entry.
    elevation, azimuth : float
        Camera angles, degrees.
    """

    def __init__(
        self,
        bounds,
        force_scale: float,
        title: str,
        size: tuple[int, int] = DEFAULT_SIZE,
        show_force: bool = True,
        elevation: float = DEFAULT_ELEVATION,
        azimuth: float = DEFAULT_AZIMUTH,
    ):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D

        width, height = size
        if width < 100 or height < 100:
            raise VizError(f"size={width}x{height}: each side must be at least 100 pixels")
        self.size = (int(width), int(height))
        self.force_scale = float(force_scale)
        self.show_force = show_force
        dpi = 100
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.0, 0.0, 1.0, 0.93), projection="3d")
        self.ax = ax
        lo, hi = (np.asarray(b, dtype=float) for b in bounds)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(tuple(hi - lo), zoom=1.15)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.zaxis.set_rotate_label(False)
        ax.set_zlabel("z [m]", rotation=90)
        ax.view_init(elev=elevation, azim=azimuth)
        ax.tick_params(labelsize=7)
        self.fig.suptitle(title, fontsize=10, y=0.985)

        # static: robot bases as squares on the floor and the world frame
        for T, half in ((np.eye(4), 0.2), (cell.T_WORLD_IRB2000, 0.3)):
            corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 0]])
            c = (corners * half) @ T[:3, :3].T + T[:3, 3]
            ax.plot(c[:, 0], c[:, 1], c[:, 2], color="0.45", lw=1.0)
        for seg, colour in zip(_triad_segments(np.eye(4), 0.3), "rgb", strict=True):
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=colour, lw=1.0, alpha=0.6)

        def line(**kw):
            (artist,) = ax.plot([], [], [], animated=True, **kw)
            return artist

        self.irb6_line = line(color="tab:blue", lw=4, marker="o", ms=4, solid_capstyle="round")
        self.irb2000_line = line(color="tab:orange", lw=4, marker="o", ms=4, solid_capstyle="round")
        self.limit_line = line(color="red", lw=7, alpha=0.85)
        self.beam_line = line(color="saddlebrown", lw=5, solid_capstyle="butt")
        self.gap_line = line(color="magenta", lw=1.5, ls=":")
        self.triads = [line(color=c, lw=2) for c in "rgbrgb"]
        self.force_line = line(color="purple", lw=2.5)
        self.labels = [
            ax.text(
                0,
                0,
                0,
                "",
                color="red",
                fontsize=7,
                animated=True,
                bbox={"facecolor": "white", "alpha": 0.75, "edgecolor": "none", "pad": 1.0},
            )
            for _ in range(12)
        ]
        self.time_text = self.fig.text(0.01, 0.01, "", fontsize=9, animated=True)

        handles = [
            Line2D([], [], color="tab:blue", lw=4, label="IRB 6 (master)"),
            Line2D([], [], color="tab:orange", lw=4, label="IRB 2000 (slave)"),
            Line2D([], [], color="saddlebrown", lw=5, label="beam, 1.0 m from the IRB 6 tool"),
            Line2D([], [], color="red", lw=5, label="joint out of its limits (thick, labelled)"),
            Line2D([], [], color="r", lw=1.5,
                   label="tool frames: x red, y green, z blue (thin)"),
        ]
        if show_force:
            handles.append(
                Line2D([], [], color="purple", lw=2.5, label=_force_scale_text(self.force_scale))
            )
        self.fig.legend(
            handles=handles,
            loc="upper right",
            fontsize=7,
            framealpha=0.8,
            bbox_to_anchor=(0.995, 0.94),
        )
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    @staticmethod
    def _set(artist, xyz: np.ndarray) -> None:
        artist.set_data_3d(xyz[:, 0], xyz[:, 1], xyz[:, 2])

    def update(self, state: SceneState) -> None:
        """Move every animated artist to ``state`` (does not render)."""
        self._set(self.irb6_line, state.p6)
        self._set(self.irb2000_line, state.p2000)
        beam = np.vstack([state.T_tool6[:3, 3], state.T_beam_end[:3, 3]])
        self._set(self.beam_line, beam)
        self._set(self.gap_line, np.vstack([state.T_beam_end[:3, 3], state.T_tcp2000[:3, 3]]))
        segs = _triad_segments(state.T_tool6, TRIAD_LENGTH)
        segs += _triad_segments(state.T_tcp2000, TRIAD_LENGTH)
        for artist, seg in zip(self.triads, segs, strict=True):
            self._set(artist, seg)
        if self.show_force and state.force is not None:
            self._set(
                self.force_line,
                _arrow_polyline(state.T_tcp2000[:3, 3], self.force_scale * state.force),
            )
        else:
            self._set(self.force_line, np.full((2, 3), np.nan))
        red6, red2000 = [], []
        for label in self.labels:
            label.set_text("")
        for k, v in enumerate(state.violations[: len(self.labels)]):
            if v.robot == "IRB6":
                segs_v, pts = IRB6_JOINT_SEGMENTS[v.joint], state.p6
                red6 += segs_v
            else:
                segs_v, pts = IRB2000_JOINT_SEGMENTS[v.joint], state.p2000
                red2000 += segs_v
            s = segs_v[-1]
            anchor = 0.5 * (pts[s] + pts[s + 1]) + np.array([0.0, 0.0, 0.07 * (k % 4)])
            text = self.labels[k]
            text.set_text(v.label)
            text.set_position((anchor[0], anchor[1]))
            text.set_3d_properties(anchor[2], None)
        red = np.vstack(
            [_segments_polyline(state.p6, red6), _segments_polyline(state.p2000, red2000)]
        )
        self._set(self.limit_line, red)
        stamp = f"t = {state.time:7.3f} s    beam end to IRB 2000 TCP: {1e3 * state.gap:.1f} mm"
        if state.violations:
            stamp += f"    {len(state.violations)} joint(s) out of limits"
        self.time_text.set_text(stamp)

    def render(self, state: SceneState) -> np.ndarray:
        """Image of ``state``.

        Returns
        -------
        ndarray, shape (height, width, 3), uint8
        """
        self.update(state)
        self.canvas.restore_region(self.background)
        renderer = self.canvas.get_renderer()
        for artist in (
            self.irb6_line,
            self.irb2000_line,
            self.limit_line,
            self.beam_line,
            self.gap_line,
            *self.triads,
            self.force_line,
            *self.labels,
            self.time_text,
        ):
            artist.draw(renderer)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        """Release the figure."""
        self.fig.clear()


def _view_for(
    motion: Motion,
    states: Sequence[SceneState],
    size: tuple[int, int],
    force_scale: float | None,
    camera: tuple[float, float] | None = None,
) -> TaskView:
    show_force = motion.force is not None
    if force_scale is None:
        norms = [float(np.linalg.norm(s.force)) for s in states if s.force is not None]
        f_max = max((n for n in norms if math.isfinite(n)), default=0.0)
        force_scale = _nice_force_scale(f_max)
    elif not force_scale > 0:
        raise VizError(f"force_scale={force_scale}: must be positive (m/N)")
    what = "results" if motion.kind == "results" else "reference trajectory"
    return TaskView(
        _bounds(states, force_scale if show_force else 0.0),
        force_scale,
        f"Cooperative task, {what}: {motion.source}",
        size=size,
        show_force=show_force,
        elevation=DEFAULT_ELEVATION if camera is None else float(camera[0]),
        azimuth=DEFAULT_AZIMUTH if camera is None else float(camera[1]),
    )


@dataclass(frozen=True)
class Rendered:
    """What :func:`render_animation` wrote.

    Attributes
    ----------
    gif : Path
        The animation.
    frames : int
        Number of frames.
    fps : int
        Frames per second (of simulated time = of playing time).
    seconds : float
        Wall-clock time to sample, render and write everything.
    mp4 : Path or None
        The MP4, when one was written.
    mp4_note : str
        Why no MP4 was written, or where it was; empty when none was asked for.
    pngs : list of Path
        The stills.
    """

    gif: Path
    frames: int
    fps: int
    seconds: float
    mp4: Path | None
    mp4_note: str
    pngs: list[Path]


def _check_fps(fps: int) -> int:
    if fps not in GIF_FPS:
        raise VizError(
            f"fps={fps}: a GIF plays in real time only when 100/fps is a whole number of "
            f"centiseconds; choose one of {', '.join(map(str, GIF_FPS))}"
        )
    return int(fps)


def render_animation(
    motion: Motion,
    out,
    fps: int = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    tool_length: float = 0.0,
    force_scale: float | None = None,
    camera: tuple[float, float] | None = None,
    mp4: bool = False,
    stills: Sequence[float] = (),
) -> Rendered:
    """Write the animation of ``motion`` as a GIF (and an MP4, and PNG stills) in real time.

    Parameters
    ----------
    motion : Motion
        From :func:`read_motion`.
    out : str or Path
        GIF file to write (its folder is created).
    fps : int
        Frames per second of simulated time, one of :data:`GIF_FPS`.
    size : tuple of int
        Width, height in pixels.
    tool_length : float
        IRB 6 tool length, m (as the IRB 6 FMU parameter).
    force_scale : float, optional
        Force arrow scale, m/N; chosen from the largest force when omitted.
    mp4 : bool
        Also write ``out`` with suffix ``.mp4`` through ffmpeg when ffmpeg is on PATH; when
        it is not, the result says so and no MP4 is written.
    camera : tuple of float, optional
        Camera ``(elevation, azimuth)`` in degrees; default :data:`DEFAULT_ELEVATION`,
        :data:`DEFAULT_AZIMUTH`.
    stills : sequence of float
        Times (s) of PNG stills, written as ``<stem>_t<time>.png`` beside ``out``.

    Returns
    -------
    Rendered
        What was written and how long it took.

    Raises
    ------
    VizError
        Bad fps, size, scale, or a still time outside the recorded span.
    """

    fps = _check_fps(fps)
    out = Path(out)
    started = _time.perf_counter()
    times = frame_times(float(motion.time[0]), float(motion.time[-1]), fps)
    still_times = [float(t) for t in stills]
    sampled = sample_motion(motion, times, force_window=1.0 / fps)
    still_motion = sample_motion(motion, still_times) if still_times else None
    states = _states(sampled, tool_length)
    still_states = _states(still_motion, tool_length) if still_motion is not None else []
    view = _view_for(motion, states + still_states, size, force_scale, camera)
    out.parent.mkdir(parents=True, exist_ok=True)
    pngs = _write_stills(view, still_states, out)
    images = []
    palette = None
    ffmpeg = shutil.which("ffmpeg") if mp4 else None
    mp4_path = out.with_suffix(".mp4") if ffmpeg else None
    proc = _start_ffmpeg(ffmpeg, view.size, fps, mp4_path) if ffmpeg else None
    try:
        for state in states:
            rgb = view.render(state)
            if proc is not None:
                proc.stdin.write(rgb.tobytes())
            if palette is None:
                palette = _gif_palette(rgb)
            images.append(_quantize(rgb, palette))
    finally:
        if proc is not None:
            proc.stdin.close()
            proc.wait()
        view.close()
    if proc is not None and proc.returncode != 0:
        raise VizError(f"ffmpeg failed with status {proc.returncode} writing {mp4_path}")
    _write_gif(out, images, palette, fps)
    if mp4 and not ffmpeg:
        note = "ffmpeg is not on PATH: no MP4 written"
    elif mp4:
        note = f"wrote {mp4_path}"
    else:
        note = ""
    return Rendered(out, len(images), fps, _time.perf_counter() - started, mp4_path, note, pngs)


def _start_ffmpeg(ffmpeg: str, size: tuple[int, int], fps: int, path: Path):
    """An ffmpeg process encoding raw RGB frames from its stdin to an H.264 MP4."""
    w, h = size
    if w % 2 or h % 2:
        raise VizError(f"size={w}x{h}: an MP4 (yuv420p) needs an even width and height")
    argv = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"]
    argv += ["-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-an", "-vcodec", "libx264"]
    argv += ["-pix_fmt", "yuv420p", str(path)]
    return subprocess.Popen(argv, stdin=subprocess.PIPE)


#: Palette index of "unchanged since the previous frame" in the GIF.
_TRANSPARENT = 255
#: Colours every frame may need although the first one lacks them (limit red, labels).
_SWATCH = ("red", "purple", "magenta", "saddlebrown", "tab:blue", "tab:orange", "r", "g", "b")


def _gif_palette(first_frame: np.ndarray):
    """One palette for the whole GIF: the first frame's colours plus exact drawing colours.

    128 colours from the first frame (median cut), then every colour of :data:`_SWATCH`
    exactly and blended half-way with white (anti-aliased edges), so the robots, the beam,
    the triads, the force and the red limit highlight keep their true colours in every frame.
    The palette is padded to 256 entries by repeating its last colour; index
    :data:`_TRANSPARENT` (255) is therefore never needed for a colour (:func:`_quantize`).
    A shared palette keeps colours steady and lets unchanged pixels be skipped.
    """
    from matplotlib.colors import to_rgb
    from PIL import Image

    base = Image.fromarray(first_frame).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    used = len(base.getcolors(256) or ())
    entries = list(base.getpalette()[: 3 * used])
    for name in _SWATCH:
        colour = [round(255 * c) for c in to_rgb(name)]
        entries += colour + [(c + 255) // 2 for c in colour]
    while len(entries) < 3 * 256:
        entries += entries[-3:]
    palette = Image.new("P", (1, 1))
    palette.putpalette(entries[: 3 * 256])
    return palette


def _quantize(rgb: np.ndarray, palette) -> np.ndarray:
    """Palette indices of an RGB frame, never :data:`_TRANSPARENT`."""
    from PIL import Image

    indices = np.asarray(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
    if np.any(indices == _TRANSPARENT):
        # entry 255 repeats an earlier colour: use that entry instead
        entries = np.asarray(palette.getpalette()[: 3 * 256]).reshape(-1, 3)
        same = int(np.flatnonzero((entries == entries[_TRANSPARENT]).all(axis=1))[0])
        indices = np.where(indices == _TRANSPARENT, same, indices).astype(np.uint8)
    return indices


def _write_gif(out: Path, frames: Sequence[np.ndarray], palette, fps: int) -> None:
    """Write palette-index frames as a looping GIF, ``1/fps`` s per frame.

    Pixels equal to the previous frame become the transparent index 255 (the frames are
    drawn over each other, disposal 1), so the static background is stored once: about 7
    times smaller files than full frames, decoding to the same images.
    """
    from PIL import Image

    images = []
    for k, frame in enumerate(frames):
        data = frame.copy()
        if k:
            data[frame == frames[k - 1]] = _TRANSPARENT
        image = Image.fromarray(data, mode="P")
        image.putpalette(palette.getpalette())
        images.append(image)
    images[0].save(
        out,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=1000 // fps,
        loop=0,
        optimize=False,
        disposal=1,
        transparency=_TRANSPARENT,
    )


def _still_path(out: Path, t: float) -> Path:
    return out.with_name(f"{out.stem}_t{t:.3f}.png")


def _write_stills(view: TaskView, states: Sequence[SceneState], out: Path) -> list[Path]:
    from PIL import Image

    paths = []
    for state in states:
        path = _still_path(out, state.time)
        Image.fromarray(view.render(state)).save(path, format="PNG")
        paths.append(path)
    return paths


def render_stills(
    motion: Motion,
    times: Sequence[float],
    out,
    size: tuple[int, int] = DEFAULT_SIZE,
    tool_length: float = 0.0,
    force_scale: float | None = None,
    camera: tuple[float, float] | None = None,
) -> list[Path]:
    """Write PNG stills at ``times`` only (no animation), camera fitted to the whole motion.

    Parameters
    ----------
    motion : Motion
        From :func:`read_motion`.
    times : sequence of float
        Still times, s, inside the recorded span.
    out : str or Path
        Base name: stills are ``<stem>_t<time>.png`` beside it.
    size, tool_length, force_scale, camera
        As :func:`render_animation`.

    Returns
    -------
    list of Path

    Raises
    ------
    VizError
        A time outside the recorded span, or no time given.
    """
    if not len(times):
        raise VizError("no still times given")
    out = Path(out)
    # the frames the animation would have: same axes and force scale as its stills
    frames = frame_times(float(motion.time[0]), float(motion.time[-1]), DEFAULT_FPS)
    states_all = _states(sample_motion(motion, frames, force_window=1.0 / DEFAULT_FPS), tool_length)
    stills = _states(sample_motion(motion, list(times)), tool_length)
    view = _view_for(motion, states_all + stills, size, force_scale, camera)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        return _write_stills(view, stills, out)
    finally:
        view.close()


# --------------------------------------------------------------------------- command line


def _default_trajectory() -> Path:
    return Path(str(resources.files("robotics") / "data" / "default_trajectory.csv"))


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as e:
        raise argparse.ArgumentTypeError(
            f"size {text!r}: expected WIDTHxHEIGHT, e.g. 800x600"
        ) from e
    return w, h


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m robotics.viz",
        description="3D view of both robots, the beam and the contact force from a results "
        "CSV or a reference trajectory table: a real-time GIF (MP4 with ffmpeg) and PNG stills.",
    )
    p.add_argument(
        "results",
        nargs="?",
        help="results CSV (time, irb6.q[1..5], irb2000.q[1..6], "
        "optionally contact.F_contact[1..3])",
    )
    p.add_argument(
        "--trajectory",
        nargs="?",
        const="",
        default=None,
        metavar="TABLE",
        help="view a reference trajectory table instead (default: the bundled "
        "robotics/data/default_trajectory.csv)",
    )
    p.add_argument("--out", required=True, help="GIF to write; stills go beside it")
    p.add_argument(
        "--at",
        nargs="+",
        type=float,
        default=[],
        metavar="T",
        help="also write PNG stills at these times, s",
    )
    p.add_argument(
        "--fps",
        type=int,
        default=DEFAULT_FPS,
        help=f"frames per second of simulated time, one of {GIF_FPS} (default {DEFAULT_FPS})",
    )
    p.add_argument("--mp4", action="store_true", help="also write an MP4 (needs ffmpeg on PATH)")
    p.add_argument("--no-animation", action="store_true", help="write only the --at stills")
    p.add_argument(
        "--size",
        type=_parse_size,
        default=DEFAULT_SIZE,
        metavar="WxH",
        help="image size in pixels (default 800x600)",
    )
    p.add_argument(
        "--tool-length",
        type=float,
        default=0.0,
        help="IRB 6 tool length beyond the flange, m (default 0)",
    )
    p.add_argument(
        "--force-scale",
        type=float,
        default=None,
        metavar="M_PER_N",
        help="force arrow length per newton, m/N (default: automatic)",
    )
    p.add_argument(
        "--camera",
        type=float,
        nargs=2,
        default=None,
        metavar=("ELEV", "AZIM"),
        help="camera elevation and azimuth, degrees (default: square to the line between "
        f"the bases, {DEFAULT_ELEVATION:.0f} {DEFAULT_AZIMUTH:.0f})",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; returns the exit status (2 on bad input)."""
    args = _parser().parse_args(argv)
    try:
        if args.trajectory is not None:
            if args.results:
                raise VizError("give either a results file or --trajectory, not both")
            path = Path(args.trajectory) if args.trajectory else _default_trajectory()
            motion = read_motion(path, kind="trajectory")
        elif args.results:
            motion = read_motion(args.results)
        else:
            raise VizError("no input: give a results CSV or --trajectory [TABLE]")
        if args.no_animation:
            for png in render_stills(
                motion,
                args.at,
                args.out,
                size=args.size,
                tool_length=args.tool_length,
                force_scale=args.force_scale,
                camera=args.camera,
            ):
                print(f"wrote {png}")
            return 0
        info = render_animation(
            motion,
            args.out,
            fps=args.fps,
            size=args.size,
            tool_length=args.tool_length,
            force_scale=args.force_scale,
            camera=args.camera,
            mp4=args.mp4,
            stills=args.at,
        )
    except RoboticsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(
        f"wrote {info.gif} ({info.frames} frames at {info.fps} fps, "
        f"rendered in {info.seconds:.2f} s)"
    )
    if info.mp4_note:
        print(info.mp4_note)
    for png in info.pngs:
        print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
