"""2-D simulation of the liquid surface of a latte while milk is poured into it.

The simulator is given only a :class:`~lattebot.latte.program.PourProgram` (where the
spout is, how high, how much flows).  It never knows which pattern is poured: the white
shapes come from where the floating foam is carried by the simulated surface flow.

Grid and frames
---------------
The surface is simulated on an ``n x n`` grid over the square ``[-1, 1]^2`` of
*normalised* coordinates ``xi = (x / R, y cos(tilt) / R)`` where ``R(t)`` is the current
surface radius and ``tilt`` the cup tilt; the liquid is the unit disc.  As the cup fills,
the flared cup's surface grows; in these coordinates that homogeneous stretching leaves
material points fixed and only rescales the metric (cell size ``2 R / n``) and dilutes
thicknesses by the area ratio.  Array index ``[i, j]`` is ``y`` (row, ascending) by ``x``
(column, ascending), as in the program's cup frame.  Velocities live on a coarser
``n/2 x n/2`` grid (they are smooth), in m/s.

Fields
------
``w``      solenoidal surface velocity (m/s), driven by the stream's drag;
``u_p``    potential surface velocity (m/s) from floating-foam buoyancy and the plunge;
``foam``   floating white foam thickness (m), conserved; the sum of the populations
           (``_fc[:-1]``) of successive pours (physics item 7);
``crema``  crema film amount (1 = the intact crema of a fresh espresso), conserved;
``milk``   milk fraction of the liquid just under the surface (tan canvas), 0..1.

Physics (each term, with its source or assumption)
--------------------------------------------------
1. *Stream as a momentum source* (:meth:`SurfaceSim._force`), two parts, both implicit
   relaxations of the surface velocity under a Gaussian footprint:
   (a) the arriving milk's horizontal momentum (lip exit speed plus spout velocity) mixes
   into the plume it forms, about the jet's penetration depth ``z`` deep and ``z/4`` in
   radius; only ``momentum_coupling`` of it stays at the surface (the rest goes down with
   the plume).  Rate ``c Q / (2 pi s^2 z)`` (momentum mixing; assumption).
   (b) the plunging column *sweeps* the surface layer (``drag_depth`` deep, footprint =
   stream radius from continuity plus a splash margin) along the direction the landing
   point moves, like a moving obstacle; rate ``sweep_coupling Q / (2 pi s^2 drag_depth)``.
   Assumption: order-of-magnitude momentum-mixing argument, no measured source.
2. *Stream as a mass source, radial spreading* (:meth:`SurfaceSim._potential`):
   floating foam is deposited in the footprint and spreads as a thin buoyant layer
   resisted by the liquid beneath: ``u = -mu grad(h^2 / 2)`` (gravity-current spreading
   with linear interfacial drag, cf. Huppert, J. Fluid Mech. 121, 1982).  The flux
   ``h u ~ h^2 grad h`` is a porous-medium equation of exponent 3 whose line solutions
   widen as ``Q^(1/2)``: doubling the flow widens a line by 41 %, the figure Barista Hustle
   gives (42 %).  Microfoam has a yield stress: the foam stops where ``|h grad h|`` falls
   below ``foam_yield_head = tau_y / (rho g')`` (Bingham-like; tau_y ~ 25 Pa, calibrated
   on blob size).  The foam's pressure acts on the liquid just ahead of its front
   (Gaussian smoothing over ``push_length``), which pushes crema ahead of it.  A
   *plunging* stream spreads the surface radially too: a source of surface area
   ``Q_dive / spread_depth`` in a potential flow (the surface sinks back uniformly), and it
   entrains floating foam under its footprint (``entrainment`` volumes of foam per volume
   of diving milk): a high pour breaks the foam and the crema.
3. *Wall*: the rim is a no-flux wall: velocities are penalised to zero at and beyond it
   (Brinkman penalisation, Angot et al., Numer. Math. 81, 1999); advected material cannot
   leave the disc (trajectory end points are projected back onto it; diffusion has no
   flux through it).
4. *Advection and viscosity*: velocity by backward semi-Lagrangian advection (Stam,
   "Stable fluids", SIGGRAPH 1999), implicit (spectral) viscosity and linear friction with
   the bulk, and an exact discrete projection onto divergence-free fields (DCT Poisson
   solve).  The viscosity is that of the foam-laden surface layer (milk microfoam is a
   viscous, ~0.1-1 Pa s material), not water's: it spreads the stream's drag sideways over
   ``sqrt(nu / friction)`` ~ 8 mm, which is what turns a cut-through into a notch and a
   point.  Foam and crema move by a mass-conserving forward semi-Lagrangian
   (cloud-in-cell) scheme on RK2 trajectories; the milk fraction by backward
   semi-Lagrangian advection plus diffusion.
5. *Dive or float* (:func:`dive_fraction`): the stream is a buoyant jet (microfoam is
   lighter than coffee) whose penetration depth is Turner's fountain height
   ``z = 2.46 M^(3/4) B^(-1/2)`` (Turner, J. Fluid Mech. 26, 1966) with momentum flux
   ``M = Q v_impact`` and buoyancy flux ``B = g' Q``.  Milk that penetrates deeper than
   what it can float back from mixes under the crema (browning the canvas, breaking the
   crema); milk that stays shallow floats as white foam.  The two thresholds are
   calibrated on the reference: at 10 ml/s it floats from 2 cm and lower and dives from
   4 cm and higher.  So the switch depends on height (impact speed) and on flow.
   Of gently poured microfoam, ``floating_fraction`` forms the white layer.
6. *Rising surface*: the level follows the volume in the cup; the surface radius of the
   flared cup grows with it (see Grid); foam and crema thin by the area ratio.  A cup
   tilt stretches the surface along y by ``1 / cos(tilt)`` (a tilted cylinder's
   horizontal section), handled by the same metric.
7. *Foam takes room, and foams of successive pours stay apart* (assumptions, calibrated):
   arriving floating foam is an areal source ``Q_foam / foam_source_depth`` in the same
   potential flow as the plunge, so what already floats is pushed aside rather than
   overrun.  Foam is kept in ``foam_populations`` cycling populations: a floating pour of
   at least ``feed_threshold`` ml/s after a pause of ``foam_set_time`` s (with at least
   ``raft_min_ml`` of foam afloat) starts the next one.  Each population moves with the
   common velocity plus a repulsion ``-seam_pressure * seam_length * grad S[cover of the
   others]`` (``S``: Gaussian of radius ``seam_length``): the coffee film caught between
   two foam rafts resists being squeezed out (a disjoining-pressure-like film), which
   leaves the brown seams of a tulip.  Not measured; the film's range and strength are
   chosen so seams are 1-2 mm wide.
8. *Rosetta terms* (on by default, the same for every pattern; assumptions, not
   calibrated on measurements): (a) ``fold_speed``: a floating pour whose landing point,
   moving faster than it, reverses direction (runs more than 90 deg away from the way it
   ran ``fold_turn_time`` before: through a halt, or sweeping round as a hand that draws
   back at a stroke's end does) folds its foam sheet and starts a new
   population (a wiggle's reversals; a standing blob never folds), but only a sheet that
   has been fed for ``foam_set_time`` (the time foam takes to set, as for a pause): a sheet
   younger than that is still fluid and the reversal only lays more of it (at a 3 Hz
   wiggle every second reversal folds, so each leaf is one whole back-and-forth stroke); (b) ``float_momentum``:
   the floating share of the milk keeps its horizontal momentum in the surface layer
   (``drag_depth``) instead of the plunge's plume, scaled by min(1, landing speed /
   ``float_momentum_speed``) (a moving stream lays a thin ribbon and keeps its momentum
   at the surface; a standing blob gets no push) and, with ``float_momentum_lateral`` = 0,
   only the lip exit velocity along the pour direction counts, not the spout's own
   sideways speed: a *forward surface jet*, fastest on the stream's line, which bends
   every earlier stroke into a crescent convex toward the far side; (c) ``seam_conserve``
   removes the cover-weighted mean of the populations' film repulsion so the film only
   moves them relative to each other (the raft does not inflate).  With 6 populations
   and a 3 mm, 3.5 cm/s film these give the rosetta's stacked leaves; see
   docs/latte-physics.md.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy import ndimage

from lattebot.errors import InputError
from lattebot.latte import _kernels
from lattebot.latte.foam_model import (  # noqa: F401  (part of this module's interface)
    DEPTH_DIVE,
    DEPTH_FLOAT,
    FOAM_REDUCED_GRAVITY,
    SurfaceParams,
    SurfaceResult,
    _Schedule,
    _reference_depth,
    _schedule,
    dive_fraction,
    penetration_depth,
    pitcher_tilts,
)
from lattebot.latte.pitcher import ML, Cup, Pitcher
from lattebot.latte.program import PourProgram
from lattebot.latte.surface_grid import SurfaceGrid

# --------------------------------------------------------------------------- simulator
FrameCallback = Callable[["SurfaceSim", float], None]


class SurfaceSim(SurfaceGrid):
    """The surface simulator.  ``n`` is the fine grid size (even, >= 32; 256 default)."""

    def __init__(
        self,
        n: int = 256,
        params: SurfaceParams | None = None,
        cup: Cup | None = None,
        pitcher: Pitcher | None = None,
        pitcher_ml: float = 250.0,
        dt: float = 0.03,
        settle: float = 0.5,
        threads: int | None = None,
    ) -> None:
        if not isinstance(n, (int, np.integer)) or n < 32 or n % 2 or n > 2048:
            raise InputError(f"grid size must be an even integer between 32 and 2048, got {n!r} (256 is the default)")
        if not (0.001 <= dt <= 0.04):
            raise InputError(f"time step {dt} s must be between 0.001 and 0.04 s")
        if not (math.isfinite(pitcher_ml) and pitcher_ml > 0):
            raise InputError(f"pitcher fill must be a positive number of ml, got {pitcher_ml}")
        if threads is not None and not (isinstance(threads, (int, np.integer)) and 1 <= threads <= 1024):
            raise InputError(f"threads must be a positive integer or None (all free cores), got {threads!r}")
        super().__init__(n, threads)
        self.params = params or SurfaceParams()
        self.cup = cup or Cup()
        self.pitcher = pitcher or Pitcher()
        if pitcher_ml > self.pitcher.capacity_ml:
            raise InputError(f"pitcher fill {pitcher_ml:.0f} ml exceeds its {self.pitcher.capacity_ml:.0f} ml capacity")
        self.pitcher_ml = float(pitcher_ml)
        self.dt = float(dt)
        self.settle = float(settle)
        n, m = self.n, self.m
        # state
        # the foam populations and the crema share one array (advected together)
        npop = self.params.foam_populations
        self._fc = np.zeros((npop + 1, n, n))
        self._fc[npop][self.mask] = 1.0
        self.crema = self._fc[npop]
        self._scratch = np.empty((npop + 1, n, n))
        self._hp = np.empty((npop, m, m))
        # fields that hold anything: a population no pour has reached yet is exactly zero
        # and stays so, so its advection is skipped (the crema is always there)
        self._active = np.zeros(npop + 1, dtype=np.bool_)
        self._active[npop] = True
        self._pop = 0  # population the stream's foam goes to now
        self.milk = np.zeros((m, m))  # on the coarse grid: it is smooth
        self.w = np.zeros((2, m, m))
        self.up = np.zeros((2, m, m))
        self.t = 0.0
        self.radius = self.cup.radius_at(self.cup.level_at(self.cup.espresso_ml))
        self.tilt = 0.0
        self.bulk_milk = 0.0
        self._has_foam = False
        self._multi = False  # whether more than one population has been poured
        self._paused = 0.0  # s since floating milk last arrived
        self._pop_age = 0.0  # s of floating pour into the current population
        self._runs: list[tuple[float, tuple[float, float]]] = []  # (t, direction) of the landing point at speed
        self._reversed_at = -1.0  # s: when it last reversed
        self.folds = 0  # new populations started (pauses and stroke reversals)

    @property
    def foam(self) -> np.ndarray:
        """Total floating foam thickness (m), all populations (a new array)."""
        return self._fc[:-1].sum(axis=0)

    # ------------------------------------------------------------------ physics terms
    def _force(self, k: int, sc: _Schedule, hx: float, hy: float) -> None:
        """Stream drag on the solenoidal velocity (physics item 1), implicit relaxation."""
        q = sc.flow[k]
        if q <= 0:
            return
        p = self.params
        sigma = max(sc.radius[k] + p.splash_radius, 0.75 * hx)
        depth = max(sc.depth[k], p.drag_depth)
        u, v = self.w
        # (a) the milk's horizontal momentum, mixed into the plume it forms: a region about
        #     the penetration depth deep and a quarter of it in radius
        sig_m = max(sigma, 0.25 * depth)
        si, sj, g = self._gauss(self.m, sc.land_x[k], sc.land_y[k], sig_m)
        a = self.dt * g * (p.momentum_coupling * q * ML / (2.0 * math.pi * sig_m * sig_m * depth))
        u[si, sj] = (u[si, sj] + a * sc.milk_vx[k]) / (1.0 + a)
        v[si, sj] = (v[si, sj] + a * sc.milk_vy[k]) / (1.0 + a)
        # (a') floating milk stays in the surface layer and brings its momentum there
        fm = p.float_momentum * (1.0 - sc.dive[k])
        if fm > 0 and p.float_momentum_speed > 0:
            fm *= min(1.0, math.hypot(sc.land_vx[k], sc.land_vy[k]) / p.float_momentum_speed)
        if fm > 0:
            si, sj, g = self._gauss(self.m, sc.land_x[k], sc.land_y[k], sigma)
            a1 = self.dt * g * (fm * q * ML / (2.0 * math.pi * sigma * sigma * p.drag_depth))
            lat = p.float_momentum_lateral
            fvx = sc.milk_vx[k] - (1.0 - lat) * sc.spout_vx[k]
            fvy = sc.milk_vy[k] - (1.0 - lat) * sc.spout_vy[k]
            u[si, sj] = (u[si, sj] + a1 * fvx) / (1.0 + a1)
            v[si, sj] = (v[si, sj] + a1 * fvy) / (1.0 + a1)
        # (b) the moving column sweeps the surface layer along the landing point's motion
        sig_s = max(sigma, p.sweep_width * depth)
        si, sj, g = self._gauss(self.m, sc.land_x[k], sc.land_y[k], sig_s)
        a2 = self.dt * g * (p.sweep_coupling * q * ML / (2.0 * math.pi * sigma * sigma * p.drag_depth))
        u[si, sj] = (u[si, sj] + a2 * sc.land_vx[k]) / (1.0 + a2)
        v[si, sj] = (v[si, sj] + a2 * sc.land_vy[k]) / (1.0 + a2)

    def _potential(self, k: int, sc: _Schedule, hx: float, hy: float) -> None:
        """Foam-buoyancy spreading and plunge spreading velocity (physics item 2).

        Foam: ``u = -mu grad(G * h^2/2)`` shrunk by the yield: foam whose driving
        ``|h grad h|`` is below ``foam_yield_head`` does not move (Bingham-like microfoam).
        Plunge: potential flow of a Gaussian areal source ``Q_dive / spread_depth``.
        """
        p = self.params
        m = self.m
        self.up[:] = 0.0
        if self._has_foam:
            self._foam_velocity(hx, hy)
        self._plunge_velocity(k, sc, hx, hy)

    def _foam_velocity(self, hx: float, hy: float) -> None:
        p = self.params
        m = self.m
        npop = self._fc.shape[0] - 1
        hp = self._hp
        act = np.flatnonzero(self._active[:npop])
        _kernels.coarsen(self._fc, act, hp)
        fc = hp[act].sum(axis=0)
        phi = self._smooth_c(0.5 * fc * fc, p.push_length)
        _kernels.foam_push(phi, hx, hy, p.foam_yield_head, p.foam_mobility, self.mask_c, self.up)
        self._rep = None
        if p.seam_pressure > 0 and self._multi:
            # disjoining pressure of the coffee film between two foam rafts of different
            # pours: each population is pushed away from the others (equal and opposite),
            # so the film between them keeps about seam_length of width
            # an empty population has no cover and no weight (exactly 0), so it is skipped
            cov = [self._smooth_c(1.0 - np.exp(-hp[i] / p.visible_thickness), p.seam_length) if i in act
                   else np.zeros((m, m)) for i in range(npop)]
            total = sum(cov)
            k = -p.seam_pressure * p.seam_length * self.mask_c
            rep = [(k * self._ddx(total - c, hx, False), k * self._ddy(total - c, hy, False)) for c in cov]
            if p.seam_conserve:
                # remove the cover-weighted mean repulsion: only relative motion remains
                wts = [1.0 - np.exp(-hp[i] / p.visible_thickness) if i in act else 0.0 for i in range(npop)]
                ws = sum(wts) + 1e-6
                mx = sum(w * r[0] for w, r in zip(wts, rep)) / ws
                my = sum(w * r[1] for w, r in zip(wts, rep)) / ws
                rep = [(r[0] - mx, r[1] - my) for r in rep]
            self._rep = rep

    def _plunge_velocity(self, k: int, sc: _Schedule, hx: float, hy: float) -> None:
        p = self.params
        m = self.m
        qd = sc.flow[k] * sc.dive[k]
        # surface area created per second (m^2/s): plunging milk spreads from its plume, and
        # floating foam takes up room on the surface, pushing what floats there aside
        area_rate = qd * ML / p.spread_depth
        if p.foam_source_depth > 0:
            area_rate += sc.flow[k] * (1.0 - sc.dive[k]) * p.floating_fraction * ML / p.foam_source_depth
        if area_rate > 0:
            sigma = max(sc.radius[k] + p.splash_radius, 0.75 * hx)
            si, sj, g = self._gauss(self.m, sc.land_x[k], sc.land_y[k], sigma)
            sig = np.zeros((m, m))
            sig[si, sj] = g * (area_rate / (2.0 * math.pi * sigma * sigma))
            lam5 = -(2.0 * self._sin_h[None, :] / hx) ** 2 - (2.0 * self._sin_h[:, None] / hy) ** 2
            lam5[0, 0] = 1.0
            sh = -self._dct(sig) / lam5
            sh[0, 0] = 0.0
            phs = self._idct(sh)
            self.up[0] -= self._ddx(phs, hx, False) * self.mask_c
            self.up[1] -= self._ddy(phs, hy, False) * self.mask_c

    def _step_velocity(self, k: int, sc: _Schedule) -> None:
        p = self.params
        m = self.m
        hx, hy = self._spacing(m)
        # self-advection (semi-Lagrangian) by the total surface velocity
        uc = (self.w[0] + self.up[0]) * (self.dt / hx)
        vc = (self.w[1] + self.up[1]) * (self.dt / hy)
        py = np.empty((m, m))
        px = np.empty((m, m))
        _kernels.departure(uc, vc, -1.0, self._ones_c, 0.5, py, px)
        out = np.empty_like(self.w)
        _kernels.gather(self.w, py, px, self._ones_c, out)
        self.w = out
        self._force(k, sc, hx, hy)
        u, v = self.w
        # viscosity and friction with the bulk, implicit (spectral, so any viscosity is stable)
        lam5 = (2.0 * self._sin_h[None, :] / hx) ** 2 + (2.0 * self._sin_h[:, None] / hy) ** 2
        damp = 1.0 / (1.0 + self.dt * (p.viscosity * lam5 + p.friction))
        u[:] = self._idct(self._dct(u) * damp) * self.mask_c
        v[:] = self._idct(self._dct(v) * damp) * self.mask_c
        self._project(u, v, hx, hy)
        u *= self.mask_c
        v *= self.mask_c
        self._potential(k, sc, hx, hy)

    def _step_fields(self, k: int, sc: _Schedule) -> None:
        """Sources, then advection of foam and crema (fine grid) and milk (coarse grid)."""
        p = self.params
        dt = self.dt
        n, m = self.n, self.m
        hx, hy = self._spacing(n)
        q = sc.flow[k]
        if q > 0:
            sigma = max(sc.radius[k] + p.splash_radius, 0.75 * hx)
            si, sj, g = self._gauss(n, sc.land_x[k], sc.land_y[k], sigma)
            g = g * self.mask[si, sj]
            gs = g.sum()
            d = sc.dive[k]
            float_vol = q * (1.0 - d) * p.floating_fraction * dt * ML
            if gs > 0 and float_vol > 0:
                pop = self._pop
                self._fc[pop, si, sj] += g * (float_vol / (gs * hx * hy))
                self._has_foam = True
                self._active[pop] = True
            if d > 0 and gs > 0 and self._has_foam:
                # a plunging jet entrains the surface under its footprint (foam goes under)
                take = g * (p.entrainment * d * q * dt * ML / (gs * hx * hy))
                fp = self._fc[:-1, si, sj]
                keep = np.maximum(1.0 - take / np.maximum(fp.sum(axis=0), 1e-12), 0.0)
                self._fc[:-1, si, sj] = fp * keep
            if d > 0:
                strength = d * q / 10.0
                si, sj, gw = self._gauss(n, sc.land_x[k], sc.land_y[k], sigma + p.turbulence_radius)
                self.crema[si, sj] *= np.exp(-dt * p.crema_break * strength * gw)
                si, sj, gw = self._gauss(m, sc.land_x[k], sc.land_y[k], sigma + p.turbulence_radius)
                mk = self.milk[si, sj]
                self.milk[si, sj] = mk + dt * p.milk_upwell * strength * gw * (1.0 - mk)
        # RK2 trajectories on the coarse grid (where the velocity lives)
        sx = dt * m / (2.0 * self.radius)
        sy = dt * m * math.cos(self.tilt) / (2.0 * self.radius)
        uc = (self.w[0] + self.up[0]) * sx
        vc = (self.w[1] + self.up[1]) * sy
        cpy = np.empty((m, m))
        cpx = np.empty((m, m))
        ii, jj = self._idx_c
        py = np.empty((n, n))
        px = np.empty((n, n))
        out = self._scratch
        # foam and crema: forward, mass-conserving, on the fine grid; with two foam
        # populations each moves with the common velocity plus its film repulsion
        rep = getattr(self, "_rep", None)
        act = np.flatnonzero(self._active)
        if rep is None:
            # one set of trajectories for every field
            py = np.empty((1, n, n))
            px = np.empty((1, n, n))
            _kernels.departure(uc, vc, 1.0, self._ones_c, 0.0, cpy, cpx)
            _kernels.positions_from_coarse(cpx - jj, cpy - ii, n / m, self.mask, 0.75, py[0], px[0])
            which = np.zeros(act.size, dtype=np.int64)
        else:
            py = np.empty((act.size, n, n))
            px = np.empty((act.size, n, n))
            for s, f in enumerate(act):
                if f == len(rep):  # the crema moves with the common velocity
                    _kernels.departure(uc, vc, 1.0, self._ones_c, 0.0, cpy, cpx)
                else:
                    _kernels.departure(uc + rep[f][0] * sx, vc + rep[f][1] * sy, 1.0, self._ones_c, 0.0, cpy, cpx)
                _kernels.positions_from_coarse(cpx - jj, cpy - ii, n / m, self.mask, 0.75, py[s], px[s])
            which = np.arange(act.size, dtype=np.int64)
        _kernels.scatter(self._fc, py, px, act.astype(np.int64), which, self.mask, out)
        # conservative 5-point smoothing (sub-grid dispersion; also removes splat noise)
        for f in act:
            _kernels.smooth(out[f], self.mask, p.foam_dispersion, self._fc[f])
        # a new floating pour starts a new foam population: the foam already on the
        # surface has left the stream and set (its yield stress and skin have developed)
        feeding = q * (1.0 - sc.dive[k]) if q > 0 else 0.0  # ml/s of floating milk now
        if feeding >= p.feed_threshold:
            new = self._paused >= p.foam_set_time
            if p.fold_speed > 0:
                # a stroke reversal of the landing point folds the foam sheet (item 8)
                vx, vy = float(sc.land_vx[k]), float(sc.land_vy[k])
                speed = math.hypot(vx, vy)
                if speed >= p.fold_speed:
                    # a reversal: the landing point runs more than 90 deg away from where it ran
                    # fold_turn_time ago (the last direction it ran at speed before then), whether
                    # it turned through a halt or swept round (a hand drawing back at the end)
                    d = (vx / speed, vy / speed)
                    hist = self._runs
                    while len(hist) > 1 and hist[1][0] <= self.t - p.fold_turn_time:
                        hist.pop(0)
                    ref = hist[0][1] if hist and hist[0][0] <= self.t - p.fold_turn_time else None
                    if (ref is not None and d[0] * ref[0] + d[1] * ref[1] < 0.0
                            and self.t - self._reversed_at >= p.fold_turn_time):
                        self._reversed_at = self.t
                        new = new or self._pop_age >= p.foam_set_time
                    hist.append((self.t, d))
            if new and self._has_foam and self._fc[self._pop].sum() * hx * hy / ML >= p.raft_min_ml:
                self._open_population()
            self._paused = 0.0
            self._pop_age += dt
        else:
            self._paused += dt
            self._runs = []
        # milk fraction: relax toward the bulk, backward semi-Lagrangian, diffuse (coarse grid)
        milk = self.milk + dt * p.surface_renewal * (self.bulk_milk - self.milk)
        milk[~self._disc_c] = self.bulk_milk
        _kernels.departure(uc, vc, -1.0, self._disc_c, 1.5, cpy, cpx)
        out1 = np.empty((1, m, m))
        _kernels.gather(milk[None], cpy, cpx, self._disc_c, out1)
        hxc = 2.0 * hx
        _kernels.smooth(out1[0], self._disc_c, min(dt * p.milk_diffusivity / hxc**2, 0.2), self.milk)
        np.clip(self.milk, 0.0, 1.0, out=self.milk)

    def _open_population(self) -> None:
        """Start the next foam population (cycling): later foam is kept apart from the earlier."""
        self._pop = (self._pop + 1) % (self._fc.shape[0] - 1)
        self.folds += 1
        self._multi = self._fc.shape[0] > 2
        self._pop_age = 0.0

    def milk_fine(self) -> np.ndarray:
        """The milk fraction interpolated onto the fine grid."""
        return ndimage.zoom(self.milk, self.n // self.m, order=1, mode="nearest", grid_mode=True)

    # ------------------------------------------------------------------ driver
    def run(
        self,
        program: PourProgram,
        progress: bool = False,
        on_frame: FrameCallback | None = None,
        frame_interval: float = 0.1,
    ) -> SurfaceResult:
        """Simulate ``program`` and return the final :class:`SurfaceResult`.

        ``progress`` shows a tqdm bar; ``on_frame(sim, t)`` is called every
        ``frame_interval`` s of simulated time (for videos).
        """
        if not isinstance(program, PourProgram):
            raise InputError(f"expected a PourProgram, got {type(program).__name__}")
        sc = _schedule(program, self.dt, self.settle, self.cup, self.pitcher, self.pitcher_ml)
        import numba

        previous = numba.get_num_threads()
        numba.set_num_threads(self._workers)
        try:
            return self._run(program, sc, progress, on_frame, frame_interval)
        finally:
            numba.set_num_threads(previous)

    def _run(self, program: PourProgram, sc: _Schedule, progress: bool, on_frame: FrameCallback | None,
             frame_interval: float) -> SurfaceResult:
        steps = range(sc.t.size)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=sc.t.size, desc=f"pouring ({self.n}x{self.n})", unit="step", leave=False)
        next_frame = 0.0
        cup_prev = self.cup.espresso_ml
        dived = 0.0
        for k in steps:
            r_new = float(sc.surf_r[k])
            tilt_new = float(sc.tilt[k])
            area_ratio = (self.radius**2 / math.cos(self.tilt)) / (r_new**2 / math.cos(tilt_new))
            for f in np.flatnonzero(self._active):
                self._fc[f] *= area_ratio
            self.radius, self.tilt = r_new, tilt_new
            dived += sc.flow[k] * sc.dive[k] * self.dt
            self.bulk_milk = dived / max(sc.cup_ml[k], 1e-9)
            self._step_velocity(k, sc)
            self._step_fields(k, sc)
            self.t = float(sc.t[k] + 0.5 * self.dt)
            cup_prev = sc.cup_ml[k]
            if on_frame is not None and self.t >= next_frame:
                on_frame(self, self.t)
                next_frame += frame_interval
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        led = sc.ledger
        return SurfaceResult(
            foam=self.foam.copy(), crema=self.crema.copy(), milk=self.milk_fine(), mask=self.mask.copy(),
            surface_radius=self.radius, rim_radius=self.cup.rim_radius, duration=program.duration,
            milk_poured_ml=led.poured_ml, milk_in_cup_ml=cup_prev - self.cup.espresso_ml,
            spilled_ml=led.spilled_ml, floating_poured_ml=sc.floating_ml,
            foam_poured_ml=sc.floating_ml * self.params.floating_fraction, cup_volume_ml=cup_prev,
            pitcher_left_ml=led.pitcher_ml, pitcher_tilt_deg=sc.pitcher_tilt, times=sc.t,
        )


def simulate(program: PourProgram, n: int = 256, progress: bool = False, **kwargs) -> SurfaceResult:
    """Convenience: run a :class:`SurfaceSim` of size ``n`` on ``program``."""
    return SurfaceSim(n=n, **kwargs).run(program, progress=progress)
