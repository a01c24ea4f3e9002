"""sim refuses unsafe trajectories and bad outputs before anything moves (issue 18 items 1, 2)."""

import json

import numpy as np
import pytest
from cli_helpers import assert_clean_refusal, files_under, cli, in_tmp  # noqa: F401 (fixtures)

from lattebot.motion.trajectory import GRIPPER_COLUMNS, Trajectory, joint_names
from lattebot.robot import yumi

HOME = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])


def write(path, times, configs):
    rows = [",".join(["t", *joint_names(), *GRIPPER_COLUMNS])]
    rows += [",".join(repr(float(v)) for v in [t, *q, 0.02, 0.02]) for t, q in zip(times, configs)]
    path.write_text("\n".join(rows) + "\n")
    return path


def moved(joint, delta):
    q = HOME.copy()
    q[joint] += delta
    return q


@pytest.mark.parametrize("rows", [2, 3])
def test_a_short_trajectory_jumping_two_radians_is_refused(cli, tmp_path, rows):
    t = [0.0, 0.004, 0.008][:rows]
    f = write(tmp_path / "t.csv", t, [HOME] + [moved(0, 2.0)] * (rows - 1))
    code, _, err = cli(["sim", "--trajectory", f, "--meshes", "coarse"])
    assert_clean_refusal(code, err, "yumi_joint_1_l", "rad/s")


def test_an_acceleration_past_the_cap_is_refused(cli, tmp_path):
    f = write(tmp_path / "t.csv", [0.0, 0.05], [HOME, moved(7, 0.1)])
    code, _, err = cli(["sim", "--trajectory", f, "--meshes", "coarse"])
    assert_clean_refusal(code, err, "rad/s^2", "yumi_joint_1_r")


def test_a_start_with_the_arms_inside_each_other_is_refused(cli, tmp_path):
    f = write(tmp_path / "t.csv", [0.0], [moved(0, 2.0)])
    code, _, err = cli(["sim", "--trajectory", f, "--meshes", "coarse"])
    assert_clean_refusal(code, err, "starts in collision", "yumi_link_")


def test_the_run_itself_stops_on_a_contact_at_the_start():
    from lattebot.sim import run, scene

    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    q = moved(0, 2.0)[None]
    traj = Trajectory(np.zeros(1), q, np.zeros((1, 14)), np.zeros((1, 14)), np.full((1, 2), 0.02))
    result = run.execute(cell, traj, run.RunConfig(hold_after=0.02))
    assert not result.completed and "at the start" in result.stop_reason
    assert result.contacts


def test_a_trajectory_of_a_million_seconds_is_refused(cli, tmp_path):
    f = write(tmp_path / "t.csv", [0.0, 1e6], [HOME, HOME])
    code, _, err = cli(["sim", "--trajectory", f])
    assert_clean_refusal(code, err, "3600 s")


@pytest.mark.parametrize("extra, fragment", [(["--fps", "0"], "--fps"), (["--fps", "-5"], "--fps"),
                                             (["--width", "100000"], "--width"),
                                             (["--contact-limit", "nan"], "--contact-limit"),
                                             (["--video", ""], "empty"), (["--video", "v.avi"], ".mp4"),
                                             (["--report", ""], "empty"), (["--report", "f/r.json"], "is a file"),
                                             (["--report", "/proc/self/r.json"], "/proc")])
def test_bad_options_are_refused_before_the_run(cli, in_tmp, extra, fragment):
    (in_tmp / "f").write_text("x")
    f = write(in_tmp / "t.csv", [0.0, 1.0], [HOME, HOME])
    code, _, err = cli(["sim", "--trajectory", f, "--meshes", "coarse", *extra])
    assert_clean_refusal(code, err, fragment)
    assert files_under(in_tmp) == {in_tmp / "f", f}


@pytest.mark.parametrize("text, fragment", [
    ("", "header"),
    (",".join(["t", *joint_names(), *GRIPPER_COLUMNS]) + "\n0,1,2\n", "line 2"),
    (",".join(["t", *joint_names(), *GRIPPER_COLUMNS]) + "\n" + ",".join(["0"] * 16 + ["9" * 300 + "x"]) + "\n",
     "line 2"),
])
def test_malformed_csv_rows_name_their_line(cli, tmp_path, text, fragment):
    f = tmp_path / "t.csv"
    f.write_text(text)
    code, _, err = cli(["sim", "--trajectory", f])
    assert_clean_refusal(code, err, fragment)
    assert "inhomogeneous" not in err and len(err) < 400


def test_a_safe_trajectory_runs_and_writes_its_report(cli, in_tmp):
    f = write(in_tmp / "t.csv", [0.0, 0.1], [HOME, HOME])
    (in_tmp / "r").mkdir()
    (in_tmp / "victim.txt").write_text("keep me")
    (in_tmp / "r" / "r.json").symlink_to(in_tmp / "victim.txt")
    code, out, err = cli(["sim", "--trajectory", f, "--meshes", "coarse", "--report", "r/r.json"])
    assert code == 0, err
    assert json.loads((in_tmp / "r" / "r.json").read_text())["completed"]
    assert (in_tmp / "victim.txt").read_text() == "keep me"


def test_a_motion_through_the_body_is_refused(cli, tmp_path):
    # Home is clear at both ends; turning yumi_joint_7_r by -0.3 rad on the way puts links 4 and 5
    # of the right arm inside the torso mesh, which the workcell does not collide distal links with.
    f = write(tmp_path / "t.csv", [0.0, 1.0, 2.0], [HOME, moved(9, -0.3), HOME])
    code, _, err = cli(["sim", "--trajectory", f, "--meshes", "coarse"])
    assert_clean_refusal(code, err, "through yumi_body", "_r")


def test_a_contact_in_the_final_hold_stops_the_run(monkeypatch):
    from lattebot.sim import run, scene

    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    traj = Trajectory(np.array([0.0, 0.1]), np.tile(HOME, (2, 1)), np.zeros((2, 14)), np.zeros((2, 14)),
                      np.full((2, 2), 0.02))
    calls = {"n": 0}
    motion_calls = 1 + len(traj.sample(250.0).t) - 1  # the start, then one per setpoint

    def contact_after_the_motion(cell, limit):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] <= motion_calls:
            return 0.0, []
        return 40.0, [("yumi_link_7_r", "table", 40.0)]

    monkeypatch.setattr(run, "unexpected_contacts", contact_after_the_motion)
    result = run.execute(cell, traj, run.RunConfig(hold_after=0.05))
    assert not result.completed
    assert "during the final hold" in result.stop_reason and "yumi_link_7_r" in result.stop_reason
