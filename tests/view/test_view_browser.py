"""The replay in a real browser: headless Chromium (Debian's package) driven by Playwright.

Skipped with the reason when Chromium or Playwright is missing, except where
LATTEBOT_REQUIRE_BROWSER is set (``.ci/run`` sets it): there a missing browser fails the test.
With LATTEBOT_VIEW_SHOTS=DIR the screenshots and the measured load time are also written to DIR
(``docs/images/viewer.png`` in the README comes from there).
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest

from lattebot.view.command import start

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1280, "height": 800}


def _chromium() -> str:
    path = shutil.which("chromium") or "/usr/bin/chromium"
    why = None
    if not os.path.exists(path):
        why = "headless Chromium is not installed (apt-get install chromium; .ci/run installs it)"
    else:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            why = "Playwright for Python is not installed (pip install -e '.[test]')"
    if why:
        if os.environ.get("LATTEBOT_REQUIRE_BROWSER"):
            pytest.fail(f"LATTEBOT_REQUIRE_BROWSER is set but {why}")
        pytest.skip(why)
    return path


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _robot_mask(img: np.ndarray) -> np.ndarray:
    """The robot's grey (r = g = b within 12, 60..235): the table is brown, the floor white, the
    machine red; the porcelain cup and steel pitcher are small next to YuMi."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (np.abs(r - g) < 12) & (np.abs(g - b) < 12) & (r > 60) & (r < 235)


@pytest.fixture(scope="module")
def browser():  # type: ignore[no-untyped-def]
    exe = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, tempfile.TemporaryDirectory(prefix="lattebot-chromium-") as profile:
        ctx = p.chromium.launch_persistent_context(profile, executable_path=exe, args=CHROMIUM_ARGS, headless=True,
                                                   viewport=VIEWPORT)
        yield ctx
        ctx.close()


class Page:
    """A page of the viewer with every request, console error and page error kept."""

    def __init__(self, ctx, viewer) -> None:  # type: ignore[no-untyped-def]
        self.viewer = viewer
        self.scene = (slice(0, VIEWPORT["height"]), slice(0, VIEWPORT["width"]))  # the 3-D view, once open
        self.page = ctx.new_page()
        self.errors: list[str] = []
        self.foreign: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", self._route)
        self.ws_bytes = 0  # what the viewer sent over its websocket
        self.page.on("websocket", lambda ws: ws.on("framereceived", self._frame))

    def _frame(self, payload) -> None:  # type: ignore[no-untyped-def]
        self.ws_bytes += len(payload)

    def _route(self, route) -> None:  # type: ignore[no-untyped-def]
        u = urlparse(route.request.url)
        if u.scheme in ("http", "https", "ws", "wss") and (u.hostname, u.port) != ("127.0.0.1", self.viewer.port):
            self.foreign.append(route.request.url)
            route.abort()
        else:
            route.continue_()

    def open(self) -> float:
        """Load the page; seconds until the scene is drawn and stops changing."""
        t0 = time.perf_counter()
        self.page.goto(self.viewer.url)
        canvas = self.page.locator("canvas[data-engine]")  # three.js's; the plots have canvases too
        canvas.wait_for(timeout=60_000)
        self.page.get_by_text("lattebot replay", exact=False).first.wait_for(timeout=60_000)
        box = canvas.bounding_box()
        x, y, w, h = (int(box[k]) for k in ("x", "y", "width", "height"))
        self.scene = (slice(y, y + h), slice(x, x + w))
        while time.perf_counter() - t0 < 120:
            if _robot_mask(self.settle()[self.scene]).sum() > 5000:  # YuMi drawn, and nothing changing
                loaded = time.perf_counter() - t0
                toast = self.page.locator(".mantine-Notification-closeButton")  # "software WebGL" notice
                if toast.count():
                    toast.first.click()
                return loaded
        raise AssertionError("the scene was never drawn")

    def settle(self) -> np.ndarray:
        """A screenshot once two in a row agree."""
        previous = None
        for _ in range(80):
            shot = _pixels(self.page.screenshot())
            if previous is not None and np.array_equal(shot, previous):
                return shot
            previous = shot
            time.sleep(0.25)
        raise AssertionError("the page never settled")

    def now(self) -> float:
        """The time the page's timeline shows (s)."""
        text = self.page.get_by_text(re.compile(r"t = [0-9.]+ s")).first.inner_text()
        return float(re.search(r"t = ([0-9.]+) s", text).group(1))  # type: ignore[union-attr]

    def set_time(self, t: float) -> None:
        """Type a time into the timeline's number box, as a user would."""
        box = self.page.locator("input.mantine-NumberInput-input").first  # the time slider's number box
        box.fill(f"{t:.2f}")
        box.press("Enter")
        self.page.get_by_text(f"t = {t:.2f} s").first.wait_for(timeout=20_000)


def _cup_view(viewer, t: float, offset: tuple[float, float, float]) -> None:  # type: ignore[no-untyped-def]
    """Every browser's camera at ``offset`` (m) from the cup's surface centre, looking at it."""
    p = viewer.player.scene.cup_position(t)
    for client in viewer.server.get_clients().values():
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(p + np.asarray(offset))
        client.camera.look_at = tuple(p)


def _centre(img: np.ndarray, half: int = 14) -> np.ndarray:
    """The middle of the 3-D view, where the camera looks (RGB rows)."""
    h, w = img.shape[0] // 2, img.shape[1] // 2
    return img[h - half:h + half, w - half:w + half].reshape(-1, 3)


def test_the_replay_in_a_real_browser(browser, default_brew):
    rep, out = default_brew
    shots_dir = os.environ.get("LATTEBOT_VIEW_SHOTS")
    viewer = start(out, port=0)
    try:
        page = Page(browser, viewer)
        load_s = page.open()
        load_bytes = page.ws_bytes
        # Two timeline positions: the robot at rest before the job, then pouring.
        page.set_time(0.0)
        before = page.settle()
        rec = viewer.player.replay.recording
        pour_mid = float(rec["latte_t"][len(rec["latte_t"]) // 2])
        t_seek = time.perf_counter()
        page.set_time(round(pour_mid, 2))
        during = page.settle()
        seek_s = time.perf_counter() - t_seek
        if shots_dir:
            Path(shots_dir).mkdir(parents=True, exist_ok=True)
            page.page.screenshot(path=str(Path(shots_dir) / "viewer.png"))
        a, b = _robot_mask(before[page.scene]), _robot_mask(during[page.scene])
        assert a.sum() > 5000 and b.sum() > 5000
        assert (a ^ b).sum() > 0.2 * a.sum()  # the arms moved
        # Play runs the timeline on, Pause holds it.
        page.page.get_by_role("button", name="Play").click()
        page.page.get_by_role("button", name="Pause").wait_for(timeout=20_000)
        time.sleep(1.0)
        page.page.get_by_role("button", name="Pause").click()
        page.page.get_by_role("button", name="Play").wait_for(timeout=20_000)
        held = page.now()
        assert held >= pour_mid + 0.9  # a second of play at 1x, at least
        time.sleep(1.0)
        assert page.now() == held
        # An event marker jumps the timeline to its time.
        event = rep["events"][0]
        page.page.get_by_text(f"{event['time_s']:.1f} s: {event['kind']}").first.click()
        page.page.get_by_text(f"t = {event['time_s']:.2f} s").first.wait_for(timeout=20_000)
        # The latte on the cup, seen from beside the pitcher during the pour and from above at its end:
        # the espresso's brown crema before the milk, the surface turning pale as it pours, white foam.
        pour = next(s for s in rep["steps"] if s["name"] == "pour")
        side, above = (0.0, 0.15, 0.25), (0.0, 0.0, 0.30)
        colours = {}
        for name, t, offset in (("before", float(rec["pour_start_s"]) - 0.2, side), ("pouring", pour_mid, side),
                                ("poured", pour["end_s"], above)):
            page.set_time(round(t, 2))
            _cup_view(viewer, t, offset)
            time.sleep(0.5)
            shot = page.settle()
            colours[name] = _centre(shot[page.scene]).mean(axis=0)
            if shots_dir:
                page.page.screenshot(path=str(Path(shots_dir) / f"viewer_cup_{name}.png"))
        r, g, b = colours["before"]
        assert r - b > 60 and r < 200, f"the crema should be brown, the cup's middle is {colours['before']}"
        assert colours["pouring"].mean() > colours["before"].mean() + 25, colours  # milk on the surface
        assert colours["poured"].min() > 200, f"the heart's middle should be foam-white: {colours['poured']}"
        assert page.errors == [], page.errors
        assert page.foreign == [], page.foreign
        if shots_dir:
            (Path(shots_dir) / "viewer_timing.json").write_text(json.dumps(
                {"page_load_s": round(load_s, 2), "seek_to_settled_s": round(seek_s, 2),
                 "websocket_bytes_at_load": load_bytes,
                 "recording_bytes": rec.size_bytes, "load_average_1min": round(os.getloadavg()[0], 2)},
                indent=2) + "\n")
        print(f"page loaded and drawn in {load_s:.2f} s ({load_bytes / 1e6:.1f} MB over the websocket); "
              f"recording {rec.size_bytes / 1e6:.2f} MB")
    finally:
        viewer.stop()


def test_the_page_says_what_to_rerun_without_a_recording(browser, default_brew, tmp_path):
    for name in ("report.json", "trajectory.csv"):
        shutil.copy(default_brew[1] / name, tmp_path / name)
    viewer = start(tmp_path, port=0)
    try:
        page = Page(browser, viewer)
        page.page.goto(viewer.url)
        page.page.get_by_text("No recording.").first.wait_for(timeout=60_000)
        assert f"lattebot brew --out {tmp_path}" in page.page.inner_text("body")
        assert page.errors == [] and page.foreign == []
    finally:
        viewer.stop()
