"""The approach's force guard rides through a wrench kick of one or two cycles and trips on a
persistent force of the same size (issue 13: over EGM a controller that missed an answer holds the
previous reference one cycle, then steps twice as far, and the wrist feels a 3-7 N kick for about
two readings; the EGM cell declares such transients, ``ft_transient_readings``). The force is a
real one: pushed on the gripper in the workcell, felt through the physics by the wrist F/T sensor.
In-process, where the servos make no such kicks, a push of two readings still trips the guard."""

import mujoco
import numpy as np
import pytest

from sim_moves import joint_move, tool_down
from lattebot.egm.cell import FT_TRANSIENT_READINGS
from lattebot.robot import yumi
from lattebot.sim import grasp, run, scene
from lattebot.sim.cell import MujocoCell
from lattebot.task import grasping, skills

EXPECTED = scene.SceneConfig().cup
START = np.array([EXPECTED.x + scene.CupGeometry().handle_offset, EXPECTED.y, scene.CupGeometry().handle_height + 0.095])
#: The pushed force (N): sideways, larger than the guard's 3 N and the size of the kicks seen over EGM.
PUSH = np.array([5.0, 0.0, 0.0])


def _cell_above_the_cup():
    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    q = cell.arm_q()
    sols = yumi.arm("left").ik(tool_down(START), np.deg2rad(-150), frame="tcp")
    q1 = q.copy()
    q1[:7] = sols[np.argmin(np.abs(sols - q[:7]).max(axis=1))]
    assert run.execute(cell, joint_move(q, q1, 0.5), start="measured").completed
    grasp.open_gripper(cell, "left", 0.025)
    return cell


def _descend_with_push(cycles: int | None, transient: int | None = FT_TRANSIENT_READINGS):
    """A 4 cm descent in free air at the approach's speed under the guard; from the 60th reading on
    the gripper is pushed with PUSH for ``cycles`` periods (None: for good); the guard rides through
    transients of ``transient`` readings (None: the cell's). The guard, the line and every reading's
    force change from the guard's baseline (N, yumi_body axes)."""
    cell = _cell_above_the_cup()
    mc = MujocoCell(cell)
    body = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_BODY, "gripper_l_base")
    guard = grasping.ForceGuard("left", *grasping.baseline_wrench(mc, "left"), transient_readings=transient)
    calls = {"n": 0}
    felt = []

    def monitor(c, t):  # the guard reads first; the push acts over the periods after this call
        why = guard(c, t)
        felt.append(skills.ft_world(c, "left").force - guard.base[0])
        calls["n"] += 1
        on = calls["n"] >= 60 and (cycles is None or calls["n"] < 60 + cycles)
        cell.data.xfrc_applied[body, :3] = PUSH if on else 0.0
        if calls["n"] == 60:
            guard.pushed_at = t
        return why

    T = tool_down(START - [0, 0, 0.04])
    r = grasping.move_tcp(mc, "left", T, grasping.QUINTIC_PEAK * 0.04 / 0.05, [0.025, 0.025], monitor=monitor)
    cell.data.xfrc_applied[body] = 0.0
    return guard, r, np.array(felt)


@pytest.fixture(scope="module")
def two_cycle_kick():
    return _descend_with_push(2)


def test_a_two_cycle_kick_is_ridden_through(two_cycle_kick):
    guard, r, felt = two_cycle_kick
    assert r.completed, r.reason
    assert guard.tripped is None and guard.peak < guard.force_limit
    kick = np.linalg.norm(felt, axis=1)
    assert np.sum(kick > guard.force_limit) == 2  # the wrist did feel it, for two readings


def test_the_same_force_persisting_trips_the_guard():
    guard, r, _ = _descend_with_push(None)
    assert not r.completed and "abnormal force" in r.reason
    dF, _, t = guard.tripped
    assert guard.force_limit < np.linalg.norm(dF) < np.linalg.norm(PUSH) + 0.5
    assert dF @ PUSH > 0.95 * np.linalg.norm(dF) * np.linalg.norm(PUSH)  # felt along the push
    assert t - guard.pushed_at == pytest.approx(0.016, abs=0.005)  # the push's 4th reading


def test_in_process_the_same_two_cycle_push_trips_the_guard_as_before():
    """The in-process cell declares no transients: its guard keeps the mean of three readings, which
    the two-cycle push exceeds (what made the brew over EGM stop on its approaches)."""
    assert MujocoCell(scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))).ft_transient_readings == 0
    guard, r, felt = _descend_with_push(2, transient=None)
    assert not r.completed and "abnormal force" in r.reason
    mean3 = np.linalg.norm((felt[:-2] + felt[1:-1] + felt[2:]) / 3, axis=1)
    assert mean3.max() > guard.force_limit


def test_settled_mean_ignores_a_transient_of_n_readings_either_way():
    base = np.zeros((7, 3))
    kick = base.copy()
    kick[3], kick[4] = [0, 0, -40.0], [0, 0, 60.0]  # one reading down, one up (the EGM kick's shape)
    assert np.allclose(grasping.settled_mean(kick, 2), 0.0)
    kick[2] = [0, 0, 50.0]  # two up, one down: still not
    assert np.allclose(grasping.settled_mean(kick, 2), 0.0)
    kick[5] = [0, 0, 50.0]  # three readings one way do move it
    assert grasping.settled_mean(kick, 2)[2] > 0
    step = base.copy()
    step[4:] = [4.0, 0, 0]  # a force that stays: three readings of seven move the middle three
    assert np.linalg.norm(grasping.settled_mean(step, 2)) == pytest.approx(4.0 / 3)
    assert np.allclose(grasping.settled_mean(step, 0), step.mean(axis=0))
