"""Plots in the style of thesis Figures 5.5-5.18: contact forces, torques, position deviation."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scenarios.metrics import column, deviation, reference, wrench  # noqa: E402

_COLORS = ("tab:blue", "tab:green", "tab:red")


def plot_run(result: np.ndarray, title: str, path: Path,
             pulse: tuple[float, float] | None = None) -> Path:
    """Three panels over time: forces (N), torques (N.m), position deviation (mm).

    Solid lines are the true contact wrench of the beam on the gripper (contact frame),
    dashed lines the force reference where the run has one; ``pulse`` = (start, duration)
    in s shades the disturbance pulse in every panel.
    """
    t = column(result, "time")
    F = wrench(result)
    ref = reference(result)
    dev = deviation(result) * 1e3
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    panels = (
        (axes[0], F[:, :3], ref[:, :3], ("Fx", "Fy", "Fz"), "contact force [N]"),
        (axes[1], F[:, 3:], ref[:, 3:], ("Mx", "My", "Mz"), "contact torque [N.m]"),
    )
    for ax, y, r, labels, ylabel in panels:
        for k in range(3):
            ax.plot(t, y[:, k], color=_COLORS[k], lw=1.2, label=labels[k])
            if np.any(r[:, k] != 0.0):  # on top of the (noisy) measured traces
                ax.plot(t, r[:, k], color="black", lw=1.0, ls=(0, (4, 2)), zorder=3)
                ax.plot(t, r[:, k], color=_COLORS[k], lw=1.0, ls=(4, (4, 2)), zorder=3,
                        label=f"{labels[k]} ref")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    for k, name in enumerate(("dx", "dy", "dz")):
        axes[2].plot(t, dev[:, k], color=_COLORS[k], lw=1.2, label=name)
    axes[2].set_ylabel("gripper - beam end [mm]")
    axes[2].set_xlabel("time [s]")
    axes[2].grid(True, alpha=0.3)
    if pulse is not None:
        for ax in axes:
            ax.axvspan(pulse[0], pulse[0] + pulse[1], color="0.6", alpha=0.35, lw=0,
                       label="disturbance pulse" if ax is axes[2] else None)
    axes[2].legend(loc="upper right", fontsize=8, ncol=4)
    fig.suptitle(f"{title}\ncontact wrench of the beam on the gripper, contact frame",
                 fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
