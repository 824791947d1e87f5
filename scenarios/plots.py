"""Plots in the style of thesis Figures 5.5-5.18: contact forces, torques, position deviation."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scenarios.metrics import column, deviation, reference, wrench  # noqa: E402

_COLORS = ("tab:blue", "tab:green", "tab:red")
#: Characters a title line holds before it wraps (8 in at 10 pt hold about 115).
TITLE_WIDTH = 105


def plot_run(result: np.ndarray, title: str, path: Path,
             pulse: tuple[float, float] | None = None,
             ref_twin: np.ndarray | None = None) -> Path:
    """Panels over time: forces (N), torques (N.m), position deviation (mm).

    Solid lines are the true contact wrench of the beam on the gripper (contact frame),
    dashed lines the force reference where the run has one; ``pulse`` = (start, duration)
    in s shades the disturbance pulse in every panel. ``ref_twin``, the same run with
    F_ref = 0, adds two panels of the response to the reference, ``F - F_twin`` against
    F_ref (the motion pushes the contact force by tens of newtons, which hides a
    reference of a few; the difference removes it, as :mod:`scenarios.metrics` does).
    """
    t = column(result, "time")
    F = wrench(result)
    ref = reference(result)
    dev = deviation(result) * 1e3
    panels = [
        (F[:, :3], ref[:, :3], ("Fx", "Fy", "Fz"), "contact force [N]"),
        (F[:, 3:], ref[:, 3:], ("Mx", "My", "Mz"), "contact torque [N.m]"),
    ]
    if ref_twin is not None:
        n = min(len(t), len(ref_twin))
        response = np.full_like(F, np.nan)
        response[:n] = F[:n] - wrench(ref_twin)[:n]
        panels += [
            (response[:, :3], ref[:, :3], ("Fx", "Fy", "Fz"), "response to F_ref [N]"),
            (response[:, 3:], ref[:, 3:], ("Mx", "My", "Mz"), "response to F_ref [N.m]"),
        ]
    fig, axes = plt.subplots(len(panels) + 1, 1, figsize=(8, 2.8 * (len(panels) + 1) + 0.1),
                             sharex=True)
    for ax, (y, r, labels, ylabel) in zip(axes, panels, strict=False):
        for k in range(3):
            ax.plot(t, y[:, k], color=_COLORS[k], lw=1.2, label=labels[k])
            if np.any(r[:, k] != 0.0):  # on top of the (noisy) measured traces
                ax.plot(t, r[:, k], color="black", lw=1.0, ls=(0, (4, 2)), zorder=3)
                ax.plot(t, r[:, k], color=_COLORS[k], lw=1.0, ls=(4, (4, 2)), zorder=3,
                        label=f"{labels[k]} ref")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    last = axes[-1]
    for k, name in enumerate(("dx", "dy", "dz")):
        last.plot(t, dev[:, k], color=_COLORS[k], lw=1.2, label=name)
    last.set_ylabel("beam end - gripper, TCP frame [mm]")
    last.set_xlabel("time [s]")
    last.grid(True, alpha=0.3)
    if pulse is not None:
        for ax in axes:
            ax.axvspan(pulse[0], pulse[0] + pulse[1], color="0.6", alpha=0.35, lw=0,
                       label="disturbance pulse" if ax is last else None)
    last.legend(loc="upper right", fontsize=8, ncol=4)
    subtitle = "contact wrench of the beam on the gripper, contact frame"
    if ref_twin is not None:
        subtitle += ";\nresponse to F_ref: this run minus the same run with F_ref = 0"
    # Wrapped to the figure's width, never inside "Fig. 5.12" (a no-break space).
    # "$" escaped: a name holding two would start matplotlib's math text (and may fail).
    text = f"{title}\n{subtitle}".replace("Fig. ", "Fig.\u00a0").replace("$", r"\$")
    lines = [textwrap.fill(line, TITLE_WIDTH) for line in text.split("\n")]
    fig.suptitle("\n".join(lines), fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
