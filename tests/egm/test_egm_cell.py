"""The EGM cell against ``lattebot virtual-yumi`` in its own process, over loopback (ports from the
OS): a trajectory played at the robot's clock, holds and monitors on the robot's cycles, a stream,
the grippers over RWS, the espresso machine on the controller's I/O, the camera as a frame source."""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.egm.cell import EgmCell, EgmCellConfig, RobotUnreachable
from lattebot.egm.link import LinkConfig
from lattebot.egm.virtual import VirtualYumiProcess
from lattebot.errors import InputError
from lattebot.motion.joint_move import move_to_config
from lattebot.task import perception
from lattebot.task.cell import Cell
from lattebot.task.scenario import load_scenario


@pytest.fixture(scope="module")
def egm_cell():
    vy = VirtualYumiProcess(scenario=None)
    # pause_limit: the virtual controller is a process on a shared machine (docs/egm.md)
    cell = EgmCell(EgmCellConfig(link=LinkConfig(port_left=0, port_right=0, wait_timeout=120.0, pause_limit=1.0)), vy.start)
    yield cell
    report = cell.close()
    summary = vy.stop()
    vy.cleanup()
    assert report.get("phase") in ("stopped", "streaming"), report
    assert summary["references_outside_limits"] == 0


def test_egm_cell_is_a_cell(egm_cell):
    assert isinstance(egm_cell, Cell)


def test_execute_follows_the_robot_clock(egm_cell):
    q0 = egm_cell.measured_q()
    q1 = q0 + np.radians([10, -8, 6, 5, -10, 8, 12, -10, 8, 6, -5, 10, -8, 12])
    traj = move_to_config(q0, q1, speed=1.0, gripper=egm_cell.gripper_command())
    t0 = egm_cell.time()
    seen: list[float] = []
    r = egm_cell.execute(traj, monitor=lambda c, t: seen.append(t) and None, settle=0.1)
    assert r.completed and r.reason is None
    # one monitor call per robot cycle (4 ms), in order, and the robot's clock moved with the plan
    steps = np.diff(seen)
    assert np.allclose(np.median(steps), 0.004, atol=1e-6) and np.all(steps > 0)
    assert egm_cell.time() - t0 >= traj.duration
    assert np.abs(egm_cell.measured_q() - q1).max() < np.radians(0.5)
    # back, stopped by a monitor half way: the arm holds near where it was told to stop
    back = move_to_config(egm_cell.measured_q(), q0, speed=1.0, gripper=egm_cell.gripper_command())
    r = egm_cell.execute(back, monitor=lambda c, t: "enough" if t - seen[-1] > back.duration / 2 else None)
    assert not r.completed and r.reason.startswith("enough at t=")
    q_stop = egm_cell.measured_q()
    egm_cell.hold(0.3)
    # the arm settles on the last reference it was sent (it lags the references by ~16-20 ms), half way
    from lattebot.egm import link

    assert np.abs(egm_cell.measured_q() - egm_cell.row[link.REF]).max() < np.radians(0.2)
    assert np.abs(egm_cell.measured_q() - q_stop).max() < np.radians(3.0)
    assert np.abs(q_stop - q0).max() > np.radians(2.0)


def test_hold_and_wrench_come_per_cycle(egm_cell):
    forces, times = [], []
    egm_cell.hold(0.2, each=lambda: forces.append(egm_cell.wrench("left").force) or times.append(egm_cell.time()))
    assert len(forces) == 50  # 0.2 s of robot time
    f = np.asarray(forces)
    # the gripper's weight (about 2.5 N) on the wrist, with the sensor's noise from cycle to cycle
    assert 1.0 < np.linalg.norm(f.mean(axis=0)) < 6.0 and f.std(axis=0).max() > 0.0
    steps = np.diff(times)  # a robot cycle each (a cycle that one arm's message missed is skipped)
    assert np.allclose(np.median(steps), 0.004, atol=1e-6) and np.all(steps > 0) and np.all(steps < 0.0125)


def test_stream_one_setpoint_per_cycle(egm_cell):
    q = egm_cell.measured_q()
    stream = egm_cell.stream()
    t0 = egm_cell.time()
    for k in range(100):  # 0.4 s: the left arm's first axis turns 0.05 rad
        qk = q.copy()
        qk[0] += 0.05 * (1 - np.cos(np.pi * k / 99)) / 2
        assert stream.send(qk, np.zeros(14), np.zeros(14)) is None
    stream.end_context()
    egm_cell.hold(0.1)
    assert abs(egm_cell.measured_q()[0] - (q[0] + 0.05)) < 2e-3
    assert 0.39 < egm_cell.time() - t0 < 0.4 + 0.1 + 0.5 + 0.2


def test_a_clean_link_delivers_the_robots_cycles(egm_cell):
    egm_cell.hold(1.0)
    assert egm_cell.link_loss(1.0) < 0.05  # a missed 4 ms cycle here and there on a busy machine
    with pytest.raises(InputError, match="window"):
        egm_cell.link_loss(0.0)


def test_grippers_over_rws(egm_cell):
    egm_cell.open_gripper("right", 0.02)
    assert abs(egm_cell.gripper_opening()[1] - 0.02) < 1e-3
    r = egm_cell.close_gripper("right", 10.0)
    assert r.outcome == "position" and r.opening < 0.001  # nothing between the fingers
    assert egm_cell.gripper_command()[1] == 0.0
    egm_cell.open_gripper("right", 0.015)
    # a probing close that a monitor stops half way: the fingers stay where they were stopped
    r = egm_cell.close_gripper("right", 10.0, speed=0.01,
                               monitor=lambda: "half" if egm_cell.gripper_opening()[1] < 0.008 else None)
    assert r.outcome == "stopped" and r.reason == "half" and 0.004 < r.opening < 0.008
    egm_cell.hold(0.2)
    assert abs(egm_cell.gripper_opening()[1] - r.opening) < 1e-3


def test_espresso_on_the_controller_io(egm_cell):
    egm_cell.espresso.pull_shot(4.0)
    t0 = egm_cell.time()
    while not egm_cell.espresso.shot_done():
        egm_cell.hold(0.1)
        assert egm_cell.time() - t0 < 5.0
    assert egm_cell.time() - t0 >= 4.0 / 8.0 - 0.05  # 8 ml/s


def test_camera_frame_finds_the_cup(egm_cell):
    rgbd = egm_cell.overhead_rgbd()
    sc = load_scenario(None)
    from lattebot.sim.scene import SceneConfig  # the bare workcell's cup (the test may look)

    det = perception.locate_cup_in(rgbd, SceneConfig().cup_geometry)
    cup = SceneConfig().cup
    assert np.hypot(det.position[0] - cup.x, det.position[1] - cup.y) < 0.005
    del sc


def test_unreachable_robot_is_refused_with_nothing_commanded():
    with pytest.raises(RobotUnreachable, match="Robot Web Services"):
        EgmCell(EgmCellConfig(link=LinkConfig(port_left=0, port_right=0, wait_timeout=1.0),
                              rws_url="http://127.0.0.1:9"))
