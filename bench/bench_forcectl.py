"""Force controllers: closed-loop step figures and the cost of one doStep through fmpy.

Prints

1. for the spring-contact harness (:func:`robotics.forcectl.simulate_spring_contact`:
   first-order joints T = 0.03 s, spring 4 N/mm and 1e6 N.mm/rad, thesis gains of 5.5,
   step 1 ms) the 10-90 % rise time and the 2 % settling time of each contact-wrench
   component after a step of F_ref to (1, 2, 3) N and (0.2, 0.1, 0.05) N.m (thesis 5.6),
   for direct force and admittance; the impedance cannot track F_ref (thesis 4.3.2), so
   it is given the equivalent step of the spring's rest pose that would need that wrench
   from a rigid robot (F_ref / K_env), and its figures refer to its own final value;
2. microseconds per doStep (inputs set, step, outputs read) of each controller FMU
   through fmpy, built with ``fmus.build`` into a temporary folder.

Run: ``.venv/bin/python bench/bench_forcectl.py``
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robotics.forcectl import (  # noqa: E402
    DEFAULT_STEP,
    HARNESS_JOINT_T,
    HARNESS_Q0,
    AdmittanceGains,
    DirectForceGains,
    ImpedanceGains,
    simulate_spring_contact,
)
from robotics.irb2000 import fk_sensor  # noqa: E402
from robotics.wrench import SENSOR_OFFSETS, gravity_wrench_sensor  # noqa: E402

F_REF = np.array([1.0, 2.0, 3.0, 0.2, 0.1, 0.05])
K_ENV = np.array([4000.0] * 3 + [1000.0] * 3)
LABELS = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]


def step_figures(t, y, final):
    """10-90 % rise time, 2 % settling time and peak / final of a step response from 0."""
    y = y / final
    rise = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)] if np.any(y >= 0.9) else np.nan
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    settle = t[outside[-1] + 1] if outside.size and outside[-1] + 1 < t.size else t[0]
    if outside.size and outside[-1] + 1 >= t.size:
        settle = np.nan
    return rise, settle, y.max()


def closed_loop_table() -> None:
    print(f"closed loop, spring contact, step h = {DEFAULT_STEP * 1e3:g} ms, "
          f"joint T = {HARNESS_JOINT_T} s")
    print(f"{'scheme':12s} {'DOF':4s} {'final':>10s} {'rise [s]':>9s} {'settle [s]':>10s} "
          f"{'peak/final':>10s}")
    cases = [
        ("direct force", DirectForceGains.create(), None, 8.0),
        ("admittance", AdmittanceGains.create(), None, 4.0),
        ("impedance", ImpedanceGains.create(), F_REF / K_ENV, 1.0),
    ]
    for name, gains, offset, t_end in cases:
        run = simulate_spring_contact(gains, F_REF, t_end, env_offset=offset)
        for j in range(6):
            final = F_REF[j] if offset is None else run["F"][-1, j]
            rise, settle, over = step_figures(run["t"], run["F"][:, j], final)
            print(f"{name:12s} {LABELS[j]:4s} {run['F'][-1, j]:10.5f} {rise:9.3f} "
                  f"{settle:10.3f} {over:10.3f}")


def fmu_timing(n_steps: int = 2000) -> None:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from fmus.build import build_one, class_name, discover

    scripts = {class_name(s): s for s in discover()}
    reading = gravity_wrench_sensor(fk_sensor(HARNESS_Q0)[:3, :3]) + SENSOR_OFFSETS
    reading[:3] += [1.0, -2.0, 3.0]
    print(f"\nfmpy, {n_steps} steps of {DEFAULT_STEP * 1e3:g} ms, inputs set every step")
    with tempfile.TemporaryDirectory() as tmp:
        for model in ("DirectForce", "Impedance", "Admittance"):
            path = build_one(scripts[model], Path(tmp))
            md = read_model_description(str(path))
            vr = {v.name: v.valueReference for v in md.modelVariables}
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), f"{tmp}/{model}"),
                            modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=model)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            ins = ([vr[f"q[{k + 1}]"] for k in range(6)] + [vr[f"q_nom[{k + 1}]"] for k in range(6)]
                   + [vr[f"F_sensor[{k + 1}]"] for k in range(6)])
            values = list(HARNESS_Q0) + list(HARNESS_Q0) + list(reading)
            fmu.setReal(ins, values)
            fmu.exitInitializationMode()
            outs = [vr[f"{b}[{k + 1}]"] for b in ("q_ref", "qd_ref", "X_mod", "F_est")
                    for k in range(6)]
            t0 = time.perf_counter()
            for k in range(n_steps):
                fmu.setReal(ins, values)
                fmu.doStep(currentCommunicationPoint=k * DEFAULT_STEP,
                           communicationStepSize=DEFAULT_STEP)
                fmu.getReal(outs)
            dt = time.perf_counter() - t0
            fmu.terminate()
            fmu.freeInstance()
            print(f"{model:12s} {dt / n_steps * 1e6:8.1f} us per doStep (set 18 + step + get 24)")


if __name__ == "__main__":
    from orchestrator.process import exit_process

    closed_loop_table()
    fmu_timing()
    exit_process(0)  # pythonfmu's exit-time bug (orchestrator.process)
