"""The replay's controls: the timeline (play, pause, speed, scrubbing, the step names), the report's
events as buttons that jump there, and plots that follow the timeline.

One timeline serves every browser connected to the viewer. Plots show a window of
:data:`PLOT_WINDOW_S` around the current time, a vertical line marking it: the selected joint's
position with its limits (rad) and velocity with its limit (rad/s), both wrists' forces (N) and
torques (N m) as the sensors read them (sensor frames), and over the whole pour the milk poured,
weighed by the right wrist and planned (ml).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from lattebot.view.replay import TIMELINE_STEP, Replay
from lattebot.view.scene import ReplayScene

PLOT_WINDOW_S = 5.0
#: Wall-clock period of the playback loop (s) and the slowest plots refresh while playing (s).
TICK_S = 0.04
PLOT_REFRESH_S = 0.25
SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


def _series(label: str, stroke: str, dash: tuple[float, ...] | None = None, scale: str | None = None,
            width: float = 1.5) -> dict:
    s: dict = {"label": label, "stroke": stroke, "width": width, "points": {"show": False}}
    if dash:
        s["dash"] = dash
    if scale:
        s["scale"] = scale
    return s


def with_now_line(x: np.ndarray, ys: list[np.ndarray], now: float) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Insert three samples at ``now`` (the curves interpolated there) and a marker series on a
    0..1 scale that stays at 0 and rises to 1 at ``now``: uPlot draws it as a vertical line."""
    i = int(np.searchsorted(x, now))
    xs = np.concatenate([x[:i], [now, now, now], x[i:]])
    out = [np.concatenate([y[:i], np.full(3, np.interp(now, x, y)), y[i:]]) for y in ys]
    mark = np.zeros(len(xs))
    mark[i + 1] = 1.0
    return xs, out, mark


class Player:
    """The shared timeline and the GUI around it; :meth:`seek` moves everything."""

    def __init__(self, server, replay: Replay, scene: ReplayScene) -> None:  # type: ignore[no-untyped-def]
        self.server, self.replay, self.scene = server, replay, scene
        self.t = 0.0
        self.playing = False
        self.speed = 1.0
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._plots_at = 0.0
        self._build_gui()
        self.seek(0.0)
        self._thread = threading.Thread(target=self._loop, name="lattebot-replay", daemon=True)
        self._thread.start()

    # -- GUI
    def _build_gui(self) -> None:
        gui, rp = self.server.gui, self.replay
        rep = rp.report
        gui.configure_theme(control_width="large", dark_mode=False, show_share_button=False)
        gui.main_panel.dock_right()  # the 3-D view beside the controls, not under them
        outcome = "served" if rep.get("success") else f"stopped safely: {rep.get('failure', '')}"
        gui.add_markdown(f"**lattebot replay**: {rep.get('pattern', '')} latte, {outcome}; "
                         f"{rp.duration:.1f} s of robot time (`{rp.folder}`)")
        if rp.missing_recording:
            gui.add_markdown(f"**No recording.** {rp.missing_recording}")
        with gui.add_folder("Timeline"):
            self.play = gui.add_button("Play", icon=None)
            self.play.on_click(lambda _: self.toggle())
            self.speed_input = gui.add_dropdown("speed", SPEEDS, initial_value="1x")
            self.speed_input.on_update(lambda _: self._set_speed())
            marks = self._marks()
            self.slider = gui.add_slider("time (s)", min=0.0, max=round(rp.duration, 2), step=TIMELINE_STEP,
                                         initial_value=0.0, marks=marks or None)
            self.slider.on_update(self._on_slider)
            self.now_text = gui.add_markdown("")
            names = [s.name for s in rp.steps]
            if names:
                steps = gui.add_button_group("jump to step", names)
                steps.on_click(lambda e: self._jump_step(e.target.value))
        with gui.add_folder("Events"):
            if not rp.markers:
                gui.add_markdown("The report has no events.")
            for m in rp.markers:
                b = gui.add_button(f"{m.time_s:.1f} s: {m.kind}", hint=m.detail)
                b.on_click(lambda _, m=m: self.jump(m.time_s))
                gui.add_markdown(f"<small>{m.detail}</small>")
        with gui.add_folder("Plots"):
            names = list(rp.joint_names)
            self.joint = gui.add_dropdown("joint", names, initial_value=names[self._closest_to_limit()])
            self.joint.on_update(lambda _: self._update_plots())
            self.plots = self._make_plots()
        self.camera_button = gui.add_button("Camera: look at the cup")
        self.camera_button.on_click(lambda e: self.look_at_cup(e.client))

    def _marks(self) -> tuple:
        """The steps' names (first words) on the slider, leaving out those that would sit on the
        previous one; the buttons below name every step."""
        out, last = [], -np.inf
        for s in self.replay.steps:
            if s.start_s - last >= 0.12 * self.replay.duration:
                out.append((round(s.start_s, 2), s.name.split()[0]))
                last = s.start_s
        return tuple(out)

    def _closest_to_limit(self) -> int:
        rp = self.replay
        margin = np.minimum(rp.q - rp.lower, rp.upper - rp.q) / (rp.upper - rp.lower)
        return int(np.argmin(margin.min(axis=0)))

    def _make_plots(self) -> dict:
        gui, rp = self.server.gui, self.replay
        z = (np.array([0.0, 1.0]),)
        now = _series("now", "#888888", scale="now", width=1.0)
        now_scale = {"x": {"time": False}, "now": {"auto": False, "range": (0.0, 1.0)}}
        plots = {}
        plots["q"] = gui.add_uplot(z * 5, (_series("t (s)", "#000"), _series("position", "#1f77b4"),
                                           _series("lower", "#d62728", (6, 4)), _series("upper", "#d62728", (6, 4)),
                                           now), scales=now_scale, title="joint position (rad)", aspect=2.0)
        plots["qd"] = gui.add_uplot(z * 5, (_series("t (s)", "#000"), _series("velocity", "#1f77b4"),
                                            _series("-limit", "#d62728", (6, 4)), _series("+limit", "#d62728", (6, 4)),
                                            now), scales=now_scale, title="joint velocity (rad/s)", aspect=2.0)
        if rp.recording is not None:
            for key, title in (("force", "wrist forces (N, sensor frames)"), ("torque", "wrist torques (N m)")):
                series = [_series("t (s)", "#000")]
                for side, dash in (("left", None), ("right", (5, 3))):
                    series += [_series(f"{side[0]} {a}", c, dash) for a, c in zip("xyz", AXIS_COLOURS)]
                plots[key] = gui.add_uplot(z * 8, (*series, now), scales=now_scale, title=title, aspect=2.0)
            if rp.recording.has("pour_t"):
                plots["pour"] = gui.add_uplot(z * 5, (_series("t (s)", "#000"), _series("poured", "#1f77b4"),
                                                      _series("weighed (F/T)", "#ff7f0e", (4, 2)),
                                                      _series("planned", "#2ca02c", (6, 4)), now),
                                              scales=now_scale, title="milk poured vs plan (ml)", aspect=2.0)
        return plots

    # -- timeline
    def toggle(self) -> None:
        with self._lock:
            if not self.playing and self.t >= self.replay.duration - 1e-6:
                self.seek(0.0)
            self.playing = not self.playing
            self.play.label = "Pause" if self.playing else "Play"

    def _set_speed(self) -> None:
        self.speed = float(self.speed_input.value.rstrip("x"))

    def _on_slider(self, event) -> None:  # type: ignore[no-untyped-def]
        if event.client is None:  # our own update while playing
            return
        self.seek(float(self.slider.value), from_slider=True)

    def _jump_step(self, name: str) -> None:
        for s in self.replay.steps:
            if s.name == name:
                self.jump(s.start_s)
                return

    def jump(self, t: float) -> None:
        """Go to ``t`` and pause there (the event markers and step buttons)."""
        with self._lock:
            self.playing = False
            self.play.label = "Play"
            self.seek(t)

    def seek(self, t: float, from_slider: bool = False) -> None:
        with self._lock:
            rp = self.replay
            self.t = float(np.clip(t, 0.0, rp.duration))
            self.scene.show(self.t)
            if not from_slider:
                self.slider.value = float(min(round(self.t / TIMELINE_STEP) * TIMELINE_STEP, round(rp.duration, 2)))
            step = rp.step_at(self.t)
            where = "" if step is None else (f" · step {rp.steps.index(step) + 1}/{len(rp.steps)} **{step.name}**: "
                                             f"{step.detail}")
            self.now_text.content = f"t = **{self.t:.2f} s**{where}"
            if not self.playing or time.perf_counter() - self._plots_at > PLOT_REFRESH_S:
                self._update_plots()

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.wait(TICK_S):
            now = time.perf_counter()
            dt, last = now - last, now
            with self._lock:
                if not self.playing:
                    continue
                t = self.t + dt * self.speed
                if t >= self.replay.duration:
                    t = self.replay.duration
                    self.playing = False
                    self.play.label = "Play"
                self.seek(t)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    # -- plots
    def _update_plots(self) -> None:
        self._plots_at = time.perf_counter()
        rp, t = self.replay, self.t
        j = rp.joint_names.index(self.joint.value)
        lo, hi = t - PLOT_WINDOW_S, t + PLOT_WINDOW_S
        sel = slice(max(rp.index(lo), 0), rp.index(hi) + 1, 10)  # 25 Hz of the 250 Hz trajectory
        x = rp.t[sel]
        ones = np.ones(len(x))
        xs, (q, a, b), mark = with_now_line(x, [rp.q[sel, j], ones * rp.lower[j], ones * rp.upper[j]], t)
        self.plots["q"].data = (xs, q, a, b, mark)
        v = rp.velocity_limit[j]
        xs, (qd, a, b), mark = with_now_line(x, [rp.qd[sel, j], -ones * v, ones * v], t)
        self.plots["qd"].data = (xs, qd, a, b, mark)
        rec = rp.recording
        if rec is None:
            return
        ts = rec["t"]
        k = (ts >= lo) & (ts <= hi)
        for key in ("force", "torque"):
            w = rec[f"ft_{key}"][k]
            xs, ys, mark = with_now_line(ts[k], [w[:, s, a].astype(float) for s in (0, 1) for a in range(3)], t)
            self.plots[key].data = (xs, *ys, mark)
        if "pour" in self.plots:
            pt = rec["pour_t"]
            now = float(np.clip(t, pt[0], pt[-1]))
            xs, ys, mark = with_now_line(pt, [rec["pour_poured_ml"], rec["pour_weighed_ml"], rec["pour_planned_ml"]],
                                         now)
            self.plots["pour"].data = (xs, *ys, mark)

    # -- camera
    def look_at_cup(self, client) -> None:  # type: ignore[no-untyped-def]
        """Put this browser's camera 35 cm above and in front of the cup, looking at its surface."""
        p = self.scene.cup_position(self.t)
        if client is None or p is None:
            return
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(p + np.array([0.18, 0.0, 0.30]))
        client.camera.look_at = tuple(p)
