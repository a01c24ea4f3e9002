"""The drawing measure (analysis.line_fidelity) on synthetic shapes: it can fail."""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.latte.analysis import line_fidelity

PIXEL = 0.25e-3
N = 400  # 100 mm across


def _coords():
    c = (np.arange(N) + 0.5 - N / 2) * PIXEL
    return np.meshgrid(c, c)  # x, y


def _ring(radius: float, width: float, shift: float = 0.0) -> np.ndarray:
    x, y = _coords()
    r = np.hypot(x - shift, y)
    return np.abs(r - radius) <= width / 2


def _circle(radius: float) -> list[np.ndarray]:
    t = np.linspace(0, 2 * np.pi, 400)
    return [np.column_stack([radius * np.cos(t), radius * np.sin(t)])]


def test_a_line_on_the_drawing_is_measured_exactly():
    f = line_fidelity(_ring(0.02, 6e-3), PIXEL, _circle(0.02))
    assert f.width == pytest.approx(6e-3, abs=0.5e-3)
    assert f.offset < 0.3e-3
    assert f.coverage == 1.0 and f.stray == 0.0


def test_an_offset_line_shows_its_offset():
    f = line_fidelity(_ring(0.023, 4e-3), PIXEL, _circle(0.02))
    assert f.offset == pytest.approx(3e-3, abs=0.4e-3)
    assert f.width == pytest.approx(4e-3, abs=0.5e-3)


def test_a_blob_is_no_line():
    x, y = _coords()
    blob = np.hypot(x, y) <= 0.03  # a filled disc over the whole drawing
    f = line_fidelity(blob, PIXEL, _circle(0.02))
    assert f.width > 0.03  # the "line" across is the whole disc


def test_a_missing_line_and_stray_white():
    x, y = _coords()
    half = _ring(0.02, 5e-3) & (y > 0)
    f = line_fidelity(half, PIXEL, _circle(0.02))
    assert f.coverage == pytest.approx(0.5, abs=0.05)
    stray = half | (np.hypot(x - 0.04, y + 0.04) < 5e-3)  # a far spot
    assert line_fidelity(stray, PIXEL, _circle(0.02)).stray > 0.1
    assert np.isnan(line_fidelity(np.zeros((N, N), bool), PIXEL, _circle(0.02)).offset)
