"""Surface physics: the issue's tests (a)-(d), conservation, the wall, and the dive decision.

All use the simulator alone: programs say only where, how high and how much is poured.
"""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.latte import analysis
from lattebot.latte.foam import SurfaceParams, SurfaceSim, dive_fraction, penetration_depth
from lattebot.latte.patterns import BaseParams, HeartParams, _base, _Builder, heart
from lattebot.latte.pitcher import Cup, Pitcher
from lattebot.latte.program import PourProgram

N = 128


def white(res) -> np.ndarray:
    return np.nan_to_num(res.foam_fraction()) > 0.5


def run(program: PourProgram, n: int = N):
    return SurfaceSim(n=n).run(program)


def test_dive_decision_height_and_flow() -> None:
    p = Pitcher()

    def d(q: float, h: float) -> float:
        return float(dive_fraction(q, np.sqrt(p.exit_speed(q) ** 2 + 2 * 9.81 * h)))

    assert d(10, 0.01) == 0.0 and d(10, 0.02) == 0.0  # floats from 1-2 cm
    assert d(10, 0.04) == 1.0 and d(10, 0.10) == 1.0  # dives above 3-4 cm
    assert 0.0 < d(10, 0.03) < 1.0  # the switch lies within 3-4 cm
    assert d(20, 0.025) > d(10, 0.025)  # more flow penetrates deeper
    assert penetration_depth(10, 1.0) > penetration_depth(10, 0.5)


def _design_at(height: float) -> PourProgram:
    """The heart's design phase (blob and cut-through path) with every design height = height."""
    return heart(HeartParams(design_height=height, cut_height=height))


def test_a_high_design_pour_leaves_no_white_low_one_does() -> None:
    high = run(_design_at(0.10))
    low = run(_design_at(0.01))
    assert high.white_fraction() < 0.05
    assert low.white_fraction() > 0.15
    assert analysis.main_blob(white(low)).sum() > 0.1 * low.mask.sum()  # one coherent patch


def _line(flow: float) -> PourProgram:
    b = _Builder()
    _base(b, BaseParams(), 120, Cup())
    b.segment(0.3, x=-0.025, y=0.0, height=0.06, flow=0.0)
    b.segment(0.2, height=0.01)
    b.segment(0.1, flow=flow)
    b.segment(2.5, x=0.025)
    b.segment(0.1, flow=0.0)
    b.segment(0.5)
    return b.program()


def _line_width(res) -> float:
    w = white(res)
    xs = (np.arange(res.n) + 0.5 - res.n / 2) * res.pixel_size
    band = np.abs(xs) < 0.012
    return float(w[:, band].sum(axis=0).mean() * res.pixel_size)


def test_b_doubling_flow_widens_line_about_42_percent() -> None:
    w1 = _line_width(run(_line(8.0)))
    w2 = _line_width(run(_line(16.0)))
    assert w1 > 0.005  # a real line, several mm wide
    assert 1.20 <= w2 / w1 <= 1.70


def test_c_foam_on_surface_matches_foam_poured_gently() -> None:
    b = _Builder()
    b.state.update(height=0.01)
    b.segment(0.2, flow=10.0)
    b.segment(3.0, x=0.01, y=-0.01)
    b.segment(0.2, flow=0.0)
    prog = b.program()
    res = run(prog)
    poured_foam = prog.volume_ml * SurfaceParams().floating_fraction  # all of it gentle (1 cm)
    assert res.foam_volume_ml == pytest.approx(poured_foam, rel=0.10)
    # after a canvas poured from 10 cm the same holds: the high pour adds no foam
    res2 = run(heart(HeartParams(cut_height=0.01)))
    gentle = res2.floating_poured_ml * SurfaceParams().floating_fraction
    assert res2.foam_volume_ml == pytest.approx(gentle, rel=0.10)


def test_d_blob_then_cut_through_becomes_heart() -> None:
    res = run(heart())
    shape = analysis.heart_shape(white(res), res.pixel_size)
    # without the cut-through the same blob is round: no notch, hardly a point
    blob = run(heart(HeartParams(cut_flow=0.0, cut_height=0.08)))
    s0 = analysis.heart_shape(white(blob), blob.pixel_size)
    assert s0.notch_depth < 0.0015 and s0.taper > 0.75
    assert shape.notch_depth > 0.004  # notch where the line entered (+y)
    assert shape.point_length > s0.point_length + 0.004  # point where it left (-y)
    assert shape.taper < 0.7  # the sides close in toward the point
    assert shape.symmetry > 0.9  # left-right symmetric


def test_foam_stays_inside_the_wall_and_conserves_volume() -> None:
    b = _Builder()
    b.state.update(height=0.01, x=0.0, y=0.0)
    b.segment(0.2, flow=15.0)
    b.segment(1.5, x=0.026)  # drive the stream toward the wall (surface radius ~3 cm)
    b.segment(1.0)
    b.segment(0.2, flow=0.0)
    prog = b.program()
    res = run(prog)
    assert np.all(res.foam[~res.mask] == 0)
    assert res.spilled_ml == 0.0
    assert res.foam_volume_ml == pytest.approx(prog.volume_ml * SurfaceParams().floating_fraction, rel=0.02)


def test_spill_outside_the_surface() -> None:
    t = np.arange(101) * 0.01
    prog = PourProgram(t=t, x=np.full(101, 0.08), y=np.zeros(101), height=np.full(101, 0.05),
                       flow=np.full(101, 10.0), cup_tilt=np.zeros(101))
    res = run(prog, 64)
    assert res.spilled_ml == pytest.approx(res.milk_poured_ml, rel=1e-6)
    assert res.foam_volume_ml == 0.0


def test_surface_rises_and_grows() -> None:
    res = run(_design_at(0.10), 64)
    cup = Cup()
    assert res.cup_volume_ml == pytest.approx(cup.espresso_ml + res.milk_in_cup_ml)
    assert res.surface_radius > cup.radius_at(cup.level_at(cup.espresso_ml)) + 0.01


def test_runs_at_128_and_256_consistently() -> None:
    prog = heart()
    a = SurfaceSim(n=128).run(prog)
    b = SurfaceSim(n=256).run(prog)
    assert a.foam_fraction().shape == (128, 128) and b.foam_fraction().shape == (256, 256)
    assert abs(a.white_fraction() - b.white_fraction()) < 0.05
    assert a.foam_volume_ml == pytest.approx(b.foam_volume_ml, rel=0.05)


def test_bad_settings() -> None:
    with pytest.raises(InputError):
        SurfaceSim(n=33)
    with pytest.raises(InputError):
        SurfaceSim(n=128, pitcher_ml=1000)
    too_much = heart(HeartParams(blob_time=30.0))
    with pytest.raises(InputError, match="pitcher holds"):
        SurfaceSim(n=32).run(too_much)


def test_cup_tilt_levelling_keeps_foam_volume() -> None:
    b = _Builder()
    b.state.update(height=0.01, cup_tilt=40.0)
    b.segment(0.2, flow=10.0)
    b.segment(2.0)
    b.segment(1.5, flow=0.0, cup_tilt=0.0)  # level the cup
    prog = b.program(tilt=True)
    assert prog.has_tilt and prog.cup_tilt.max() == 40.0
    res = run(prog, 64)
    assert res.foam_volume_ml == pytest.approx(res.foam_poured_ml, rel=0.02)
