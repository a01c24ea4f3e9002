"""The pour plan at the robot's pour station: the lip where the program says, the pour model's flow,
the spout facing the cup, every stream inside the milk surface; and the payload limit."""

import dataclasses

import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.latte import patterns
from lattebot.latte.pitcher import Pitcher
from lattebot.task import pour_plan
from lattebot.task.pour import POUR_SMOOTHING_BY_PATTERN_S, POUR_STATION
from lattebot.task.recipe import check_payload

HEART = pour_plan.robot_program("heart")
STATION = dataclasses.replace(POUR_STATION, smoothing_s=POUR_SMOOTHING_BY_PATTERN_S["heart"][0])


@pytest.fixture(scope="module")
def heart_plan():
    """The heart as the robot pours it: its barista program, at the brew's pour station and smoothing,
    with the default scenario's milk and shot."""
    return pour_plan.plan_pour(HEART, 200.0, STATION, espresso_ml=32.0)


def test_pour_plan_puts_the_lip_where_the_program_says_in_the_pour_frame(heart_plan):
    p = heart_plan
    prog = HEART
    c = np.asarray(p.station.centre)
    # The robot's frame: program +y = world -y, program +x = world -x; height above the rising surface.
    k = int((pour_plan.LEAD_IN_S + 9.5) * pour_plan.PLAN_RATE)  # the heart's blob, 8 mm above the milk
    s = prog.at(prog.t[0] + p.t[k] - pour_plan.LEAD_IN_S)
    assert p.lip[k, 1] == pytest.approx(c[1] - s["y"], abs=0.004)  # smoothed by 0.1 s
    assert p.lip[k, 2] - (c[2] + p.level[k] - p.level[0]) == pytest.approx(s["height"], abs=0.01)
    # The lip is the pitcher body's lip point: pitcher_pose maps it there.
    T = p.pitcher_pose(k)
    assert np.allclose(T[:3, :3] @ pour_plan.lip_local(p.pitcher) + T[:3, 3], p.lip[k], atol=1e-12)


def test_pour_plan_flow_is_the_pour_models_flow_for_the_planned_tilt(heart_plan):
    p = heart_plan
    pitcher = Pitcher()
    for k in range(0, len(p.t), 400):
        milk = p.milk_start_ml - p.poured[k]
        assert p.flow[k] == pytest.approx(pitcher.flow(p.pitcher_tilt[k], milk), rel=1e-6, abs=1e-9)
    # and it pours about what the program asks (the smoothing rounds the flow's corners)
    assert p.poured[-1] == pytest.approx(HEART.volume_ml, rel=0.15)
    # no milk flows in the lead-in (the arms arrive, the wrist is tared) nor in the tail
    assert p.flow[: int(0.8 * pour_plan.PLAN_RATE)].max() < 0.05 and p.flow[-10:].max() < 0.05


def test_pour_plan_spout_faces_the_cup_and_the_tilted_cup_does_not_spill(heart_plan):
    p = heart_plan
    spout = p.pitcher_R[:, :, 0]  # pitcher +x: towards the spout
    horizontal = spout[:, :2] / np.linalg.norm(spout[:, :2], axis=1, keepdims=True)
    assert np.allclose(horizontal, [0.0, 1.0], atol=1e-9)  # towards world +y, the cup
    assert np.all(np.diff(p.cup_tilt[p.poured > 80.0]) <= 1e-9) and p.cup_tilt[-1] < 0.5  # levelled as it fills
    assert pour_plan.lowest_rim_margin(p) > 0.003


def test_pour_plan_aims_every_stream_inside_the_milk_surface(heart_plan):
    from lattebot.latte.pitcher import stream_impact

    p = heart_plan
    F = pour_plan.rot_z(p.station.frame_yaw)
    local = (p.lip - np.asarray(p.station.centre)) @ F
    h = p.lip[:, 2] - (p.station.centre[2] + p.level - p.level[0])
    t = p.t
    ev = np.array([p.pitcher.exit_speed(f) for f in p.flow])
    imp = stream_impact(local[:, 0], local[:, 1], np.maximum(h, 1e-3), p.flow, np.gradient(local[:, 0], t),
                        np.gradient(local[:, 1], t), ev)
    r = p.cup.radius_at(p.level)
    pouring = p.flow > 0.5
    assert np.all(np.hypot(imp.x, imp.y)[pouring] < r[pouring])


def test_pour_plan_refuses_a_pitcher_without_enough_milk():
    with pytest.raises(InputError, match="holds only"):
        pour_plan.plan_pour(patterns.heart(), 120.0)


def test_payload_over_half_a_kilo_is_refused():
    check_payload(0.499, "the pitcher")
    with pytest.raises(InputError, match="payload limit"):
        check_payload(0.62, "the pitcher")
