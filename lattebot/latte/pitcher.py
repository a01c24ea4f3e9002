"""The milk pitcher, the falling stream, the cup, and the volume ledger.

Frames and units: SI (m, s, m^3/s) inside; ml and ml/s at the interfaces that say so.
Pitcher tilt is measured from upright (deg at the interface, rad inside); the spout tilts
down.  Positions of the stream are in the cup frame of :mod:`lattebot.latte.program`.

Sources and assumptions
-----------------------
* Outflow: the weir law for a wide rectangular spout, ``Q = (2/3) C_d b sqrt(2 g) h^1.5``,
  ``C_d = 0.62`` (engineeringtoolbox, via the reference), where ``h`` is the height of the
  milk surface above the spout lip.  The pitcher body is a straight cylinder (350 ml steel
  pitchers are close to one); the liquid volume below a tilted free surface is integrated
  exactly over the circular base.  Flow is therefore not linear in tilt (Reyes-Montiel et
  al., ICINCO 2022).
* Stream: the milk leaves the lip at the mean weir speed ``Q / (b h)`` along the pour
  direction, plus the spout's own velocity, and falls freely (no air drag, no lip
  clinging: Duez et al. 2010 show slow pours cling, which we ignore above 2 ml/s).
* Cup: a 240 ml ceramic latte cup modelled as a conical frustum (bottom radius 25 mm,
  rim radius 47.5 mm, 60 mm deep: 255 ml to the brim).  A double espresso (35 ml) is in
  it at the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lattebot.errors import InputError

G = 9.81  #: gravity (m/s^2)
ML = 1e-6  #: one millilitre in m^3


def _interp_rows(x: float, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """``np.interp(x, xp, row)`` for every row of ``fp`` (2-D) at once, with NumPy's own arithmetic
    (same results to the last bit): ``xp`` increasing and ``xp[0] <= x <= xp[-1]``."""
    j = int(np.searchsorted(xp, x, side="right")) - 1
    if j >= xp.size - 1:
        return fp[:, -1].copy()
    if xp[j] == x:
        return fp[:, j].copy()
    slope = (fp[:, j + 1] - fp[:, j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[:, j]


# --------------------------------------------------------------------------- pitcher
#: head tables by pitcher body (radius, height), shared by every Pitcher of that shape
_HEAD_TABLES: dict[tuple[float, float], dict] = {}


@dataclass(frozen=True)
class Pitcher:
    """A cylindrical milk pitcher with a rectangular spout lip at the rim.

    ``radius`` and ``height`` (m) are the inner body; the lip sits at the rim, ``radius``
    from the axis on the spout side; ``spout_width`` (m) is the weir width ``b``.
    """

    radius: float = 0.036
    height: float = 0.088  # 358 ml to the lip: a "350 ml" pitcher
    spout_width: float = 0.020
    discharge_coefficient: float = 0.62
    _table: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def capacity_ml(self) -> float:
        """Volume up to the lip when upright (ml)."""
        return math.pi * self.radius**2 * self.height / ML

    # -- geometry ------------------------------------------------------------------
    def _volume_below(self, z_surface: np.ndarray, tilt: float) -> np.ndarray:
        """Liquid volume (m^3) below a horizontal surface at world height ``z_surface``.

        World height of a body point at axial height ``a`` and base coordinate ``u``
        (``u`` toward the spout) is ``a cos(tilt) - u sin(tilt)``; the column above base
        point ``u`` is clipped to ``[0, height]`` (milk above the lip has already left).
        """
        n = 256
        u = -self.radius + (np.arange(n) + 0.5) * (2 * self.radius / n)
        chord = 2.0 * np.sqrt(np.maximum(self.radius**2 - u**2, 0.0)) * (2 * self.radius / n)
        ct, st = math.cos(tilt), math.sin(tilt)
        col = (np.asarray(z_surface)[..., None] + u * st) / ct
        return np.sum(np.clip(col, 0.0, self.height) * chord, axis=-1)

    def _build_table(self) -> None:
        # the table depends only on the body's shape; every simulation builds a Pitcher, so
        # the (deterministic, ~1 s) table is computed once per shape and process
        key = (self.radius, self.height)
        cached = _HEAD_TABLES.get(key)
        if cached is not None:
            self._table.update(cached)
            return
        tilts = np.radians(np.linspace(0.0, 88.0, 177))
        vols = np.linspace(0.0, self.capacity_ml * ML, 180)
        head = np.empty((tilts.size, vols.size))
        for i, th in enumerate(tilts):
            z_lip = self.height * math.cos(th) - self.radius * math.sin(th)
            z_lo = -self.radius * math.sin(th) - 1e-6
            z_hi = self.height * math.cos(th) + self.radius * math.sin(th) + 1e-6
            zs = np.linspace(z_lo, z_hi, 600)
            v = self._volume_below(zs, th)
            v = np.maximum.accumulate(v + np.arange(v.size) * 1e-15)
            head[i] = np.interp(vols, v, zs) - z_lip
        for arr in (tilts, vols, head):
            arr.setflags(write=False)
        self._table.update(tilts=tilts, vols=vols, head=head)
        _HEAD_TABLES[key] = dict(self._table)

    def head(self, tilt_deg: float, milk_ml: float) -> float:
        """Height (m) of the milk surface above the spout lip; negative means no outflow.

        Uses the still-surface volume balance (quasi-static: the milk that pours out in one
        step is small against what is left).
        """
        if not self._table:
            self._build_table()
        tb = self._table
        th = math.radians(float(np.clip(tilt_deg, 0.0, 88.0)))
        v = float(np.clip(milk_ml * ML, 0.0, tb["vols"][-1]))
        i = np.interp(th, tb["tilts"], np.arange(tb["tilts"].size))
        i0 = int(min(math.floor(i), tb["tilts"].size - 2))
        w = i - i0
        row = (1 - w) * tb["head"][i0] + w * tb["head"][i0 + 1]
        return float(np.interp(v, tb["vols"], row))

    def flow_from_head(self, head_m: float) -> float:
        """Weir law: outflow (ml/s) for a surface ``head_m`` (m) above the lip."""
        h = max(float(head_m), 0.0)
        q = (2.0 / 3.0) * self.discharge_coefficient * self.spout_width * math.sqrt(2 * G) * h**1.5
        return q / ML

    def head_for_flow(self, flow_ml_s: float) -> float:
        """Inverse weir law: the head (m) that gives ``flow_ml_s``."""
        q = max(float(flow_ml_s), 0.0) * ML
        return (q / ((2.0 / 3.0) * self.discharge_coefficient * self.spout_width * math.sqrt(2 * G))) ** (2.0 / 3.0)

    def flow(self, tilt_deg: float, milk_ml: float) -> float:
        """Outflow (ml/s) at pitcher tilt ``tilt_deg`` (deg from upright) holding ``milk_ml``."""
        if not (math.isfinite(tilt_deg) and math.isfinite(milk_ml)):
            raise InputError(f"pitcher tilt and fill must be finite, got tilt={tilt_deg}, fill={milk_ml}")
        if milk_ml < 0:
            raise InputError(f"pitcher fill {milk_ml} ml is negative")
        return self.flow_from_head(self.head(tilt_deg, milk_ml))

    def tilt_for_flow(self, flow_ml_s: float, milk_ml: float) -> float:
        """Inverse model: the tilt (deg) that pours ``flow_ml_s`` with ``milk_ml`` left.

        Raises :class:`InputError` when even the steepest tilt (88 deg) cannot give that
        flow (the pitcher is nearly empty) or when the request is not physical.
        """
        if not (math.isfinite(flow_ml_s) and math.isfinite(milk_ml)) or flow_ml_s < 0 or milk_ml < 0:
            raise InputError(f"need a finite flow >= 0 and fill >= 0, got flow={flow_ml_s}, fill={milk_ml}")
        if not self._table:
            self._build_table()
        tb = self._table
        need = self.head_for_flow(flow_ml_s) if flow_ml_s > 0 else 0.0
        v = float(np.clip(milk_ml * ML, 0.0, tb["vols"][-1]))
        heads = _interp_rows(v, tb["vols"], tb["head"])
        heads = np.maximum.accumulate(heads)
        if need > heads[-1] + 1e-12:
            raise InputError(
                f"the pitcher cannot pour {flow_ml_s:.1f} ml/s with only {milk_ml:.0f} ml left "
                f"(at most {self.flow_from_head(heads[-1]):.1f} ml/s); lower the flow or start with more milk"
            )
        return float(np.degrees(np.interp(need, heads + np.arange(heads.size) * 1e-12, tb["tilts"])))

    def exit_speed(self, flow_ml_s: float) -> float:
        """Mean speed (m/s) of the milk over the lip: ``Q / (b h)`` from the weir law."""
        if flow_ml_s <= 0:
            return 0.0
        h = self.head_for_flow(flow_ml_s)
        return flow_ml_s * ML / (self.spout_width * h)


# --------------------------------------------------------------------------- stream
@dataclass(frozen=True)
class StreamImpact:
    """Where and how a falling stream meets the surface (cup frame, SI units).

    ``x, y`` landing point (m); ``vx, vy`` horizontal milk velocity at impact (m/s);
    ``speed`` impact speed (m/s); ``radius`` stream radius at impact (m); ``fall_time`` (s).
    """

    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    speed: np.ndarray
    radius: np.ndarray
    fall_time: np.ndarray


def stream_impact(
    x: np.ndarray,
    y: np.ndarray,
    height: np.ndarray,
    flow_ml_s: np.ndarray,
    spout_vx: np.ndarray,
    spout_vy: np.ndarray,
    exit_speed: np.ndarray,
    pour_direction: tuple[float, float] = (0.0, -1.0),
) -> StreamImpact:
    """Free fall of the stream from the spout lip to the surface (vectorised).

    The milk leaves the lip with the spout velocity plus ``exit_speed`` along
    ``pour_direction`` (unit vector in the cup's x-y plane; default -y, away from the
    pitcher), starting with no vertical speed, and falls ``height`` (m) under gravity.
    Continuity gives the stream radius at impact, ``sqrt(Q / (pi v))``.
    """
    h = np.maximum(np.asarray(height, dtype=float), 0.0)
    t_f = np.sqrt(2.0 * h / G)
    vx = np.asarray(spout_vx) + exit_speed * pour_direction[0]
    vy = np.asarray(spout_vy) + exit_speed * pour_direction[1]
    lx = np.asarray(x) + vx * t_f
    ly = np.asarray(y) + vy * t_f
    vz = G * t_f
    speed = np.sqrt(vx**2 + vy**2 + vz**2)
    q = np.maximum(np.asarray(flow_ml_s, dtype=float), 0.0) * ML
    radius = np.sqrt(q / (math.pi * np.maximum(speed, 1e-3)))
    return StreamImpact(x=lx, y=ly, vx=vx, vy=vy, speed=speed, radius=radius, fall_time=t_f)


# --------------------------------------------------------------------------- cup
@dataclass(frozen=True)
class Cup:
    """A conical-frustum latte cup (inner dimensions, m); volumes in ml."""

    bottom_radius: float = 0.025
    rim_radius: float = 0.0475
    depth: float = 0.060
    espresso_ml: float = 35.0

    @property
    def brim_ml(self) -> float:
        """Volume to the brim (ml)."""
        return self.volume_at(self.depth)

    def radius_at(self, level: float | np.ndarray) -> np.ndarray | float:
        """Surface radius (m) at liquid ``level`` (m above the cup bottom)."""
        return self.bottom_radius + (self.rim_radius - self.bottom_radius) * np.asarray(level) / self.depth

    def volume_at(self, level: float | np.ndarray) -> float | np.ndarray:
        """Liquid volume (ml) up to ``level`` (m)."""
        r = self.radius_at(level)
        r0 = self.bottom_radius
        return math.pi * np.asarray(level) / 3.0 * (r0 * r0 + r0 * r + r * r) / ML

    def level_at(self, volume_ml: float | np.ndarray) -> np.ndarray:
        """Liquid level (m above the bottom) holding ``volume_ml`` (clipped to the brim)."""
        levels = np.linspace(0.0, self.depth, 2001)
        return np.interp(np.asarray(volume_ml, dtype=float), self.volume_at(levels), levels)


# --------------------------------------------------------------------------- ledger
@dataclass
class VolumeLedger:
    """Volume accounting during a pour (ml): what is left, poured, in the cup, spilled."""

    pitcher_ml: float
    cup_ml: float
    cup_brim_ml: float
    poured_ml: float = 0.0
    spilled_ml: float = 0.0
    overflow_ml: float = 0.0

    def pour(self, volume_ml: float, lands_on_surface: bool) -> float:
        """Pour ``volume_ml`` out of the pitcher; return the part that enters the cup.

        A stream that lands outside the liquid surface is spilled; milk that would take the
        cup past its brim overflows (also spilled).
        """
        volume_ml = min(max(volume_ml, 0.0), self.pitcher_ml)
        self.pitcher_ml -= volume_ml
        self.poured_ml += volume_ml
        if not lands_on_surface:
            self.spilled_ml += volume_ml
            return 0.0
        room = max(self.cup_brim_ml - self.cup_ml, 0.0)
        into = min(volume_ml, room)
        self.cup_ml += into
        self.overflow_ml += volume_ml - into
        self.spilled_ml += volume_ml - into
        return into
