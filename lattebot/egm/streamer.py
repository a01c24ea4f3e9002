"""The sensor side of EGM, one robot message at a time, with no sockets.

A :class:`Streamer` is fed every ``EgmRobot`` of both arms (:meth:`Streamer.on_message`) and answers
each with the joint :class:`~lattebot.egm.messages.Reference` for that moment, or with nothing while
it has not started. It asks a :data:`SetpointSource` for the setpoint at robot time ``t`` (seconds
since the start, on the controller's own clock, so network jitter never bends the plan); a
:class:`TrajectorySource` plays a planned trajectory, and a robot cell can supply setpoints one
cycle at a time instead.

Phases: ``waiting`` (no reference sent) -> ``streaming`` -> ``holding`` (the last setpoint, after
the source ends) -> ``done``; or ``refused`` (a start check failed, nothing was ever sent) or
``stopped`` (a safe stop: the last commanded reference is held from then on).

Start checks, once both arms have reported: motors on, EGM (MCI) running, and the feedback within
``start_tolerance_deg`` of the first setpoint on every axis. Safe stops: motors off or EGM stopped
during the job, a malformed message, a lost link (reported by the caller, which owns the clock), and
feedback lagging: the measured joints are further than ``lag_bound_deg`` on some axis from every
reference sent in the last ``lag_window_s`` of robot time.

Guard: every reference is clamped into the joint limits, and each step from the previous reference
of that arm is clamped to ``velocity limit x elapsed robot time``, whatever the source says; each
clamp is counted in the report.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from lattebot.egm.messages import Reference, RobotState
from lattebot.errors import InputError
from lattebot.motion.limits import JointLimits, default_limits
from lattebot.motion.trajectory import SIDES, Trajectory, arm_slice


@dataclass(frozen=True)
class Setpoint:
    """Both arms' joint setpoint: q (14,) rad and qd (14,) rad/s, left then right, chain order."""

    q: np.ndarray
    qd: np.ndarray


#: ``source(t, feedback) -> Setpoint`` at robot time t (s since the start), given the latest
#: feedback of each arm; None once the motion is finished (the last setpoint is then held).
SetpointSource = Callable[[float, Mapping[str, RobotState]], "Setpoint | None"]


class TrajectorySource:
    """A planned :class:`Trajectory` as a setpoint source (its own Hermite interpolation)."""

    def __init__(self, traj: Trajectory) -> None:
        self.traj = traj
        self.duration = traj.duration

    def __call__(self, t: float, feedback: Mapping[str, RobotState]) -> Setpoint | None:
        if t > self.duration + 1e-9:
            return None
        s = self.traj.at(np.array([self.traj.t[0] + t]))
        return Setpoint(s.q[0], s.qd[0])


@dataclass(frozen=True)
class StreamConfig:
    """Start tolerance (deg), lag bound (deg) and window (s of robot time), hold at the end (s of
    robot time)."""

    start_tolerance_deg: float = 0.5
    lag_bound_deg: float = 2.0
    lag_window_s: float = 0.1
    hold_s: float = 0.5

    def __post_init__(self) -> None:
        for name in ("start_tolerance_deg", "lag_bound_deg", "lag_window_s"):
            if not 0 < getattr(self, name) < np.inf:
                raise InputError(f"{name} must be a positive finite number")
        if not 0 <= self.hold_s < np.inf:
            raise InputError("the hold at the end must be a finite number of seconds >= 0")


@dataclass
class _Arm:
    last_seqno: int = -1
    last_clock: float = -np.inf
    ref: np.ndarray | None = None  # last commanded q (7,) rad
    ref_clock: float = 0.0
    history: deque = field(default_factory=lambda: deque(maxlen=64))  # (clock, q)
    sent: int = 0
    seqno: int = 0


def refuse_trajectory(traj: Trajectory, limits: JointLimits | None = None, tol: float = 1e-6) -> None:
    """Refuse before anything moves a trajectory that leaves the joint limits or exceeds the velocity
    limits (:class:`~lattebot.errors.JointLimitError` naming the first sample and joint)."""
    from lattebot.errors import JointLimitError
    from lattebot.motion.check import check

    lim = limits or default_limits()
    inf = np.full(14, np.inf)
    # Velocity with the same 0.1 % slack as the simulator's check of the same CSVs (spline round-off).
    bad = check(traj, JointLimits(lim.lower - tol, lim.upper + tol, lim.velocity * (1 + 1e-3) + tol, inf, inf),
                first_only=True)
    if bad:
        raise JointLimitError(f"trajectory refused before start: {bad[0]}")


class Streamer:
    """The per-message state machine described in the module docstring."""

    def __init__(self, source: SetpointSource, config: StreamConfig | None = None,
                 limits: JointLimits | None = None) -> None:
        self.source = source
        self.config = config or StreamConfig()
        self.limits = limits or default_limits()
        self.phase = "waiting"
        self.reason: str | None = None
        self.t0: float | None = None
        self.t_end: float | None = None
        self.latest: dict[str, RobotState] = {}
        self.arms = {s: _Arm() for s in SIDES}
        self.clamped = 0
        self.worst_clamp_rad = 0.0
        self.stale = 0
        #: Whether the last answer repeated the held reference (stale message, end, safe stop).
        self.last_was_hold = False
        self._cache: tuple[float, Setpoint | None] | None = None

    # -- lifecycle
    @property
    def finished(self) -> bool:
        return self.phase in ("done", "stopped", "refused")

    def stop(self, reason: str) -> None:
        """Safe stop: from now on every message gets the last commanded reference."""
        if self.phase in ("waiting", "refused"):
            self.phase, self.reason = "refused", reason
        elif not self.finished:
            self.phase, self.reason = "stopped", reason

    def robot_time(self, state: RobotState) -> float:
        return 0.0 if self.t0 is None else state.clock - self.t0

    def _try_start(self) -> None:
        sp = self.source(0.0, self.latest)
        if sp is None:
            self.phase, self.reason = "refused", "the setpoint source has nothing to stream"
            return
        tol = np.radians(self.config.start_tolerance_deg)
        for side in SIDES:
            st = self.latest[side]
            if not st.motors_on:
                return self.stop(f"{side} arm: motors are off; switch them on (Motors On) before streaming")
            if not st.egm_running:
                return self.stop(f"{side} arm: EGM is not running; start EGMRunJoint in the arm's RAPID task")
            err = np.abs(st.q - sp.q[arm_slice(side)])
            if err.max() > tol:
                from lattebot.egm.axes import chain_to_abb_deg

                axis = int(np.argmax(np.abs(chain_to_abb_deg(st.q) - chain_to_abb_deg(sp.q[arm_slice(side)])))) + 1
                return self.stop(
                    f"{side} arm is {np.degrees(err.max()):.3f} deg from the trajectory's first sample on axis "
                    f"{axis} (tolerance {self.config.start_tolerance_deg} deg); move it to the start first")
        self.t0 = max(st.clock for st in self.latest.values())
        self.phase = "streaming"
        for side in SIDES:
            self.arms[side].history.append((self.latest[side].clock, self.latest[side].q.copy()))

    # -- one message
    def on_message(self, side: str, state: RobotState, tm_ms: int = 0) -> Reference | None:
        """The reply to one ``EgmRobot`` of ``side``: a Reference, or None (nothing to command)."""
        arm = self.arms[side]
        if self.phase == "refused":
            return None
        if state.seqno <= arm.last_seqno or state.clock < arm.last_clock:
            # A duplicate or a late, reordered message: never step back; repeat the last reference.
            self.stale += 1
            return self.hold(side, tm_ms)
        arm.last_seqno, arm.last_clock = state.seqno, state.clock
        self.latest[side] = state
        if self.phase == "waiting":
            if len(self.latest) < len(SIDES):
                return None
            self._try_start()
            if self.phase != "streaming":
                return None
        if self.finished:
            return self.hold(side, tm_ms)
        t = self.robot_time(state)
        if not state.motors_on:
            self.stop(f"{side} arm: motors went off at robot time {t:.3f} s")
            return self.hold(side, tm_ms)
        if not state.egm_running:
            self.stop(f"{side} arm: EGM stopped running at robot time {t:.3f} s")
            return self.hold(side, tm_ms)
        lag = self._lag(arm, state)
        if lag > np.radians(self.config.lag_bound_deg):
            self.stop(f"{side} arm: feedback is {np.degrees(lag):.2f} deg from every reference of the last "
                      f"{1e3 * self.config.lag_window_s:.0f} ms (bound {self.config.lag_bound_deg} deg) at robot "
                      f"time {t:.3f} s")
            return self.hold(side, tm_ms)
        sp = self._setpoint(t)
        if sp is None:
            if self.phase == "streaming":
                self.phase, self.t_end = "holding", t
            if t >= self.t_end + self.config.hold_s:
                self.phase = "done"
            return self.hold(side, tm_ms)
        s = arm_slice(side)
        q = self._guard(arm, sp.q[s], state.clock, s)
        vmax = self.limits.velocity[s]
        qd = np.clip(sp.qd[s], -vmax, vmax)
        return self._send(side, q, qd, state.clock, tm_ms)

    def _setpoint(self, t: float) -> Setpoint | None:
        # Both arms' messages of one cycle carry the same clock: one source call per cycle.
        if self._cache is None or self._cache[0] != t:
            self._cache = (t, self.source(t, self.latest) if self.phase == "streaming" else None)
        return self._cache[1]

    def _lag(self, arm: _Arm, state: RobotState) -> float:
        recent = [q for c, q in arm.history if c >= state.clock - self.config.lag_window_s]
        if not recent:
            recent = [arm.history[-1][1]]
        return float(np.abs(np.asarray(recent) - state.q).max(axis=1).min())

    def _guard(self, arm: _Arm, q: np.ndarray, clock: float, s: slice) -> np.ndarray:
        lo, hi, vmax = self.limits.lower[s], self.limits.upper[s], self.limits.velocity[s]
        out = np.clip(q, lo, hi)
        if arm.ref is not None:
            prev, reach = arm.ref, vmax * max(0.0, clock - arm.ref_clock)
        else:
            # An arm's first reference: the start check allowed the plan's first sample to be
            # start_tolerance_deg from the feedback; then vmax for the time since the start.
            side = "left" if s.start == 0 else "right"
            prev = self.latest[side].q
            reach = np.radians(self.config.start_tolerance_deg) + vmax * max(0.0, clock - self.t0)
        out = np.clip(out, prev - reach, prev + reach)
        excess = float(np.abs(out - q).max())
        if excess > 1e-12:
            self.clamped += 1
            self.worst_clamp_rad = max(self.worst_clamp_rad, excess)
        return out

    def _send(self, side: str, q: np.ndarray, qd: np.ndarray | None, clock: float, tm_ms: int) -> Reference:
        arm = self.arms[side]
        arm.ref, arm.ref_clock = q, clock
        self.last_was_hold = False
        arm.history.append((clock, q))
        arm.seqno += 1
        arm.sent += 1
        return Reference(arm.seqno, tm_ms, q, qd)

    def hold(self, side: str, tm_ms: int) -> Reference | None:
        arm = self.arms[side]
        if arm.ref is None:
            return None
        self.last_was_hold = True
        arm.seqno += 1
        arm.sent += 1
        return Reference(arm.seqno, tm_ms, arm.ref, np.zeros(7))

    def report(self) -> dict:
        return {
            "phase": self.phase,
            "reason": self.reason,
            "robot_time_s": None if self.t0 is None else max(
                (st.clock - self.t0 for st in self.latest.values()), default=0.0),
            "references_sent": {s: a.sent for s, a in self.arms.items()},
            "stale_or_duplicate_messages": self.stale,
            "clamped_references": self.clamped,
            "worst_clamp_deg": float(np.degrees(self.worst_clamp_rad)),
        }
