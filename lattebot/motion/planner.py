"""Collision-checked joint moves: plan with Ruckig, check every limit and the clearance, and detour
through a via point when the direct move would collide."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from lattebot.errors import LattebotError

from lattebot.motion.check import Violation, check
from lattebot.motion.collision import CollisionModel
from lattebot.motion.joint_move import PlanningError, move_through, move_to_config
from lattebot.motion.limits import JointLimits, default_limits
from lattebot.motion.trajectory import Trajectory, arm_slice
from lattebot.robot import yumi
from lattebot.robot.geometry import rot, rotation_log

#: Every how many 250 Hz samples the clearance is evaluated (every 20 ms).
COLLISION_STRIDE = 5


def _home() -> np.ndarray:
    return np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])


def via_candidates(q0: np.ndarray, q1: np.ndarray) -> list[np.ndarray]:
    """Via points to try, in order: each arm alone first, then both arms through home, then a raised
    midpoint (both shoulders lifted by 0.4 rad towards their upper limit)."""
    home = _home()
    out = []
    for side in ("left", "right"):
        v = q0.copy()
        v[arm_slice(side)] = q1[arm_slice(side)]
        out.append(v)
    out.append(home)
    mid = 0.5 * (q0 + q1)
    lim = default_limits()
    for side in ("left", "right"):
        j = arm_slice(side).start + 1  # ABB axis 2 of each arm
        mid[j] = min(lim.upper[j], mid[j] + 0.4)
    out.append(mid)
    return out


def plan_joint_move(q_start: np.ndarray, q_goal: np.ndarray, limits: JointLimits | None = None, speed: float = 1.0,
                    synchronize: bool = True, collisions: CollisionModel | None = None) -> Trajectory:
    """A joint move that passes the checker: limits and clearance. Tries the direct Ruckig move, then
    the via points of :func:`via_candidates` (stopping there). Raises :class:`PlanningError` with the
    first collision of the direct move if nothing works."""
    limits = limits or default_limits()
    cm = collisions or CollisionModel()
    q0, q1 = np.asarray(q_start, float), np.asarray(q_goal, float)
    direct = move_to_config(q0, q1, limits, speed, synchronize)
    problems = verify(direct, limits, cm)
    if not problems:
        return direct
    for via in via_candidates(q0, q1):
        try:
            traj = move_through(np.stack([q0, via, q1]), limits, speed, synchronize)
        except Exception:  # an infeasible via point: try the next one
            continue
        if not verify(traj, limits, cm):
            return traj
    raise PlanningError(f"the joint move collides and no via point avoids it: first problem {problems[0]}")


def verify(trajectory: Trajectory, limits: JointLimits | None = None,
           collisions: CollisionModel | None = None) -> list[Violation]:
    """Every limit violation and collision of a trajectory (the planner's own acceptance test)."""
    cm = collisions or CollisionModel()
    return check(trajectory, limits, collisions=lambda q: cm.check(q, stride=COLLISION_STRIDE))


#: Raised via points the detour tries, in order: each moving arm's TCP at the midpoint of its start
#: and goal, ``lift`` m above the higher of the two and ``pull`` m towards the body (-x) (m, m).
DETOUR_VIAS = ((0.10, 0.0), (0.10, 0.08), (0.18, 0.08), (0.18, 0.15), (0.10, -0.08), (0.25, 0.0))


@dataclass(frozen=True)
class JointPlan:
    """A checked joint move: the trajectory, and how it avoided a clash of the direct move (None: it
    did not need to; ``"raised"``: through a raised via point; ``"wide"``: out wide on each arm's side
    first) with the clash it avoided."""

    trajectory: Trajectory
    detour: str | None = None
    avoided: str = ""


def plan_clear_joint_move(q_start: np.ndarray, q_goal: np.ndarray, limits: JointLimits, speed: float,
                          collisions: CollisionModel, gripper: np.ndarray,
                          clear: Callable[[np.ndarray], object | None],
                          wide_via: Callable[[str, np.ndarray], np.ndarray | None] | None = None) -> JointPlan:
    """The joint planner with detours: :func:`plan_joint_move` (limits, capsule clearance, its own via
    points), then ``clear(q)`` (the world's path check: an object that says why, or None) on the
    result. On a clash, a move through one via point: the raised points of :data:`DETOUR_VIAS`, then
    ``wide_via(side, q_arm)`` per moving arm (a wide, high configuration, or None). Each candidate
    passes every check. Raises :class:`PlanningError` naming the first clash."""
    q0, q1 = np.asarray(q_start, float), np.asarray(q_goal, float)
    gripper = np.asarray(gripper, dtype=float)
    try:
        traj = plan_joint_move(q0, q1, limits, speed=speed, collisions=collisions)
    except PlanningError as exc:
        first = str(exc)
    else:
        traj = dataclasses.replace(traj, gripper=np.tile(gripper, (len(traj.t), 1)))
        clash = clear(traj.q)
        if clash is None:
            return JointPlan(traj)
        first = str(clash)

    def through(via: np.ndarray) -> Trajectory | None:
        try:
            t = move_through(np.stack([q0, via, q1]), limits, speed=speed)
        except LattebotError:
            return None
        t = dataclasses.replace(t, gripper=np.tile(gripper, (len(t.t), 1)))
        return t if not verify(t, collisions=collisions) and clear(t.q) is None else None

    moving = [s for s in ("left", "right") if np.abs(q1[arm_slice(s)] - q0[arm_slice(s)]).max() >= 1e-6]
    # The tool kept as it starts, then turned half way to its goal's orientation (a carried vessel
    # that must not tip on the way wants the second where the first swings the wrist past both ends).
    for (lift, pull), turn in [(v, 0.0) for v in DETOUR_VIAS] + [(v, 0.5) for v in DETOUR_VIAS]:
        via = q0.copy()
        try:
            for side in moving:
                sl = arm_slice(side)
                arm = yumi.arm(side)
                T0, T1 = arm.fk(q0[sl], frame="tcp"), arm.fk(q1[sl], frame="tcp")
                T = T0.copy()
                if turn:
                    w = rotation_log(T0[:3, :3].T @ T1[:3, :3])
                    angle = float(np.linalg.norm(w))
                    if angle > 1e-9:
                        T[:3, :3] = T0[:3, :3] @ rot(w / angle, turn * angle)
                T[:3, 3] = 0.5 * (T0[:3, 3] + T1[:3, 3])
                T[2, 3] = max(T0[2, 3], T1[2, 3]) + lift
                T[0, 3] -= pull
                via[sl] = arm.ik_nearest(T, 0.5 * (q0[sl] + q1[sl]), frame="tcp")
        except LattebotError:
            continue
        traj = through(via)
        if traj is not None:
            return JointPlan(traj, "raised", first)
    if wide_via is not None:
        via = q0.copy()
        for side in moving:
            v = wide_via(side, q0[arm_slice(side)])
            if v is None:
                break
            via[arm_slice(side)] = v
        else:
            traj = through(via)
            if traj is not None:
                return JointPlan(traj, "wide", first)
    raise PlanningError(f"{first} and no via point avoids it")
