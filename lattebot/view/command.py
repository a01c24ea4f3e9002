"""``lattebot view DIR``: the browser replay of a finished brew.

    lattebot view [DIR] [--host 127.0.0.1] [--port 8080] [--fine-meshes] [--open]

Serves a local web page (viser; its client is served from the installed package, nothing is fetched
from elsewhere) on 127.0.0.1 only unless ``--host`` names another interface, prints its address and
runs until Ctrl-C. ``--port 0`` takes a free port. The page shows YuMi and the props moving as the
brew executed them (``trajectory.csv``, ``recording.npz``), a timeline with play, pause, speed and
scrubbing, the steps, the report's events, joint, F/T and pour plots, and the latte forming.
"""

from __future__ import annotations

import argparse
import errno
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from lattebot.errors import InputError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("view", help="replay a finished brew in the browser (3-D, timeline, plots)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", nargs="?", default="out/brew", metavar="DIR",
                   help="a folder `lattebot brew` wrote (default out/brew)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="interface to serve on (default 127.0.0.1: this machine only; 0.0.0.0 for every interface)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="TCP port (default 8080; 0: any free port)")
    p.add_argument("--fine-meshes", action="store_true",
                   help="the URDF's fine visual meshes (1.2 M triangles, slow to load) instead of the coarse ones")
    p.add_argument("--open", action="store_true", help="also open the page in this machine's web browser")
    p.set_defaults(func=run)


@dataclass
class Viewer:
    """A running replay server."""

    server: object  # viser.ViserServer
    player: object  # lattebot.view.player.Player
    host: str
    port: int

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def stop(self) -> None:
        self.player.stop()  # type: ignore[attr-defined]
        self.server.stop()  # type: ignore[attr-defined]


def has_display() -> bool:
    """Whether a graphical browser could open here (an X or Wayland display)."""
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_port_free(host: str, port: int) -> None:
    """Refuse a port another program listens on (viser would quietly move to the next one)."""
    if not 0 <= port <= 65535:
        raise InputError(f"--port must be 0..65535, got {port}")
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise InputError(f"port {port} on {host} is in use (another viewer?); pick another with --port, "
                                 "or --port 0 for any free one") from None
            raise InputError(f"cannot serve on {host}:{port}: {exc.strerror}; check --host and --port") from None


def start(folder: str | Path, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, fine_meshes: bool = False) -> Viewer:
    """Load the brew folder and start serving its replay; returns when the page can be opened."""
    from lattebot.view import replay as replay_mod

    rp = replay_mod.load(folder)  # bad folders are refused before anything listens
    check_port_free(host, port)
    import viser

    from lattebot.view.player import Player
    from lattebot.view.scene import ReplayScene

    server = viser.ViserServer(host=host, port=port, label="lattebot replay", verbose=False)
    bound = server.get_port()
    if port and bound != port:  # lost a race for the port: viser moved on to another one
        server.stop()
        raise InputError(f"port {port} on {host} is in use; pick another with --port, or --port 0 for any free one")
    try:
        scene = ReplayScene(server, rp, fine_meshes=fine_meshes)
        player = Player(server, rp, scene)
    except BaseException:
        server.stop()
        raise
    return Viewer(server, player, host, bound)


def serve_until_stopped(folder: Path, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, fine_meshes: bool = False,
                        open_browser: bool = False) -> None:
    viewer = start(folder, host, port, fine_meshes)
    rp = viewer.player.replay  # type: ignore[attr-defined]
    if rp.missing_recording:
        print(f"lattebot view: warning: {rp.missing_recording}", file=sys.stderr)
    print(f"replay of {folder} at {viewer.url}  (Ctrl-C to stop)", flush=True)
    if open_browser:
        import webbrowser

        webbrowser.open(viewer.url)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it as cleanly as Ctrl-C
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()


def _interrupt(signum, frame) -> None:  # type: ignore[no-untyped-def]
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    serve_until_stopped(Path(args.folder), args.host, args.port, args.fine_meshes, args.open)
    return 0
