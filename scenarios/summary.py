"""The figures of merit of a set of runs, each run measured against its twins."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from scenarios import experiments as ex
from scenarios.metrics import summarize, unit


def twins(exp: ex.Experiment) -> tuple[ex.Experiment | None, ex.Experiment | None]:
    """(the same run without the pulse, the same run with F_ref = 0), None where none exists."""
    pulse = ex.Experiment(exp.scheme, exp.variant.removesuffix("_pulse")) \
        if exp.variant.endswith("_pulse") else None
    ref = None
    if exp.fref_set != "fref_zero":
        ref = ex.Experiment(exp.scheme, "fref0_pulse" if pulse else "fref0")
    return pulse, ref


def summary_rows(results: dict[str, object]) -> list[dict[str, object]]:
    """One row per experiment: the figures of :mod:`scenarios.metrics`."""
    rows = []
    for name, result in results.items():
        exp = ex.experiment(name)
        pulse, ref = twins(exp)
        m = summarize(result,
                      pulse_twin=results.get(pulse.name) if pulse else None,
                      pulse_start=ex.PULSE["start"] if pulse else None,
                      ref_twin=results.get(ref.name) if ref else None)
        rows.append({"experiment": name, "figure": exp.figure, **m})
    return rows


def write_summary(results: dict[str, object], path: Path) -> Path:
    """``summary.csv``: one row per experiment, blank where a figure does not apply; each
    figure's header names its unit, ``rms_F[4] (N.m)``."""
    rows = summary_rows(results)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        keys = list(rows[0])
        w.writerow([k if k in ("experiment", "figure") else f"{k} ({unit(k)})" for k in keys])
        for row in rows:
            values = (row[k] for k in keys)
            w.writerow([f"{v:.6g}" if isinstance(v, float) and not math.isnan(v) else
                        ("" if isinstance(v, float) else v) for v in values])
    return path
