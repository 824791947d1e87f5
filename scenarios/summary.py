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
    """One row per experiment: the figures of :mod:`scenarios.metrics`, each measured
    against its twins in ``results`` (a figure that needs a twin ``results`` lacks is
    NaN)."""
    rows = []
    for name in results:
        exp = ex.experiment(name)
        pulse, ref = twins(exp)
        m = summarize(results[name],
                      pulse_twin=results.get(pulse.name) if pulse else None,
                      pulse_start=ex.PULSE["start"] if pulse else None,
                      ref_twin=results.get(ref.name) if ref else None)
        rows.append({"experiment": name, "figure": exp.figure, **m})
    return rows


def write_summary(results: dict[str, object], path: Path,
                  changed: dict[str, str] | None = None) -> Path:
    """``summary.csv``: one row per experiment of ``results``, each measured against its
    twins among them, blank where a figure does not apply (or its twin was not run);
    each figure's header names its unit, ``rms_F[4] (N.m)``; the last column,
    ``changed``, what the run changed from its SSD (``changed``, "" for none)."""
    rows = summary_rows(results)
    keys = list(rows[0])
    header = [k if k in ("experiment", "figure") else f"{k} ({unit(k)})" for k in keys]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([*header, "changed"])
        for row in rows:
            w.writerow([f"{v:.6g}" if isinstance(v, float) and not math.isnan(v) else
                        ("" if isinstance(v, float) else v) for v in (row[k] for k in keys)]
                       + [(changed or {}).get(row["experiment"], "")])
    return path
