"""Workspace maps, reach queries, clearance checks, collision-aware planning, plots and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lattebot.cli import main
from lattebot.motion.check import check
from lattebot.motion.collision import CollisionModel, table_height
from lattebot.motion.joint_move import PlanningError, move_to_config
from lattebot.motion.planner import plan_joint_move, verify
from lattebot.motion.workspace import reach, sample_pointing_down, sample_workspace, voxel_table
from lattebot.report.trajectory_plots import plot_arm
from lattebot.robot import yumi

HOME = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])


def test_workspace_samples_are_real_fk_and_flag_pointing_down() -> None:
    w = sample_workspace("left", 20_000, seed=3)
    assert w.positions.shape == (20_000, 3)
    assert 0 < w.pointing_down.mean() < 0.2
    arm = yumi.arm("left")
    reach_max = np.linalg.norm(w.positions - arm.shoulder, axis=1).max()
    assert reach_max < arm.max_reach + 0.2  # TCP is at most 114 mm + wrist offset beyond the wrist point


def test_pointing_down_samples_point_down() -> None:
    pts = sample_pointing_down("right", 5_000, seed=1)
    assert len(pts) > 1000
    # every sample is a real TCP position: some pose of the arm puts its tool straight down there
    for p in pts[:3]:
        assert reach("right", p, yaw_steps=24, psi_steps=36).reachable


def test_reach_answers_with_a_margin() -> None:
    r = reach("left", np.array([0.35, 0.15, 0.05]))
    assert r.reachable and r.margin > 0 and r.q is not None
    T = yumi.arm("left").fk(r.q, frame="tcp")
    np.testing.assert_allclose(T[:3, 3], [0.35, 0.15, 0.05], atol=1e-9)
    assert T[2, 2] < -0.999999  # tool z straight down
    assert not reach("left", np.array([1.5, 0.0, 0.2])).reachable


def test_voxel_table_counts_samples() -> None:
    samples = [sample_workspace(s, 5_000, seed=2) for s in ("left", "right")]
    table, columns = voxel_table(samples)
    assert columns == ["x", "y", "z", "left_reach", "left_down", "right_reach", "right_down"]
    assert table[:, 3].sum() == 5_000 and table[:, 5].sum() == 5_000


def test_table_is_the_urdf_world_floor() -> None:
    assert table_height() == pytest.approx(-0.1)


def _both_grippers_at(p: np.ndarray) -> np.ndarray:
    """A 14-joint configuration with both TCPs at p, pointing down."""
    return np.concatenate([reach("left", p).q, reach("right", p).q])


def test_home_is_clear_and_crossed_arms_collide() -> None:
    cm = CollisionModel()
    assert cm.check(HOME[None]) == []
    q = _both_grippers_at(np.array([0.40, 0.0, 0.15]))
    hits = cm.check(q[None])
    assert any("gripper_l" in pair and "gripper_r" in pair for _, pair, _ in hits)


def test_held_objects_are_checked_against_the_table() -> None:
    from lattebot.motion.collision import Capsule

    cm = CollisionModel()
    assert not any("held" in pair for pair in cm.distances(HOME[None]))
    cup = Capsule(np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.5]), 0.04)  # a long held object
    cm.hold("right", cup)
    assert any("object held by right arm" in pair for pair in cm.distances(HOME[None]))


def test_planner_returns_only_verified_moves() -> None:
    goal = HOME.copy()
    goal[[1, 8]] = -1.0
    traj = plan_joint_move(HOME, goal)
    assert verify(traj) == []


def test_planner_refuses_a_colliding_goal() -> None:
    goal = _both_grippers_at(np.array([0.40, 0.0, 0.15]))
    with pytest.raises(PlanningError, match="collides"):
        plan_joint_move(HOME, goal)


def test_joint_plot_is_written(tmp_path) -> None:  # type: ignore[no-untyped-def]
    traj = move_to_config(HOME, np.clip(HOME + 0.3, -2, 2))
    path = plot_arm(traj, "right", tmp_path / "right.png")
    assert path.stat().st_size > 20_000


def test_cli_plan_reach_workspace(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    goal = HOME.copy()
    goal[[1, 8]] = -1.0  # both shoulders forward
    assert main(["plan", "--to", " ".join(map(str, goal)), "--out", str(tmp_path / "p")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["violations"] == [] and (tmp_path / "p" / "trajectory.csv").exists()
    assert main(["reach", "0.35", "0.15", "0.05", "--upright"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["arms"][0]["reachable"]
    assert main(["workspace", "--samples", "20000", "--out", str(tmp_path / "w")]) == 0
    assert (tmp_path / "w" / "workspace.png").exists() and (tmp_path / "w" / "reachability.csv").exists()


def test_cli_plan_bad_config_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--to", "1 2 3"]) == 2
    assert "14 numbers" in capsys.readouterr().err
