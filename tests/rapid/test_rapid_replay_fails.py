"""The replay's checks can fail: a program that drives the right gripper into the table is caught by
the clearance check and stopped by the workcell's contact detection."""

from __future__ import annotations

import numpy as np

from lattebot.motion.trajectory import Trajectory
from lattebot.rapid.build import build_program
from lattebot.rapid.export import parse_program
from lattebot.rapid.program import TASKS, LoadData, module_text
from lattebot.rapid.roundtrip import replay_checks, replay_trajectory
from lattebot.robot import yumi
from lattebot.sim.replay import replay
from lattebot.task.scenario import load_scenario

DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _into_the_table() -> Trajectory:
    """The right TCP (pointing down) from 10 cm above the table to 1 cm below its top, clear of the
    props; the left arm at home."""
    home = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
    arm = yumi.arm("right")
    T = np.eye(4)
    T[:3, :3] = DOWN
    T[:3, 3] = [0.30, -0.05, -0.11]  # yumi_body; the table top is at z = -0.1
    above = T.copy()
    above[2, 3] = 0.0
    psi = np.deg2rad(60.0)  # elbow out: the wrist clear of the gripper and the body
    q_above = max(arm.ik(above, psi, frame="tcp"), key=lambda q: np.minimum(q - arm.lower, arm.upper - q).min())
    q_low = min(arm.ik(T, psi, frame="tcp"), key=lambda q: np.abs(q - q_above).sum())
    t = np.arange(0, 2.0 + 1e-9, 0.004)
    s = t / t[-1]
    p = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    q = np.tile(home, (len(t), 1))
    q[:, 7:] = q_above + p * (q_low - q_above)  # the replay starts the arms at the first sample
    qd = np.gradient(q, t, axis=0)
    return Trajectory(t, q, qd, np.gradient(qd, t, axis=0), np.full((len(t), 2), 0.02))


def test_a_program_into_the_table_fails_the_replay():
    plan = _into_the_table()
    load = LoadData(0.2, (0.0, 0.0, 40.0))
    program, _ = build_program(plan, {"left": load, "right": load}, 20.0)
    parsed, _ = parse_program({t: module_text(program.tasks[t]) for t in TASKS})
    traj = replay_trajectory(parsed)
    checks = replay_checks(traj, plan)
    assert checks.clearance < 0 and "table" in checks.clearance_pair
    sim = replay(traj, load_scenario(None))
    assert not sim["completed"] and "unexpected contact" in sim["stop_reason"] and "table" in sim["stop_reason"]
