"""Offscreen rendering: stills and MP4 video of the workcell (imageio + imageio-ffmpeg).

Cameras: ``overhead`` (straight down on the table, the perception camera), ``front`` (the robot
seen from the front-right) or any camera name in the model. Images are (H, W, 3) uint8 RGB; depth
images (H, W) float metres along the optical axis.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from lattebot.errors import InputError, LattebotError
from lattebot.sim.scene import Workcell


class RenderingUnavailable(LattebotError):
    """No OpenGL backend (EGL or OSMesa) could create an offscreen context."""


@functools.lru_cache(maxsize=1)
def rendering_available() -> tuple[bool, str]:
    """Whether offscreen rendering works here, and why not (tries a 16x16 render)."""
    import os

    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
        with mujoco.Renderer(m, 16, 16) as r:
            r.update_scene(mujoco.MjData(m))
            r.render()
        return True, f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}"
    except Exception as exc:  # noqa: BLE001 - any GL failure means "unavailable"
        return False, f"offscreen OpenGL unavailable (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}): {exc}"


class Camera:
    """A reusable offscreen renderer for one camera of a workcell (width x height pixels)."""

    def __init__(self, cell: Workcell, camera: str = "front", width: int = 640, height: int = 480,
                 shadows: bool | None = None) -> None:
        import mujoco

        ok, why = rendering_available()
        if not ok:
            raise RenderingUnavailable(why)
        if mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise InputError(f"no camera named {camera!r}; the workcell has overhead and front")
        if not (16 <= width <= 1280 and 16 <= height <= 960):
            raise InputError("image size must be 16..1280 x 16..960 pixels")
        self.cell, self.camera, self.width, self.height = cell, camera, width, height
        self._r = mujoco.Renderer(cell.model, height, width)
        self._shadows = shadows

    def _scene(self) -> None:
        import mujoco

        self._r.update_scene(self.cell.data, camera=self.camera)
        if self._shadows is False:
            self._r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False

    def rgb(self) -> np.ndarray:
        self._scene()
        return self._r.render().copy()

    def depth(self) -> np.ndarray:
        self._r.enable_depth_rendering()
        try:
            self._scene()
            return self._r.render().copy()
        finally:
            self._r.disable_depth_rendering()

    def close(self) -> None:
        self._r.close()

    def __enter__(self) -> "Camera":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def still(cell: Workcell, path: str | Path, camera: str = "front", width: int = 640, height: int = 480) -> Path:
    """Write a PNG of the current moment."""
    import imageio.v3 as iio

    with Camera(cell, camera, width, height) as cam:
        img = cam.rgb()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, img)
    return path


class VideoWriter:
    """Collects frames from one or more cameras (side by side) at ``fps`` into an MP4.

    Use as ``execute(..., on_setpoint=writer)``: it renders every ``1/fps`` s of sim time."""

    def __init__(self, cell: Workcell, path: str | Path, cameras: tuple[str, ...] = ("front", "overhead"),
                 width: int = 640, height: int = 480, fps: int = 25, shadows: bool = False) -> None:
        import imageio.v2 as iio2

        if not cameras:
            raise InputError("at least one camera is needed for a video")
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise InputError(f"video path must end in .mp4, got {self.path}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.cams = [Camera(cell, c, width, height, shadows) for c in cameras]
        self.fps = fps
        self._next = float(cell.data.time)
        self._w = iio2.get_writer(str(self.path), fps=fps, codec="libx264", quality=7, macro_block_size=16)
        self.frames = 0

    @property
    def size(self) -> tuple[int, int]:
        """Frame size (height, width) in pixels: the cameras side by side."""
        return self.cams[0].height, sum(c.width for c in self.cams)

    def frame(self) -> None:
        self.append(np.concatenate([c.rgb() for c in self.cams], axis=1))

    def append(self, image: np.ndarray) -> None:
        """Add one frame (height, width, 3) uint8 of :attr:`size`, e.g. a title or a result still."""
        self._w.append_data(image)
        self.frames += 1

    def __call__(self, cell: Workcell, t: float) -> None:
        if t + 1e-9 >= self._next:
            self.frame()
            self._next += 1.0 / self.fps

    def close(self) -> Path:
        self._w.close()
        for c in self.cams:
            c.close()
        return self.path
