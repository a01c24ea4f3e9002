"""The overhead camera of the MuJoCo workcell: one rendered RGB-D frame, and the cup located in it
with :mod:`lattebot.task.perception` (image processing only; it knows nothing of MuJoCo)."""

from __future__ import annotations

import numpy as np

from lattebot.errors import LattebotError
from lattebot.sim.render import Camera
from lattebot.sim.scene import TABLE_TOP_Z, Workcell
from lattebot.task.cell import RGBD
from lattebot.task.perception import (CupDetection, HeldCupDetection, NotFoundError, back_project,  # noqa: F401
                                      fit_circle, locate_cup, locate_cup_in)
from lattebot.task import perception as _image


def overhead_rgbd(cell: Workcell, camera: Camera | None = None) -> RGBD:
    """Render the overhead camera of ``cell`` (``camera`` if given, else a temporary one): RGB, depth
    (m), vertical field of view (deg), camera position (table frame) and rotation."""
    import mujoco

    own = camera is None
    cam = camera or Camera(cell, "overhead", cell.config.camera_width, cell.config.camera_height)
    try:
        rgb, depth = cam.rgb(), cam.depth()
    finally:
        if own:
            cam.close()
    cid = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_CAMERA, "overhead")
    pos = cell.data.cam_xpos[cid].copy()
    pos[2] -= TABLE_TOP_Z
    return RGBD(rgb, depth, float(cell.model.cam_fovy[cid]), pos, cell.data.cam_xmat[cid].reshape(3, 3).copy())


def locate_held_cup(cell: Workcell, expected: np.ndarray, camera: Camera | None = None) -> HeldCupDetection:
    """Render the overhead camera and find the held cup near ``expected`` (its pose, table frame)."""
    return _image.locate_held_cup(overhead_rgbd(cell, camera), expected, cell.config.cup_geometry)


def locate_cup_in_cell(cell: Workcell, camera: Camera | None = None) -> CupDetection:
    """Render the overhead camera of ``cell`` and locate the cup (table frame, m)."""
    return locate_cup_in(overhead_rgbd(cell, camera), cell.config.cup_geometry)


def random_cup_placement(rng: np.random.Generator, cell: Workcell):  # type: ignore[no-untyped-def]
    """A random free spot for the cup on the placeable table area ("placed at random"): clear of the
    pitcher (12 cm), the espresso machine's footprint and the table edge; random yaw."""
    from lattebot.sim.scene import PLACEABLE_X, PLACEABLE_Y, Placement
    from lattebot.task.scenario import machine_overlap

    pitcher = cell.body_position("pitcher")[:2]
    for _ in range(1000):
        x, y = rng.uniform(*PLACEABLE_X), rng.uniform(*PLACEABLE_Y)
        if np.hypot(x - pitcher[0], y - pitcher[1]) < 0.12:
            continue
        p = Placement(float(x), float(y), float(rng.uniform(-np.pi, np.pi)))
        if machine_overlap(cell.config.machine, "cup", p) > 0:  # espresso machine and its drip tray
            continue
        return p
    raise LattebotError("no free spot for the cup")  # pragma: no cover
