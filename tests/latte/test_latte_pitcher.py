"""Pitcher outflow (weir law), its inverse, the falling stream, cup geometry, volume ledger."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from lattebot.errors import InputError
from lattebot.latte.pitcher import G, Cup, Pitcher, VolumeLedger, stream_impact

P = Pitcher()


def test_weir_law_value() -> None:
    h = 0.005
    q = P.flow_from_head(h)
    expected = (2 / 3) * 0.62 * P.spout_width * math.sqrt(2 * G) * h**1.5 * 1e6
    assert q == pytest.approx(expected)
    assert P.head_for_flow(q) == pytest.approx(h)


def test_no_flow_upright_and_monotone_in_tilt() -> None:
    assert P.flow(0.0, 250.0) == 0.0
    tilts = np.linspace(0, 85, 60)
    flows = np.array([P.flow(t, 250.0) for t in tilts])
    assert np.all(np.diff(flows) >= -1e-9)
    assert flows[-1] > 50.0
    # flow is not linear in tilt: equal tilt steps give growing flow steps once pouring
    pouring = np.diff(flows)[flows[1:] > 1.0]
    assert pouring[-1] > 2 * pouring[0]


def test_less_milk_needs_more_tilt() -> None:
    assert P.tilt_for_flow(10.0, 100.0) > P.tilt_for_flow(10.0, 250.0)


@settings(max_examples=60, deadline=None)
@given(st.floats(1.0, 40.0), st.floats(60.0, 340.0))
def test_inverse_roundtrip(flow: float, fill: float) -> None:
    tilt = P.tilt_for_flow(flow, fill)
    assert P.flow(tilt, fill) == pytest.approx(flow, rel=0.03, abs=0.2)


def test_inverse_unreachable_and_bad_input() -> None:
    with pytest.raises(InputError, match="cannot pour"):
        P.tilt_for_flow(200.0, 5.0)
    with pytest.raises(InputError):
        P.tilt_for_flow(float("nan"), 100.0)
    with pytest.raises(InputError):
        P.flow(10.0, -1.0)


def test_stream_free_fall() -> None:
    h = np.array([0.01, 0.1])
    imp = stream_impact(np.zeros(2), np.zeros(2), h, np.array([10.0, 10.0]), np.zeros(2), np.zeros(2), np.full(2, 0.1))
    assert imp.fall_time == pytest.approx(np.sqrt(2 * h / G))
    assert imp.y == pytest.approx(-0.1 * imp.fall_time)  # lands ahead, away from the pitcher
    assert imp.speed == pytest.approx(np.sqrt(0.01 + 2 * G * h))
    assert imp.radius[1] < imp.radius[0]  # a faster stream is thinner (continuity)


def test_cup_geometry() -> None:
    c = Cup()
    assert 240 <= c.brim_ml <= 270
    lv = c.level_at(120.0)
    assert c.volume_at(lv) == pytest.approx(120.0, rel=1e-3)
    assert c.radius_at(c.level_at(200)) > c.radius_at(c.level_at(50))


def test_ledger_spill_and_overflow() -> None:
    led = VolumeLedger(pitcher_ml=100, cup_ml=200, cup_brim_ml=250)
    assert led.pour(10, lands_on_surface=False) == 0
    assert led.spilled_ml == 10 and led.cup_ml == 200
    assert led.pour(60, lands_on_surface=True) == 50
    assert led.overflow_ml == 10 and led.spilled_ml == 20 and led.pitcher_ml == 30
    assert led.poured_ml == 70
