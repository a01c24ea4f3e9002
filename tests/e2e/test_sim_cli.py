"""The scene and sim subcommands (through lattebot.sim.command.main, as cli.py wires them)."""

import lattebot.sim  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)

import json

import mujoco
import numpy as np

from lattebot.motion.joint_move import move_to_config
from lattebot.sim import command, grasp, scene


def test_scene_writes_a_loadable_mjcf(tmp_path, capsys):
    out = tmp_path / "scene.xml"
    assert command.main(["scene", "--out", str(out), "--meshes", "coarse"]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nu == 18


def test_sim_replays_a_csv_and_reports(tmp_path, capsys):
    q1 = scene.ready_qpos14()
    q1[7:] += np.array([0.3, 0.2, -0.2, 0.1, 0.3, 0.2, 0.4])
    csv = move_to_config(scene.ready_qpos14(), q1, speed=0.8, gripper=np.array([0.02, 0.02])).to_csv(tmp_path / "t.csv")
    rep = tmp_path / "r.json"
    assert command.main(["sim", "--trajectory", str(csv), "--meshes", "coarse", "--report", str(rep)]) == 0
    report = json.loads(rep.read_text())
    assert report["completed"] and report["tracking_rms_mrad"] < 1.0


def test_bad_trajectory_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,a,b\n0,1,2\n")
    assert command.main(["sim", "--trajectory", str(bad), "--meshes", "coarse"]) == 2
    assert "header" in capsys.readouterr().err
