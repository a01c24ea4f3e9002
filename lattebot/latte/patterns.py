"""Pour-program generators for the classic latte-art patterns, with barista parameters.

Each generator returns a :class:`~lattebot.latte.program.PourProgram` (cup frame: +y
toward the pitcher, metres, seconds, ml/s).  They describe only what a barista's hand
does -- heights, flows, positions, timing -- never the shape: the shape comes out of
the surface simulation.  Default numbers are from the reference (Barista Hustle):

* base phase ("canvas"): spout 10 cm above the liquid, 10-20 ml/s, until the cup is
  about half full (heart, rosetta) or a third full (tulip);
* design: spout under 1 cm, heart 10 ml/s rising to 20 ml/s; rosetta base shake about
  30 ml/s, top about 20 ml/s; wiggle about 1 cm side to side (3 Hz, vendor figure),
  stepping back about 5 mm per pair of petals, about 6 leaves;
* cut-through: spout lifted slightly, low flow, a quick line through the pattern
  (the last ~2 s of a heart).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lattebot.errors import InputError
from lattebot.latte.pitcher import Cup
from lattebot.latte.program import PourProgram

RATE_HZ = 100.0


class _Builder:
    """Accumulates piecewise-linear pour segments sampled at 100 Hz."""

    def __init__(self) -> None:
        self.t: list[np.ndarray] = []
        self.cols: dict[str, list[np.ndarray]] = {k: [] for k in ("x", "y", "height", "flow", "cup_tilt")}
        self.now = 0.0
        self.state = {"x": 0.0, "y": 0.0, "height": 0.1, "flow": 0.0, "cup_tilt": 0.0}
        self.volume = 0.0

    def segment(self, duration: float, path=None, **targets: float) -> None:
        """Run for ``duration`` s, ramping listed columns linearly to ``targets``.

        ``path(s)`` (s in [0, 1]) may return (x, y) offsets added to the ramped x, y.
        """
        if duration <= 0:
            return
        k = max(int(round(duration * RATE_HZ)), 1)
        s = (np.arange(1, k + 1)) / k
        tt = self.now + s * duration
        start = dict(self.state)
        for name in self.cols:
            end = targets.get(name, start[name])
            vals = start[name] + (end - start[name]) * s
            self.cols[name].append(vals)
            self.state[name] = float(end)
        if path is not None:
            ox, oy = path(s)
            self.cols["x"][-1] = self.cols["x"][-1] + ox
            self.cols["y"][-1] = self.cols["y"][-1] + oy
        fl = self.cols["flow"][-1]
        self.volume += float(np.sum(fl) * duration / k)
        self.t.append(tt)
        self.now = float(tt[-1])

    def program(self, tilt: bool = False) -> PourProgram:
        t = np.concatenate([[0.0]] + self.t)
        cols = {}
        for name, parts in self.cols.items():
            first = parts[0][0] if parts else 0.0
            cols[name] = np.concatenate([[first]] + parts)
        return PourProgram(t=t, has_tilt=tilt, **cols)


def _check_positive(**values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"pattern parameter {name} must be a positive finite number, got {v!r}")


@dataclass(frozen=True)
class BaseParams:
    """The base ("canvas") phase: high, steady pour that dives and browns the crema."""

    height: float = 0.10  #: m above the liquid (at least 5 cm, 10 cm typical)
    flow: float = 15.0  #: ml/s (10-20)
    circle_radius: float = 0.008  #: m: small circles keep the canvas even
    circle_hz: float = 1.0  #: circles per second
    lower_time: float = 0.5  #: s to bring the spout down to the design height


def _base(b: _Builder, base: BaseParams, fill_to_ml: float, cup: Cup, start_y: float = 0.0) -> None:
    """Pour the canvas until the cup holds ``fill_to_ml`` (ml, espresso included)."""
    vol = max(fill_to_ml - cup.espresso_ml, 1.0)
    ramp = 0.1
    b.state.update(x=0.0, y=start_y, height=base.height, flow=0.0)
    b.segment(ramp, flow=base.flow)
    dur = max((vol - 0.5 * base.flow * ramp) / base.flow, 0.5)
    r, f = base.circle_radius, base.circle_hz

    def circles(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ph = 2 * math.pi * f * s * dur
        env = np.minimum(1.0, np.minimum(s, 1 - s) * dur / 0.3)
        return r * env * np.sin(ph), r * env * np.cos(ph)

    b.segment(dur, path=circles)


@dataclass(frozen=True)
class HeartParams:
    """Barista parameters of a heart (m, s, ml/s)."""

    base: BaseParams = BaseParams()
    switch_fill_ml: float = 120.0  #: cup volume when the design starts (about half of 240 ml)
    design_height: float = 0.008  #: m, spout almost touching
    design_y: float = 0.006  #: m: where the blob is poured (toward the pitcher: the flow pushes it forward)
    flow_start: float = 10.0  #: ml/s at the start of the blob
    flow_end: float = 20.0  #: ml/s reached halfway through the blob
    blob_time: float = 3.0  #: s of blob pouring
    lift_time: float = 0.25  #: s to lift the spout for the cut-through
    cut_height: float = 0.04  #: m: "lifted slightly": the thin stream dives and only drags
    cut_flow: float = 6.0  #: ml/s during the cut-through
    cut_from: float | None = 0.03  #: m: where the line starts: just behind the blob (None: where it was poured)
    cut_to: float = -0.03  #: m: and leaves at -y
    cut_speed: float = 0.12  #: m/s: a quick line
    #: m: the spout's height where the line's flow starts (None: ``cut_height``); lowered to
    #: ``cut_height`` over the line's first ``entry_length``. A higher entry dives wholly, so a line
    #: started behind the blob draws nothing on the canvas before it meets the blob.
    entry_height: float | None = None
    entry_length: float = 0.01  #: m
    #: s the line's flow runs at its entry before the spout moves: a robot's pitcher tilt is
    #: smoothed, so its flow needs this long to reach ``cut_flow`` before the line meets the blob
    entry_dwell: float = 0.0
    reposition_speed: float = 0.1  #: m/s: lifted, back to the cut's entry
    stop_time: float = 0.2  #: s to stop the flow at the end
    #: m/s the spout travels on while the flow stops (None: ``cut_speed``); a robot whose stream
    #: must keep landing inside the surface stops sooner
    stop_speed: float | None = None


def heart(params: HeartParams = HeartParams(), cup: Cup | None = None) -> PourProgram:
    """A heart: canvas, a stationary blob, then a quick cut-through from +y to -y."""
    p = params
    cup = cup or Cup()
    _check_positive(design_height=p.design_height, blob_time=p.blob_time, cut_speed=p.cut_speed,
                    flow_start=p.flow_start, flow_end=p.flow_end)
    b = _Builder()
    _base(b, p.base, p.switch_fill_ml, cup)
    b.segment(p.base.lower_time, x=0.0, y=p.design_y, height=p.design_height, flow=p.flow_start)
    b.segment(0.5 * p.blob_time, flow=p.flow_end)
    b.segment(0.5 * p.blob_time)
    # lift (the thin stream now dives), then move back to the entry of the cut
    cut_from = p.design_y if p.cut_from is None else p.cut_from
    if abs(cut_from - p.design_y) > 1e-4:
        # lift, stop pouring, move to the back edge of the blob and start the line there
        entry_height = p.cut_height if p.entry_height is None else p.entry_height
        b.segment(p.lift_time, height=entry_height, flow=0.0)
        b.segment(abs(cut_from - p.design_y) / p.reposition_speed, y=cut_from)
        b.segment(0.1, flow=p.cut_flow)
        if p.entry_dwell > 0:
            b.segment(p.entry_dwell)
        if p.entry_height is not None:
            step = math.copysign(p.entry_length, p.cut_to - cut_from)
            b.segment(p.entry_length / p.cut_speed, y=cut_from + step, height=p.cut_height)
            cut_from += step
    else:
        b.segment(p.lift_time, height=p.cut_height, flow=p.cut_flow)
    b.segment(abs(cut_from - p.cut_to) / p.cut_speed, y=p.cut_to)
    # finish the line while the flow stops (a stationary plunge would dig a hole)
    stop_speed = p.cut_speed if p.stop_speed is None else p.stop_speed
    b.segment(p.stop_time, flow=0.0, height=p.cut_height + 0.02, y=p.cut_to - stop_speed * p.stop_time)
    return b.program()


@dataclass(frozen=True)
class TulipParams:
    """Barista parameters of a tulip: stacked blobs, each pushing the last, then a cut."""

    base: BaseParams = BaseParams()
    switch_fill_ml: float = 110.0  #: first blob between 1/3 and 1/2 full
    layers: int = 4  #: number of stacked blobs (>= 3)
    design_height: float = 0.007
    first_y: float = -0.010  #: m: first blob just past the centre
    #: m: each next blob lands on the back of the last one and pushes into it, so the last one
    #: is displaced forward and around it into a ring (18 mm, on fresh canvas, only stacked them)
    layer_step: float = 0.009
    push: float = 0.004  #: m: each blob pushes forward (-y) while it is poured
    blob_flow: float = 9.0  #: ml/s
    blob_times: tuple[float, ...] = (1.2, 1.0, 0.8, 0.6)  #: s per blob (last value repeats), smaller each time
    gap_time: float = 0.35  #: s lifted between blobs
    gap_height: float = 0.06  #: m: lifted so the stream dives and draws nothing
    gap_flow: float = 0.0  #: ml/s while lifted (the pitcher tips back between blobs)
    cut_height: float = 0.03
    #: ml/s: a thin stream pulls the seams' middles through into a stem; 5 ml/s dragged them
    #: into one deep V per seam
    cut_flow: float = 2.0
    cut_to: float = -0.04
    cut_speed: float = 0.12


def tulip(params: TulipParams = TulipParams(), cup: Cup | None = None) -> PourProgram:
    """A tulip: canvas to a third full, then ``layers`` blobs stacked toward the pitcher, then a cut."""
    p = params
    cup = cup or Cup()
    if not isinstance(p.layers, int) or p.layers < 3 or p.layers > 8:
        raise InputError(f"a tulip needs 3 to 8 layers, got {p.layers!r}")
    _check_positive(design_height=p.design_height, blob_flow=p.blob_flow, cut_speed=p.cut_speed)
    b = _Builder()
    _base(b, p.base, p.switch_fill_ml, cup)
    y = p.first_y
    for i in range(p.layers):
        dur = p.blob_times[min(i, len(p.blob_times) - 1)]
        if i == 0:
            b.segment(p.base.lower_time, x=0.0, y=y, height=p.design_height, flow=p.blob_flow)
        else:
            b.segment(0.12, height=p.design_height, flow=p.blob_flow)
        b.segment(dur, y=y - p.push)
        if i < p.layers - 1:
            y = y + p.layer_step
            b.segment(0.12, height=p.gap_height, flow=p.gap_flow)
            b.segment(p.gap_time, y=y)
    end_y = b.state["y"]
    b.segment(0.2, height=p.cut_height, flow=p.cut_flow, y=end_y + 0.012)
    b.segment(abs(end_y + 0.012 - p.cut_to) / p.cut_speed, y=p.cut_to)
    b.segment(0.2, flow=0.0, height=p.cut_height + 0.02)
    return b.program()


@dataclass(frozen=True)
class RosettaParams:
    """Barista parameters of a rosetta: a wiggling pour stepping back, then a cut-through."""

    base: BaseParams = BaseParams()
    switch_fill_ml: float = 120.0  #: about half full
    design_height: float = 0.006
    start_y: float = -0.012  #: m: the wiggle starts past the centre (the jet pushes it forward)
    wiggle_amplitude: float = 0.005  #: m: half of the ~1 cm side-to-side stroke
    wiggle_hz: float = 3.0  #: side-to-side strokes per second (vendor figure)
    leaves: int = 9  #: wiggle periods (pairs of petals); each makes one leaf (6-7 counted at 256 x 256)
    step_back: float = 0.006  #: m per pair of petals, toward the pitcher (+y); about 5 mm
    flow_shake: float = 28.0  #: ml/s at the start of the shake
    flow_top: float = 20.0  #: ml/s at the top; below 20 ml/s petals merge
    settle_time: float = 0.05  #: s of straight pour before the wiggle starts (the wiggle starts at once)
    cut_height: float = 0.025
    cut_flow: float = 2.0  #: ml/s: a thin stream; a heavier one stretches the leaves into a fan
    cut_to: float = -0.042
    cut_speed: float = 0.15
    lift_time: float = 0.2  #: s to lift the spout into the cut after the wiggle
    cut_back: float = 0.004  #: m: the cut starts this far behind the wiggle's end
    #: share of each side-to-side stroke, centred on its reversal, over which the hand steps
    #: back (1: steadily all the time; smaller: the strokes run across at one distance and the
    #: hand draws back at their ends)
    step_share: float = 0.3


def rosetta(params: RosettaParams = RosettaParams(), cup: Cup | None = None) -> PourProgram:
    """A rosetta: canvas to half full, a wiggle stepping back toward the pitcher, a cut."""
    p = params
    cup = cup or Cup()
    if not isinstance(p.leaves, int) or p.leaves < 2 or p.leaves > 20:
        raise InputError(f"a rosetta needs 2 to 20 leaves, got {p.leaves!r}")
    _check_positive(design_height=p.design_height, wiggle_amplitude=p.wiggle_amplitude,
                    wiggle_hz=p.wiggle_hz, step_back=p.step_back, flow_shake=p.flow_shake,
                    flow_top=p.flow_top, cut_speed=p.cut_speed)
    b = _Builder()
    _base(b, p.base, p.switch_fill_ml, cup)
    b.segment(p.base.lower_time, x=0.0, y=p.start_y, height=p.design_height, flow=p.flow_shake)
    b.segment(p.settle_time)
    dur = p.leaves / p.wiggle_hz
    amp, f = p.wiggle_amplitude, p.wiggle_hz

    w = min(max(p.step_share, 1e-3), 1.0)

    def wiggle(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        env = np.minimum(1.0, s * dur / 0.15)
        u = 2.0 * f * s * dur  # half strokes done; reversals at u = k + 1/2
        k = np.floor(u)
        r = np.clip((u - k - 0.5) / w + 0.5, 0.0, 1.0)
        steps = k + r * r * (3.0 - 2.0 * r) if w < 1.0 else u  # smoothed staircase
        return amp * env * np.sin(math.pi * u), 0.5 * p.step_back * steps

    y_end = p.start_y + p.step_back * p.leaves
    b.segment(dur, path=wiggle, flow=p.flow_top)
    b.state["y"] = y_end
    b.segment(p.lift_time, height=p.cut_height, flow=p.cut_flow, y=y_end + p.cut_back)
    b.segment(abs(y_end + p.cut_back - p.cut_to) / p.cut_speed, y=p.cut_to)
    b.segment(0.2, flow=0.0, height=p.cut_height + 0.02)
    return b.program()


PATTERNS = {"heart": heart, "tulip": tulip, "rosetta": rosetta}


def pattern_program(name: str) -> PourProgram:
    """The default program of a named pattern (heart, tulip, rosetta)."""
    try:
        return PATTERNS[name]()
    except KeyError:
        raise InputError(f"unknown pattern {name!r}; choose one of {', '.join(PATTERNS)}") from None
