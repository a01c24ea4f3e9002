"""Both ends over loopback: the sensor (lattebot.egm) streaming to the virtual YuMi (the MuJoCo
workcell as an EGM controller), on ports the OS picks. Protocol behaviour, not speed: the plan
reproduced, sequence numbers, refusals, safe stops, faults ridden through, never a jump."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from egm_helpers import cell, host_stalled, traj  # noqa: F401 (fixtures)

from lattebot.egm.sensor import EgmSensorServer, SensorConfig
from lattebot.egm.streamer import StreamConfig, Streamer, TrajectorySource
from lattebot.motion.trajectory import SIDES
from lattebot.sim.virtual_yumi import Faults, VirtualYumi, VirtualYumiConfig

#: A measured per-cycle joint step above this many velocity limits x 4 ms would be a jump. The
#: servos overshoot the velocity-limited command a little when a late answer makes the reference
#: catch up; a jump is many times the limit.
NO_JUMP = 1.5


def stream(cell, traj, faults=Faults(), start_q=None, config=StreamConfig(hold_s=0.1), retry=2):  # type: ignore[no-untyped-def]
    cell.reset()
    server = EgmSensorServer(Streamer(TrajectorySource(traj), config),
                             SensorConfig(port_left=0, port_right=0, wait_timeout=30.0))
    out: dict = {}
    thread = threading.Thread(target=lambda: out.update(report=server.run()), daemon=True)
    thread.start()
    vy = VirtualYumi(cell, VirtualYumiConfig(port_left=server.ports["left"], port_right=server.ports["right"],
                                             idle_exit=0.25, wait_exit=1.0, duration=traj.duration + 2.0,
                                             faults=faults),
                     start_q=traj.q[0] if start_q is None else start_q)
    result = vy.run()
    thread.join(10.0)
    assert not thread.is_alive()
    report = out["report"]
    if retry and host_stalled(report["reason"], result, faults):
        return stream(cell, traj, faults, start_q, config, retry - 1)
    return report, result, server


def plan_error_deg(server, traj) -> float:
    """Worst difference between what the sensor sent for robot time t and the plan at t."""
    worst = 0.0
    for side, _, t, _, _, _, ref, held in server.rows:
        if t <= traj.duration and not held:
            s = slice(0, 7) if side == "left" else slice(7, 14)
            worst = max(worst, float(np.abs(ref - traj.at(np.array([traj.t[0] + t])).q[0, s]).max()))
    return float(np.degrees(worst))


def test_nominal_stream_reproduces_the_plan(cell, traj):
    report, result, server = stream(cell, traj)
    assert report["phase"] == "done", report["reason"]
    assert plan_error_deg(server, traj) < 0.01
    for side in SIDES:
        seq = [r[3] for r in server.rows if r[0] == side]
        assert len(seq) > 0.9 * traj.duration * 250 and np.all(np.diff(seq) > 0)
    assert result.references_outside_limits == 0
    # the virtual YuMi ends at the plan's last sample
    assert np.degrees(np.abs(result.q[-1] - traj.q[-1]).max()) < 0.5
    assert result.max_step_ratio() < NO_JUMP


@pytest.mark.parametrize("kind", ["off_start", "motors_off"])
def test_refusal_commands_nothing(cell, traj, kind):
    q = traj.q[0].copy()
    faults = Faults()
    if kind == "off_start":
        q[2] += np.radians(1.0)  # left arm, ABB axis 7
    else:
        faults = Faults(motors_off_at=0.0)
    report, result, _ = stream(cell, traj, faults, start_q=q)
    assert report["phase"] == "refused"
    assert ("axis 7" in report["reason"]) if kind == "off_start" else ("motors are off" in report["reason"])
    assert result.received == 0  # not a single reference went out


def test_lost_link_is_a_safe_stop(cell, traj):
    report, result, server = stream(cell, traj, Faults(cut_at=0.4))
    assert report["phase"] == "stopped" and "no EgmRobot message for" in report["reason"]
    assert report["robot_time_s"] < 0.45
    assert result.max_step_ratio() < NO_JUMP


@pytest.mark.parametrize("faults", [
    Faults(drop=0.10, seed=1),
    Faults(drop=0.01, reorder=0.05, duplicate=0.05, seed=2),
    Faults(stall_at=0.3, stall_s=0.02),
], ids=["drop10", "drop1-reorder-duplicate", "stall20ms"])
def test_short_gaps_are_ridden_through(cell, traj, faults):
    report, result, server = stream(cell, traj, faults)
    assert report["phase"] == "done", report["reason"]
    assert plan_error_deg(server, traj) < 0.01
    if faults.reorder:
        assert report["stale_or_duplicate_messages"] > 0
    assert result.references_outside_limits == 0
    assert result.max_step_ratio() < NO_JUMP
    assert np.degrees(np.abs(result.q[-1] - traj.q[-1]).max()) < 0.5


@pytest.mark.parametrize("kind, faults, expect", [
    ("motors", Faults(motors_off_at=0.4), "motors went off"),
    ("stuck", Faults(stuck_at=0.4), "deg from every reference"),
    ("malformed", Faults(garbage_at=0.4), "malformed message"),
])
def test_faults_end_in_a_held_safe_stop(cell, traj, kind, faults, expect):
    report, result, server = stream(cell, traj, faults)
    assert report["phase"] == "stopped" and expect in report["reason"]
    assert result.max_step_ratio() < NO_JUMP
    # from the stop on, every answer repeats the last commanded reference of its arm
    first = next(i for i, r in enumerate(server.rows) if r[7])
    after = server.rows[first:]
    assert after and all(r[7] for r in after)
    for side in SIDES:
        refs = [r[6] for r in after if r[0] == side]
        assert all(np.array_equal(x, refs[0]) for x in refs)


def test_a_collision_trips_the_virtual_yumis_motion_supervision(cell):
    """An arm driven into the table: the virtual YuMi stops it where it is and ends EGM, as YuMi's
    collision detection does, and says what touched what; the sensor stops safely."""
    from lattebot.motion.joint_move import move_to_config
    from lattebot.robot import yumi
    from lattebot.robot.frames import BODY_ABOVE_TABLE
    from lattebot.sim import scene

    q0 = scene.ready_qpos14()
    arm = yumi.arm("right")
    T = arm.fk(q0[7:], frame="tcp")
    T[2, 3] = -BODY_ABOVE_TABLE - 0.04  # straight down from the ready pose, 4 cm into the table
    q_in = arm.ik_nearest(T, q0[7:], frame="tcp")
    start = q0
    dive = move_to_config(start, np.concatenate([q0[:7], q_in]), speed=0.3)
    report, result, _ = stream(cell, dive, start_q=start)
    assert result.supervision is not None, "the arm went through the table"
    assert result.supervision["touched"] == "table" and result.supervision["force_n"] > 15.0
    assert result.supervision["robot_body"].endswith("_r")
    assert report["phase"] == "stopped" and "EGM stopped running" in report["reason"]
    assert result.max_step_ratio() < NO_JUMP
    # stopped where it met the table, not at the plan's end under it
    assert np.degrees(np.abs(result.q[-1, 7:] - q_in).max()) > 1.0
