"""The virtual YuMi's overhead RGB-D camera as a frame source over HTTP, the way a networked camera
of a real cell would deliver frames.

``GET /camera/overhead`` answers one frame as a NumPy ``.npz``: ``rgb`` (H, W, 3) uint8, ``depth``
(H, W) float32 metres along the optical axis, ``fovy_deg`` (vertical field of view; square pixels,
principal point at the centre), ``cam_pos`` (3,) m and ``cam_mat`` (3, 3) (the camera's pose in the
world frame, MuJoCo's convention: looking along -z of ``cam_mat``) and ``robot_time`` (s, the
controller clock of the arm state it shows). The frame is rendered from a copy of the arm and prop
state that the virtual YuMi publishes each cycle, on the server's own thread and GL context, so a
request never holds up the 4 ms cycle beyond the copy.
"""

from __future__ import annotations

import io
import multiprocessing as mp
from http.server import BaseHTTPRequestHandler, HTTPServer

import numpy as np

from lattebot.sim.scene import TABLE_TOP_Z, Workcell


#: A fresh interpreter for the camera (a fork of a process that already has threads or a GL state
#: can hang in its first render); the shared state is created from the same context.
_CTX = mp.get_context("spawn")


class StateSnapshot:
    """The latest (robot time, qpos) of a workcell in shared memory: written by the cycle loop, read
    by the camera's own process."""

    def __init__(self, cell: Workcell) -> None:
        self.lock = _CTX.Lock()
        self._t = _CTX.RawValue("d", 0.0)
        self._q = _CTX.RawArray("d", len(cell.data.qpos))
        self.qpos = np.frombuffer(self._q, dtype=np.float64)
        self.qpos[:] = cell.data.qpos

    def publish(self, t: float, qpos: np.ndarray) -> None:
        """Never waits: while the camera's process (ordinary priority) reads, this cycle is skipped
        and the camera sees the state of a cycle before."""
        if not self.lock.acquire(block=False):
            return
        try:
            self._t.value = t
            self.qpos[:] = qpos
        finally:
            self.lock.release()

    def read(self) -> tuple[float, np.ndarray]:
        with self.lock:
            return float(self._t.value), self.qpos.copy()

    def __getstate__(self) -> dict:
        return {"lock": self.lock, "_t": self._t, "_q": self._q}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.qpos = np.frombuffer(self._q, dtype=np.float64)


def _serve(model, width: int, height: int, snapshot: StateSnapshot, bind: str, port: int, conn, frames) -> None:  # type: ignore[no-untyped-def]
    """The camera process: bind, render a first frame (the GL context), answer its port, serve."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from lattebot.egm.link import exit_with_parent

    exit_with_parent()

    data = mujoco.MjData(model)
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overhead")
    renderer = mujoco.Renderer(model, height, width)

    def render() -> bytes:
        t, qpos = snapshot.read()
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="overhead")
        rgb = renderer.render().copy()
        renderer.enable_depth_rendering()
        try:
            renderer.update_scene(data, camera="overhead")
            depth = renderer.render().astype(np.float32)
        finally:
            renderer.disable_depth_rendering()
        buf = io.BytesIO()
        np.savez(buf, rgb=rgb, depth=depth, fovy_deg=float(model.cam_fovy[cid]),
                 cam_pos=data.cam_xpos[cid].copy(), cam_mat=data.cam_xmat[cid].reshape(3, 3).copy(),
                 robot_time=t, table_top_z=TABLE_TOP_Z)
        frames.value += 1
        return buf.getvalue()

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # type: ignore[no-untyped-def]
            pass

        def do_GET(self) -> None:  # noqa: N802
            if self.path.split("?")[0] != "/camera/overhead":
                body, code, kind = b"only /camera/overhead is served\n", 404, "text/plain"
            else:
                body, code, kind = render(), 200, "application/octet-stream"
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

    try:
        httpd = HTTPServer((bind, port), Handler)
    except OSError as exc:
        conn.send(("error", exc.strerror or str(exc)))
        return
    render()
    frames.value = 0
    conn.send(("port", httpd.server_address[1]))
    try:
        httpd.serve_forever()
    finally:
        renderer.close()


class CameraServer:
    """Serves the overhead camera of ``cell``'s model, posed from ``snapshot``, on ``bind``:``port``,
    from a process of its own: rendering never holds up the controller's 4 ms cycle (a thread
    would, through the interpreter lock). Raises OSError if the port cannot be served."""

    def __init__(self, cell: Workcell, snapshot: StateSnapshot, bind: str = "127.0.0.1", port: int = 0,
                 timeout: float = 120.0) -> None:
        self.snapshot = snapshot
        self.width, self.height = cell.config.camera_width, cell.config.camera_height
        self._frames = _CTX.RawValue("q", 0)
        recv, send = _CTX.Pipe(duplex=False)
        self.proc = _CTX.Process(target=_serve, args=(cell.model, self.width, self.height, snapshot, bind, port, send,
                                                       self._frames), daemon=True, name="lattebot-virtual-camera")
        self.proc.start()
        if not recv.poll(timeout):
            self.close()
            raise OSError(f"the camera process did not start within {timeout:g} s")
        kind, value = recv.recv()
        if kind == "error":
            self.proc.join(5)
            raise OSError(value)
        self.port = int(value)
        self.url = f"http://{bind}:{self.port}/camera/overhead"

    @property
    def frames(self) -> int:
        return int(self._frames.value)

    def close(self) -> None:
        self.proc.terminate()
        self.proc.join(5)
