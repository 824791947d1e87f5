"""Monolithic reference of the experiments of 5.6: the same ``robotics/`` functions, no FMI.

The thesis simulated the cell as one Simulink diagram; this module is that diagram as a
plain Python loop. Every block of :mod:`scenarios.wiring` (trajectory, both plants, the
beam contact, the force controller, the two signal sources) is a small object with the
discrete step of its FMU, built from the same pure functions of ``robotics/``
(:func:`robotics.plant.first_order_step`, :mod:`robotics.wrench`, :mod:`robotics.forcectl`,
:mod:`robotics.signals`), wired by the connections of :func:`scenarios.wiring.connections`
and parameterized by the parameter sets of :mod:`scenarios.parameters`. It is an oracle for
the FMUs, the SSP files and the orchestrator together.

Two orderings:

``"jacobi"``
    What the orchestrator's Jacobi master does (``orchestrator.master``): at ``t_k`` every
    block takes its inputs from the outputs published at ``t_k``, every block advances over
    ``[t_k, t_k+1]`` with those inputs held, then every block publishes its outputs at
    ``t_k+1``, computed from its new state and the inputs of ``t_k`` (a feedthrough block's
    outputs are read after ``fmi2DoStep`` before new inputs are set). The outputs at ``t_0``
    are the fixed point of the initialization (feedthrough chain evaluated in dependency
    order). With the same step the orchestrator must agree with it to rounding.
``"immediate"``
    The sampled system without communication delay: at ``t_k`` the blocks are evaluated in
    dependency order (sources, plants, contact, controller), each output reaching the
    next block at once; then every block advances with its inputs held. At a small step
    (:data:`FINE_STEP`) this is the reference solution the co-simulation converges to.

What the FMUs do and this module reproduces (their README files state the equations):

* plants: exact first-order step for held references, then the joint stops
  (:func:`robotics.plant.saturate`); outputs are the states and the TCP pose
  (``p``, ``quat`` from the forward kinematics). The IRB 6 FMU also holds the
  parallelogram angle ``|q2 - q3|`` at its limit; the reference of the experiments never
  reaches it, and this loop raises :class:`robotics.errors.JointLimitError` if it would.
* beam contact: displacement of the beam end from the TCP, damper rate by the backward
  difference ``(dX(u_k) - dX(u_k-1)) / h`` between the inputs of the last two communication
  points (the current inputs if new ones were set since the last step; zero before the
  first step), spring-damper wrench plus ``F_dist``, JR3 reading
  with gravity, offsets, noise (numpy PCG64 seeded with ``seed``, one draw at
  initialization and one per step) and range clipping.
* controllers: gravity-compensated contact-frame estimate, law input, exact ZOH law step
  (:func:`robotics.forcectl.law_step`), output ``X_mod``, joint references by the IK
  nearest to the measured joints and the Jacobian solve for ``qd_ref``; no filter and no
  dead zone (the experiments leave them off).
* trajectory: linear interpolation of the bundled table at ``t_k = t0 + k h``; signals:
  :func:`robotics.signals.waveform` at ``t_k``.

The beam's damper and the direct force controller: the damper path from the TCP position
over one communication step back to the joint reference has the loop gain
``Kc D / T = 5e-4 m/N * 100 N.s/m / 0.03 s = 1.7`` (the plant moves ``h/T`` of a held
reference change per step, the difference divides by ``h``), so with the thesis' damper a
fixed-step co-simulation of the direct force scheme is unstable at any step (the thesis'
continuous-time Simulink model solved that path as an algebraic loop). The experiments
therefore run the beam undamped (``scenarios.parameters``), and so does the convergence
oracle.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from robotics import forcectl, irb6, irb2000, wrench
from robotics.cell import BEAM_LENGTH, IRB2000_BASE_POSITION, IRB2000_BASE_YAW
from robotics.errors import JointLimitError
from robotics.frames import inv_transform, quat_from_rot, rot_from_quat, rot_z, transform
from robotics.plant import first_order_step, saturate
from robotics.signals import parse_table, waveform
from robotics.trajectory import DEFAULT_TABLE, load_table
from scenarios import parameters, wiring
from scenarios.experiments import STEP_SIZE, STOP_TIME, Experiment, experiment

__all__ = [
    "ORDERINGS",
    "FINE_STEP",
    "JOINT_T_DEFAULT",
    "NOISE_STD_DEFAULT",
    "NOISE_OFF",
    "component_parameters",
    "build_blocks",
    "simulate",
    "run_orchestrator",
    "compare",
]

#: Orderings of :func:`simulate`.
ORDERINGS = ("jacobi", "immediate")
#: Step of the fine reference solution, s (0.05 ms: 20 x finer than the default 1 ms).
FINE_STEP = 5e-5
#: Joint time constant of both plant FMUs when no parameter set gives one, s (the FMUs'
#: default; the thesis gives none).
JOINT_T_DEFAULT = 0.03
#: The BeamContact FMU's default noise standard deviations, N and N.m (thesis: none given).
NOISE_STD_DEFAULT = (0.2, 0.2, 0.2, 0.01, 0.01, 0.01)
#: Parameter override that switches the sensor noise off (``overrides=`` of the functions here).
NOISE_OFF: dict[str, dict[str, float]] = {
    "contact": {f"noise_std[{i}]": 0.0 for i in range(1, 7)}}

#: Evaluation order of the ``"immediate"`` ordering (each block after what feeds it).
_DEPENDENCY_ORDER = ("trajectory", "fref", "disturbance", "irb6", "irb2000", "contact",
                     "controller")


def component_parameters(exp: Experiment,
                         overrides: Mapping[str, Mapping[str, object]] | None = None
                         ) -> dict[str, dict[str, object]]:
    """Parameter values of every component of ``exp``, as the SSD binds them.

    Parameters
    ----------
    exp : Experiment
        The run (:mod:`scenarios.experiments`).
    overrides : mapping, optional
        ``{component: {variable: value}}`` applied last (e.g. :data:`NOISE_OFF`).

    Returns
    -------
    dict
        ``{component: {FMU variable name: value}}`` from the ``.ssv`` sets of
        :func:`scenarios.parameters.parameter_sets`, in binding order, then ``overrides``.

    Raises
    ------
    KeyError
        If ``overrides`` names a component the run does not have.
    """
    sets = parameters.all_sets()
    comps = wiring.components(exp)
    values: dict[str, dict[str, object]] = {}
    for comp in comps:
        merged: dict[str, object] = {}
        for name in parameters.parameter_sets(exp, comp):
            merged.update(sets[name])
        values[comp] = merged
    for comp, extra in (overrides or {}).items():
        if comp not in values:
            raise KeyError(f"overrides: experiment {exp.name} has no component {comp!r} "
                           f"(components: {', '.join(comps)})")
        values[comp].update(extra)
    return values


def _vector(params: Mapping[str, object], name: str, n: int, default) -> np.ndarray:
    """``name[1..n]`` from a parameter dict, each element defaulting to ``default``."""
    base = np.broadcast_to(np.asarray(default, dtype=float), (n,))
    return np.array([float(params.get(f"{name}[{i + 1}]", base[i])) for i in range(n)])


def _strings(params: Mapping[str, object], name: str, n: int, default: str) -> list[str]:
    return [str(params.get(f"{name}[{i + 1}]", default)) for i in range(n)]


# --------------------------------------------------------------------------- blocks


class _Trajectory:
    """Linear interpolation of the reference table (Trajectory FMU)."""

    inputs: tuple[str, ...] = ()

    def __init__(self, params: Mapping[str, object]):
        path = params.get("table_file") or DEFAULT_TABLE
        time, q6, q_nom, qd_nom = load_table(path)
        self.times = np.asarray(time, dtype=float)
        self.values = np.hstack([q6, q_nom, qd_nom])

    def output(self, t: float, u) -> dict[str, np.ndarray]:
        times, values = self.times, self.values
        if t <= times[0]:
            row = values[0]
        elif t >= times[-1]:
            row = values[-1]
        else:
            i = int(np.searchsorted(times, t, side="right")) - 1
            w = (t - times[i]) / (times[i + 1] - times[i])
            row = values[i] + w * (values[i + 1] - values[i])
        return {"q6_ref": row[:5], "q_nom": row[5:11], "qd_nom": row[11:17]}

    def start(self, t: float, u) -> None:
        """No state."""

    def advance(self, t: float, h: float, u) -> None:
        """No state: the table is a function of time."""


class _Signals:
    """Six waveforms of :func:`robotics.signals.waveform` (Signals FMU)."""

    inputs: tuple[str, ...] = ()

    def __init__(self, params: Mapping[str, object]):
        n = 6
        self.kind = _strings(params, "kind", n, "constant")
        self.args = {name: _vector(params, name, n, 0.0) for name in
                     ("offset", "amplitude", "start", "duration", "slope", "freq", "phase")}
        tables = _strings(params, "table", n, "0:0")
        self.tables = [parse_table(tables[i], f"table[{i + 1}]") if self.kind[i] == "table"
                       else (None, None) for i in range(n)]

    def output(self, t: float, u) -> dict[str, np.ndarray]:
        if all(k == "constant" for k in self.kind):
            return {"y": self.args["offset"].copy()}
        y = np.empty(6)
        for i in range(6):
            times, values = self.tables[i]
            y[i] = float(waveform(self.kind[i], t, times=times, values=values,
                                  **{k: v[i] for k, v in self.args.items()}))
        return {"y": y}

    def start(self, t: float, u) -> None:
        """No state."""

    def advance(self, t: float, h: float, u) -> None:
        """No state: the waveforms are functions of time."""


class _Plant:
    """First-order joints with stops and the TCP pose (IRB6 and IRB2000 FMUs)."""

    inputs: tuple[str, ...] = ("q_ref", "qd_ref")
    #: Outputs are states: evaluated without inputs.
    feedthrough = False

    def __init__(self, robot: str, params: Mapping[str, object]):
        self.robot = robot
        n = irb6.N_JOINTS if robot == "irb6" else 6
        self.n = n
        self.T = _vector(params, "T", n, JOINT_T_DEFAULT)
        self.x = _vector(params, "q0", n, 0.0)
        self.xd = np.zeros(n)
        if robot == "irb6":
            self.lower, self.upper = irb6.JOINT_LIMITS
            self.tool_length = float(params.get("tool_length", 0.0))
        else:
            lower, upper = irb2000.JOINT_LIMITS
            self.lower = _vector(params, "q_min", n, lower)
            self.upper = _vector(params, "q_max", n, upper)

    def output(self, t: float, u) -> dict[str, np.ndarray]:
        if self.robot == "irb6":
            T_tcp = irb6.fk(self.x, tool_length=self.tool_length, check=False)
        else:
            T_tcp = irb2000.fk(self.x)
        return {"q": self.x.copy(), "qd": self.xd.copy(), "p": T_tcp[:3, 3].copy(),
                "quat": quat_from_rot(T_tcp[:3, :3])}

    def start(self, t: float, u) -> None:
        """Starts at rest at ``q0`` (set in the constructor)."""

    def advance(self, t: float, h: float, u) -> None:
        qd_ref = u.get("qd_ref", 0.0)
        x, xd = first_order_step(self.x, u["q_ref"], qd_ref, self.T, h)
        x, xd, _ = saturate(x, xd, self.lower, self.upper)
        if self.robot == "irb6" and abs(x[1] - x[2]) > irb6.J23_LIMIT:
            raise JointLimitError(irb6.ROBOT, irb6.J23_NAME, x[1] - x[2], -irb6.J23_LIMIT,
                                  irb6.J23_LIMIT)
        self.x, self.xd = x, xd


class _Contact:
    """Beam spring-damper, gravity and the JR3 reading (BeamContact FMU)."""

    inputs: tuple[str, ...] = ("p6", "quat6", "p2000", "quat2000", "F_dist")
    #: Pose of the TCP in the JR3 frame (Table 2.1: 281 mm along z), as the FMU has it.
    T_sensor_tcp = inv_transform(irb2000.fk_sensor(np.zeros(6))) @ irb2000.fk(np.zeros(6))

    def __init__(self, params: Mapping[str, object]):
        self.beam_length = float(params.get("beam_length", BEAM_LENGTH))
        self.base = transform(rot_z(float(params.get("base_yaw", IRB2000_BASE_YAW))),
                              _vector(params, "base_p", 3, IRB2000_BASE_POSITION))
        self.K = _vector(params, "K", 3, wrench.CONTACT_K)
        self.D = _vector(params, "D", 3, wrench.CONTACT_D)
        self.K_rot = _vector(params, "K_rot", 3, wrench.CONTACT_K_ROT)
        self.mass = float(params.get("mass", wrench.EE_MASS))
        self.cog = _vector(params, "cog", 3, wrench.EE_COG)
        self.offsets = _vector(params, "offsets", 6, wrench.SENSOR_OFFSETS)
        self.noise_std = _vector(params, "noise_std", 6, NOISE_STD_DEFAULT)
        self.force_range = float(params.get("force_range", wrench.JR3_FORCE_RANGE))
        self.torque_range = float(params.get("torque_range", wrench.JR3_TORQUE_RANGE))
        self.rng = np.random.default_rng(int(params.get("seed", 2005)))
        self.noise = self.rng.standard_normal(6) * self.noise_std
        self.dX_prev = np.zeros(6)
        self.dX_held = np.zeros(6)
        self.held_key = b""
        self.h_prev = 0.0

    def output(self, t: float, u) -> dict[str, np.ndarray]:
        T_world_tool6 = transform(rot_from_quat(u["quat6"]), u["p6"])
        T_base_tcp = transform(rot_from_quat(u["quat2000"]), u["p2000"])
        T_base_end = inv_transform(self.base) @ wrench.beam_end_pose(T_world_tool6,
                                                                     self.beam_length)
        dX = wrench.contact_displacement(T_base_end, T_base_tcp)
        if self.h_prev == 0.0:
            rate = np.zeros(6)
        elif self._key(u) == self.held_key:  # the inputs held over the last step
            rate = (self.dX_held - self.dX_prev) / self.h_prev
        else:  # new inputs since the last step
            rate = (dX - self.dX_held) / self.h_prev
        F = wrench.spring_damper_wrench(dX, rate, self.K, self.D, self.K_rot) + u["F_dist"]
        R_base_sensor = T_base_tcp[:3, :3] @ self.T_sensor_tcp[:3, :3].T
        raw = (wrench.to_sensor_frame(F, self.T_sensor_tcp)
               + wrench.gravity_wrench_sensor(R_base_sensor, self.mass, self.cog)
               + self.offsets + self.noise)
        return {"F_sensor": wrench.saturate(raw, self.force_range, self.torque_range),
                "F_contact": np.asarray(F, dtype=float), "dX": dX}

    def start(self, t: float, u) -> None:
        """Seeded in the constructor: no displacement history, rate 0."""

    def advance(self, t: float, h: float, u) -> None:
        held = self.output(t, u)["dX"]
        self.dX_prev = self.dX_held if self.h_prev > 0.0 else held
        self.dX_held = held
        self.held_key = self._key(u)
        self.h_prev = h
        self.noise = self.rng.standard_normal(6) * self.noise_std

    @staticmethod
    def _key(u) -> bytes:
        return b"".join(np.asarray(u[n], dtype=float).tobytes()
                        for n in ("p6", "quat6", "p2000", "quat2000"))


def _direct_force_gains(p: Mapping[str, object]) -> forcectl.DirectForceGains:
    ti = _vector(p, "Ti", 6, forcectl.DIRECT_FORCE_TI)
    return forcectl.DirectForceGains.create(
        _vector(p, "Kc", 6, forcectl.DIRECT_FORCE_KC), ti, _vector(p, "Tt", 6, ti),
        _vector(p, "X_limit", 6, forcectl.DIRECT_FORCE_LIMIT))


def _impedance_gains(p: Mapping[str, object]) -> forcectl.ImpedanceGains:
    return forcectl.ImpedanceGains.create(_vector(p, "K", 6, forcectl.IMPEDANCE_K),
                                          _vector(p, "D", 6, forcectl.IMPEDANCE_D))


def _admittance_gains(p: Mapping[str, object]) -> forcectl.AdmittanceGains:
    return forcectl.AdmittanceGains.create(_vector(p, "D", 6, forcectl.ADMITTANCE_D))


#: Controller model -> (gains class, gains from the parameters); the FMUs' defaults.
_GAINS = {
    "DirectForce": (forcectl.DirectForceGains, _direct_force_gains),
    "Impedance": (forcectl.ImpedanceGains, _impedance_gains),
    "Admittance": (forcectl.AdmittanceGains, _admittance_gains),
}


class _Controller:
    """Force controller: estimate, law, joint references (DirectForce/Impedance/Admittance)."""

    inputs: tuple[str, ...] = ("F_sensor", "q", "q_nom", "qd_nom", "F_ref")

    def __init__(self, model: str, params: Mapping[str, object]):
        unsupported = [f"{k} = {v}" for k, v in params.items()
                       if (k == "T_filter" or k.startswith("dead_zone[")) and float(v) != 0.0
                       or k.startswith("active[") and not v]
        if unsupported:
            raise ValueError(f"{model}: the monolithic loop has no filter, dead zone or "
                             f"deselected DOF; parameters {', '.join(unsupported)}")
        cls, make = _GAINS[model]
        self.gains = make(params)
        self.rate_gain = float(params.get("rate_gain",
                                          forcectl.default_rate_gain(cls.create())))
        self.mass_est = float(params.get("mass_est", wrench.EE_MASS))
        self.cog_est = _vector(params, "cog_est", 3, wrench.EE_COG)
        self.offset_est = _vector(params, "offset_est", 6, wrench.SENSOR_OFFSETS)
        self.state = np.zeros(6)

    def _law_input(self, u) -> np.ndarray:
        f_est = forcectl.estimate_contact_wrench(u["F_sensor"], u["q"], self.mass_est,
                                                 self.cog_est, self.offset_est)
        return f_est, forcectl.law_input(self.gains, f_est, u["F_ref"])

    def output(self, t: float, u) -> dict[str, np.ndarray]:
        f_est, e = self._law_input(u)
        x_mod = forcectl.law_output(self.gains, e, self.state)
        rate = self.rate_gain * forcectl.law_rate(self.gains, e, self.state)
        q_ref, qd_ref = forcectl.joint_references(u["q_nom"], u["qd_nom"], u["q"], x_mod, rate)
        return {"q_ref": q_ref, "qd_ref": qd_ref, "X_mod": x_mod, "F_est": f_est}

    def start(self, t: float, u) -> None:
        """Zero law state (no filter to start)."""
        self.state = np.zeros(6)

    def advance(self, t: float, h: float, u) -> None:
        _, e = self._law_input(u)
        self.state, _ = forcectl.law_step(self.gains, e, self.state, h)


def build_blocks(exp: Experiment, overrides: Mapping[str, Mapping[str, object]] | None = None
                 ) -> dict[str, object]:
    """One block per component of ``exp`` (same names as the SSD), parameterized as it binds.

    Parameters
    ----------
    exp : Experiment
    overrides : mapping, optional
        ``{component: {variable: value}}`` (see :func:`component_parameters`).

    Returns
    -------
    dict
        Component name -> block with ``output(t, u)``, ``start(t, u)``, ``advance(t, h, u)``.
    """
    params = component_parameters(exp, overrides)
    blocks: dict[str, object] = {}
    for comp, model in wiring.components(exp).items():
        p = params[comp]
        if model == "Trajectory":
            blocks[comp] = _Trajectory(p)
        elif model == "Signals":
            blocks[comp] = _Signals(p)
        elif model in ("IRB6", "IRB2000"):
            blocks[comp] = _Plant(comp, p)
        elif model == "BeamContact":
            blocks[comp] = _Contact(p)
        else:
            blocks[comp] = _Controller(model, p)
    return blocks


# --------------------------------------------------------------------------- wiring


def _base(name: str) -> tuple[str, int]:
    """``"q_ref[3]"`` -> ``("q_ref", 2)``."""
    base, _, index = name.partition("[")
    return base, int(index.rstrip("]")) - 1


class _Wires:
    """For every block input vector, which output vector elements feed it."""

    def __init__(self, exp: Experiment):
        groups: dict[tuple[str, str, str, str], tuple[list[int], list[int]]] = {}
        sizes: dict[tuple[str, str], int] = {}
        for (sc, sv), (ec, ev) in wiring.connections(exp):
            src, i = _base(sv)
            dst, j = _base(ev)
            src_idx, dst_idx = groups.setdefault((ec, dst, sc, src), ([], []))
            src_idx.append(i)
            dst_idx.append(j)
            sizes[(ec, dst)] = max(sizes.get((ec, dst), 0), j + 1)
        self.sources: dict[str, list] = {}
        for (ec, dst, sc, src), (src_idx, dst_idx) in groups.items():
            self.sources.setdefault(ec, []).append(
                (dst, sizes[(ec, dst)], sc, src, np.array(src_idx), np.array(dst_idx)))

    def inputs(self, comp: str, published: Mapping[str, Mapping[str, np.ndarray]]
               ) -> dict[str, np.ndarray]:
        """Input vectors of ``comp`` from the outputs ``published`` so far."""
        u: dict[str, np.ndarray] = {}
        for dst, size, sc, src, src_idx, dst_idx in self.sources.get(comp, ()):
            vec = u.get(dst)
            if vec is None:
                vec = u[dst] = np.zeros(size)
            vec[dst_idx] = published[sc][src][src_idx]
        return u


def _evaluation_inputs(block, wires: _Wires, comp: str,
                       published: Mapping[str, Mapping[str, np.ndarray]]) -> dict:
    """Inputs for an output evaluation in dependency order (none for a state-output block)."""
    return wires.inputs(comp, published) if getattr(block, "feedthrough", True) else {}


def _flatten(t: float, order: list[str], outputs: Mapping[str, Mapping[str, np.ndarray]]
             ) -> list[float]:
    parts = [np.array([t])]
    for comp in order:
        parts.extend(outputs[comp].values())
    return np.concatenate(parts)


def _columns(order: list[str], outputs: Mapping[str, Mapping[str, np.ndarray]]) -> list[str]:
    cols = ["time"]
    for comp in order:
        for name, vec in outputs[comp].items():
            cols.extend(f"{comp}.{name}[{i + 1}]" for i in range(len(vec)))
    return cols


def simulate(exp: Experiment | str, step_size: float = STEP_SIZE, stop_time: float = STOP_TIME,
             ordering: str = "jacobi",
             overrides: Mapping[str, Mapping[str, object]] | None = None,
             start_time: float = 0.0, every: int = 1) -> np.ndarray:
    """Run one experiment as a plain Python loop.

    Parameters
    ----------
    exp : Experiment or str
        The run, or its name (``admittance_fref0_pulse``).
    step_size : float
        Step ``h``, s. Time is ``t_k = start_time + k h`` (integer counter); each
        block advances by ``t_k+1 - t_k``, the step size the orchestrator passes.
    stop_time : float
        End, s: the orchestrator's whole steps (``orchestrator.run.step_count``).
    ordering : {"jacobi", "immediate"}
        See the module docstring.
    overrides : mapping, optional
        ``{component: {variable: value}}`` over the experiment's parameter sets
        (:data:`NOISE_OFF` switches the sensor noise off).
    start_time : float
        ``t_0``, s.
    every : int
        Keep every ``every``-th row (and the first), for long fine runs.

    Returns
    -------
    numpy.ndarray
        Structured array, ``time`` then ``<component>.<variable>[i]`` for every output of
        every component: the orchestrator's column names.

    Raises
    ------
    ValueError
        Unknown ``ordering``, non-positive ``step_size`` or ``every``.
    robotics.errors.RoboticsError
        A block failed (unreachable or singular modified pose, joint stop of the IRB 6
        parallelogram): the step where the FMU would refuse ``fmi2DoStep``.
    """
    if isinstance(exp, str):
        exp = experiment(exp)
    if ordering not in ORDERINGS:
        raise ValueError(f"ordering must be one of {ORDERINGS}, got {ordering!r}")
    if not step_size > 0.0:
        raise ValueError(f"step_size must be > 0 s, got {step_size}")
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    blocks = build_blocks(exp, overrides)
    wires = _Wires(exp)
    order = [c for c in _DEPENDENCY_ORDER if c in blocks]
    record = list(wiring.components(exp))
    from orchestrator.run import step_count  # the same steps as the orchestrator's

    n_steps = step_count(start_time, stop_time, step_size)

    # t_0: the initialization's fixed point, the feedthrough chain in dependency order.
    published: dict[str, dict[str, np.ndarray]] = {}
    for comp in order:
        u = _evaluation_inputs(blocks[comp], wires, comp, published)
        blocks[comp].start(start_time, u)
        published[comp] = blocks[comp].output(start_time, u)
    rows = [_flatten(start_time, record, published)]
    columns = _columns(record, published)

    for k in range(n_steps):
        t = start_time + k * step_size
        t_next = start_time + (k + 1) * step_size
        held = {comp: wires.inputs(comp, published) for comp in order}
        for comp in order:  # by t_next - t, as the orchestrator steps its FMUs
            blocks[comp].advance(t, t_next - t, held[comp])
        if ordering == "jacobi":
            published = {comp: blocks[comp].output(t_next, held[comp]) for comp in order}
        else:
            published = {}
            for comp in order:
                u = _evaluation_inputs(blocks[comp], wires, comp, published)
                published[comp] = blocks[comp].output(t_next, u)
        if (k + 1) % every == 0 or k + 1 == n_steps:
            rows.append(_flatten(t_next, record, published))
    data = np.vstack(rows)
    result = np.empty(len(rows), dtype=[(c, "f8") for c in columns])
    for k, c in enumerate(columns):
        result[c] = data[:, k]
    return result


def run_orchestrator(ssp, exp: Experiment | str, step_size: float | None = None,
                     stop_time: float | None = None, algorithm: str = "jacobi",
                     overrides: Mapping[str, Mapping[str, object]] | None = None,
                     record=None) -> np.ndarray:
    """Run one experiment of an SSP package through the orchestrator, with parameter overrides.

    The same chain as :func:`orchestrator.run.run` (load and validate, instantiate,
    initialize and step), with ``overrides`` applied to the loaded configuration's
    parameter values after the SSP bindings: that is how the oracle tests switch the
    sensor noise off without writing another ``.ssv`` file.

    Parameters
    ----------
    ssp : str or Path
        ``cooperative.ssp`` or its unpacked folder.
    exp : Experiment or str
        The run; its SSD ``<scheme>_<variant>.ssd`` is loaded.
    step_size, stop_time : float, optional
        Overrides of the SSD's DefaultExperiment, s.
    algorithm : {"jacobi", "gauss-seidel"}
    overrides : mapping, optional
        ``{component: {variable: value}}``.
    record : sequence of str, optional
        Glob patterns of the recorded variables (default: every output).

    Returns
    -------
    numpy.ndarray
        The orchestrator's structured result.

    Raises
    ------
    KeyError
        If ``overrides`` names a component the SSD does not have.
    orchestrator.errors.SspError
        As :func:`orchestrator.run.run`.
    """

    from orchestrator.build import instantiate, read_model_info
    from orchestrator.loader import load
    from orchestrator.run import simulate_system

    if isinstance(exp, str):
        exp = experiment(exp)
    config = load(ssp, exp.ssd)
    try:
        for comp, values in (overrides or {}).items():
            if comp not in config.components:
                raise KeyError(f"overrides: {exp.ssd} has no component {comp!r}")
            config.components[comp].parameters.update(values)
        models = {name: read_model_info(c.fmu) for name, c in config.components.items()}
        slaves = instantiate(config, models)
        return simulate_system(config, slaves, stop_time=stop_time, step_size=step_size,
                               algorithm=algorithm, record=record)
    finally:
        config.close()


def compare(a: np.ndarray, b: np.ndarray, patterns: tuple[str, ...] = ("",)
            ) -> dict[str, float]:
    """Largest absolute difference per common column at common times.

    Parameters
    ----------
    a, b : numpy.ndarray
        Structured results (``time`` first). ``b`` may be on a finer grid: its rows are
        matched to ``a``'s times (within 1e-9 s); every time of ``a`` must be in ``b``.
    patterns : tuple of str
        Keep the columns containing any of these substrings (default: all).

    Returns
    -------
    dict
        Column -> ``max |a - b|`` over the common times.

    Raises
    ------
    ValueError
        If a time of ``a`` is not in ``b`` or no column is common.
    """
    ta, tb = a["time"], b["time"]
    idx = np.searchsorted(tb, ta - 1e-9)
    idx = np.minimum(idx, len(tb) - 1)
    if not np.all(np.abs(tb[idx] - ta) <= 1e-9):
        bad = ta[np.abs(tb[idx] - ta) > 1e-9][0]
        raise ValueError(f"compare: time {bad} s of the first result is not in the second")
    common = [c for c in a.dtype.names if c != "time" and c in b.dtype.names
              and any(p in c for p in patterns)]
    if not common:
        raise ValueError(f"compare: no common column matches {patterns}")
    return {c: float(np.max(np.abs(a[c] - b[c][idx]))) for c in common}
