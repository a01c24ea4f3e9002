"""Grasping on a :class:`~lattebot.task.cell.Cell`: force-guarded approach, re-centring grasp on an
uneven grip, slip watch, and the force-guarded set-down.

- :class:`ForceGuard`: a per-setpoint monitor that stops a motion on an abnormal wrist force.
- :func:`guarded_approach`: descend onto a grasp pose under the guard; on a stop back off, re-aim
  over the contact (located from the wrench) or raise the goal, and try again.
- :func:`probe_close` / :func:`centred_grasp`: an uneven grip (one finger touching first, felt by the
  F/T sensor as a push across the jaws) gives the object's offset; release, re-centre, re-grasp.
- :class:`SlipMonitor`: the fingers closing further than the grasp opening is slip.
- :func:`guarded_descent`: a slow line that decelerates to rest within the joint limits when the
  wrist feels the table (:class:`lattebot.motion.stops.GuardedLine`).

Poses in yumi_body (m) unless named ``_table``; forces in N in yumi_body axes; openings per finger.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from lattebot.errors import InputError, LattebotError
from lattebot.motion.cartesian import timed_line
from lattebot.motion.joint_move import PlanningError
from lattebot.motion.stops import GuardedLine
from lattebot.motion.trajectory import arm_slice
from lattebot.robot import yumi
from lattebot.robot.description import load_description
from lattebot.task.cell import FINGER_SPEED, MAX_OPENING, Cell, MotionResult, arm_index
from lattebot.robot.description import PAYLOAD_LIMIT, SMART_GRIPPER_COG, SMART_GRIPPER_MASS
from lattebot.task.skills import GRAVITY, PLANNING_LIMITS, StepFailed, ft_world, hold_and_read, payload_kg, tcp_pose

#: A probing close's finger speed (m/s), and its timeout (s).
PROBE_SPEED = 0.01
PROBE_TIMEOUT_S = 3.0
#: Finger force (N) without a sideways push that makes a probe's touch "even".
EVEN_FORCE = 2.0
#: Smallest sideways push (N) that counts as an uneven touch (raised to six standard deviations of
#: the mean of three readings for a noisier sensor).
TOUCH_FORCE_MIN = 0.3
#: A probe that closes to this opening (m) found nothing.
EMPTY_OPENING = 0.0005
#: Still time (s) over which a baseline wrench is averaged before a guarded motion or a probe.
BASELINE_S = 0.06
#: Hold after each grasp line (s): the guard and the next probe see a still arm.
LINE_SETTLE_S = 0.05
#: Time (s) of the short re-centring and back-off lines.
SHORT_LINE_S = 0.6
#: A quintic line's peak speed is this many times its mean speed; an approach's lines last at least
#: MIN_LINE_S and move above the goal at ABOVE_SPEED (m/s peak).
QUINTIC_PEAK = 1.875
MIN_LINE_S = 0.4
ABOVE_SPEED = 0.1
#: The longest wrist-reading transient (readings) a guard is asked to ride through.
MAX_TRANSIENT_READINGS = 5


def closing_axis(cell: Cell, side: str) -> np.ndarray:
    """Unit vector (yumi_body axes) from the gripper's centre towards its first finger: that finger
    opens along it, its twin the opposite way. From the description's finger joint and the
    controller's flange pose."""
    a = cell.flange_pose(side)[:3, :3] @ _finger_axis(side)
    return a / np.linalg.norm(a)


@lru_cache(maxsize=2)
def _finger_axis(side: str) -> np.ndarray:
    j = load_description().arm(side).fingers[0]
    return j.origin[:3, :3] @ j.axis


def _flange_position(cell: Cell, side: str) -> np.ndarray:
    return yumi.arm(side).fk(cell.measured_q()[arm_slice(side)], frame="flange")[:3, 3]


def contact_offset(cell: Cell, side: str, dF: np.ndarray, dtau: np.ndarray) -> np.ndarray:
    """Where a single contact force met the tool, from the wrench it added at the flange (``dF`` N,
    ``dtau`` N m about the flange, yumi_body axes): the offset (3,) m of its line of action from the
    TCP, perpendicular to the force (tau = r x F gives r up to the line)."""
    n2 = float(dF @ dF)
    if n2 < 1e-6:
        raise InputError("no contact force to locate")
    r = np.cross(dF, dtau) / n2  # flange -> nearest point of the line of action
    d = _flange_position(cell, side) + r - tcp_pose(cell, side)[:3, 3]
    n = dF / np.sqrt(n2)
    return d - (d @ n) * n


def settled_mean(readings: list[np.ndarray], transient: int) -> np.ndarray:
    """Per axis, the mean of ``readings`` (K, ...) with the ``transient`` largest and smallest left
    out (fewer while K < 3 + 2 ``transient``): with ``transient`` = 0 the plain mean; over 3 + 2 n
    readings the mean of the middle three, which a transient of at most n readings either way
    cannot move."""
    a = np.asarray(readings, dtype=float)
    n = min(transient, (len(a) - 1) // 2)
    if n == 0:
        return np.mean(a, axis=0)
    return np.sort(a, axis=0)[n:len(a) - n].mean(axis=0)


class ForceGuard:
    """A motion monitor: stops the motion when the flange force (yumi_body axes) departs from
    ``base_force`` by more than ``force_limit`` N: a finger landing on a rim or the table. The force
    change is the mean of three readings, or, where the cell's wrist readings have transients of up
    to n readings (``cell.ft_transient_readings``, or ``transient_readings``), the
    :func:`settled_mean` of the last 3 + 2 n: a kick of n readings never trips it, a force that
    persists trips it n readings later. Keeps the wrench change at the stop (``tripped``: force,
    torque, time) and the largest force change seen (``peak``, N)."""

    def __init__(self, side: str, base_force: np.ndarray, base_torque: np.ndarray, force_limit: float = 3.0,
                 transient_readings: int | None = None) -> None:
        arm_index(side)
        if not force_limit > 0:
            raise InputError("force guard limit must be positive (N)")
        if transient_readings is not None and not 0 <= transient_readings <= MAX_TRANSIENT_READINGS:
            raise InputError(f"force guard transient must be 0..{MAX_TRANSIENT_READINGS} readings, "
                             f"got {transient_readings}")
        self.side = side
        self.base = (np.asarray(base_force, dtype=float), np.asarray(base_torque, dtype=float))
        self.force_limit = force_limit
        self.transient_readings = transient_readings
        self._recent: list[tuple[np.ndarray, np.ndarray]] = []
        self.tripped: tuple[np.ndarray, np.ndarray, float] | None = None
        self.peak = 0.0

    def __call__(self, cell: Cell, t: float) -> str | None:
        n = cell.ft_transient_readings if self.transient_readings is None else self.transient_readings
        w = ft_world(cell, self.side)
        self._recent = [*self._recent[-2 - 2 * n:], (w.force - self.base[0], w.torque - self.base[1])]
        dF = settled_mean([r[0] for r in self._recent], n)
        self.peak = max(self.peak, float(np.linalg.norm(dF)))
        if self.tripped is None and len(self._recent) == 3 + 2 * n and np.linalg.norm(dF) > self.force_limit:
            self.tripped = (dF, settled_mean([r[1] for r in self._recent], n), t)
            return f"abnormal force: {np.linalg.norm(dF):.1f} N on the {self.side} F/T sensor"
        return None


class SlipMonitor:
    """A motion monitor for a held object: flags slip (``slip_time``: when) when the gripper's
    opening shrinks by more than ``closing`` (m) from where the grasp closed (the object slid out
    from between the fingers), or, given the held ``payload_kg``, when the wrist feels less than
    ``1 - lost_fraction`` of it (mean of three readings, or the :func:`settled_mean` of 3 + 2 n where
    the cell's readings have transients of n, as :class:`ForceGuard`; a weak grip whose fingers
    barely move)."""

    def __init__(self, side: str, grasp_opening: float, closing: float = 0.0015, payload_kg: float | None = None,
                 lost_fraction: float = 0.5) -> None:
        self.i = arm_index(side)
        self.side = side
        self.grasp_opening = grasp_opening
        self.closing = closing
        self.payload_kg, self.lost_fraction = payload_kg, lost_fraction
        self._loads: list[float] = []
        self.slip_time: float | None = None

    def __call__(self, cell: Cell, t: float) -> None:
        if self.slip_time is not None:
            return
        if cell.gripper_opening()[self.i] < self.grasp_opening - self.closing:
            self.slip_time = t
        elif self.payload_kg is not None:
            n = cell.ft_transient_readings
            load = -ft_world(cell, self.side).force[2] / GRAVITY - SMART_GRIPPER_MASS
            self._loads = [*self._loads[-2 - 2 * n:], load]
            if len(self._loads) == 3 + 2 * n and settled_mean(self._loads, n) < (1.0 - self.lost_fraction) * self.payload_kg:
                self.slip_time = t

    @property
    def slipped(self) -> bool:
        return self.slip_time is not None


def _with_side(cell: Cell, side: str, opening: float) -> np.ndarray:
    g = cell.gripper_command()
    g[arm_index(side)] = opening
    return g


#: A check of a planned joint path before it moves: ``check(q, what)`` raises when the path (N, 14)
#: touches or comes too close to something (:func:`lattebot.task.skills.check_path`).
PathCheck = Callable[[np.ndarray, str], None]


def move_tcp(cell: Cell, side: str, T_goal: np.ndarray, duration: float, gripper: np.ndarray,
             monitor=None, check: PathCheck | None = None, what: str = "a grasp line") -> MotionResult:  # type: ignore[no-untyped-def]
    """A short straight TCP line (:func:`lattebot.motion.cartesian.timed_line`) from the measured
    joints, checked by ``check`` before it moves, executed, then LINE_SETTLE_S still."""
    traj = timed_line(side, cell.measured_q(), T_goal, duration, gripper, cell.rate)
    if check is not None:
        check(traj.q, what)
    return cell.execute(traj, monitor, settle=LINE_SETTLE_S)


def baseline_wrench(cell: Cell, side: str, duration: float = BASELINE_S) -> tuple[np.ndarray, np.ndarray]:
    """Mean force and torque (yumi_body axes) over ``duration`` s at rest."""
    F: list[np.ndarray] = []
    tau: list[np.ndarray] = []
    # Force and torque come from two readings (as the guard's baseline always has).
    cell.hold(duration, each=lambda: (F.append(ft_world(cell, side).force), tau.append(ft_world(cell, side).torque))
              and None)
    return np.mean(F, axis=0), np.mean(tau, axis=0)


@dataclass(frozen=True)
class Touch:
    """How a probing close ended: ``"uneven"`` (one finger touched first: the sensor felt the push
    across the jaws), ``"even"`` (the grip force rose with no sideways push) or ``"empty"``; the
    ``opening`` (m per finger) where it stopped, the sideways force ``lateral`` (N along ``axis``,
    positive: the object is on the first finger's side), the finger force ``grip`` (N)."""

    outcome: str
    opening: float
    lateral: float
    grip: float
    axis: np.ndarray

    def offset(self, width: float) -> float:
        """The object's centre along the closing axis from the gripper centre (m) for an object
        ``width`` m across. Zero for an even touch; NaN when nothing was touched."""
        if self.outcome == "empty":
            return float("nan")
        if self.outcome == "even":
            return 0.0
        return float(np.sign(self.lateral) * max(0.0, self.opening - width / 2))


def probe_close(cell: Cell, side: str, speed: float = PROBE_SPEED, touch_force: float | None = None,
                even_force: float = EVEN_FORCE, until_opening: float = EMPTY_OPENING,
                timeout: float = PROBE_TIMEOUT_S) -> Touch:
    """Close one gripper slowly, arms still, and stop the fingers at the first touch (see
    :class:`Touch`): the sideways push is the mean of three readings against a baseline taken
    before closing, above ``touch_force`` N."""
    i = arm_index(side)
    if not 0 < speed <= FINGER_SPEED:
        raise InputError(f"probe speed must be in (0, {FINGER_SPEED}] m/s, got {speed}")
    if touch_force is None:
        touch_force = max(TOUCH_FORCE_MIN, 6.0 * cell.ft_force_noise / np.sqrt(3.0))
    if not (touch_force > 0 and even_force > 0):
        raise InputError("touch and even-grip forces must be positive (N)")
    axis = closing_axis(cell, side)
    samples: list[np.ndarray] = []
    cell.hold(BASELINE_S, each=lambda: samples.append(ft_world(cell, side).force) and None)
    base = np.mean(samples, axis=0)
    state = {"recent": [], "lateral": 0.0, "grip": 0.0}

    def touched() -> str | None:
        recent = [*state["recent"][-2:], float((ft_world(cell, side).force - base) @ axis)]
        state["recent"] = recent
        state["lateral"] = lateral = float(np.mean(recent))
        state["grip"] = grip = cell.gripper_force(side)
        opening = float(cell.gripper_opening()[i])
        if len(recent) == 3 and abs(lateral) >= touch_force:
            return "uneven"
        if grip >= even_force:
            return "even"
        if opening <= until_opening:
            return "empty"
        return None

    try:
        r = cell.close_gripper(side, cell.max_grip_force, speed=speed, timeout=timeout, monitor=touched)
    except LattebotError:
        raise LattebotError(f"{side} gripper probe did not end within {timeout} s") from None
    return Touch(r.reason or "empty", r.opening, state["lateral"], state["grip"], axis)


@dataclass(frozen=True)
class CentredGrasp:
    """A re-centring grasp: every probe, the object's offsets (m) estimated at each, how many times
    the gripper was re-centred, whether the last probe was within tolerance, the final close."""

    touches: tuple[Touch, ...]
    offsets: tuple[float, ...]
    corrections: int
    centred: bool
    close: object | None

    @property
    def off_centre(self) -> bool:
        return self.corrections > 0 or not self.centred


def centred_grasp(cell: Cell, side: str, width: float, force: float | None = None, tolerance: float = 0.003,
                  max_corrections: int = 2, move_time: float = SHORT_LINE_S,
                  check: PathCheck | None = None) -> CentredGrasp:
    """Grasp an object ``width`` m across the jaws, re-centring the gripper on an uneven grip (at
    most ``max_corrections`` times, within ``tolerance`` m), then close with ``force`` (N, default
    the gripper's largest). Nothing touched: no close, ``close`` is None. ``check``: every re-centring
    line's (:func:`move_tcp`)."""
    arm_index(side)
    if not 0 < width < 0.05:
        raise InputError(f"object width across the jaws must be in (0, 0.05) m, got {width}")
    if not (tolerance > 0 and max_corrections >= 0 and move_time > 0):
        raise InputError("tolerance and move time must be positive, max_corrections >= 0")
    force = cell.max_grip_force if force is None else force
    touches: list[Touch] = []
    offsets: list[float] = []
    corrections = 0
    while True:
        touch = probe_close(cell, side)
        touches.append(touch)
        if touch.outcome == "empty":
            return CentredGrasp(tuple(touches), tuple(offsets), corrections, False, None)
        e = touch.offset(width)
        offsets.append(e)
        if abs(e) <= tolerance or corrections >= max_corrections:
            break
        cell.open_gripper(side, MAX_OPENING)
        T = tcp_pose(cell, side)
        T[:3, 3] += e * touch.axis
        r = move_tcp(cell, side, T, move_time, _with_side(cell, side, MAX_OPENING), check=check,
                     what=f"re-centring the {side} gripper")
        if not r.completed:
            raise LattebotError(f"re-centring the {side} gripper failed: {r.reason}")
        corrections += 1
    closed = cell.close_gripper(side, force)
    return CentredGrasp(tuple(touches), tuple(offsets), corrections, abs(offsets[-1]) <= tolerance, closed)


@dataclass(frozen=True)
class ApproachAttempt:
    """One try of a guarded approach: its goal (4, 4), whether it got there, why it stopped, where
    the contact was (offset from the TCP, m, or None), the change made for the next try
    (``"re-aim"`` over the contact, ``"raise"`` the goal, or None) and the peak force change (N)."""

    goal: np.ndarray
    reached: bool
    reason: str | None
    contact: np.ndarray | None
    change: str | None
    peak_force: float


@dataclass(frozen=True)
class ApproachResult:
    reached: bool
    attempts: tuple[ApproachAttempt, ...]
    goal: np.ndarray


def guarded_approach(cell: Cell, side: str, T_goal: np.ndarray, clearance: float = 0.05, force_limit: float = 3.0,
                     speed: float = 0.05, backoff: float = 0.03, raise_by: float = 0.02, aim_threshold: float = 0.008,
                     max_attempts: int = 3, check: PathCheck | None = None) -> ApproachResult:
    """Descend onto a grasp pose ``T_goal`` (yumi_body, gripper open) from ``clearance`` m above it at
    ``speed`` m/s peak under a :class:`ForceGuard`. On a stop the gripper backs off ``backoff`` m; a
    contact more than ``aim_threshold`` m off the gripper axis along the closing axis was a finger
    landing on the object (re-aim over it), otherwise the goal was too low (raise it ``raise_by``).
    ``check`` sees every line before it moves (:func:`move_tcp`): a descent that would end touching
    something but the object is refused above it."""
    i = arm_index(side)
    if not (clearance > 0 and speed > 0 and backoff > 0 and raise_by > 0 and aim_threshold > 0):
        raise InputError("clearance, speed, backoff, raise and aim threshold must be positive")
    if not 1 <= max_attempts <= 5:
        raise InputError(f"max_attempts must be 1..5, got {max_attempts}")
    up = np.array([0.0, 0.0, 1.0])
    goal = np.asarray(T_goal, dtype=float).copy()
    opening = float(cell.gripper_command()[i])
    attempts: list[ApproachAttempt] = []

    def shifted(T: np.ndarray, dp: np.ndarray) -> np.ndarray:
        T = T.copy()
        T[:3, 3] += dp
        return T

    for _ in range(max_attempts):
        tried = goal
        above = shifted(goal, clearance * up)
        dist = float(np.linalg.norm(above[:3, 3] - tcp_pose(cell, side)[:3, 3]))
        if dist > 1e-4:
            r = move_tcp(cell, side, above, max(MIN_LINE_S, QUINTIC_PEAK * dist / ABOVE_SPEED), _with_side(cell, side, opening),
                         check=check, what="moving above the approach goal")
            if not r.completed:
                raise LattebotError(f"moving above the approach goal failed: {r.reason}")
        guard = ForceGuard(side, *baseline_wrench(cell, side), force_limit)
        r = move_tcp(cell, side, goal, max(MIN_LINE_S, QUINTIC_PEAK * clearance / speed), _with_side(cell, side, opening),
                     monitor=guard, check=check, what="the approach")
        if r.completed:
            attempts.append(ApproachAttempt(tried, True, None, None, None, guard.peak))
            return ApproachResult(True, tuple(attempts), goal)
        if not r.stable:
            raise LattebotError(f"the approach went unstable: {r.reason}")
        contact, change = None, "raise"
        if guard.tripped is not None:
            contact = contact_offset(cell, side, guard.tripped[0], guard.tripped[1])
            axis = closing_axis(cell, side)
            along = float(contact @ axis)
            if abs(along) > aim_threshold:
                change = "re-aim"
                goal = shifted(goal, along * axis)
        if change == "raise":
            goal = shifted(goal, raise_by * up)
        attempts.append(ApproachAttempt(tried, False, r.reason, contact, change, guard.peak))
        rb = move_tcp(cell, side, shifted(tcp_pose(cell, side), backoff * up), SHORT_LINE_S,
                      _with_side(cell, side, opening), check=check, what="backing off")
        if not rb.completed:
            raise LattebotError(f"backing off after an abnormal force failed: {rb.reason}")
    return ApproachResult(False, tuple(attempts), goal)


def guarded_descent(cell: Cell, side: str, T_goal: np.ndarray, guard: ForceGuard, speed: float, what: str,
                    slow_from: float = 0.0, slow_speed: float | None = None) -> bool:
    """A slow straight line of one TCP to ``T_goal`` (yumi_body) that comes to rest within the joint
    limits once ``guard`` feels contact, at ``speed`` m/s and over its last ``slow_from`` m at
    ``slow_speed`` m/s: the arm's servos are stiff, and in the workcell a cup touching down at 15 mm/s
    hits with about 20 N and ends pressed with 30 N, at 3 mm/s with about 3 N beyond its weight.
    Returns whether it touched. Raises StepFailed."""
    legs = [(np.asarray(T_goal, dtype=float), speed)]
    if slow_from > 0 and slow_speed is not None:
        T_slow = legs[0][0].copy()
        T_slow[2, 3] += slow_from
        above = tcp_pose(cell, side)[2, 3] - T_slow[2, 3]
        legs = [(T_slow, speed), (legs[0][0], slow_speed)] if above > 1e-4 else [(legs[0][0], slow_speed)]
    return any(_guarded_line(cell, side, T, guard, v, what) for T, v in legs)


def _guarded_line(cell: Cell, side: str, T_goal: np.ndarray, guard: ForceGuard, speed: float, what: str) -> bool:
    """One leg of :func:`guarded_descent`: whether it touched."""
    q_start = cell.measured_q()
    try:
        path = GuardedLine(side, q_start, tcp_pose(cell, side), T_goal, speed, PLANNING_LIMITS, cell.rate)
    except PlanningError as exc:
        raise StepFailed(f"cannot plan {what}: {exc}") from None
    if path.done:
        return False
    stream = cell.stream()
    for _ in range(path.max_steps):
        if not path.is_touched and guard(cell, cell.time()) is not None:
            path.touched()
        q, qd, qdd = path.step(q_start)
        stop = stream.send(q, qd, qdd)
        if stop is not None:
            raise StepFailed(f"{what} stopped: unexpected contact: {stop}")
        if path.done:
            break
    return path.is_touched


@dataclass(frozen=True)
class GraspCheck:
    """Grasp verification: measured and expected payload (kg), relative error, and the verdict."""

    measured: float
    expected: float
    relative_error: float
    ok: bool
    reason: str


def verify_grasp(cell: Cell, side: str, expected_mass: float, tolerance: float = 0.05,
                 bias: np.ndarray | None = None) -> GraspCheck:
    """Compare the F/T payload (:func:`lattebot.task.skills.payload_kg`) with ``expected_mass`` (kg).
    A lift that failed reads about zero."""
    if not 0 < expected_mass <= PAYLOAD_LIMIT:
        raise InputError(f"expected payload must be in (0, {PAYLOAD_LIMIT}] kg (YuMi's limit), got {expected_mass}")
    m = payload_kg(cell, side, bias)
    err = (m - expected_mass) / expected_mass
    if m < 0.2 * expected_mass:
        return GraspCheck(m, expected_mass, err, False, "lift failed: the sensor feels no payload")
    if abs(err) > tolerance:
        return GraspCheck(m, expected_mass, err, False, f"payload {m * 1e3:.0f} g, expected {expected_mass * 1e3:.0f} g")
    return GraspCheck(m, expected_mass, err, True, "ok")


def payload_com(cell: Cell, side: str, duration: float = 0.2, settle: float = 0.2) -> tuple[float, np.ndarray]:
    """The held payload's mass (kg) and the horizontal position of its centre of mass relative to the
    TCP (3,) m in yumi_body axes (z = 0), from the F/T sensor at rest: the torque of the payload's
    weight about the flange, the tool load (tooldata mass and centre of gravity) removed. An
    off-centre grip shows as a centre of mass off the gripper's axes."""
    F: list[np.ndarray] = []
    tau: list[np.ndarray] = []

    def read() -> None:
        w = ft_world(cell, side)
        F.append(w.force)
        tau.append(w.torque)

    hold_and_read(cell, settle, duration, read)
    f, t = np.mean(F, axis=0), np.mean(tau, axis=0)
    R = cell.flange_pose(side)[:3, :3]
    w_tool = np.array([0.0, 0.0, -SMART_GRIPPER_MASS * GRAVITY])
    cog = R @ np.asarray(SMART_GRIPPER_COG, dtype=float)
    f_p, t_p = f - w_tool, t - np.cross(cog, w_tool)
    weight = -f_p[2]
    if weight < 0.02 * GRAVITY:
        raise LattebotError(f"the {side} gripper holds no payload (F/T feels {weight / GRAVITY * 1e3:.0f} g)")
    r = np.array([t_p[1] / weight, -t_p[0] / weight, 0.0])  # weight along -z: r x F = tau
    tcp = tcp_pose(cell, side)[:3, 3]
    return float(weight / GRAVITY), r - np.array([*(tcp - _flange_position(cell, side))[:2], 0.0])
