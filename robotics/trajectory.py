"""Master and slave reference trajectories (thesis 3, 5.1, Figure C.1) and their table.

Pipeline (``generate``)
-----------------------
1. Cartesian path of the IRB 6 tool through the waypoints with zones (:mod:`robotics.path`).
2. Joint path of the IRB 6 by variable-step splines, wrist joints 4 and 5 fixed or
   interpolated (:func:`robotics.jointpath.cart2jsp6`).
3. Velocity profile (:mod:`robotics.velocity_profile`): the thesis' receding LP with the linear
   or symmetric end, or the whole-path optimum; resampled at ``h = 5 ms``; if the motion is
   shorter than ``min_duration`` the final pose is held.
4. IRB 6 joint references ``q6_ref(t_k) = phi(l(t_k))``.
5. IRB 2000 nominal references (thesis 5.1, Figure C.1): at every sample the beam end pose
   (:func:`robotics.wrench.beam_end_pose`: 1.0 m along the IRB 6 tool x axis, grasp rotation
   R of 5.1), expressed in the IRB 2000 base frame (at [1.15, -2.15, 0] m, turned pi/4), its
   inverse kinematics nearest to the previous sample, ``q_nom``; ``qd_nom`` by the filtered
   derivative ``s / (0.01 s + 1)`` of ``derjoints``.
6. :func:`check_joint` on the whole reference of both robots.

Table
-----
CSV with a header row ``time,q6_ref[1],...,q6_ref[5],q_nom[1],...,q_nom[6],qd_nom[1],...,
qd_nom[6]``, one row every ``h``, SI units (s, rad, rad/s). The Trajectory FMU interpolates it
linearly; :func:`load_table` reads it back.

Command line
------------
``python -m robotics.trajectory [CONFIG.json] --out traj.csv [--plots DIR]``; the JSON keys are
the fields of :class:`TrajectoryConfig` (``limits`` as a dict of :class:`Limits` fields).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robotics.errors import RoboticsError
from robotics.frames import inv_transform

__all__ = [
    "TrajectoryError",
    "ReferenceLimitError",
    "TableError",
    "TrajectoryConfig",
    "DEFAULT_CONFIG",
    "THESIS_TEST_CONFIG",
    "Trajectory",
    "TABLE_COLUMNS",
    "DEFAULT_TABLE",
    "generate",
    "slave_pose",
    "slave_references",
    "check_joint",
    "write_table",
    "load_table",
    "generate_profiles",
    "plot_figures",
    "main",
]

#: Column names of the trajectory table (1-based FMI structured names).
TABLE_COLUMNS = (
    ["time"]
    + [f"q6_ref[{i}]" for i in range(1, 6)]
    + [f"q_nom[{i}]" for i in range(1, 7)]
    + [f"qd_nom[{i}]" for i in range(1, 7)]
)
#: The default table bundled with the Trajectory FMU.
DEFAULT_TABLE = Path(__file__).resolve().parent / "data" / "default_trajectory.csv"


class TrajectoryError(RoboticsError):
    """A trajectory cannot be generated from its configuration."""


class ReferenceLimitError(TrajectoryError):
    """A joint reference leaves its limits: names the robot, joint, sample and time.

    Attributes
    ----------
    robot, joint : str
    sample : int
        0-based row of the reference.
    time : float
        s.
    value, lower, upper : float
        rad.
    """

    def __init__(self, robot, joint, sample, time, value, lower, upper):
        self.robot, self.joint, self.sample, self.time = robot, joint, sample, time
        self.value, self.lower, self.upper = value, lower, upper
        super().__init__(
            f"{robot}: {joint} = {math.degrees(value):.4f} deg at sample {sample} "
            f"(t = {time:.3f} s) is outside its limits [{math.degrees(lower):.1f}, "
            f"{math.degrees(upper):.1f}] deg"
        )


class TableError(TrajectoryError):
    """A trajectory table file is malformed: names the file and line."""


def _limits_default():
    from robotics.velocity_profile import THESIS_LIMITS

    return THESIS_LIMITS


@dataclass(frozen=True)
class TrajectoryConfig:
    """Everything :func:`generate` needs, SI units.

    Attributes
    ----------
    waypoints : list of [x, y, z]
        IRB 6 tool positions in world (m).
    zones : float or list of float
        Zone radii at the interior waypoints (m).
    j4, j5 : float or list of float
        IRB 6 wrist joints (rad): fixed (thesis) or one value per waypoint (interpolated).
    tool_length : float
        IRB 6 tool length beyond the flange (m).
    gamma : float
        Largest Cartesian deviation of the joint path (m) (thesis: maxerror).
    delta : float
        Initial spline step (m).
    dl : float
        Path sample spacing of the velocity profile (m) (thesis test case: 0.01).
    n : int
        Horizon of the thesis' LP (thesis: 10).
    method : str
        ``"linear"``, ``"symmetric"`` or ``"optimal"``.
    limits : Limits
        Path and IRB 6 joint limits (thesis: path2traj defaults).
    h : float
        Table period (s) (thesis: 0.005).
    min_duration : float
        Shortest table (s); the final pose is held until then.
    tau : float
        Time constant of the velocity filter (s) (thesis derjoints: 0.01).
    q2000_near : list of float
        IRB 2000 joints the first inverse kinematics solution is chosen near (rad).
    """

    waypoints: tuple
    zones: float | tuple = 0.0
    j4: float | tuple = 0.0
    j5: float | tuple = 0.0
    tool_length: float = 0.0
    gamma: float = 1e-4
    delta: float = 0.01
    dl: float = 0.01
    n: int = 10
    method: str = "symmetric"
    limits: object = field(default_factory=_limits_default)
    h: float = 0.005
    min_duration: float = 6.0
    tau: float = 0.01
    q2000_near: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def from_dict(cls, data: dict, source: str = "configuration") -> TrajectoryConfig:
        """Build a configuration from a JSON-like dict; missing keys take the defaults.

        Parameters
        ----------
        data : dict
        source : str
            Name of the origin (file name) for error messages.

        Returns
        -------
        TrajectoryConfig

        Raises
        ------
        TrajectoryError
            An unknown key (in the configuration or in ``limits``), or a value of the wrong type.
        """
        from robotics.velocity_profile import Limits

        if not isinstance(data, dict):
            raise TrajectoryError(f"{source}: the configuration must be a JSON object")
        known = {f.name for f in dataclasses.fields(cls)}
        for key in data:
            if key not in known:
                raise TrajectoryError(f"{source}: unrecognized key {key!r}")
        values = {**dataclasses.asdict(DEFAULT_CONFIG), **data}
        values["limits"] = DEFAULT_CONFIG.limits
        if "limits" in data:
            lim = data["limits"]
            lim_known = {f.name for f in dataclasses.fields(Limits)}
            if not isinstance(lim, dict):
                raise TrajectoryError(
                    f"{source}: limits must be an object with keys among {sorted(lim_known)}")
            for key, value in lim.items():
                if key not in lim_known:
                    raise TrajectoryError(f"{source}: limits: unrecognized key {key!r} (the "
                                          f"keys are {', '.join(sorted(lim_known))})")
                try:
                    np.asarray(value, dtype=float)
                except (TypeError, ValueError):
                    raise TrajectoryError(f"{source}: limits: {key} = {value!r} is not a "
                                          f"number or a list of numbers") from None
            values["limits"] = Limits(**{**dataclasses.asdict(DEFAULT_CONFIG.limits), **lim})
        for key in ("waypoints", "zones", "j4", "j5", "q2000_near"):
            if isinstance(values[key], list):
                values[key] = _tupled(values[key])
        return cls(**values)

    def to_dict(self) -> dict:
        """JSON-ready dict of the configuration."""
        d = dataclasses.asdict(self)
        limits = dataclasses.asdict(self.limits)
        d["limits"] = {k: np.asarray(v).tolist() for k, v in limits.items()}
        return json.loads(json.dumps(d, default=lambda o: np.asarray(o).tolist()))


#: The default trajectory of the study (robotics/data/README.md): IRB 6 tool positions about
#: 0.8 m from its base axis, 1.1-1.35 m high, between azimuth -58 and -40 deg, so that the beam
#: (along the tool x axis, radially outwards) points towards the IRB 2000; about 1 m of path.
DEFAULT_CONFIG = TrajectoryConfig(
    waypoints=(
        (0.420, -0.680, 1.150),
        (0.560, -0.660, 1.320),
        (0.640, -0.480, 1.250),
        (0.520, -0.450, 1.080),
        (0.420, -0.600, 1.100),
        (0.500, -0.700, 1.250),
    ),
    zones=0.05,
    j4=0.0,
    j5=0.0,
)

#: The thesis' test case of 3.3 (limits -2 <= a <= 2, 0 <= v <= 0.25, |qd| <= 4,
#: -2 <= qdd <= 2, n = 10, dl = 0.01) on a simple IRB 6 path: two segments with a zone.
THESIS_TEST_CONFIG = TrajectoryConfig(
    waypoints=((0.45, -0.70, 1.20), (0.40, -0.85, 1.25), (0.55, -0.80, 1.15)),
    zones=0.05,
    j4=0.1,
    min_duration=0.0,
)


@dataclass(frozen=True)
class Trajectory:
    """A generated trajectory: the table columns and what led to them.

    Attributes
    ----------
    time : ndarray, shape (K,)
        ``t_k = k h`` (s).
    q6 : ndarray, shape (K, 5)
        IRB 6 joint references (rad).
    q_nom, qd_nom : ndarray, shape (K, 6)
        IRB 2000 nominal joint positions (rad) and velocities (rad/s).
    config : TrajectoryConfig
    path, spline, samples, profile, resampled
        The intermediate results (CartesianPath, JointSpline, PathSamples, VelocityProfile,
        Resampled).
    """

    time: np.ndarray
    q6: np.ndarray
    q_nom: np.ndarray
    qd_nom: np.ndarray
    config: TrajectoryConfig
    path: object
    spline: object
    samples: object
    profile: object
    resampled: object


def generate(config: TrajectoryConfig = DEFAULT_CONFIG) -> Trajectory:
    """Generate the references of both robots (module docstring, steps 1-6).

    Parameters
    ----------
    config : TrajectoryConfig, optional
        Default :data:`DEFAULT_CONFIG`.

    Returns
    -------
    Trajectory

    Raises
    ------
    PathError, JointPathError, InfeasibleProfileError
        From the path, joint path and profile steps.
    ReferenceLimitError
        If a reference of either robot leaves its joint limits (joint, sample, time named).
    UnreachablePoseError, JointLimitError
        If the IRB 6 path or an IRB 2000 pose is out of reach.
    """
    from robotics.jointpath import cart2jsp6
    from robotics.path import make_path
    from robotics.velocity_profile import profile, resample, sample_path

    path = make_path(config.waypoints, config.zones)
    spline = cart2jsp6(path, gamma=config.gamma, delta=config.delta, j4=config.j4, j5=config.j5,
                       tool_length=config.tool_length)
    samples = sample_path(spline, config.dl)
    prof = profile(samples, config.limits, method=config.method, n=config.n)
    res = resample(prof, h=config.h, hold=config.min_duration)
    q6 = spline.evaluate(res.l)
    check_joint(res.t, q6, robot="IRB6")
    q_nom, qd_nom = slave_references(q6, config.tool_length, config.q2000_near, config.h,
                                     config.tau)
    check_joint(res.t, q_nom, robot="IRB2000")
    return Trajectory(res.t, q6, q_nom, qd_nom, config, path, spline, samples, prof, res)


def slave_pose(q6, tool_length: float = 0.0) -> np.ndarray:
    """Nominal IRB 2000 TCP pose in its base frame for an IRB 6 configuration (thesis 5.1).

    ``T_base = T_WORLD_IRB2000^-1 beam_end_pose(fk6(q6))`` (Figure C.1).

    Parameters
    ----------
    q6 : array_like, shape (5,)
        IRB 6 joints (rad).
    tool_length : float, optional
        IRB 6 tool length (m).

    Returns
    -------
    ndarray, shape (4, 4)
    """
    from robotics import cell, irb6, wrench

    T6 = irb6.fk(q6, tool_length=tool_length, check=False)
    return inv_transform(cell.T_WORLD_IRB2000) @ wrench.beam_end_pose(T6)


def slave_references(q6, tool_length: float = 0.0, q_near=None, h: float = 0.005,
                     tau: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """IRB 2000 nominal joint positions and velocities along an IRB 6 reference (thesis 5.1).

    Parameters
    ----------
    q6 : array_like, shape (K, 5)
        IRB 6 joint references at ``t_k = k h`` (rad).
    tool_length : float, optional
        IRB 6 tool length (m).
    q_near : array_like, shape (6,), optional
        Joints the first solution is chosen near (default zeros); later samples take the
        solution nearest to the previous sample.
    h, tau : float, optional
        Period and filter time constant (s) of
        :func:`robotics.velocity_profile.filtered_derivative`.

    Returns
    -------
    q_nom, qd_nom : ndarray, shape (K, 6)

    Raises
    ------
    TrajectoryError
        If a sample's pose is unreachable (sample named).
    """
    from robotics import irb2000
    from robotics.velocity_profile import filtered_derivative

    q6 = np.asarray(q6, dtype=float)
    prev = np.zeros(6) if q_near is None else np.asarray(q_near, dtype=float)
    q_nom = np.empty((q6.shape[0], 6))
    for k, q in enumerate(q6):
        try:
            prev = irb2000.ik(slave_pose(q, tool_length), prev)
        except RoboticsError as err:
            raise TrajectoryError(
                f"IRB2000 reference at sample {k} (t = {k * h:.3f} s): {err}"
            ) from err
        q_nom[k] = prev
    return q_nom, filtered_derivative(q_nom, h, tau)


def check_joint(time, q, robot: str = "IRB2000", limits=None) -> None:
    """Check a whole joint reference against the joint limits (thesis 5.1 ``check_joint``).

    Parameters
    ----------
    time : array_like, shape (K,)
        Sample times (s).
    q : array_like, shape (K, n)
        Joint values (rad).
    robot : {"IRB2000", "IRB6"}
        Whose limits: :data:`robotics.irb2000.JOINT_LIMITS` (chosen from the robot's data, the
        thesis gives none) or :data:`robotics.irb6.JOINT_LIMITS` plus ``|q2 - q3| <= 40 deg``.
    limits : tuple of two array_like, optional
        ``(lower, upper)`` overriding the robot's limits.

    Raises
    ------
    ReferenceLimitError
        At the first violation in time, naming the joint, the sample and the time.
    TrajectoryError
        Unknown robot or shapes that do not match.
    """
    from robotics import irb6, irb2000

    time = np.asarray(time, dtype=float)
    q = np.asarray(q, dtype=float)
    if robot == "IRB2000":
        lower, upper = irb2000.JOINT_LIMITS if limits is None else limits
        names = [f"joint {i}" for i in range(1, 7)]
        values = q
    elif robot == "IRB6":
        lower, upper = irb6.JOINT_LIMITS if limits is None else limits
        names = list(irb6.JOINT_NAMES) + [irb6.J23_NAME]
        values = np.column_stack([q, q[:, 1] - q[:, 2]]) if q.ndim == 2 else q
        lower = np.append(lower, -irb6.J23_LIMIT)
        upper = np.append(upper, irb6.J23_LIMIT)
    else:
        raise TrajectoryError(f"robot = {robot!r} is not 'IRB2000' or 'IRB6'")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if values.ndim != 2 or values.shape[1] != lower.size or values.shape[0] != time.size:
        raise TrajectoryError(
            f"{robot}: joint reference of shape {q.shape} does not match {time.size} samples"
        )
    bad = (values < lower) | (values > upper)
    if np.any(bad):
        k, j = (int(v) for v in np.argwhere(bad)[0])
        raise ReferenceLimitError(robot, names[j], k, float(time[k]), float(values[k, j]),
                                  float(lower[j]), float(upper[j]))


def write_table(path, time, q6, q_nom, qd_nom) -> Path:
    """Write the trajectory table (module docstring) as CSV.

    Parameters
    ----------
    path : str or Path
    time : array_like, shape (K,)
    q6 : array_like, shape (K, 5)
    q_nom, qd_nom : array_like, shape (K, 6)

    Returns
    -------
    Path

    Raises
    ------
    TrajectoryError
        If the shapes do not match.
    """
    time = np.asarray(time, dtype=float)
    cols = [time[:, None], np.asarray(q6, float), np.asarray(q_nom, float),
            np.asarray(qd_nom, float)]
    widths = (1, 5, 6, 6)
    for c, w, name in zip(cols, widths, ("time", "q6", "q_nom", "qd_nom"), strict=True):
        if c.shape != (time.size, w):
            raise TrajectoryError(f"{name} has shape {c.shape}, expected ({time.size}, {w})")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = np.hstack(cols)
    np.savetxt(path, data, delimiter=",", header=",".join(TABLE_COLUMNS), comments="",
               fmt="%.9g")
    return path


#: Tables parsed so far, by the file's bytes (the last :data:`_TABLES_KEPT`). Every FMU
#: module that takes its start values from the default table reads its own bundled copy
#: while it is imported, so one host process would otherwise parse the same text once
#: per FMU.
_TABLES: dict[bytes, np.ndarray] = {}
_TABLES_KEPT = 4


def load_table(path=DEFAULT_TABLE) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Read a trajectory table (module docstring).

    A file whose bytes equal those of a table read before, from any path, is not parsed
    again (the arrays returned are fresh copies either way).

    Parameters
    ----------
    path : str or Path, optional
        Default the bundled :data:`DEFAULT_TABLE`.

    Returns
    -------
    time : ndarray, shape (K,)
    q6 : ndarray, shape (K, 5)
    q_nom, qd_nom : ndarray, shape (K, 6)

    Raises
    ------
    TableError
        Missing file, wrong header, a row without 18 numbers, a non-finite value, time not
        strictly increasing, or fewer than two rows; the message names the file and line.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise TableError(f"{path}: cannot read the trajectory table ({err.strerror})") from err
    cached = _TABLES.get(raw)
    if cached is not None:
        data = cached.copy()
    else:
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise TableError(f"{path}: the trajectory table is not UTF-8 text ({err})") from err
        data = _parse_table(path, text)
        _TABLES[raw] = data.copy()
        while len(_TABLES) > _TABLES_KEPT:
            del _TABLES[next(iter(_TABLES))]
    return data[:, 0], data[:, 1:6], data[:, 6:12], data[:, 12:18]


def _parse_table(path: Path, text: str) -> np.ndarray:
    """The ``(K, 18)`` values of a table's text; the first bad line raises, naming it."""
    lines = text.splitlines()
    if not lines:
        raise TableError(f"{path}: line 1: empty file, expected the header")
    header = [c.strip() for c in lines[0].split(",")]
    if header != TABLE_COLUMNS:
        raise TableError(
            f"{path}: line 1: header must be {','.join(TABLE_COLUMNS)!r}, got {lines[0]!r}"
        )
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != len(TABLE_COLUMNS):
            raise TableError(
                f"{path}: line {number}: {len(fields)} values, expected {len(TABLE_COLUMNS)}"
            )
        try:
            values = [float(f) for f in fields]
        except ValueError:
            bad = next(f for f in fields if not _is_float(f))
            raise TableError(f"{path}: line {number}: {bad.strip()!r} is not a number") from None
        if not all(math.isfinite(v) for v in values):
            raise TableError(f"{path}: line {number}: non-finite value")
        if rows and values[0] <= rows[-1][0]:
            raise TableError(
                f"{path}: line {number}: time {values[0]!r} s does not increase "
                f"(previous {rows[-1][0]!r} s)"
            )
        rows.append(values)
    if len(rows) < 2:
        raise TableError(f"{path}: needs at least two rows of data, got {len(rows)}")
    return np.array(rows)


def generate_profiles(config: TrajectoryConfig) -> dict:
    """The velocity profile of every method for a configuration's IRB 6 path (thesis 3.3).

    Parameters
    ----------
    config : TrajectoryConfig

    Returns
    -------
    dict of str to VelocityProfile
        Keyed by method (:data:`robotics.velocity_profile.METHODS`).
    """
    from robotics.jointpath import cart2jsp6
    from robotics.path import make_path
    from robotics.velocity_profile import METHODS, profile, sample_path

    path = make_path(config.waypoints, config.zones)
    spline = cart2jsp6(path, gamma=config.gamma, delta=config.delta, j4=config.j4, j5=config.j5,
                       tool_length=config.tool_length)
    samples = sample_path(spline, config.dl)
    return {m: profile(samples, config.limits, method=m, n=config.n) for m in METHODS}


def plot_figures(traj: Trajectory, outdir, profiles=None, test_case: bool = True) -> list[Path]:
    """PNG plots like thesis Figures 3.3/3.4 (speed and acceleration along the path per method),
    5.1 (Cartesian path) and 5.2 (joint references of both robots).

    Parameters
    ----------
    traj : Trajectory
    outdir : str or Path
    profiles : dict of str to VelocityProfile, optional
        Profiles to compare in the 3.3/3.4 plot; default all three methods on ``traj.samples``.
    test_case : bool, optional
        Also plot the three methods on the thesis' test case (``thesis_test_profiles.png``).

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robotics.velocity_profile import METHODS, profile

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    cfg = traj.config
    if profiles is None:
        profiles = {m: profile(traj.samples, cfg.limits, method=m, n=cfg.n) for m in METHODS}
    written = []

    written.append(_plot_profiles(
        plt, profiles, "Velocity profiles along the path (thesis Fig. 3.3, 3.4)",
        outdir / "velocity_profiles.png"))
    if test_case:
        test = generate_profiles(THESIS_TEST_CONFIG)
        written.append(_plot_profiles(
            plt, test, "Thesis test case of 3.3 (Fig. 3.3: linear, Fig. 3.4: symmetric)",
            outdir / "thesis_test_profiles.png"))

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ls = np.linspace(0.0, traj.path.length, 400)
    p = traj.path.evaluate(ls)
    ax.plot(p[:, 0], p[:, 1], p[:, 2], label="IRB 6 tool path")
    w = traj.path.waypoints
    ax.scatter(w[:, 0], w[:, 1], w[:, 2], color="k", label="waypoints")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("Cartesian path of the IRB 6 tool (thesis Fig. 5.1)")
    ax.legend()
    written.append(_save(fig, outdir / "cartesian_path.png"))

    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for i in range(5):
        axes[0].plot(traj.time, np.degrees(traj.q6[:, i]), label=f"q6_ref[{i + 1}]")
    for i in range(6):
        axes[1].plot(traj.time, np.degrees(traj.q_nom[:, i]), label=f"q_nom[{i + 1}]")
        axes[2].plot(traj.time, np.degrees(traj.qd_nom[:, i]), label=f"qd_nom[{i + 1}]")
    axes[0].set_ylabel("IRB 6 joints [deg]")
    axes[1].set_ylabel("IRB 2000 joints [deg]")
    axes[2].set_ylabel("IRB 2000 joint rates [deg/s]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(f"Joint references (thesis Fig. 5.2), method {cfg.method}")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    written.append(_save(fig, outdir / "joint_references.png"))
    return written


def main(argv=None) -> int:
    """Command line: ``python -m robotics.trajectory [CONFIG.json] --out traj.csv [--plots DIR]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on a configuration or generation error (printed).
    """
    parser = argparse.ArgumentParser(
        prog="python -m robotics.trajectory",
        description="Generate the IRB 6 / IRB 2000 reference table (thesis chapter 3, 5.1).",
        epilog="Configuration keys (SI units; missing keys take the defaults, see "
               "--print-config): waypoints (IRB 6 tool positions, m), zones (zone radii, m), "
               "j4, j5 (IRB 6 wrist joints, rad), tool_length (m), gamma (largest "
               "Cartesian deviation of the joint path, m), delta (initial spline step, m), "
               "dl (profile sample spacing, m), n (LP horizon), method (linear, symmetric "
               "or optimal), limits, h (table period, s), min_duration (s), tau (velocity "
               "filter time constant, s), q2000_near (IRB 2000 joints, rad). Details: "
               "robotics.trajectory.TrajectoryConfig and robotics/data/README.md.",
    )
    parser.add_argument("config", nargs="?", help="JSON configuration (default: built-in)")
    parser.add_argument("--out", help="CSV table to write (required unless --print-config "
                                      "alone)")
    parser.add_argument("--plots", help="directory for PNG plots")
    parser.add_argument("--print-config", action="store_true",
                        help="print the configuration used as JSON")
    args = parser.parse_args(argv)
    try:
        config = DEFAULT_CONFIG
        if args.config:
            try:
                data = json.loads(Path(args.config).read_text(encoding="utf-8"))
            except OSError as err:
                raise TrajectoryError(f"{args.config}: cannot read ({err.strerror})") from err
            except json.JSONDecodeError as err:
                raise TrajectoryError(
                    f"{args.config}: line {err.lineno}: invalid JSON ({err.msg})"
                ) from err
            config = TrajectoryConfig.from_dict(data, source=args.config)
        if args.print_config:
            print(json.dumps(config.to_dict(), indent=2))
            if args.out is None:
                return 0
        if args.out is None:
            parser.error("--out is required (the CSV table to write)")
        traj = generate(config)
        out = write_table(args.out, traj.time, traj.q6, traj.q_nom, traj.qd_nom)
        print(f"wrote {out} ({traj.time.size} rows, motion {traj.profile.duration:.3f} s, "
              f"table {traj.time[-1]:.3f} s, method {config.method})")
        if args.plots:
            for p in plot_figures(traj, args.plots):
                print(f"wrote {p}")
    except (RoboticsError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


def _plot_profiles(plt, profiles: dict, title: str, path: Path) -> Path:
    """Speed and acceleration along the path, one line per method (thesis Fig. 3.3, 3.4)."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    styles = {"linear": "-", "symmetric": "--", "optimal": ":"}
    for method, p in profiles.items():
        ls = styles.get(method, "-")
        axes[0].plot(p.l, p.v, ls, lw=2, label=f"{method} ({p.duration:.3f} s)")
        axes[1].step(p.l, p.a, ls, where="pre", lw=2, label=method)
    axes[0].set_ylabel("linear velocity dl/dt [m/s]")
    axes[1].set_ylabel("linear acceleration [m/s$^2$]")
    axes[1].set_xlabel("path parameter l [m]")
    axes[0].legend(title="method (duration)")
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _tupled(value):
    """Nested lists to nested tuples (hashable, frozen)."""
    return tuple(_tupled(v) for v in value) if isinstance(value, list) else value


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


if __name__ == "__main__":
    sys.exit(main())
