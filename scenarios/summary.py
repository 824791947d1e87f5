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


def summary_rows(results: dict[str, object], names=None) -> list[dict[str, object]]:
    """One row per experiment of ``names`` (default: every one of ``results``): the
    figures of :mod:`scenarios.metrics`, each measured against its twins in ``results``
    (a figure that needs a twin ``results`` lacks is NaN)."""
    rows = []
    for name in results if names is None else names:
        exp = ex.experiment(name)
        pulse, ref = twins(exp)
        m = summarize(results[name],
                      pulse_twin=results.get(pulse.name) if pulse else None,
                      pulse_start=ex.PULSE["start"] if pulse else None,
                      ref_twin=results.get(ref.name) if ref else None)
        rows.append({"experiment": name, "figure": exp.figure, **m})
    return rows


def changed_column(path: Path) -> dict[str, str]:
    """Experiment -> the ``changed`` of its row in the summary ``path`` ({} if none)."""
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        return {row["experiment"]: row["changed"] for row in csv.DictReader(f)
                if "changed" in row and row.get("experiment")}


def write_summary(results: dict[str, object], path: Path, names=None,
                  changed: dict[str, str] | None = None, merge: bool = False,
                  drop: tuple = ()) -> Path:
    """``summary.csv``: one row per experiment of ``names`` (default: all of
    ``results``; the others are twins to measure them against), blank where a figure
    does not apply; each figure's header names its unit, ``rms_F[4] (N.m)``; the last
    column, ``changed``, what the run changed from its SSD (``changed``, "" for none).

    ``merge``: these rows replace those of the same experiments in an existing ``path``
    with the same header, whose other rows are kept, and a replaced row ``changed``
    does not name keeps its ``changed``; the rows of ``drop`` go; all in the order of
    the thesis' figures (``scenarios run`` of a few experiments)."""
    rows = summary_rows(results, names)
    keys = list(rows[0])
    header = [k if k in ("experiment", "figure") else f"{k} ({unit(k)})" for k in keys]
    header.append("changed")
    lines = {row["experiment"]: [f"{v:.6g}" if isinstance(v, float) and not math.isnan(v)
                                 else ("" if isinstance(v, float) else v)
                                 for v in (row[k] for k in keys)] for row in rows}
    old: dict[str, list[str]] = {}
    if merge and path.is_file():
        with open(path, newline="") as f:
            kept = list(csv.reader(f))
        if kept and kept[0] == header:
            old = {row[0]: row for row in kept[1:] if row}
    for name, line in lines.items():
        line.append((changed or {}).get(name, old[name][-1] if name in old else ""))
    lines = {k: v for k, v in old.items() if k not in drop} | lines
    order = {e.name: i for i, e in enumerate(ex.all_experiments())}
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for name in sorted(lines, key=lambda n: order.get(n, len(order))):
            w.writerow(lines[name])
    return path
