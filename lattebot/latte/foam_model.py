"""The foam model's parameters, its dive/float rule and the pour schedule it runs on
(:mod:`lattebot.latte.foam` has the surface simulator and the model's full description).

Units: metres, seconds, ml, ml/s, degrees for tilts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lattebot.errors import InputError
from lattebot.latte.pitcher import ML, Cup, Pitcher, VolumeLedger, stream_impact, G
from lattebot.latte.program import PourProgram


# --------------------------------------------------------------------------- dive/float
#: Reduced gravity of microfoam (33 % aeration, ~775 kg/m^3) in coffee (~1010 kg/m^3).
FOAM_REDUCED_GRAVITY = G * (1.0 - 775.0 / 1010.0)


def penetration_depth(flow_ml_s: np.ndarray | float, impact_speed: np.ndarray | float) -> np.ndarray:
    """Turner (1966) fountain height (m) of the buoyant milk jet: 2.46 M^(3/4) B^(-1/2)."""
    q = np.maximum(np.asarray(flow_ml_s, dtype=float), 1e-3) * ML
    v = np.maximum(np.asarray(impact_speed, dtype=float), 1e-3)
    return 2.46 * (q * v) ** 0.75 / np.sqrt(FOAM_REDUCED_GRAVITY * q)


def _reference_depth(height: float, flow_ml_s: float = 10.0) -> float:
    v0 = Pitcher().exit_speed(flow_ml_s)
    return float(penetration_depth(flow_ml_s, math.sqrt(v0 * v0 + 2 * G * height)))


#: Calibration on the reference: fully floating up to 2 cm, fully diving from 4 cm (10 ml/s).
DEPTH_FLOAT = _reference_depth(0.02)
DEPTH_DIVE = _reference_depth(0.04)


def dive_fraction(flow_ml_s: np.ndarray | float, impact_speed: np.ndarray | float) -> np.ndarray:
    """Fraction (0..1) of the poured milk that dives under the crema instead of floating.

    Smoothstep of the jet's penetration depth between the calibrated float and dive
    depths (see the module docstring, item 5).
    """
    z = penetration_depth(flow_ml_s, impact_speed)
    s = np.clip((z - DEPTH_FLOAT) / (DEPTH_DIVE - DEPTH_FLOAT), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class SurfaceParams:
    """Physical constants of the surface model (SI units).  See the module docstring."""

    foam_mobility: float = 1.0  #: mu (1/s): foam velocity -mu grad(h^2/2)
    #: m: yield "head" tau_y / (rho g') of microfoam (~25 Pa); calibrated so that the foam
    #: of a ~60 ml heart blob comes to rest about 5 cm across
    foam_yield_head: float = 0.011
    #: volume of surface foam a plunging jet entrains per volume of diving milk
    entrainment: float = 1.5
    foam_dispersion: float = 0.01  #: explicit smoothing of foam and crema per step (cells^2)
    #: s: a pause in the floating pour this long makes the foam on the surface "set": a
    #: separate population from the foam of the next pour (assumption)
    foam_set_time: float = 0.2
    feed_threshold: float = 6.0  #: ml/s of floating milk below which the floating pour counts as paused
    raft_min_ml: float = 1.0  #: ml: less foam than this on the surface is no raft to keep apart
    foam_populations: int = 6  #: foams of this many successive pours are kept apart (cycling)
    #: m/s: a floating stream whose landing point, moving at least this fast, reverses its
    #: direction (turns by more than 90 deg) folds its foam sheet: the foam laid before the
    #: reversal starts a new population (0 disables)
    fold_speed: float = 0.04
    #: s: a landing point that runs more than 90 deg away from where it ran this long ago has
    #: reversed (through a halt, or sweeping round); two reversals are at least this far apart
    fold_turn_time: float = 0.1
    seam_length: float = 3e-3  #: m: reach of the coffee film between foams of different pours
    #: m/s: speed at which that film pushes the two foams apart (0.08 before: wider seams,
    #: and the rosetta's mirrored seams fall on the other side's leaves)
    seam_pressure: float = 0.035
    visible_thickness: float = 1.0e-3  #: m: foam thinner than this is translucent
    #: m: floating foam arriving at Q_f (m^3/s) makes Q_f / foam_source_depth of surface per s
    foam_source_depth: float = 0.03
    push_length: float = 1.5e-3  #: m: reach of the foam's pressure on the liquid around it
    drag_depth: float = 6e-3  #: m: surface layer into which the stream's momentum mixes
    sweep_coupling: float = 3.0  #: moving-column sweep relative to the momentum-mixing rate
    #: share of the milk's horizontal momentum that stays near the surface (the rest
    #: goes down with the plume); assumption
    momentum_coupling: float = 0.1
    #: share of the horizontal momentum of *floating* milk that mixes into the surface layer
    #: (``drag_depth``) under the footprint: milk that floats does not take it down (0 disables)
    float_momentum: float = 1.0
    #: m/s: if > 0, the floating-momentum share is scaled by min(1, landing speed / this):
    #: only a moving stream, laying a thin ribbon (foam per length = flow / speed), keeps
    #: its momentum in the surface layer; a standing stream's goes into its own foam pile
    float_momentum_speed: float = 0.05
    #: share of the *spout's* (lateral) velocity in the floating momentum; 0 keeps only
    #: the lip exit velocity along the pour direction (a forward surface jet)
    float_momentum_lateral: float = 0.0
    #: if True the coffee-film repulsion between populations only moves them relative to
    #: each other (the cover-weighted mean repulsion is removed: an internal force does not
    #: make the combined raft grow)
    seam_conserve: bool = True
    sweep_width: float = 0.0  #: optional: swept zone radius as a share of the penetration depth
    splash_radius: float = 2.5e-3  #: m: margin of the footprint beyond the stream radius
    friction: float = 3.0  #: 1/s: damping of surface currents by the liquid below
    viscosity: float = 2e-4  #: m^2/s: effective viscosity of the foam-laden surface layer
    spread_depth: float = 8e-3  #: m: plunging milk creates Q_dive / spread_depth of surface per s
    crema_break: float = 0.6  #: 1/s at 10 ml/s fully diving: crema destruction rate in the splash zone
    milk_upwell: float = 2.0  #: 1/s at 10 ml/s: milk brought to the surface near a plunge
    surface_renewal: float = 0.25  #: 1/s: surface liquid relaxes toward the bulk mixture
    milk_diffusivity: float = 3e-6  #: m^2/s: turbulent mixing of the milk fraction
    turbulence_radius: float = 6e-3  #: m: extra radius of the plunge's turbulent zone
    #: share of gently poured microfoam that forms the white layer: the air (33 % aeration
    #: = 25 % of the volume) held in a surface foam of ~60 % gas; the rest drains under.
    floating_fraction: float = (0.33 / 1.33) / 0.60


@dataclass
class SurfaceResult:
    """Final state and accounting of a simulated pour.

    Fields are ``n x n`` arrays on the final surface's bounding square, index ``[i, j]``
    = (y ascending, x ascending), cup frame; outside the disc they are meaningless
    (``mask`` is False there).  Volumes in ml, lengths in m, times in s.
    """

    foam: np.ndarray
    crema: np.ndarray
    milk: np.ndarray
    mask: np.ndarray
    surface_radius: float
    rim_radius: float
    duration: float
    milk_poured_ml: float
    milk_in_cup_ml: float
    spilled_ml: float
    floating_poured_ml: float  #: milk poured gently enough to float (ml)
    foam_poured_ml: float  #: white foam that milk carries to the surface (ml)
    cup_volume_ml: float
    pitcher_left_ml: float
    pitcher_tilt_deg: np.ndarray = field(repr=False)
    times: np.ndarray = field(repr=False)

    @property
    def n(self) -> int:
        return int(self.foam.shape[0])

    @property
    def pixel_size(self) -> float:
        """Grid cell size at the end (m)."""
        return 2.0 * self.surface_radius / self.n

    @property
    def foam_volume_ml(self) -> float:
        """Foam volume floating on the surface (ml)."""
        return float(np.sum(self.foam[self.mask]) * self.pixel_size**2 / ML)

    def foam_fraction(self, visible_thickness: float = 1.0e-3) -> np.ndarray:
        """White-foam cover fraction in [0, 1], NaN outside the surface (float32).

        Foam thinner than ``visible_thickness`` (m) is translucent: cover = 1 - exp(-h/h0).
        """
        frac = 1.0 - np.exp(-np.maximum(self.foam, 0.0) / visible_thickness)
        out = frac.astype(np.float32)
        out[~self.mask] = np.nan
        return out

    def white_fraction(self, threshold: float = 0.5) -> float:
        """Share of the surface whose foam cover exceeds ``threshold``."""
        return float(np.mean(self.foam_fraction()[self.mask] > threshold))


# --------------------------------------------------------------------------- schedule
@dataclass
class _Schedule:
    t: np.ndarray
    flow: np.ndarray  # ml/s entering the cup on the surface (0 when spilled)
    land_x: np.ndarray
    land_y: np.ndarray
    land_vx: np.ndarray  # landing-point velocity (m/s)
    land_vy: np.ndarray
    milk_vx: np.ndarray  # milk horizontal velocity at impact (m/s)
    milk_vy: np.ndarray
    spout_vx: np.ndarray  # spout velocity when the landing milk left the lip (m/s)
    spout_vy: np.ndarray
    radius: np.ndarray  # stream radius at impact (m)
    dive: np.ndarray
    depth: np.ndarray  # jet penetration depth (m)
    surf_r: np.ndarray  # surface radius (m)
    tilt: np.ndarray  # cup tilt (rad)
    cup_ml: np.ndarray
    ledger: VolumeLedger
    pitcher_tilt: np.ndarray
    floating_ml: float


def _schedule(program: PourProgram, dt: float, settle: float, cup: Cup, pitcher: Pitcher, pitcher_ml: float) -> _Schedule:
    """Everything about the stream, per time step, that does not depend on the fields."""
    if program.volume_ml > pitcher_ml + 1e-6:
        raise InputError(
            f"the pour program pours {program.volume_ml:.0f} ml but the pitcher holds {pitcher_ml:.0f} ml; "
            "lower the flow or shorten the pour (a latte takes about 200 ml)"
        )
    t0, t1 = float(program.t[0]), float(program.t[-1])
    n_steps = int(math.ceil((t1 - t0 + settle) / dt))
    t = t0 + (np.arange(n_steps) + 0.5) * dt
    s = program.at(t)
    flow = np.where(t <= t1, s["flow"], 0.0)
    # spout velocity from the program's path
    gx = np.gradient(program.x, program.t) if len(program) > 1 else np.zeros(1)
    gy = np.gradient(program.y, program.t) if len(program) > 1 else np.zeros(1)
    q_safe = np.maximum(flow, 1e-6)
    head = (q_safe * ML / ((2 / 3) * pitcher.discharge_coefficient * pitcher.spout_width * math.sqrt(2 * G))) ** (2 / 3)
    exit_v = np.where(flow > 0, q_safe * ML / (pitcher.spout_width * head), 0.0)
    # the milk landing now left the lip one fall time ago
    t_fall = np.sqrt(2 * np.maximum(s["height"], 0) / G)
    ts = np.clip(t - t_fall, t0, t1)
    s0 = program.at(ts)
    spx, spy = np.interp(ts, program.t, gx), np.interp(ts, program.t, gy)
    # the direction the pitcher faced when the landing milk left the lip
    imp = stream_impact(s0["x"], s0["y"], s0["height"], flow, spx, spy, exit_v, program.pour_vectors(ts))
    lvx = np.gradient(imp.x, t) if t.size > 1 else np.zeros_like(t)
    lvy = np.gradient(imp.y, t) if t.size > 1 else np.zeros_like(t)
    dive = dive_fraction(np.maximum(flow, 1e-3), imp.speed)
    tilt = np.radians(np.abs(s["cup_tilt"]))
    ledger = VolumeLedger(pitcher_ml=pitcher_ml, cup_ml=cup.espresso_ml, cup_brim_ml=cup.brim_ml)
    entering = np.zeros_like(t)
    surf_r = np.zeros_like(t)
    cup_ml = np.zeros_like(t)
    fills = np.zeros_like(t)
    floating = 0.0
    for k in range(t.size):
        r = float(cup.radius_at(cup.level_at(ledger.cup_ml)))
        surf_r[k] = r
        on = (imp.x[k] / r) ** 2 + (imp.y[k] * math.cos(tilt[k]) / r) ** 2 <= 1.0
        fills[k] = ledger.pitcher_ml
        into = ledger.pour(flow[k] * dt, bool(on))
        entering[k] = into / dt
        floating += into * (1.0 - dive[k])  # milk poured gently (ml)
        cup_ml[k] = ledger.cup_ml
    pitcher_tilt = pitcher_tilts(pitcher, flow, fills, t)
    return _Schedule(
        t=t, flow=entering, land_x=imp.x, land_y=imp.y, land_vx=lvx, land_vy=lvy,
        milk_vx=imp.vx, milk_vy=imp.vy, spout_vx=spx, spout_vy=spy, radius=imp.radius, dive=dive,
        depth=penetration_depth(np.maximum(flow, 1e-3), imp.speed), surf_r=surf_r, tilt=tilt,
        cup_ml=cup_ml, ledger=ledger, pitcher_tilt=pitcher_tilt, floating_ml=floating,
    )


def pitcher_tilts(pitcher: Pitcher, flow: np.ndarray, fill_ml: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Pitcher tilt (deg) that gives ``flow`` (ml/s) at each fill (ml); vectorised inverse."""
    pitcher.head(0.0, 0.0)  # builds the table
    tb = pitcher._table
    v = np.clip(fill_ml * ML, 0.0, tb["vols"][-1])
    heads = np.stack([np.interp(v, tb["vols"], row) for row in tb["head"]], axis=1)  # (steps, tilts)
    heads = np.maximum.accumulate(heads, axis=1)
    need = np.where(flow > 0, (np.maximum(flow, 0) * ML / ((2 / 3) * pitcher.discharge_coefficient * pitcher.spout_width * math.sqrt(2 * G))) ** (2 / 3), 0.0)
    bad = np.flatnonzero(need > heads[:, -1] + 1e-12)
    if bad.size:
        k = int(bad[0])
        raise InputError(
            f"at t={t[k]:.2f} s the pitcher, with {fill_ml[k]:.0f} ml left, cannot pour {flow[k]:.1f} ml/s "
            f"even tilted to 88 deg; lower the flow or start with more milk"
        )
    out = np.empty_like(flow)
    ramp = np.arange(heads.shape[1]) * 1e-12
    for k in range(flow.size):
        out[k] = np.interp(need[k], heads[k] + ramp, tb["tilts"]) if flow[k] > 0 else 0.0
    return np.degrees(out)
