"""lattebot brew end to end: the whole latte in the workcell served within every limit, the latte
simulated from the executed pour, faults found or aborted safely, bad layouts refused before
anything moves."""

import dataclasses
import json

import numpy as np
import pytest

from lattebot.task.recipe import STEPS
from lattebot.task.scenario import Faults, load_scenario


# ------------------------------------------------------------------ in the workcell

def _brew(tmp_path, **faults):
    """A brew with faults, robot and physics only: the latte, its figures and the RAPID modules are the
    default brew's tests' (``default_brew``)."""
    from lattebot.brew_command import brew

    sc = load_scenario()
    if faults:
        sc = dataclasses.replace(sc, faults=dataclasses.replace(Faults(), **faults))
    rep = brew(sc, tmp_path, video=False, progress=False, rapid=False, latte=False, figures=False)
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk["success"] == rep["success"]
    return rep


def _step(rep, name):
    return next(s for s in rep["steps"] if s["name"] == name)


# ``default_brew`` (tests/conftest.py): the default scenario brewed once for the session.


def test_the_default_brew_serves_a_latte_within_every_limit(default_brew):
    rep, out = default_brew
    assert rep["success"], rep["failure"]
    assert [s["name"] for s in rep["steps"]] == list(STEPS) and all(s["ok"] for s in rep["steps"])
    assert rep["limit_violations"] == 0
    assert rep["spilled_ml"] < 0.5
    assert rep["cycle_time_s"] < 90.0
    assert rep["max_tracking_error_rad"] < 0.005
    est, true = np.array(rep["cup_position_estimated"]), np.array(rep["cup_position_true"])
    assert np.linalg.norm(est - true) < 0.005
    detail = _step(rep, "espresso + pick pitcher")["detail"]
    shot = float(detail.split("espresso ")[1].split(" ml")[0])
    assert 29.0 <= shot <= 35.0  # the 32 ml shot, as weighed by the left wrist
    assert 100.0 < rep["poured_ml"] < 200.0
    for f in ("trajectory.csv", "joints_left.png", "joints_right.png", "ft.png", "latte.png", "foam.npy",
              "latte.json", "report.json"):
        assert (out / f).is_file(), f


def test_the_trajectory_csv_is_the_whole_job_and_within_the_limits(default_brew):
    from lattebot.motion.check import check
    from lattebot.motion.trajectory import Trajectory

    rep, out = default_brew
    traj = Trajectory.from_csv(out / "trajectory.csv")
    assert traj.t[-1] == pytest.approx(rep["cycle_time_s"], abs=0.05)
    assert np.allclose(np.diff(traj.t), 1 / 250, atol=1e-6)
    # position limits hold exactly on the CSV's own samples (the report checks v, a, j on the references)
    assert not [v for v in check(traj) if v.kind == "position"]


def test_the_latte_is_the_executed_pour_and_shows_the_hearts_point_and_notch(default_brew):
    from lattebot.latte import analysis

    rep, out = default_brew
    meta = json.loads((out / "latte.json").read_text())
    assert meta["source"].startswith("executed pour")
    white = np.load(out / "foam.npy") > 0.5
    shape = analysis.heart_shape(white, meta["pixel_size_mm"] / 1000)
    assert 0.03 < shape.width < 0.07
    # The cut-through pulled a point out of the blob: pointier than a round blob of the same width
    # (whose edge at a quarter width is 0.134 radii above its bottom), by at least a millimetre.
    assert shape.point_length > 0.134 * shape.width / 2 + 0.001
    # ... and a notch where the cut-through entered (+y): the robot's pour is a heart, not a teardrop
    # (the weighed flow control and the no-creep grips keep the executed cut on its plan).
    assert shape.notch_depth > 0.004
    assert shape.symmetry > 0.85
    # the cut closes the lobes: a notch, not a brown line through most of the heart (measured 14 mm;
    # 33 mm when the line ran on past where its stream could land and the aiming slowed it)
    from lattebot.latte import pattern_measures

    assert pattern_measures.heart_cut(np.load(out / "foam.npy"), meta["pixel_size_mm"] / 1000) < 0.02
    # in the middle of the cup: the pitcher's path followed the cup where the camera saw it in the hand
    blob = analysis.main_blob(white)
    x = (np.arange(white.shape[1]) + 0.5 - white.shape[1] / 2) * meta["pixel_size_mm"] / 1000
    assert abs(float((blob.sum(axis=0) * x).sum() / blob.sum())) < 0.0025
    # ... on the pour axis itself: the camera's rim slope gives the cup's lean in the fingers, which puts
    # the milk's surface centre 0.7 mm further off than the rim's (mirror IoU about x = 0 measured 0.995;
    # 0.91 when the pitcher followed the rim's centre)
    assert pattern_measures.symmetry_iou(np.load(out / "foam.npy"), meta["pixel_size_mm"] / 1000) > 0.97
    assert any(e["kind"] == "correction" and "in the hand" in e["detail"] for e in rep["events"])
    assert meta["white_fraction"] > 0.15


def test_a_misplaced_cup_is_found_by_the_camera_and_the_latte_still_served(tmp_path):
    rep = _brew(tmp_path, cup_offset=(0.02, -0.015))
    est, true = np.array(rep["cup_position_estimated"]), np.array(rep["cup_position_true"])
    assert np.linalg.norm(est - true) < 0.005
    assert any(e["kind"] == "fault detected" and "cm from where" in e["detail"] for e in rep["events"])
    assert rep["success"], rep["failure"]


def test_a_missing_pitcher_aborts_safely_naming_it_and_puts_the_cup_down(tmp_path):
    rep = _brew(tmp_path, pitcher_missing=True)
    assert not rep["success"]
    assert "pitcher" in rep["failure"] and "closed on nothing" in rep["failure"]
    assert any(e["kind"] == "fault detected" for e in rep["events"])
    assert any("cup was set down" in e["detail"] for e in rep["events"])  # nothing dropped
    assert rep["limit_violations"] == 0


def test_an_unreachable_layout_is_refused_before_anything_moves(tmp_path, capsys):
    from lattebot.cli import main

    bad = tmp_path / "far.toml"
    bad.write_text('[pitcher]\nposition = [0.62, -0.40]\n')
    code = main(["brew", "--scenario", str(bad), "--out", str(tmp_path / "out"), "--no-video", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "out of reach" in err and "right arm" in err
    assert not (tmp_path / "out" / "trajectory.csv").exists()
