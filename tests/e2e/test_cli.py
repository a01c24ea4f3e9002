"""The command line prints JSON and turns bad input into a one-line error, never a traceback."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lattebot.cli import main
from lattebot.robot import yumi
from lattebot.robot.geometry import matrix_to_quat


def test_fk_prints_the_pose(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fk", "--arm", "left", "0", "0", "0", "0", "0", "0", "0"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["position_m"], yumi.arm("left").fk(np.zeros(7))[:3, 3], atol=1e-12)
    assert out["joint_names"][2] == "yumi_joint_7_l"


def test_ik_round_trip(capsys: pytest.CaptureFixture[str]) -> None:
    arm = yumi.arm("right")
    q = np.array([0.4, -1.1, 0.3, -0.7, 0.6, 0.8, -0.2])
    T = arm.fk(q)
    pose = [*T[:3, 3], *matrix_to_quat(T[:3, :3])]
    psi = float(arm.sew_angle(q))
    assert main(["ik", "--arm", "right", "--pose", *map(str, pose), "--psi", str(psi)]) == 0
    sols = json.loads(capsys.readouterr().out)["solutions"]
    assert min(np.abs(np.array(s["q_rad"]) - q).max() for s in sols) < 1e-6


def test_ik_without_psi_reports_feasible_arm_angles(capsys: pytest.CaptureFixture[str]) -> None:
    arm = yumi.arm("right")
    T = arm.fk(np.array([0.4, -1.1, 0.3, -0.7, 0.6, 0.8, -0.2]))
    pose = [*T[:3, 3], *matrix_to_quat(T[:3, :3])]
    assert main(["ik", "--pose", *map(str, pose)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible_arm_angles_deg"] and out["best"]["limit_margin_rad"] > 0


def test_unreachable_pose_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ik", "--pose", "2", "0", "0", "1", "0", "0", "0", "--psi", "0"]) == 2
    err = capsys.readouterr().err
    assert "out of reach" in err and "Traceback" not in err


def test_zero_quaternion_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ik", "--pose", "0.3", "0", "0.3", "0", "0", "0", "0", "--psi", "0"]) == 2
    assert "quaternion" in capsys.readouterr().err


def test_help_explains_frames_and_units(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["ik", "--help"])
    text = capsys.readouterr().out
    assert "yumi_body" in text and "metres" in text and "tool0" in text
