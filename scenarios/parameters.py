"""The parameter sets (``.ssv`` files) of the experiments, with the thesis value behind each.

Every set is written once into ``resources/<set>.ssv`` of ``cooperative.ssp`` and bound by
the components that use it. The values are SI; the thesis' own numbers (mm, N.mm) are in
the comments. The FMUs' defaults are the same thesis values: the sets state them
explicitly so that an SSP user sees, and can change, what each experiment runs with.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from robotics import forcectl
from robotics.trajectory import DEFAULT_TABLE, load_table
from scenarios.experiments import FREF_CONST, FREF_VARYING_PROFILE, PULSE, Experiment

N = 6


def _vector(name: str, values) -> dict[str, float]:
    return {f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)}


@cache
def _initial_joints() -> tuple[np.ndarray, np.ndarray]:
    """First row of the bundled default trajectory: the robots start on their references."""
    table = load_table(DEFAULT_TABLE)
    return table[1][0], table[2][0]


def _signals(kind: str, **vectors) -> dict[str, object]:
    values: dict[str, object] = {f"kind[{i + 1}]": kind for i in range(N)}
    for name, vec in vectors.items():
        values.update(_vector(name, vec))
    return values


def all_sets() -> dict[str, dict[str, object]]:
    """Set name -> {FMU variable name: value}."""
    q6_0, q2000_0 = _initial_joints()
    varying = {
        f"table[{i + 1}]": ";".join(f"{t:g}:{s * FREF_CONST[i]:g}" for t, s in FREF_VARYING_PROFILE)
        for i in range(N)
    }
    pulse = _signals("constant")
    ch = PULSE["channel"]
    pulse.update({f"kind[{ch}]": "pulse", f"start[{ch}]": PULSE["start"],
                  f"duration[{ch}]": PULSE["duration"], f"amplitude[{ch}]": PULSE["amplitude"]})
    return {
        # Initial joints = the first sample of the reference, so no start-up transient.
        "irb6_initial": _vector("q0", q6_0),
        "irb2000_initial": _vector("q0", q2000_0),
        # The beam: thesis 5.4 without its damper. D = 0.1 N.s/mm (the BeamContact default)
        # closes a loop with the direct force P-gain and the joint servo whose gain
        # Kc D / T = 5e-4 * 100 / 0.03 = 1.7 exceeds 1 through the one communication step
        # of delay of any fixed-step co-simulation: that run diverges (to the JR3 range) at
        # every step size. The thesis' Simulink model solved the path in continuous time.
        # All schemes run the same undamped beam so that they stay comparable.
        "beam": _vector("D", [0.0, 0.0, 0.0]),
        # Thesis 5.5, converted from mm: Kc = [0.5 mm/N x3, 1e-5 rad/(N.mm) x3], Ti = [0.3 x3,
        # 0.5 x3] s, tracking time = Ti. Each gain set also holds the controller's one
        # unconnected input: ``reset`` false, the law state integrates over the whole run
        # (the reset logic of thesis 6.2 is not part of the experiments of 5.6).
        "direct_force_gains": {**_vector("Kc", forcectl.DIRECT_FORCE_KC),
                               **_vector("Ti", forcectl.DIRECT_FORCE_TI),
                               **_vector("Tt", forcectl.DIRECT_FORCE_TI), "reset": False},
        # Thesis 5.5: K = [0.7 N/mm x3, 1e5 N.mm/rad x3], D = [0.01 N.s/mm x3, 500 N.mm.s/rad x3].
        "impedance_gains": {**_vector("K", forcectl.IMPEDANCE_K),
                            **_vector("D", forcectl.IMPEDANCE_D), "reset": False},
        # Thesis 5.5: D = [0.7 N.s/mm x3, 5e4 N.mm.s/rad x3].
        "admittance_gains": {**_vector("D", forcectl.ADMITTANCE_D), "reset": False},
        "fref_zero": _signals("constant", offset=[0.0] * N),
        "fref_const": _signals("constant", offset=FREF_CONST),
        "fref_varying": {**_signals("table"), **varying},
        "dist_none": _signals("constant", offset=[0.0] * N),
        "dist_pulse": pulse,
    }


#: Controller model -> its gain set.
_GAINS = {"DirectForce": "direct_force_gains", "Impedance": "impedance_gains",
          "Admittance": "admittance_gains"}


def parameter_sets(exp: Experiment, component: str) -> list[str]:
    """Names of the sets bound to ``component`` in run ``exp``, in binding order."""
    if component == "irb6":
        return ["irb6_initial"]
    if component == "irb2000":
        return ["irb2000_initial"]
    if component == "contact":
        return ["beam"]
    if component == "controller":
        return [_GAINS[exp.controller]]
    if component == "fref":
        return [exp.fref_set]
    if component == "disturbance":
        return [exp.disturbance_set]
    return []
