"""The overhead camera as a frame source over HTTP: the virtual YuMi's renders, fetched by the
cell-side client, find the cup where the workcell put it."""

from __future__ import annotations

import socket
import threading

import numpy as np
import pytest
from egm_helpers import cell  # noqa: F401 (fixture)

from lattebot.egm.camera import FrameError, HttpFrameSource
from lattebot.sim import perception, render
from lattebot.sim.virtual_camera import CameraServer, StateSnapshot
from lattebot.sim.virtual_yumi import VirtualYumi, VirtualYumiConfig

ok, why = render.rendering_available()
pytestmark = pytest.mark.skipif(not ok, reason=f"no offscreen rendering: {why}")


def test_frames_over_http_locate_the_cup(cell):
    cell.reset()
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    snapshot = StateSnapshot(cell)
    camera = CameraServer(cell, snapshot)
    stop = threading.Event()
    vy = VirtualYumi(cell, VirtualYumiConfig(port_left=sink.getsockname()[1], port_right=sink.getsockname()[1],
                                             idle_exit=1e9), snapshot=snapshot)
    thread = threading.Thread(target=vy.run, args=(stop,), daemon=True)
    thread.start()
    try:
        while snapshot.read()[0] < 0.05:
            stop.wait(0.01)
        frame = HttpFrameSource(camera.url).frame()
        assert frame.rgb.shape == (cell.config.camera_height, cell.config.camera_width, 3)
        assert frame.robot_time > 0
        g = cell.config.cup_geometry
        found = perception.locate_cup(frame.rgb, frame.depth, frame.fovy_deg, frame.cam_pos, frame.cam_mat,
                                      rim_height=g.height, outer_radius=g.rim_outer_radius)
        placed = np.array([cell.config.cup.x, cell.config.cup.y])
        assert np.linalg.norm(found.position[:2] - placed) < 0.003
        with pytest.raises(FrameError):
            HttpFrameSource(camera.url.replace("overhead", "front")).frame()
    finally:
        stop.set()
        thread.join(5)
        camera.close()
        sink.close()
