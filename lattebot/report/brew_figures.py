"""Figures of a brew: the F/T readings of both wrists over the whole job, with the step boundaries.
Headless: matplotlib's Agg backend."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lattebot.report.trajectory_plots import save_figure  # noqa: E402


def plot_ft(t: np.ndarray, force: np.ndarray, torque: np.ndarray, steps: Sequence[tuple[str, float, float]],
            path: str | Path, title: str = "flange force/torque sensors") -> Path:
    """Force (N) and torque (N m) of the left and right flange sensors (sensor frame, as read) over
    time (s); ``steps`` (name, start s, end s) are shaded and labelled. ``force``/``torque``: (N, 2, 3)."""
    t = np.asarray(t, dtype=float)
    force, torque = np.asarray(force, dtype=float), np.asarray(torque, dtype=float)
    if force.shape != (len(t), 2, 3) or torque.shape != (len(t), 2, 3):
        raise ValueError(f"force and torque must be (N, 2, 3) for N = {len(t)} times")
    fig, axes = plt.subplots(4, 1, figsize=(12, 10), sharex=True)
    labels = ("x", "y", "z")
    colours = ("tab:red", "tab:green", "tab:blue")
    for row, (side, i) in enumerate((("left", 0), ("right", 1))):
        for kind, data, unit, ax in (("force", force, "N", axes[2 * row]), ("torque", torque, "N m", axes[2 * row + 1])):
            for j in range(3):
                ax.plot(t, data[:, i, j], color=colours[j], lw=1.0, label=f"{kind} {labels[j]}")
            ax.set_ylabel(f"{side} {kind} ({unit})")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8, ncol=3)
    shade = ("#f2f2f2", "#ffffff")
    for k, (name, start, end) in enumerate(steps):
        if not (np.isfinite(start) and np.isfinite(end)):
            continue
        for ax in axes:
            ax.axvspan(start, end, color=shade[k % 2], zorder=0)
            ax.axvline(start, color="0.5", lw=0.6, ls=":")
        axes[0].text(0.5 * (start + end), 1.02, name, transform=axes[0].get_xaxis_transform(), ha="center",
                     va="bottom", fontsize=8, rotation=20)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, y=0.995)
    return save_figure(fig, path, dpi=100)
