"""The brew's recording (recording.npz) and how the replay reads a brew folder back."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from lattebot.view import replay
from lattebot.view.player import with_now_line


@pytest.fixture(scope="module")
def rp(default_brew):  # type: ignore[no-untyped-def]
    return replay.load(default_brew[1])


def test_the_recording_is_on_the_reports_clock_at_25_hz(rp, default_brew):
    rep, out = default_brew
    rec = rp.recording
    assert "recording.npz" in rep["files"] and (out / "recording.npz").is_file()
    t = rec["t"]
    assert np.allclose(np.diff(t), 0.04, atol=1e-9)
    assert rec.meta["trajectory_offset_s"] == pytest.approx(0.004)  # the first 250 Hz setpoint
    assert t[0] == pytest.approx(0.004) and t[-1] == pytest.approx(rep["cycle_time_s"], abs=0.04)
    assert rp.t[0] == pytest.approx(t[0]) and rp.t[-1] == pytest.approx(rep["cycle_time_s"], abs=1e-6)
    n = len(t)
    assert rec["body_pos"].shape == (n, 5, 3) and rec["ft_force"].shape == (n, 2, 3)
    assert rec.size_bytes < 2_000_000


def test_the_props_move_as_the_brew_moved_them(rp, default_brew):
    rep, _ = default_brew
    rec = rp.recording
    cup, table = rec.meta["bodies"].index("cup"), rec.meta["bodies"].index("table")
    assert np.allclose(rec["body_pos"][0, cup, :2], rep["cup_position_true"], atol=1e-3)
    served = [float(v) for v in rep["steps"][-2]["detail"].split("(")[1].split(")")[0].split(",")]
    assert np.allclose(rec["body_pos"][-1, cup, :2], served, atol=2e-3)
    assert np.ptp(rec["body_pos"][:, table], axis=0).max() == 0.0  # the table stays put
    assert rec["body_pos"][:, cup, 2].max() > 0.1  # the cup was lifted
    names = {g["name"] for g in rec.meta["geoms"]}
    assert {"table_top", "machine_housing", "serving_coaster", "cup_handle_bar", "pitcher_handle_bar"} <= names


def test_the_pour_and_the_latte_frames_sit_inside_the_pour_step(rp, default_brew):
    rep, out = default_brew
    rec = rp.recording
    pour = next(s for s in rp.steps if s.name == "pour")
    start = float(rec["pour_start_s"])
    assert pour.start_s < start < pour.end_s
    assert pour.start_s < rec["latte_t"][0] and rec["latte_t"][-1] < pour.end_s
    assert rec["pour_poured_ml"][-1] == pytest.approx(rep["poured_ml"], abs=0.5)
    assert rec["pour_planned_ml"][-1] == pytest.approx(json.loads((out / "latte.json").read_text())["milk_poured_ml"],
                                                       rel=0.1)
    # the cup fills with milk over the pour and the last frame is the latte's picture (white foam on it)
    ml = rec["liquid_ml"][:, 0]
    k0, k1 = np.searchsorted(rec["t"], [start, pour.end_s])
    assert ml[k1] - ml[k0] == pytest.approx(rep["poured_ml"], abs=2.0)
    first, last = (replay.decode_jpeg(rec.latte_jpeg(i)).astype(float) for i in (0, len(rec["latte_t"]) - 1))
    c = slice(48, 80)  # the middle of the 128 px frames
    assert last[c, c].mean() > first[c, c].mean() + 40


def test_the_viewers_robot_is_the_projects_abb_kinematics():
    from lattebot.robot import yumi
    from lattebot.robot.description import load_description
    from lattebot.view.scene import yumi_urdf

    urdf = yumi_urdf(False)
    body = np.eye(4)
    for j in load_description().chain_to_body():
        body = body @ j.origin
    rng = np.random.default_rng(3)
    for side in ("left", "right"):
        arm = yumi.arm(side)
        for q in rng.uniform(arm.lower, arm.upper, size=(5, 7)):
            urdf.update_cfg({n: v for n, v in zip(arm.joint_names, q)})
            T = urdf.get_transform(f"gripper_{side[0]}_base", "world", collision_geometry=True)
            assert np.allclose(T, body @ arm.fk(q, frame="flange"), atol=1e-9)


def test_a_folder_without_a_recording_says_what_to_rerun(tmp_path, default_brew):
    src = default_brew[1]
    for name in ("report.json", "trajectory.csv"):
        shutil.copy(src / name, tmp_path / name)
    r = replay.load(tmp_path)
    assert r.recording is None
    assert "no recording.npz" in r.missing_recording and f"lattebot brew --out {tmp_path}" in r.missing_recording


@pytest.mark.parametrize("case", ["missing", "file", "empty", "bad_report", "bad_recording", "other_brews_recording"])
def test_what_is_not_a_brew_is_refused_clearly(tmp_path, default_brew, case):
    src = default_brew[1]
    target = tmp_path / "x"
    if case == "file":
        target.write_text("hello")
    elif case != "missing":
        target.mkdir()
    if case in ("bad_report", "bad_recording"):
        shutil.copy(src / "trajectory.csv", target / "trajectory.csv")
        (target / "report.json").write_text("{}" if case == "bad_report" else (src / "report.json").read_text())
    if case == "bad_recording":
        (target / "recording.npz").write_bytes(b"not a zip")
    if case == "other_brews_recording":  # a shorter brew's report beside this brew's recording
        rep = json.loads((src / "report.json").read_text())
        rep["cycle_time_s"] = 30.0
        (target / "report.json").write_text(json.dumps(rep))
        shutil.copy(src / "trajectory.csv", target / "trajectory.csv")
        shutil.copy(src / "recording.npz", target / "recording.npz")
    with pytest.raises(replay.NotABrewError, match="brew|folder|recording"):
        replay.load(target)


def test_the_plots_now_line_is_a_vertical_rise_at_now():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    xs, (y,), mark = with_now_line(x, [x * 2.0], 1.5)
    assert list(xs) == [0.0, 1.0, 1.5, 1.5, 1.5, 2.0, 3.0]
    assert list(y) == [0.0, 2.0, 3.0, 3.0, 3.0, 4.0, 6.0]
    assert list(mark) == [0, 0, 0, 1, 0, 0, 0]
