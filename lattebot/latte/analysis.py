"""Shape measurements of a simulated surface (used by the tests and the docs).

All functions take a white-foam mask (``n x n`` bool, index [i, j] = y, x ascending, cup
frame) with the grid's cell size in metres, and return lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage


def main_blob(white: np.ndarray) -> np.ndarray:
    """The largest connected white region."""
    lab, k = ndimage.label(white)
    if k == 0:
        return np.zeros_like(white, dtype=bool)
    sizes = ndimage.sum(white, lab, index=np.arange(1, k + 1))
    return lab == (1 + int(np.argmax(sizes)))


def mirror_iou(white: np.ndarray) -> float:
    """Intersection over union of a mask and its mirror image about x = 0 (1 = symmetric)."""
    mirrored = white[:, ::-1]
    union = np.logical_or(white, mirrored).sum()
    return float(np.logical_and(white, mirrored).sum() / union) if union else 1.0


def edges(white: np.ndarray, pixel: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column x (m): the highest and lowest white y (m), NaN where a column is empty."""
    n = white.shape[0]
    coord = (np.arange(n) + 0.5 - n / 2) * pixel
    any_col = white.any(axis=0)
    top = np.where(any_col, coord[n - 1 - np.argmax(white[::-1], axis=0)], np.nan)
    bot = np.where(any_col, coord[np.argmax(white, axis=0)], np.nan)
    return coord, top, bot


@dataclass(frozen=True)
class HeartShape:
    """Heart measurements (m): notch depth at +y, point sharpness at -y, symmetry."""

    notch_depth: float  #: how far the +y edge at x=0 lies below the lobes' tops
    point_length: float  #: how far the -y tip at x=0 reaches beyond the edge at +-half width/2
    width: float  #: widest extent in x
    symmetry: float  #: mirror IoU about x = 0
    taper: float  #: width at 80 % of the way down to the tip over the maximum width


def heart_shape(white: np.ndarray, pixel: float) -> HeartShape:
    """Measure a white blob as a heart whose notch is at +y and point at -y, about its own axis: the
    blob is first shifted (whole pixels) so that its centroid lies at x = 0, since a pour that landed
    a few millimetres to the side is still a heart."""
    blob = main_blob(white)
    if blob.any():
        n = blob.shape[1]
        centroid = float((blob.sum(axis=0) * np.arange(n)).sum() / blob.sum())
        blob = np.roll(blob, int(round((n - 1) / 2 - centroid)), axis=1)
    x, top, bot = edges(blob, pixel)
    cols = np.flatnonzero(np.isfinite(top))
    if cols.size < 3:
        return HeartShape(0.0, 0.0, 0.0, 0.0, 1.0)
    width = float(x[cols[-1]] - x[cols[0]] + pixel)
    centre = np.abs(x) <= 1.5 * pixel
    lobes = np.isfinite(top) & (np.abs(x) > 0.1 * width) & (np.abs(x) < 0.4 * width)
    top_c = float(np.nanmax(top[centre])) if np.isfinite(top[centre]).any() else np.nan
    notch = float(np.nanmax(top[lobes]) - top_c) if lobes.any() else 0.0
    side = np.isfinite(bot) & (np.abs(x) > 0.2 * width) & (np.abs(x) < 0.3 * width)
    bot_c = float(np.nanmin(bot[centre])) if np.isfinite(bot[centre]).any() else np.nan
    point = float(np.nanmean(bot[side]) - bot_c) if side.any() else 0.0
    # width profile toward the tip
    n = blob.shape[0]
    ycoord = (np.arange(n) + 0.5 - n / 2) * pixel
    rows = blob.sum(axis=1) * pixel
    ytop = float(np.nanmax(top))
    y80 = ytop - 0.8 * (ytop - bot_c) if np.isfinite(bot_c) else ytop
    taper = float(rows[np.argmin(np.abs(ycoord - y80))] / max(rows.max(), pixel))
    return HeartShape(notch, point, width, mirror_iou(blob), taper)


def count_bands(profile: np.ndarray, high: float = 0.8, low: float = 0.6) -> int:
    """Number of white bands along a foam-cover profile (values in [0, 1], NaN = outside).

    A band is a run reaching above ``high``; two bands count as separate only if the
    profile falls below ``low`` between them (a darker seam), hysteresis on the two levels.
    """
    bands = 0
    inside = False
    for v in np.nan_to_num(np.asarray(profile, dtype=float)):
        if not inside and v >= high:
            bands += 1
            inside = True
        elif inside and v < low:
            inside = False
    return bands


def axis_bands(cover: np.ndarray, pixel: float, x: float, half_width: float = 0.5e-3,
               high: float = 0.8, low: float = 0.6) -> int:
    """White bands met along the line x = ``x`` (m) of a foam-cover map (index [y, x]),
    averaging columns within ``half_width`` (m) of it (see :func:`count_bands`)."""
    n = cover.shape[1]
    xs = (np.arange(n) + 0.5 - n / 2) * pixel
    cols = np.abs(xs - x) <= max(half_width, 0.5 * pixel)
    return count_bands(np.nanmean(np.where(np.isnan(cover[:, cols]), 0.0, cover[:, cols]), axis=1), high, low)


def chevron_orientation(cover: np.ndarray, pixel: float, inner: float = 2e-3, reach: float = 0.02) -> tuple[float, float]:
    """Which way the seams inside a foam pattern lean, in -1..1 (image-blind; for tests).

    ``cover`` is the white cover (0..1, NaN outside the surface), index [i, j] = (y, x)
    ascending, +y toward the pitcher.  Uses the structure tensor of the cover inside the
    foam region (eroded by ``inner`` m so the outline does not count), on either side of
    the axis x = 0 out to ``reach`` m.  Positive: on the right (x > 0) seams rise toward +y
    away from the axis and on the left mirror-wise, i.e. nested crescents convex toward -y
    (the far side) whose tips trail back toward the pitcher, as a rosetta's leaves.
    Negative: arches convex toward the pitcher.  Near 0: no leaning seams.  Returned
    with the seams' crosswise share in -1..1: positive when they run more across the axis
    than along it (stacked leaves), negative when they run along it (a fan of streaks).
    """
    c = np.nan_to_num(np.asarray(cover, dtype=float))
    n = c.shape[0]
    region = ndimage.binary_fill_holes(ndimage.binary_closing(c > 0.5, iterations=max(int(1.5e-3 / pixel), 1)))
    region = ndimage.binary_erosion(region, iterations=max(int(inner / pixel), 1))
    gy, gx = np.gradient(ndimage.gaussian_filter(c, max(0.5e-3 / pixel, 0.5)))
    x = (np.arange(n) + 0.5 - n / 2) * pixel
    right = region & ((x > inner) & (x < reach))[None, :]
    left = region & ((x < -inner) & (x > -reach))[None, :]
    if not right.any() or not left.any():
        return 0.0, 0.0
    cross = gx * gy
    energy = gx * gx + gy * gy
    num = -cross[right].sum() + cross[left].sum()
    den = energy[right].sum() + energy[left].sum()
    if den <= 0:
        return 0.0, 0.0
    both = right | left
    across = float((np.sum(gy[both] ** 2) - np.sum(gx[both] ** 2)) / den)
    return float(num / den), across


@dataclass(frozen=True)
class LineFidelity:
    """How well a white line follows a drawing (lengths in m).

    Measured across the line at every drawing point (spacing ``step``): along the drawing's
    normal, the white run nearest the drawing point; ``offset`` is the mean distance from
    the drawing to that run's middle (the white line's centreline), ``width`` the median run
    length, ``coverage`` the share of drawing points with a white run within ``reach``,
    ``stray`` the share of the white area farther than ``reach`` from the drawing.
    """

    offset: float
    width: float
    coverage: float
    stray: float


def line_fidelity(white: np.ndarray, pixel: float, strokes: list[np.ndarray], reach: float = 8e-3,
                  step: float = 1e-3) -> LineFidelity:
    """Compare a white mask (index [i, j] = y, x ascending, centred grid of cell ``pixel`` m)
    with a drawing: ``strokes`` of (k, 2) points (m, cup frame).  See :class:`LineFidelity`."""
    white = np.asarray(white, dtype=bool)
    n0, n1 = white.shape
    offsets: list[float] = []
    widths: list[float] = []
    total = 0
    near = np.zeros_like(white)
    ds = min(pixel / 2.0, step)
    s_axis = np.arange(-3 * reach, 3 * reach + 0.5 * ds, ds)  # search wide so a run's far edge is found
    for stroke in strokes:
        pts = np.asarray(stroke, dtype=float)
        if len(pts) < 2:
            continue
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        if arc[-1] <= 0:
            continue
        u = np.linspace(0.0, arc[-1], max(int(arc[-1] / step), 1) + 1)
        px = np.interp(u, arc, pts[:, 0])
        py = np.interp(u, arc, pts[:, 1])
        tx, ty = np.gradient(px), np.gradient(py)
        norm = np.hypot(tx, ty) + 1e-15
        nx, ny = -ty / norm, tx / norm
        for x0, y0, ux, uy in zip(px, py, nx, ny):
            total += 1
            xs = x0 + s_axis * ux
            ys = y0 + s_axis * uy
            jj = np.round(xs / pixel + n1 / 2 - 0.5).astype(int)
            ii = np.round(ys / pixel + n0 / 2 - 0.5).astype(int)
            ok = (ii >= 0) & (ii < n0) & (jj >= 0) & (jj < n1)
            prof = np.zeros(s_axis.size, dtype=bool)
            prof[ok] = white[ii[ok], jj[ok]]
            if not prof.any():
                continue
            lab, k = ndimage.label(prof)
            best = None
            for r in range(1, k + 1):
                idx = np.flatnonzero(lab == r)
                d = 0.0 if s_axis[idx[0]] <= 0 <= s_axis[idx[-1]] else min(abs(s_axis[idx[0]]), abs(s_axis[idx[-1]]))
                if best is None or d < best[0]:
                    best = (d, idx)
            if best[0] > reach:
                continue
            idx = best[1]
            lo, hi = s_axis[idx[0]] - 0.5 * ds, s_axis[idx[-1]] + 0.5 * ds
            offsets.append(abs(0.5 * (lo + hi)))
            widths.append(hi - lo)
        # white within reach of the drawing
        for x0, y0 in zip(px, py):
            r = int(math.ceil(reach / pixel))
            ci = int(round(y0 / pixel + n0 / 2 - 0.5))
            cj = int(round(x0 / pixel + n1 / 2 - 0.5))
            i0, i1 = max(ci - r, 0), min(ci + r + 1, n0)
            j0, j1 = max(cj - r, 0), min(cj + r + 1, n1)
            if i0 >= i1 or j0 >= j1:
                continue
            yy = (np.arange(i0, i1) + 0.5 - n0 / 2) * pixel - y0
            xx = (np.arange(j0, j1) + 0.5 - n1 / 2) * pixel - x0
            near[i0:i1, j0:j1] |= (yy[:, None] ** 2 + xx[None, :] ** 2) <= reach * reach
    if total == 0:
        raise ValueError("line_fidelity needs a drawing with at least one stroke of positive length")
    area = white.sum()
    stray = float((white & ~near).sum() / area) if area else 0.0
    if not offsets:
        return LineFidelity(float("nan"), 0.0, 0.0, stray)
    return LineFidelity(float(np.mean(offsets)), float(np.median(widths)), len(offsets) / total, stray)
