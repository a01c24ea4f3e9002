"""lattebot brew: the pour plan's geometry and flow, and the recipe's steps in the workcell as far as
they go today (calibrate, locate, grasp the cup, espresso while the right arm picks the pitcher),
with the faults it must handle and the safe stop it must make when a step cannot be done."""

import dataclasses
import json
import math

import numpy as np
import pytest

from lattebot.latte import patterns
from lattebot.latte.pitcher import Pitcher
from lattebot.task import pour_plan
from lattebot.task.recipe import check_payload
from lattebot.task.scenario import Faults, load_scenario
from lattebot.errors import InputError


@pytest.fixture(scope="module")
def heart_plan():
    return pour_plan.plan_pour(patterns.heart(), 190.0, espresso_ml=31.0)


def test_pour_plan_puts_the_lip_where_the_program_says_in_the_pour_frame(heart_plan):
    p = heart_plan
    prog = patterns.heart()
    c = np.asarray(p.station.centre)
    # Default frame: program +y = world -y, program +x = world -x; height above the rising surface.
    k = len(p.t) // 2
    s = prog.at(prog.t[0] + p.t[k])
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
    assert p.poured[-1] == pytest.approx(patterns.heart().volume_ml, rel=0.15)


def test_pour_plan_spout_faces_the_cup_and_the_tilted_cup_does_not_spill(heart_plan):
    p = heart_plan
    spout = p.pitcher_R[:, :, 0]  # pitcher +x: towards the spout
    horizontal = spout[:, :2] / np.linalg.norm(spout[:, :2], axis=1, keepdims=True)
    assert np.allclose(horizontal, [0.0, 1.0], atol=1e-9)  # towards world +y, the cup
    assert np.all(np.diff(p.cup_tilt[p.poured > 80.0]) <= 1e-9) and p.cup_tilt[-1] < 0.5  # levelled as it fills
    assert pour_plan.lowest_rim_margin(p) > 0.003


def test_pour_plan_refuses_a_pitcher_without_enough_milk():
    with pytest.raises(InputError, match="holds only"):
        pour_plan.plan_pour(patterns.heart(), 120.0)


def test_payload_over_half_a_kilo_is_refused():
    check_payload(0.499, "the pitcher")
    with pytest.raises(InputError, match="payload limit"):
        check_payload(0.62, "the pitcher")


# ------------------------------------------------------------------ in the workcell

def _brew(tmp_path, **faults):
    from lattebot.brew_command import brew

    sc = load_scenario()
    if faults:
        sc = dataclasses.replace(sc, faults=dataclasses.replace(Faults(), **faults))
    rep = brew(sc, tmp_path, video=False, progress=False)
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk["success"] == rep["success"]
    return rep


def _step(rep, name):
    return next(s for s in rep["steps"] if s["name"] == name)


@pytest.fixture(scope="module")
def default_brew(tmp_path_factory):
    return _brew(tmp_path_factory.mktemp("brew"))


def test_brew_locates_grasps_weighs_and_fills_the_cup_and_picks_the_pitcher(default_brew):
    rep = default_brew
    for name in ("calibrate F/T", "locate cup", "grasp cup", "espresso + pick pitcher"):
        assert _step(rep, name)["ok"], _step(rep, name)
    est, true = np.array(rep["cup_position_estimated"]), np.array(rep["cup_position_true"])
    assert np.linalg.norm(est - true) < 0.005
    detail = _step(rep, "espresso + pick pitcher")["detail"]
    shot = float(detail.split("espresso ")[1].split(" ml")[0])
    assert 29.0 <= shot <= 35.0  # the 32 ml shot, as weighed by the left wrist
    for f in ("trajectory.csv", "joints_left.png", "joints_right.png", "ft.png", "report.json"):
        assert f in rep["files"]


def test_a_step_that_cannot_be_done_ends_in_a_safe_stop_with_the_reason(default_brew):
    rep = default_brew
    if rep["success"]:
        pytest.skip("the whole brew succeeded")
    assert rep["failure"]
    assert any(e["kind"] == "stop" and "aborted" in e["detail"] for e in rep["events"])
    assert not any(s["name"] == "home" and not s["ok"] for s in rep["steps"])


def test_a_misplaced_cup_is_found_by_the_camera(tmp_path):
    # (The grasp of this displaced cup does not succeed yet: see the note. Here: the camera
    # finds it, the fault is reported, and the run ends with a reason rather than a crash.)
    rep = _brew(tmp_path, cup_offset=(0.02, -0.015))
    assert rep["success"] or rep["failure"]
    est, true = np.array(rep["cup_position_estimated"]), np.array(rep["cup_position_true"])
    assert np.linalg.norm(est - true) < 0.005
    assert any(e["kind"] == "fault detected" and "cm from where" in e["detail"] for e in rep["events"])


def test_a_missing_pitcher_aborts_safely_naming_it(tmp_path):
    rep = _brew(tmp_path, pitcher_missing=True)
    assert not rep["success"]
    assert "pitcher" in rep["failure"] and "closed on nothing" in rep["failure"]
    assert any(e["kind"] == "fault detected" for e in rep["events"])
