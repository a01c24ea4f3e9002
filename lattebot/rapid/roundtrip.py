"""Checks of a parsed program against the plan it came from.

- :func:`round_trip`: each target's joints and TCP (ABB kinematics) against the plan at that
  target's time in the program's :func:`~lattebot.rapid.program.schedule`, and the printed
  precision that bounds them.
- :func:`replay_trajectory`: the program as the replay runs it, linear joint interpolation between
  targets with the ``\\T`` durations, waits held, both tasks on one clock; grippers as the
  SmartGripper moves (``g_MoveTo`` jumps to the opening, ``g_GripIn`` closes at 25 mm/s, then
  squeezes).
- :func:`deviation`: how far that replay leaves the plan (TCP, joints), for the stated tolerance.
- :func:`replay_checks`: the replay against the joint position and velocity limits and the
  workcell's clearance model (arms, body, table).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lattebot.motion.collision import CollisionModel
from lattebot.motion.limits import default_limits
from lattebot.motion.trajectory import Trajectory, arm_slice
from lattebot.rapid.program import ANGLE_DECIMALS, SIDE_OF_TASK, TASKS, Gripper, Program, schedule
from lattebot.robot import yumi

#: The SmartGripper's finger speed (m/s) the replay closes at.
GRIPPER_SPEED = 0.025


@dataclass(frozen=True)
class RoundTrip:
    """Largest difference of a target from the plan at its time: joint (deg) and TCP (m), both arms;
    the printed precision (deg); the number of targets compared; ``ok`` when every joint is within it."""

    max_joint_deg: float
    max_tcp_m: float
    precision_deg: float
    targets: int
    ok: bool


def round_trip(program: Program, plan: Trajectory) -> RoundTrip:
    """Parse-back check: every target (and the start pose) against the plan at the target's time."""
    sch = schedule(program)
    worst_j, worst_p, n = 0.0, 0.0, 0
    t0 = plan.t[0]
    for task in TASKS:
        side = SIDE_OF_TASK[task]
        sl = arm_slice(side)
        times = [0.0] + [m.end for m in sch.moves[task]]
        targets = [program.moves(task)[0].q()] + [m.move.q() for m in sch.moves[task]]
        qp = plan.at(t0 + np.array(times)).q[:, sl]
        qt = np.array(targets)
        arm = yumi.arm(side)
        dp = np.linalg.norm(arm.fk(qt, frame="tcp")[:, :3, 3] - arm.fk(qp, frame="tcp")[:, :3, 3], axis=1)
        worst_j = max(worst_j, float(np.rad2deg(np.abs(qt - qp)).max()))
        worst_p = max(worst_p, float(dp.max()))
        n += len(targets)
    precision = 0.5 * 10.0 ** -ANGLE_DECIMALS
    return RoundTrip(worst_j, worst_p, precision, n, worst_j <= precision * (1 + 1e-6) + 1e-9)


def replay_trajectory(program: Program, rate: float = 250.0) -> Trajectory:
    """Both tasks on the schedule's clock at ``rate`` Hz: joints linear between targets, grippers as
    the SmartGripper moves. Its time 0 is the start rendezvous."""
    sch = schedule(program)
    n = int(round(sch.total * rate)) + 1
    t = np.arange(n) / rate
    q = np.zeros((n, 14))
    grip = np.zeros((n, 2))
    for i, task in enumerate(TASKS):
        sl = arm_slice(SIDE_OF_TASK[task])
        start = program.moves(task)[0]
        knots_t, knots_q = [0.0], [start.q()]
        for m in sch.moves[task]:
            if m.start > knots_t[-1] + 1e-12:  # a wait: hold
                knots_t.append(m.start)
                knots_q.append(knots_q[-1])
            knots_t.append(m.end)
            knots_q.append(m.move.q())
        kt, kq = np.array(knots_t), np.array(knots_q)
        for j in range(7):
            q[:, sl.start + j] = np.interp(t, kt, kq[:, j])
        opening = next((g.position_mm * 1e-3 for g in program.tasks[task].body
                        if isinstance(g, Gripper) and g.position_mm is not None), 0.02)
        g = np.full(n, opening)
        for time, ins in sch.marks[task]:
            if not isinstance(ins, Gripper):
                continue
            k = int(round(time * rate))
            if ins.name == "g_MoveTo":
                g[k:] = ins.position_mm * 1e-3
            elif ins.name == "g_GripIn":
                g0 = g[k]
                g[k:] = np.maximum(0.0, g0 - GRIPPER_SPEED * (t[k:] - t[k]))
        grip[:, i] = g
    qd = np.gradient(q, t, axis=0) if n > 1 else np.zeros_like(q)
    return Trajectory(t, q, qd, np.zeros_like(q), grip)


@dataclass(frozen=True)
class Deviation:
    """Largest distance of the replay from the plan over the plan's samples: TCP (m) and joint (rad),
    and when (s)."""

    tcp: float
    joint: float
    tcp_at: float
    joint_at: float


def deviation(replay: Trajectory, plan: Trajectory) -> Deviation:
    """The replay (time from the start rendezvous) against the plan at the plan's own samples."""
    tp = plan.t - plan.t[0]
    r = replay.at(np.clip(tp, replay.t[0], replay.t[-1]))
    dj = np.abs(r.q - plan.q)
    dp = np.zeros(len(tp))
    for side in ("left", "right"):
        arm = yumi.arm(side)
        sl = arm_slice(side)
        a = arm.fk(r.q[:, sl], frame="tcp")[:, :3, 3]
        b = arm.fk(plan.q[:, sl], frame="tcp")[:, :3, 3]
        dp = np.maximum(dp, np.linalg.norm(a - b, axis=1))
    kj = int(np.argmax(dj.max(axis=1)))
    kp = int(np.argmax(dp))
    return Deviation(float(dp[kp]), float(dj[kj].max()), float(tp[kp]), float(tp[kj]))


@dataclass(frozen=True)
class ReplayCheck:
    """The replay against the limits and the clearance model: problems (empty: pass), the smallest
    clearance of the replay and of the plan (m) with their pairs, the fastest joint as a fraction of
    its velocity limit."""

    problems: list[str]
    clearance: float
    clearance_pair: str
    plan_clearance: float
    plan_clearance_pair: str
    peak_velocity_fraction: float


def replay_checks(replay: Trajectory, plan: Trajectory, stride: int = 5) -> ReplayCheck:
    """Joint position and velocity limits at every replay sample; clearance (arms against each other,
    the body and the table, no held objects) every ``stride`` samples, for the replay and the plan:
    the replay must not come closer than the plan does, less the tolerance's 1 mm, nor penetrate."""
    lim = default_limits()
    problems = []
    names = [n for s in ("left", "right") for n in yumi.arm(s).joint_names]
    bad = np.argwhere((replay.q < lim.lower - 1e-9) | (replay.q > lim.upper + 1e-9))
    if len(bad):
        k, j = bad[0]
        problems.append(f"the replay puts {names[j]} at {replay.q[k, j]:.5f} rad at t = {replay.t[k]:.3f} s, outside its limits")
    # the slope of each linear piece (the gradient's centred average at the knots is never larger)
    v = np.abs(np.diff(replay.q, axis=0)) / np.diff(replay.t)[:, None]
    frac = v / lim.velocity
    if frac.max() > 1 + 1e-6:
        k, j = np.unravel_index(int(np.argmax(frac)), frac.shape)
        problems.append(f"the replay moves {names[j]} at {v[k, j]:.3f} rad/s at t = {replay.t[k]:.3f} s, above its "
                        f"limit {lim.velocity[j]:.3f} rad/s")
    cm = CollisionModel(clearance=0.0)
    c_r, p_r = cm.min_clearance(replay.q[::stride])
    c_p, p_p = cm.min_clearance(plan.q[::stride])
    if c_r < min(0.0, c_p - 0.001):
        problems.append(f"the replay's clearance falls to {c_r * 1e3:.1f} mm ({p_r}); the plan keeps {c_p * 1e3:.1f} mm")
    return ReplayCheck(problems, c_r, p_r, c_p, p_p, float(frac.max()))
