"""The sensor's per-message logic without sockets: start checks, robot-clock pacing, the limit and
velocity guard, stale messages, safe stops and the hold at the end."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lattebot.egm.messages import RobotState
from lattebot.egm.streamer import Setpoint, StreamConfig, Streamer, TrajectorySource, refuse_trajectory
from lattebot.errors import JointLimitError
from lattebot.motion.joint_move import move_to_config
from lattebot.motion.limits import default_limits
from lattebot.motion.trajectory import SIDES, Trajectory, arm_slice
from lattebot.sim.scene import ready_qpos14

T = 0.004
LIM = default_limits()


@pytest.fixture(scope="module")
def traj() -> Trajectory:
    q0 = ready_qpos14()
    q1 = q0 + np.radians([20, -10, 15, 10, -20, 25, 30, -15, 10, -20, 10, 20, -25, 15])
    return move_to_config(q0, q1, speed=0.5)


def msg(side, k, q, motors=True, egm=True, clock=None):  # type: ignore[no-untyped-def]
    return RobotState(k, 4 * k, 100.0 + k * T if clock is None else clock, np.asarray(q)[arm_slice(side)], None,
                      motors, egm, True)


def start(streamer: Streamer, q14: np.ndarray, **kw):  # type: ignore[no-untyped-def]
    assert streamer.on_message("left", msg("left", 1, q14, **kw)) is None  # one arm is not enough
    return streamer.on_message("right", msg("right", 1, q14, **kw))


def test_starts_within_tolerance_and_paces_by_robot_clock(traj):
    s = Streamer(TrajectorySource(traj))
    q0 = traj.q[0] + np.radians(0.4)
    first = start(s, q0)
    assert s.phase == "streaming" and np.allclose(first.q, traj.q[0, 7:], atol=1e-12)
    # Feed back exactly what was commanded, with an irregular robot clock (a jittery network does
    # not matter: the plan is sampled at the robot's own time).
    rng = np.random.default_rng(0)
    clock, seq, last = 100.0 + T, {"left": 1, "right": 1}, {}
    q_fb = q0.copy()
    while s.phase == "streaming":
        clock += T * rng.choice([1, 1, 1, 2, 3])
        for side in SIDES:
            seq[side] += 1
            ref = s.on_message(side, msg(side, seq[side], q_fb, clock=clock))
            plan = traj.at(np.array([clock - (100.0 + T)])).q[0, arm_slice(side)]
            if s.phase == "streaming":
                assert np.degrees(np.abs(ref.q - plan).max()) < 0.01
            assert ref.seqno > last.get(side, 0)
            last[side] = ref.seqno
            q_fb[arm_slice(side)] = ref.q
    assert s.phase == "holding"
    end_ref = ref.q
    while s.phase == "holding":
        clock += T
        for side in SIDES:
            seq[side] += 1
            ref = s.on_message(side, msg(side, seq[side], q_fb, clock=clock))
            if side == "right":
                assert np.array_equal(ref.q, end_ref)
    assert s.phase == "done" and s.reason is None


@pytest.mark.parametrize("kind, expect", [("off", "0.6"), ("motors", "motors are off"), ("egm", "EGM is not running")])
def test_refuses_to_start(traj, kind, expect):
    s = Streamer(TrajectorySource(traj))
    q = traj.q[0].copy()
    if kind == "off":
        q[7 + 3] += np.radians(0.6)  # right arm, ABB axis 3
    ref = start(s, q, motors=kind != "motors", egm=kind != "egm")
    assert ref is None and s.phase == "refused" and expect in s.reason
    if kind == "off":
        assert "axis 3" in s.reason and "right arm" in s.reason
    # and it never commands anything afterwards
    assert s.on_message("left", msg("left", 2, traj.q[0])) is None


def test_stale_and_duplicate_messages_never_step_back(traj):
    s = Streamer(TrajectorySource(traj))
    start(s, traj.q[0])
    for k in range(2, 60):
        for side in SIDES:
            s.on_message(side, msg(side, k, traj.at(np.array([(k - 1) * T])).q[0]))
    newest = s.arms["right"].ref.copy()
    for late in (59, 30):  # a duplicate, then an old one arriving late
        ref = s.on_message("right", msg("right", late, traj.q[0]))
        assert np.array_equal(ref.q, newest)
    assert s.stale == 2


def test_motors_off_and_lag_are_safe_stops_that_hold(traj):
    for kind in ("motors", "lag"):
        s = Streamer(TrajectorySource(traj), StreamConfig(lag_bound_deg=2.0))
        start(s, traj.q[0])
        for k in range(2, 400):
            fb = traj.q[0] if kind == "lag" else traj.at(np.array([(k - 1) * T])).q[0]  # lag: arm never moves
            for side in SIDES:
                ref = s.on_message(side, msg(side, k, fb, motors=not (kind == "motors" and k == 100)))
            if s.finished:
                break
        assert s.phase == "stopped"
        assert ("motors went off" if kind == "motors" else "deg from every reference") in s.reason
        held = s.arms["right"].ref.copy()
        ref = s.on_message("right", msg("right", 1000, fb))
        assert np.array_equal(ref.q, held)


class Wild:
    """A source that commands anything: out of the limits, and far from one moment to the next."""

    def __init__(self, targets: np.ndarray) -> None:
        self.targets, self.k = targets, 0

    def __call__(self, t, feedback):  # type: ignore[no-untyped-def]
        if t == 0.0:
            return Setpoint(ready_qpos14(), np.zeros(14))
        self.k += 1
        return Setpoint(self.targets[self.k % len(self.targets)], np.full(14, 1e3))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.lists(st.floats(-20, 20), min_size=14, max_size=14), min_size=1, max_size=6),
       st.lists(st.integers(1, 5), min_size=40, max_size=40))
def test_guard_never_leaves_limits_or_exceeds_velocity(targets, steps):
    s = Streamer(Wild(np.array(targets)))
    q = ready_qpos14()
    start(s, q)
    prev = {side: q[arm_slice(side)] for side in SIDES}
    first = {"left": True, "right": False}  # the right arm's first reference came with the start
    clock = 100.0 + T
    for k, n in enumerate(steps, start=2):
        clock += n * T
        for side in SIDES:
            ref = s.on_message(side, msg(side, k, np.concatenate([prev["left"], prev["right"]]), clock=clock))
            if s.finished:
                return  # the feedback check may stop it; what was sent was still checked
            sl = arm_slice(side)
            assert np.all(ref.q >= LIM.lower[sl] - 1e-12) and np.all(ref.q <= LIM.upper[sl] + 1e-12)
            slack = np.radians(0.5) if first[side] else 0.0  # the start tolerance
            first[side] = False
            assert np.all(np.abs(ref.q - prev[side]) <= LIM.velocity[sl] * n * T + slack + 1e-12)
            assert np.all(np.abs(ref.qd) <= LIM.velocity[sl])
            prev[side] = ref.q


def test_trajectory_past_limits_is_refused_before_start(traj):
    q = traj.q.copy()
    q[len(q) // 2, 3] = LIM.upper[3] + 0.1
    with pytest.raises(JointLimitError, match="refused before start"):
        refuse_trajectory(Trajectory(traj.t, q, traj.qd, traj.qdd, traj.gripper))
    fast = Trajectory(traj.t, traj.q, traj.qd * 20, traj.qdd, traj.gripper)
    with pytest.raises(JointLimitError, match="velocity"):
        refuse_trajectory(fast)
    refuse_trajectory(traj)
