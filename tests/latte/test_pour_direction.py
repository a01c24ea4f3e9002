"""Any pour direction: the same pour from another side gives the same shape, rotated."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from lattebot.errors import InputError
from lattebot.latte import foam, patterns
from lattebot.latte.program import PourProgram


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


@pytest.fixture(scope="module")
def heart_minus_y():
    return foam.SurfaceSim(n=64).run(patterns.pattern_program("heart"))


def test_rotated_program_turns_path_and_direction():
    p = patterns.pattern_program("heart")
    r = p.rotated(90.0)
    np.testing.assert_allclose(r.x, -p.y, atol=1e-15)
    np.testing.assert_allclose(r.y, p.x, atol=1e-15)
    np.testing.assert_allclose(r.pour_dir, 0.0)  # -y turned by 90 deg is +x
    vx, vy = r.pour_vectors(1.0)
    assert vx == pytest.approx(1.0) and vy == pytest.approx(0.0, abs=1e-12)
    assert p.has_dir is False and r.has_dir is True


def test_heart_poured_along_plus_x_is_the_heart_rotated(heart_minus_y):
    """+x vs -y: the 90 deg turn maps the grid onto itself, so the masks agree to the pixel."""
    plus_x = foam.SurfaceSim(n=64).run(patterns.pattern_program("heart").rotated(90.0))
    a = heart_minus_y.foam_fraction() > 0.5
    b = plus_x.foam_fraction() > 0.5
    expected = a[::-1, :].T  # a counter-clockwise quarter turn of [y, x] arrays
    assert _iou(expected, b) > 0.97
    assert _iou(a, b) < 0.9  # and it is not simply the unrotated heart (the test can fail)
    assert plus_x.foam_volume_ml == pytest.approx(heart_minus_y.foam_volume_ml, rel=1e-6)


def test_heart_poured_from_an_oblique_side(heart_minus_y):
    """30 deg: off the grid's axes, the shape still turns with the pour (IoU after turning back)."""
    oblique = foam.SurfaceSim(n=64).run(patterns.pattern_program("heart").rotated(30.0))
    a = heart_minus_y.foam_fraction() > 0.5
    cover = np.nan_to_num(oblique.foam_fraction())
    # ndimage turns [y, x] arrays with y ascending clockwise for a positive angle
    back = ndimage.rotate(cover, 30.0, reshape=False, order=1) > 0.5
    assert _iou(back & heart_minus_y.mask, a) > 0.9
    assert _iou(cover > 0.5, a) < _iou(back & heart_minus_y.mask, a)


def test_pour_dir_column_round_trips_through_csv():
    p = patterns.pattern_program("heart").rotated(-135.0)
    q = PourProgram.from_csv_text(p.to_csv())
    assert q.has_dir
    np.testing.assert_array_equal(q.pour_dir, p.pour_dir)
    text = "t,x,y,height,flow,pour_dir\n0,0,0,0.02,5,720\n0.01,0,0,0.02,5,0\n"
    with pytest.raises(InputError, match="pour_dir"):
        PourProgram.from_csv_text(text)


def test_pour_dir_interpolates_the_short_way_round():
    t = np.array([0.0, 0.01])
    p = PourProgram(t=t, x=np.zeros(2), y=np.zeros(2), height=np.full(2, 0.02), flow=np.full(2, 5.0),
                    cup_tilt=np.zeros(2), pour_dir=np.array([170.0, -170.0]))
    assert abs(abs(float(p.at(0.005)["pour_dir"])) - 180.0) < 1e-9
