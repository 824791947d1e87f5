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


def write_summary(results: dict[str, object], path: Path, merge: bool = False) -> Path:
    """``summary.csv``: one row per experiment, blank where a figure does not apply; each
    figure's header names its unit, ``rms_F[4] (N.m)``.

    ``merge``: the rows of ``results`` replace those of the same experiments in an
    existing ``path`` with the same header, whose other rows are kept; all of them in
    the order of the thesis' figures (``scenarios run`` of a few experiments)."""
    rows = summary_rows(results)
    keys = list(rows[0])
    header = [k if k in ("experiment", "figure") else f"{k} ({unit(k)})" for k in keys]
    lines = {row["experiment"]: [f"{v:.6g}" if isinstance(v, float) and not math.isnan(v)
                                 else ("" if isinstance(v, float) else v)
                                 for v in (row[k] for k in keys)] for row in rows}
    if merge and path.is_file():
        with open(path, newline="") as f:
            kept = list(csv.reader(f))
        if kept and kept[0] == header:
            lines = {row[0]: row for row in kept[1:] if row} | lines
    order = {e.name: i for i, e in enumerate(ex.all_experiments())}
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for name in sorted(lines, key=lambda n: order.get(n, len(order))):
            w.writerow(lines[name])
    return path
