"""The kinematic cell's overhead camera: an RGB-D frame ray-cast against the table and the cup.

The camera is the workcell's (:data:`lattebot.task.scenario.OVERHEAD_CAMERA_X` and its height and
field of view): straight down, image right = table -y, image up = table +x. The cup is its rim (a
porcelain ring at the rim's height in the cup's frame, at any pose: on the table or held, tilted),
its content (coffee brown) or its white inner bottom; everything else is the wooden table top. That
is all the recipe's cup locators look at. Metres; depth along the optical axis.
"""

from __future__ import annotations

import numpy as np

from lattebot.latte.vessels import CupGeometry
from lattebot.task.cell import RGBD
from lattebot.task.scenario import OVERHEAD_CAMERA_HEIGHT, OVERHEAD_CAMERA_X, OVERHEAD_FOVY_DEG

WIDTH, HEIGHT = 640, 480
#: Camera axes in the table frame (columns: image right, image up, backwards).
CAMERA_ROTATION = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
PORCELAIN, COFFEE, TABLE = (235, 235, 232), (90, 55, 30), (150, 105, 65)


def render_overhead(cup_pose: np.ndarray, g: CupGeometry, cup_ml: float, width: int = WIDTH,
                    height: int = HEIGHT) -> RGBD:
    """One overhead frame with the cup at ``cup_pose`` (4, 4, table frame) holding ``cup_ml``."""
    pos = np.array([OVERHEAD_CAMERA_X, 0.0, OVERHEAD_CAMERA_HEIGHT])
    f = 0.5 * height / np.tan(np.deg2rad(OVERHEAD_FOVY_DEG) / 2)
    u = np.arange(width) + 0.5 - width / 2
    v = np.arange(height) + 0.5 - height / 2
    dc = np.stack(np.broadcast_arrays(u[None, :] / f, -v[:, None] / f, -np.ones((1, 1))), axis=-1)
    dw = dc @ CAMERA_ROTATION.T  # ray directions, table frame, unit depth along the optical axis
    depth = np.full((height, width), pos[2] / -dw[..., 2].mean())
    depth = (0.0 - pos[2]) / dw[..., 2]
    rgb = np.empty((height, width, 3), dtype=np.uint8)
    rgb[:] = TABLE
    R, p = cup_pose[:3, :3], cup_pose[:3, 3]
    o = R.T @ (pos - p)
    d = dw @ R  # rows: R^T d
    level = g.bottom + float(g.latte_cup().level_at(max(cup_ml, 0.0))) if cup_ml > 0 else g.bottom
    for z, r0, r1, colour in ((g.height, g.inner_rim_radius, g.rim_outer_radius, PORCELAIN),
                              (level, 0.0, g.inner_rim_radius, COFFEE if cup_ml > 0 else PORCELAIN)):
        t = (z - o[2]) / d[..., 2]
        hit = o[None, None, :2] + t[..., None] * d[..., :2]
        r = np.hypot(hit[..., 0], hit[..., 1])
        sel = (r >= r0) & (r <= r1) & (t > 0) & (t < depth)
        depth = np.where(sel, t, depth)
        rgb[sel] = colour
    return RGBD(rgb, depth, OVERHEAD_FOVY_DEG, pos, CAMERA_ROTATION.copy())
