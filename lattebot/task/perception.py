"""Locate the cup from the overhead RGB-D image: segmentation by colour and height, depth
back-projection, and a circle fit to the rim (NumPy + SciPy).

The overhead camera looks straight down. Each pixel is back-projected with the pinhole model of
the camera (:class:`lattebot.task.cell.RGBD`: vertical field of view ``fovy``, square pixels,
principal point at the image centre) into the table frame. Cup pixels are the bright, unsaturated (porcelain white) ones whose
height above the table lies within the rim band; the largest connected blob is the cup rim, and an
algebraic (Kasa) circle fit with outlier trimming gives its centre. The cup stands on the table,
so its position is that centre at z = 0 (table frame, metres).

A cup held in a gripper (:func:`locate_held_cup`) is found the same way in the frame where the cup
should be: the rim's pixels are those near the expected rim plane, and the circle's centre is how
far the cup sits from where the grip should hold it (the fingers hold by friction; it slides).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lattebot.errors import LattebotError
from lattebot.latte.vessels import CupGeometry
from lattebot.robot.frames import TABLE_TOP_IN_TABLE as TABLE_TOP_Z
from lattebot.task.cell import RGBD

_CUP = CupGeometry()
#: Half the height band (m) around the rim's height in which rim pixels are looked for.
RIM_BAND = 0.004
#: How far (m) a held cup's rim is looked for above or below where its grip should hold it.
HELD_RIM_SEARCH = 0.015


class NotFoundError(LattebotError):
    """The cup is not visible in the image."""


@dataclass(frozen=True)
class CupDetection:
    """Cup position in the table frame (m), fitted rim radius (m), rim pixels used, RMS fit residual
    (m), and how far the rim's plane is tilted from level (deg; NaN when too little of it is seen)."""

    position: np.ndarray
    radius: float
    pixels: int
    residual: float
    tilt_deg: float = float("nan")


def back_project(depth: np.ndarray, fovy_deg: float, cam_pos: np.ndarray, cam_mat: np.ndarray) -> np.ndarray:
    """Depth (H, W) metres along the optical axis -> world points (H, W, 3). MuJoCo camera frame:
    x right, y up, looking along -z; image row 0 is the top."""
    H, W = depth.shape
    f = 0.5 * H / np.tan(np.deg2rad(fovy_deg) / 2)
    u = np.arange(W) + 0.5 - W / 2
    v = np.arange(H) + 0.5 - H / 2
    xc = u[None, :] / f * depth
    yc = -v[:, None] / f * depth
    pc = np.stack([xc, yc, -depth], axis=-1)
    return pc @ cam_mat.T + cam_pos


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares circle (Kasa) through points (n, 2): centre, radius, RMS residual."""
    A = np.column_stack([2 * xy, np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2]
    r = float(np.sqrt(sol[2] + c @ c))
    res = np.linalg.norm(xy - c, axis=1) - r
    return c, r, float(np.sqrt(np.mean(res**2)))


def locate_cup(rgb: np.ndarray, depth: np.ndarray, fovy_deg: float, cam_pos: np.ndarray, cam_mat: np.ndarray,
               rim_height: float = _CUP.height, outer_radius: float = _CUP.rim_outer_radius) -> CupDetection:
    """Find the cup in an overhead RGB-D pair (camera pose in the world frame) -> table frame.
    ``rim_height`` (m above the table) and ``outer_radius`` (the rim's outer radius, m) describe the cup."""
    from scipy import ndimage

    pts = back_project(depth, fovy_deg, cam_pos, cam_mat)
    height = pts[..., 2] - TABLE_TOP_Z
    band = np.abs(height - rim_height) < RIM_BAND
    mask = _porcelain(rgb) & band
    labels, n = ndimage.label(mask)
    if n == 0:
        raise NotFoundError("no cup rim in the overhead image")
    best = None
    for k in range(1, n + 1):
        sel = labels == k
        if sel.sum() < 20:
            continue
        xy = pts[sel][:, :2]
        c, r, res = fit_circle(xy)
        score = abs(r - outer_radius + 0.0015)
        if best is None or score < best[0]:
            best = (score, xy, c, r, res)
    if best is None or best[0] > 0.01:
        raise NotFoundError("no cup-sized ring in the overhead image")
    _, xy, c, r, res = best
    c, r, res, xy = _trimmed_circle(xy)
    return CupDetection(np.array([c[0], c[1], 0.0]), r, int(len(xy)), res,
                        rim_tilt(pts, _porcelain(rgb), height, c, r, rim_height))


#: The rim's plane is fitted to porcelain pixels this far (m) across the fitted rim circle and this
#: far (m) above or below the rim's height: wide enough for a cup tilted well past 10 degrees.
TILT_ANNULUS = 0.006
TILT_BAND = 0.03
#: Fewest pixels a tilt is fitted to.
TILT_MIN_PIXELS = 50


def rim_tilt(pts: np.ndarray, porcelain: np.ndarray, height: np.ndarray, centre: np.ndarray, radius: float,
             rim_height: float) -> float:
    """Tilt (deg) of the plane through the rim's pixels near the fitted circle (least squares
    z = a x + b y + c, trimmed once at 3 sigma); NaN with fewer than TILT_MIN_PIXELS pixels."""
    d = np.hypot(pts[..., 0] - centre[0], pts[..., 1] - centre[1])
    sel = porcelain & (np.abs(d - radius) < TILT_ANNULUS) & (np.abs(height - rim_height) < TILT_BAND)
    p = pts[sel]
    if len(p) < TILT_MIN_PIXELS:
        return float("nan")
    for _ in range(2):
        A = np.column_stack([p[:, 0], p[:, 1], np.ones(len(p))])
        sol, *_ = np.linalg.lstsq(A, p[:, 2], rcond=None)
        res = p[:, 2] - A @ sol
        keep = np.abs(res) < max(3 * float(np.std(res)), 1e-3)
        if keep.sum() < TILT_MIN_PIXELS or keep.all():
            break
        p = p[keep]
    return float(np.degrees(np.arctan(np.hypot(sol[0], sol[1]))))


def _porcelain(rgb: np.ndarray) -> np.ndarray:
    """Pixels of porcelain white: bright and unsaturated (H, W) bool."""
    img = rgb.astype(float) / 255.0
    return (img.min(axis=-1) > 0.55) & ((img.max(axis=-1) - img.min(axis=-1)) < 0.12)


def _trimmed_circle(xy: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray]:
    c, r, res = fit_circle(xy)
    for _ in range(2):  # trim outliers (handle corners, shading at the wall)
        d = np.abs(np.linalg.norm(xy - c, axis=1) - r)
        xy = xy[d < max(3 * res, 1e-3)]
        c, r, res = fit_circle(xy)
    return c, r, res, xy


@dataclass(frozen=True)
class HeldCupDetection:
    """Where a held cup's rim centre is in the frame the cup should be in (m, its x and y; the cup
    body frame of the expected pose), the fitted rim radius (m), rim pixels used, RMS residual (m),
    and how far (m) the rim is above where the grip should hold it (negative: slid down); ``slope``:
    the rim plane's slope (dz/dx, dz/dy, that frame; zeros when too little of it is seen): the cup has
    turned in the fingers as well, so its axis, and the milk's surface centre under the rim, lean by
    it (a 0.8 deg turn puts the surface centre 0.7 mm further off than the rim's centre)."""

    offset: np.ndarray
    radius: float
    pixels: int
    residual: float
    rim_height_error: float = 0.0
    slope: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def axis_offset(self, below_rim: float) -> np.ndarray:
        """Where the cup's axis is (m, x and y of the expected frame) ``below_rim`` m under the rim's
        centre: the axis is normal to the rim's plane, so it leans by ``-slope``."""
        return self.offset + self.slope * below_rim


def locate_held_cup(image: RGBD, expected: np.ndarray, g: CupGeometry = _CUP) -> HeldCupDetection:
    """Find a held cup's rim (geometry ``g``) in an overhead frame near where the cup body should be
    (``expected``: its pose (4, 4), table frame, z up its axis): the rim's offset in that frame.
    Raises :class:`NotFoundError` when too little of the rim is in view."""
    pts = back_project(image.depth, image.fovy_deg, image.position, image.rotation).reshape(-1, 3)
    pts[:, 2] -= TABLE_TOP_Z
    porcelain = _porcelain(image.rgb).reshape(-1)
    local = (pts - expected[:3, 3]) @ expected[:3, :3]
    r = np.hypot(local[:, 0], local[:, 1])
    ring = porcelain & (r > g.inner_rim_radius - 0.01) & (r < g.rim_outer_radius + 0.01)
    # The cup slides down in the fingers as well as sideways (5 mm measured), so the rim is looked
    # for at the top of the porcelain seen in the ring, not at the grip's nominal height.
    seen = local[ring, 2]
    seen = seen[np.abs(seen - g.height) < HELD_RIM_SEARCH]
    rim_z = float(np.percentile(seen, 99)) if len(seen) else g.height
    rim = ring & (np.abs(local[:, 2] - rim_z) < RIM_BAND)
    if rim.sum() < 100:
        raise NotFoundError(f"only {int(rim.sum())} rim pixels of the held cup in the overhead image")
    c, radius, res, xy = _trimmed_circle(local[rim, :2])
    if abs(radius - g.rim_outer_radius + 0.0015) > 0.005:
        raise NotFoundError(f"the held cup's rim fits a {radius * 1e3:.1f} mm circle, not the cup's")
    return HeldCupDetection(c, radius, int(len(xy)), res, rim_z - g.height, rim_slope(local[rim], c))


#: The rim's crest is taken in this many sectors around its centre, at this percentile of height
#: in each, and a slope is fitted when at least RIM_SLOPE_MIN_SECTORS sectors hold
#: RIM_SLOPE_MIN_PIXELS pixels.
RIM_SLOPE_SECTORS = 36
RIM_SLOPE_PERCENTILE = 90.0
RIM_SLOPE_MIN_SECTORS = 24
RIM_SLOPE_MIN_PIXELS = 6


def rim_slope(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The slope (dz/dx, dz/dy) of the plane through a rim's crest: ``points`` (n, 3) of the rim band
    around ``centre`` (x, y), any frame (m). Per sector the crest is a high percentile of the heights
    (a plane through all the band's pixels leans toward the wall pixels inside and outside the rim,
    which the camera sees unevenly). Zeros when too few sectors are seen."""
    ang = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    sector = np.minimum(((ang + np.pi) / (2 * np.pi) * RIM_SLOPE_SECTORS).astype(int), RIM_SLOPE_SECTORS - 1)
    rows = []
    for k in range(RIM_SLOPE_SECTORS):
        p = points[sector == k]
        if len(p) >= RIM_SLOPE_MIN_PIXELS:
            rows.append((*p[:, :2].mean(axis=0), np.percentile(p[:, 2], RIM_SLOPE_PERCENTILE)))
    if len(rows) < RIM_SLOPE_MIN_SECTORS:
        return np.zeros(2)
    r = np.array(rows)
    sol, *_ = np.linalg.lstsq(np.column_stack([r[:, 0], r[:, 1], np.ones(len(r))]), r[:, 2], rcond=None)
    return sol[:2]


def locate_cup_in(image: RGBD, g: CupGeometry = _CUP) -> CupDetection:
    """Locate a cup of geometry ``g`` standing on the table in one overhead frame (table frame, m)."""
    return locate_cup(image.rgb, image.depth, image.fovy_deg, image.position, image.rotation,
                      rim_height=g.height, outer_radius=g.rim_outer_radius)
