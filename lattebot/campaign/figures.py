"""A campaign's figures: the table map by outcome, cycle times, success per factor, latte contact sheet."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lattebot.campaign.stats import factor_value, per_factor  # noqa: E402
from lattebot.report.trajectory_plots import save_figure  # noqa: E402
from lattebot.task import scenario as sc  # noqa: E402

#: Outcome colours (served, stopped safely, refused before motion, crashed, timed out).
COLOURS = {"served": "tab:green", "stopped": "tab:orange", "refused": "tab:grey", "error": "tab:red",
           "timeout": "tab:purple"}
#: Latte images on the contact sheet.
SHEET_MAX = 64


def table_map(records: list[dict], path: Path) -> Path:
    """Every cup position (the scenario's, table frame, m) coloured by outcome, on the table layout."""
    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    (x0, x1), (y0, y1) = sc.PLACEABLE_X, sc.PLACEABLE_Y
    ax.add_patch(plt.Rectangle((y0, x0), y1 - y0, x1 - x0, fill=False, ls="--", color="k", lw=0.8,
                               label="placeable area"))
    (cx0, cx1), (cy0, cy1) = sc.CUP_AREA
    ax.add_patch(plt.Rectangle((cy0, cx0), cy1 - cy0, cx1 - cx0, fill=False, ls="-", color="tab:green", lw=0.8,
                               label="cup's area (served)"))
    s = records[0]["scenario"] if records else None
    if s is not None:
        m = sc.Placement(s["machine_x"], s["machine_y"], s["machine_yaw"])
        for k, box in enumerate(sc.machine_corners(m)):
            ax.fill(box[:, 1], box[:, 0], color="0.6", alpha=0.5, label="espresso machine" if k == 0 else None)
        # the part of the cup's area the layout rules keep free: a cup there would stand in the machine
        gx, gy = np.meshgrid(np.linspace(cx0, cx1, 60), np.linspace(cy0, cy1, 80), indexing="ij")
        into = np.array([[sc.machine_overlap(m, "cup", sc.Placement(x, y, s["cup_yaw"])) > 0
                          for x, y in zip(rx, ry)] for rx, ry in zip(gx, gy)])
        if into.any():
            ax.contourf(gy, gx, into.astype(float), levels=[0.5, 1.5], colors="none", hatches=["////"])
            ax.add_patch(plt.Rectangle((0, 0), 0, 0, fill=False, hatch="////", lw=0,
                                       label="cup's area kept clear of the machine"))
        ax.add_patch(plt.Circle((s["pitcher_y"], s["pitcher_x"]), 0.045, color="tab:blue", alpha=0.3, label="pitcher"))
        ax.add_patch(plt.Circle((s["serving_y"], s["serving_x"]), 0.04, fill=False, color="tab:blue", ls=":",
                                label="serving spot"))
    for outcome, colour in COLOURS.items():
        pts = np.array([(r["scenario"]["cup_y"], r["scenario"]["cup_x"]) for r in records if r["outcome"] == outcome])
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=22, color=colour, label=f"{outcome} ({len(pts)})", zorder=3)
    ax.set_xlim(sc.PLACEABLE_Y[1] + 0.05, sc.PLACEABLE_Y[0] - 0.05)  # y to the robot's left: left on the page
    ax.set_ylim(sc.PLACEABLE_X[0] - 0.05, sc.PLACEABLE_X[1] + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("y (m, table frame; robot's left to the left)")
    ax.set_ylabel("x (m, away from the robot)")
    ax.set_title("cup positions by outcome")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return save_figure(fig, path)


def cycle_histogram(records: list[dict], path: Path) -> Path:
    """Histogram of the served episodes' cycle times (s of robot time)."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    t = np.array([r["cycle_time_s"] for r in records if r["success"]], dtype=float)
    if t.size:
        ax.hist(t, bins=min(30, max(5, t.size // 3)), color="tab:green")
        ax.axvline(np.median(t), color="k", ls="--", lw=1, label=f"median {np.median(t):.1f} s")
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no episode was served", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("cycle time (s of robot time)")
    ax.set_ylabel("served episodes")
    ax.set_title(f"cycle time of the {t.size} served episodes")
    return save_figure(fig, path)


def factors_figure(records: list[dict], varied: tuple[str, ...], path: Path) -> Path | None:
    """Success rate (with its 95 % Wilson interval) against each varied factor."""
    if not varied:
        return None
    n = len(varied)
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, f in zip(axes.flat, varied):
        groups = per_factor(records, f)
        labels = [str(g.get("value", "")) if "value" in g else f"{np.mean(g['range']):.3g}" for g in groups]
        rate = np.array([g["rate"] if g["rate"] is not None else np.nan for g in groups], dtype=float)
        lo = np.array([g["wilson95"][0] for g in groups])
        hi = np.array([g["wilson95"][1] for g in groups])
        xs = np.arange(len(groups))
        ax.errorbar(xs, rate, yerr=[np.nan_to_num(rate - lo), np.nan_to_num(hi - rate)], fmt="o", capsize=3)
        for x, g in zip(xs, groups):
            ax.annotate(f"n={g['n']}", (x, 0.02), ha="center", fontsize=7)
        ax.set_xticks(xs, labels, fontsize=7, rotation=30)
        ax.set_ylim(0, 1.05)
        ax.set_title(f, fontsize=9)
        ax.set_ylabel("served")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle("success against each varied factor (95 % Wilson intervals)", fontsize=10)
    return save_figure(fig, path)


def contact_sheet(out: Path, records: list[dict], path: Path) -> Path | None:
    """The latte images of the first :data:`SHEET_MAX` episodes that have one, labelled."""
    import imageio.v2 as iio

    items = []
    for r in records:
        p = out / "episodes" / f"{r['index']:05d}" / "latte.png"
        if p.is_file():
            items.append((r, p))
        if len(items) >= SHEET_MAX:
            break
    if not items:
        return None
    cols = min(8, len(items))
    rows = (len(items) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(1.6 * cols, 1.8 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, (r, p) in zip(axes.flat, items):
        ax.imshow(iio.imread(p))
        ax.set_title(f"#{r['index']} {r['scenario']['pattern']}", fontsize=6,
                     color=COLOURS.get(r["outcome"], "k"))
    return save_figure(fig, path)


def write_figures(out: Path, records: list[dict], varied: tuple[str, ...]) -> list[str]:
    """All figures into ``out``; returns the file names written."""
    files = [table_map(records, out / "table_map.png").name, cycle_histogram(records, out / "cycle_times.png").name]
    for p in (factors_figure(records, varied, out / "factors.png"), contact_sheet(out, records, out / "lattes.png")):
        if p is not None:
            files.append(p.name)
    _ = factor_value  # re-exported for callers that plot their own factors
    return files
