"""The force guard over EGM rides through the wrench kick of a held reference (issue 13): the
virtual YuMi stops talking for 20 ms in the middle of a descent at the cup approach's speed, holds
its reference, then steps to the one the sensor answers after the gap; the wrist feels a kick of
several newtons for a reading or two. The EGM cell's guard (``ft_transient_readings`` 2) lets the
descent finish; the in-process rule, a mean of three readings, would have stopped it (what ended
brews over EGM on a loaded machine)."""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.egm import link as L
from lattebot.egm.cell import EgmCell, EgmCellConfig
from lattebot.egm.link import LinkConfig
from lattebot.egm.virtual import VirtualYumiProcess
from lattebot.motion.joint_move import move_to_config
from lattebot.robot import yumi
from lattebot.robot.frames import table_to_body
from lattebot.sim import scene
from lattebot.task import grasping
from lattebot.task.skills import ft_world

#: The virtual YuMi's robot time (s) of the 20 ms stall.
STALL_AT = 12.0
DESCENT, SPEED = 0.04, 0.05  # m, m/s peak: the cup approach's
TOOL_DOWN = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])


def _tool_down(p_table: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = TOOL_DOWN, p_table
    return table_to_body(T)


@pytest.fixture(scope="module")
def stalling_cell():
    vy = VirtualYumiProcess(scenario=None, extra=["--stall-at", str(STALL_AT), "--stall-ms", "20"])
    cell = EgmCell(EgmCellConfig(link=LinkConfig(port_left=0, port_right=0, wait_timeout=120.0, pause_limit=1.0)), vy.start)
    yield cell
    cell.close()
    summary = vy.stop()
    vy.cleanup()
    assert summary["stalled_cycles"] == 5


def test_a_20_ms_stall_in_a_guarded_descent_is_ridden_through(stalling_cell):
    cell = stalling_cell
    cup = scene.SceneConfig().cup
    start = np.array([cup.x + scene.CupGeometry().handle_offset, cup.y, scene.CupGeometry().handle_height + 0.095])
    q = cell.measured_q()
    sols = yumi.arm("left").ik(_tool_down(start), np.deg2rad(-150), frame="tcp")
    q1 = q.copy()
    q1[:7] = sols[np.argmin(np.abs(sols - q[:7]).max(axis=1))]
    assert cell.execute(move_to_config(q, q1, speed=0.5, gripper=cell.gripper_command()), settle=0.1).completed
    duration = grasping.QUINTIC_PEAK * DESCENT / SPEED
    # the stall comes half way down, at the descent's peak speed
    wait = STALL_AT - duration / 2 - grasping.BASELINE_S - float(cell.row[L.CLOCK])
    assert wait > 0.2, "the virtual YuMi's clock ran past the planned stall before the descent"
    cell.hold(wait)
    guard = grasping.ForceGuard("left", *grasping.baseline_wrench(cell, "left"))
    in_process_rule = grasping.ForceGuard("left", *guard.base, transient_readings=0)
    felt = []

    def monitor(c, t):  # type: ignore[no-untyped-def]
        felt.append(float(np.linalg.norm(ft_world(c, "left").force - guard.base[0])))
        in_process_rule(c, t)
        return guard(c, t)

    r = grasping.move_tcp(cell, "left", _tool_down(start - [0, 0, DESCENT]), duration, cell.gripper_command(),
                          monitor=monitor)
    assert cell.ft_transient_readings == 2
    assert max(felt) > 2 * guard.force_limit  # the wrist did feel a kick
    assert r.completed, r.reason
    assert guard.tripped is None
    assert in_process_rule.tripped is not None  # a mean of three readings takes it for contact
