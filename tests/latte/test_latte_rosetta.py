"""Rosetta physics (docs/latte-physics.md, "Rosetta"): the stroke-fold groups, the
forward surface jet of floating milk, the area-conserving seam film, and the rosetta
they make together with the default program.
"""

from __future__ import annotations

import numpy as np

from lattebot.latte import analysis
from lattebot.latte.foam import SurfaceParams, SurfaceSim
from lattebot.latte.patterns import RosettaParams, _Builder, heart, rosetta

N = 128
#: the film and momentum settings before the rosetta work (everything else default)
OLD_FILM = dict(seam_conserve=False, seam_pressure=0.03, seam_length=2e-3)


def _run(prog, **kw):
    return SurfaceSim(n=N, params=SurfaceParams(**kw)).run(prog)


def test_defaults_are_the_same_for_every_pattern() -> None:
    p = SurfaceParams()
    assert p.fold_speed == 0.04 and p.float_momentum == 1.0 and p.float_momentum_speed == 0.05
    assert p.float_momentum_lateral == 0.0 and p.seam_conserve is True and p.foam_populations == 6
    assert p.seam_pressure == 0.035 and p.seam_length == 3e-3


def test_the_default_rosetta_has_leaves_not_a_fan() -> None:
    res = _run(rosetta())
    lean, across = analysis.chevron_orientation(res.foam_fraction(), res.pixel_size)
    # nested crescents convex toward the far side, tips trailing back to the pitcher ...
    assert lean > 0.1
    # ... stacked along the axis: the seams run across it rather than along it
    assert across > -0.05
    assert 0.35 < res.white_fraction() < 0.65
    # the old program (0.6 s straight pour, 6 ml/s cut) stretches the leaves into a fan
    old = RosettaParams(settle_time=0.6, start_y=-0.006, step_back=0.005, cut_flow=6.0, cut_speed=0.11)
    fan = _run(rosetta(old))
    assert analysis.chevron_orientation(fan.foam_fraction(), fan.pixel_size)[1] < across - 0.08


def test_area_conserving_seams_stop_the_folded_raft_inflating() -> None:
    prog = rosetta()
    inflated = _run(prog, **OLD_FILM)
    kept = _run(prog)
    # the push-apart of 15 folded sheets spreads the foam over most of the cup ...
    assert inflated.white_fraction() > kept.white_fraction() + 0.05  # measured 0.71 against 0.64
    # ... an internal film pressure only moves the sheets relative to each other
    assert kept.white_fraction() < 0.65
    assert abs(kept.foam_volume_ml - inflated.foam_volume_ml) < 0.05 * inflated.foam_volume_ml


def test_speed_gated_floating_momentum_leaves_a_standing_blob_alone() -> None:
    prog = heart()

    def width(res) -> float:
        w = np.nan_to_num(res.foam_fraction()) > 0.5
        return analysis.heart_shape(w, res.pixel_size).width

    plain = width(_run(prog, float_momentum=0.0))
    ungated = width(_run(prog, float_momentum_speed=0.0))
    gated = width(_run(prog))
    assert ungated > plain + 0.008  # the standing stream's forward push spreads the heart
    assert abs(gated - plain) < 0.002  # a standing stream lays no thin ribbon: no push


def test_axial_floating_momentum_drops_the_spouts_sideways_velocity() -> None:
    # a floating line poured sideways (+x) at constant y, spout low: the milk's own
    # horizontal velocity is the lip exit (-y) plus the spout's (+x)
    b = _Builder()
    b.state.update(x=-0.02, y=0.0, height=0.006, flow=0.0)
    b.segment(0.1, flow=15.0)
    b.segment(0.4, x=0.02)
    b.segment(0.1, flow=0.0)
    prog = b.program()

    def centroid_x(res) -> float:
        h = np.where(res.mask, res.foam, 0.0)
        xs = (np.arange(res.n) + 0.5) * res.pixel_size - res.surface_radius
        return float((h.sum(axis=0) * xs).sum() / h.sum())

    full = _run(prog, float_momentum_lateral=1.0)
    axial = _run(prog)
    # keeping the spout's sideways speed in the surface layer carries the foam along +x
    assert centroid_x(full) > centroid_x(axial) + 5e-4


def test_a_sheet_folds_only_once_it_has_set_so_each_leaf_spans_the_width() -> None:
    # at 256 x 256 (coarser grids merge the thin seams of the upper leaves)
    from lattebot.latte import pattern_measures as pm

    def measure(**kw):
        res = SurfaceSim(n=256, threads=1, params=SurfaceParams(**kw)).run(rosetta())
        return pm.layers(res.foam_fraction(), res.pixel_size), pm.symmetry_iou(res.foam_fraction(), res.pixel_size)

    leaves, iou = measure()
    assert leaves.count >= 6 and leaves.nested >= 4  # measured 6 leaves, 5 nested pairs
    assert leaves.spans[0] > 0.9 and leaves.spans[-1] < 0.6  # wide at the bottom, shrinking to the top
    assert iou > 0.8  # measured 0.82 (0.85 asked by issue 14: not reached)
    # the film of the earlier calibration (0.08 m/s) widens every seam, and mirrored, the seams of
    # one side fall on the leaves of the other
    _, iou_wide = measure(seam_pressure=0.08)
    assert iou > iou_wide + 0.05  # measured 0.735
    # a hand stepping back steadily all through each stroke tilts every crescent
    steady = SurfaceSim(n=256, threads=1).run(rosetta(RosettaParams(step_share=1.0)))
    iou_steady = pm.symmetry_iou(steady.foam_fraction(), steady.pixel_size)
    assert iou > iou_steady + 0.03  # measured 0.77, and 4 leaves


def test_a_stroke_that_sweeps_round_reverses_too() -> None:
    """A floating stroke along +x that turns back along -x through a half circle at speed
    (never slowing below ``fold_speed``) folds its sheet once, as a stroke that stops and
    reverses does; the same path carried on along +x does not fold."""
    import math

    def path(turn: bool):
        b = _Builder()
        b.state.update(x=-0.02, y=0.0, height=0.006, flow=0.0)
        b.segment(0.1, flow=15.0)
        b.segment(0.4, x=0.01)
        r = 0.004
        if turn:
            b.segment(0.15, y=2 * r, path=lambda s: (r * np.sin(math.pi * s), r * (1 - np.cos(math.pi * s)) - 2 * r * s))
            b.segment(0.4, x=-0.02)
        else:
            b.segment(0.55, x=0.0375)
        b.segment(0.1, flow=0.0)
        return b.program()

    folds = {}
    for turn in (False, True):
        sim = SurfaceSim(n=64, threads=1)
        sim.run(path(turn))
        folds[turn] = sim.folds
    assert folds == {False: 0, True: 1}
