"""The robot cell over the network: :class:`lattebot.task.cell.Cell` on a YuMi (or ``lattebot
virtual-yumi``) through EGM, Robot Web Services and a camera frame source.

- **Arms and wrist wrenches: EGM** (:mod:`lattebot.egm.link`, the sensor in its own process). Every
  robot cycle (4 ms of the controller's clock) is one row: measured joints, the reference answered,
  both wrenches (``measuredForce``, flange frames). The cell's clock is the robot's clock; a
  trajectory is played at the robot's clock; monitors, ``hold``'s ``each`` and a stream's setpoints
  go one per row, in order. Between motions (while the recipe plans) the sensor keeps answering
  with the last setpoint: the arms stand.
- **Grippers: the SmartGripper routines over RWS** (:class:`~lattebot.egm.rws_gripper.RwsGripper`,
  the RAPID variable protocol of ``lattebot egm --write-rapid``).
- **Overhead camera: an HTTP frame source** (:class:`~lattebot.egm.camera.HttpFrameSource`).
- **Espresso machine: controller I/O over RWS** (:class:`RwsEspresso`): the analog output
  ``lb_espresso_ml`` (dose, ml), the digital output ``lb_espresso_start`` and the digital input
  ``lb_espresso_done``.

Frames and units as :mod:`lattebot.task.cell`: rad, the chain order of both arms, wrenches in the
flange (sensor) frames, openings in metres per finger, times in seconds of the robot's clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lattebot.egm import link as L
from lattebot.egm.link import EgmLink, LinkConfig, LinkError
from lattebot.errors import InputError, LattebotError
from lattebot.motion.trajectory import DEFAULT_RATE, Trajectory, arm_slice
from lattebot.robot import yumi
from lattebot.task.cell import FINGER_SPEED, GRIP_COMMAND, MAX_OPENING, RGBD, GripResult, Monitor, MotionResult, Wrench, arm_index

_SIDES = ("left", "right")
#: After a trajectory the arm has converged when every joint is this close (rad) to the last
#: reference (EGM's convergence band), or after CONVERGE_S s of robot time.
CONVERGE_RAD, CONVERGE_S = 1e-3, 0.5
#: A trajectory must start this close (rad) to the measured joints: EGM's start tolerance (0.5 deg);
#: the arm converges into a band of CONVERGE_RAD after each motion.
START_TOLERANCE = L.START_TOLERANCE
#: Stream setpoints that may wait in the sensor's queue beyond the one due next: slack (cycles of
#: 4 ms) for the recipe's computation, at the price of that many cycles of delay in what it senses.
STREAM_AHEAD = 2
#: Gripper position and force are read over RWS at most this often (s of robot time).
GRIPPER_REFRESH_S = 0.02
#: Wrist readings over EGM have transients of two readings that are no force on the tool: when an
#: answer misses its 4 ms cycle the controller keeps the previous reference one cycle and then steps
#: twice as far (the virtual YuMi's model of EGM), the arm's acceleration dips and recovers, and
#: the wrist feels the tool's inertia as a kick one way and then the other (3-7 N at the approach's
#: speed, one reading each, measured in the virtual YuMi; a wrist F/T sensor also has single-sample
#: spikes of its own). The force guards take the mean of the middle three of seven readings (28 ms)
#: rather than the mean of three: a force that persists trips them two readings (8 ms) later.
FT_TRANSIENT_READINGS = 2


@dataclass(frozen=True)
class EgmCellConfig:
    """The robot's interfaces: the EGM link, the RWS base URL (``http://192.168.125.1``), the camera
    frame URL, the wrist sensors' force noise (N, their specification) and the longest transient
    of their readings that the force guards ride through (readings, FT_TRANSIENT_READINGS), the
    grippers' force limit (N), RWS credentials (None: the RobotWare 6 default user)."""

    link: LinkConfig = field(default_factory=LinkConfig)
    rws_url: str = "http://127.0.0.1"
    camera_url: str = "http://127.0.0.1/camera/overhead"
    ft_force_noise: float = 0.05
    ft_transient_readings: int = FT_TRANSIENT_READINGS
    max_grip_force: float = 20.0
    username: str | None = None
    password: str | None = None


class RwsEspresso:
    """The espresso machine on the controller's I/O (see the module docstring), set and read over RWS."""

    def __init__(self, rws) -> None:  # type: ignore[no-untyped-def]
        self.rws = rws
        self.asked = False

    def pull_shot(self, ml: float) -> None:
        if not (np.isfinite(ml) and 0 < ml <= 120):
            raise InputError(f"an espresso shot must be 0..120 ml, got {ml}")
        self.rws.set_digital_io("lb_espresso_start", 0)
        self.rws.set_analog_io("lb_espresso_ml", float(ml))
        self.rws.set_digital_io("lb_espresso_start", 1)
        self.asked = True

    def shot_done(self) -> bool:
        done = self.asked and self.rws.get_digital_io("lb_espresso_done") == 1
        if done:
            self.rws.set_digital_io("lb_espresso_start", 0)
        return done


class EgmStream:
    """Setpoints one per robot cycle; up to STREAM_AHEAD more wait in the sensor's queue."""

    def __init__(self, cell: "EgmCell", context: object | None) -> None:
        self.cell, self.context = cell, context
        cell._begin()
        self.id = cell.link.command("stream")
        cell._active = self
        self.sent = 0
        self.consumed = -1  # the highest setpoint number the sensor has sent
        self.late = 0
        # The recipe computes each setpoint in this thread: with real-time scheduling, just below
        # the sensor's priority while it streams (a closed loop at 250 Hz on a busy computer).
        self._sched = None
        rt = cell.config.link.realtime
        if rt:
            import os

            try:
                self._sched = os.sched_getscheduler(0), os.sched_getparam(0)
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(max(1, rt - 5)))
            except (PermissionError, OSError):
                self._sched = None

    def send(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, fingers: np.ndarray | None = None) -> str | None:
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        if q.shape != (14,) or not np.all(np.isfinite(q)) or not np.all(np.isfinite(qd)):
            raise InputError("a streamed setpoint must be 14 finite joint values")
        if fingers is not None:
            self.cell._fingers_to(np.asarray(fingers, dtype=float))
        self.cell.link.setpoint(self.id, self.sent, q, qd)
        self.sent += 1
        return self.cell._wait_consumed(self, self.sent - 1 - STREAM_AHEAD)

    def end_context(self) -> None:
        self.context = None

    def finish(self) -> None:
        """Wait until the sensor has sent the last setpoint (the arm then holds it)."""
        try:
            self.cell._wait_consumed(self, self.sent - 1)
        finally:
            if self._sched is not None:
                import os

                os.sched_setscheduler(0, *self._sched)
                self._sched = None


class EgmCell:
    """:class:`lattebot.task.cell.Cell` over EGM, RWS and a frame source; :meth:`close` at the end."""

    def __init__(self, config: EgmCellConfig,
                 start_robot: Callable[[dict[str, int], EgmCellConfig], EgmCellConfig] | None = None) -> None:
        """Open the EGM link (the sensor's ports), then ``start_robot(ports, config)`` if given (the
        virtual YuMi: it returns the config with its RWS and camera addresses), then RWS, then wait
        for the robot's first cycle. :class:`RobotUnreachable` if an interface does not answer."""
        self.link = EgmLink(config.link)
        try:
            if start_robot is not None:
                config = start_robot(self.link.ports, config)
            self._connect(config)
        except BaseException:
            self.link.close()
            raise

    def _connect(self, config: EgmCellConfig) -> None:
        from abb_robot_client.rws import RWS

        from lattebot.egm.camera import HttpFrameSource
        from lattebot.egm.rws_gripper import RwsGripper

        self.config = config
        self.rate = DEFAULT_RATE
        self.ft_force_noise = float(config.ft_force_noise)
        from lattebot.task.grasping import MAX_TRANSIENT_READINGS

        if not 0 <= config.ft_transient_readings <= MAX_TRANSIENT_READINGS:
            raise InputError(f"F/T transient must be 0..{MAX_TRANSIENT_READINGS} readings, "
                             f"got {config.ft_transient_readings}")
        self.ft_transient_readings = int(config.ft_transient_readings)
        self.max_grip_force = float(config.max_grip_force)
        try:
            self.grippers = {s: RwsGripper(config.rws_url, s, config.username, config.password) for s in _SIDES}
            pos = {s: self.grippers[s].position_mm() for s in _SIDES}
        except Exception as exc:  # requests' and abb_robot_client's errors: the controller is not there
            raise RobotUnreachable(f"cannot reach the controller's Robot Web Services at {config.rws_url}: "
                                   f"{type(exc).__name__}: {exc}") from None
        self.espresso = RwsEspresso(RWS(config.rws_url, config.username, config.password))
        self.camera = HttpFrameSource(config.camera_url)
        self._grip = {s: (-np.inf, pos[s] / 2e3, 0.0) for s in _SIDES}  # (robot time, opening m, force N)
        # closed fingers read as a squeeze (0), as gripper_command() reports a grip
        self._command = np.array([pos[s] / 2e3 if pos[s] / 2e3 > GRIP_COMMAND else 0.0 for s in _SIDES])
        self._active: EgmStream | None = None
        self._hold_id: int | None = None
        self.log: list[np.ndarray] = []  # every row read, for the job's record
        self.log_grip: list[np.ndarray] = []
        self.rows_skipped = 0
        self.late_setpoints = 0
        self.monitor_lag_max = 0
        try:
            self.row = self.link.latest(config.link.wait_timeout + 5.0)
        except LinkError as exc:
            raise RobotUnreachable(f"no EGM exchange with the robot: {exc}") from None
        self._record(self.row)
        self.t0 = float(self.row[L.CLOCK])
        self._check(self.row)

    # -- rows
    def _record(self, row: np.ndarray) -> None:
        self.row = row
        self.log.append(row)
        self.log_grip.append(self._command.copy())

    def _sync(self) -> None:
        """Catch up with the robot: every row that came since, recorded; the newest is current."""
        n = self.link.available
        first = max(self.link.read, n - L.RING_ROWS + 16)
        self.rows_skipped += first - self.link.read
        self.link.read = first
        while self.link.read < n:
            self._record(self.link.next())
        self._check(self.row)

    def _next(self) -> np.ndarray:
        row = self.link.next()
        self._record(row)
        self._check(row)
        return row

    def _check(self, row: np.ndarray) -> None:
        if not row[L.MOTORS] or not row[L.EGM]:
            raise LinkError(f"the robot stopped at robot time {row[L.CLOCK] - self.t0:.3f} s: "
                            + ("motors off" if not row[L.MOTORS] else "EGM not running"))

    def _begin(self) -> None:
        """Before a new motion: the previous stream sent out, then the current row."""
        if self._active is not None:
            self._active.finish()
            self.late_setpoints += self._active.late
            self._active = None
            self._sync()
            self._settle(0.0, None, converge=True)
        self._sync()

    def _hold(self) -> None:
        if self._hold_id is None:
            self._hold_id = self.link.command("hold")

    def _wait_consumed(self, stream: EgmStream, n: int) -> str | None:
        for _ in range(int(self.rate)):  # a setpoint is sent within a cycle or two; 1 s is a broken link
            if stream.consumed >= n:
                return None
            row = self._next()
            if row[L.CMD_ID] == stream.id:
                if row[L.LATE] and stream.consumed >= 0:
                    stream.late += 1
                stream.consumed = max(stream.consumed, int(row[L.CMD_INDEX]))
        raise LinkError(f"the EGM sensor did not send stream setpoint {n} within 1 s")

    # -- clock, joints, sensors
    def time(self) -> float:
        self._sync_outside()
        return float(self.row[L.CLOCK]) - self.t0

    def link_loss(self, window_s: float = 1.0) -> float:
        """The robot's cycles (one per 1 / rate s of its clock) in the last ``window_s`` of robot time
        for which no row came: a message of either arm lost or dropped on the way. One-way (robot to
        sensor): a lost reference on the way back shows only in the tracking."""
        if not window_s > 0:
            raise InputError(f"the window must be > 0 s, got {window_s}")
        self._sync_outside()
        clocks = np.array([r[L.CLOCK] for r in self.log[-int(2 * window_s * self.rate) - 2:]])
        start = max(clocks[-1] - window_s, clocks[0])
        expected = round((clocks[-1] - start) * self.rate)
        if expected <= 0:
            return 0.0
        return max(0.0, 1.0 - int((clocks > start + 0.5 / self.rate).sum()) / expected)

    def _sync_outside(self) -> None:
        # Inside a motion (a monitor, a hold's each(), between a stream's setpoints) the current row
        # is the one being handled; outside, the robot's newest.
        if self._looping == 0 and self._active is None:
            self._sync()

    _looping = 0

    def measured_q(self) -> np.ndarray:
        self._sync_outside()
        return self.row[L.Q].copy()

    def flange_pose(self, side: str) -> np.ndarray:
        arm_index(side)
        return yumi.arm(side).fk(self.measured_q()[arm_slice(side)], frame="flange")

    def wrench(self, side: str) -> Wrench:
        i = arm_index(side)
        self._sync_outside()
        w = self.row[L.WRENCH][6 * i:6 * i + 6]
        return Wrench(w[:3].copy(), w[3:].copy(), f"flange_{side[0]}")

    # -- motion
    def execute(self, traj: Trajectory, monitor: Monitor | None = None, settle: float = 0.0) -> MotionResult:
        from lattebot.egm.streamer import refuse_trajectory

        refuse_trajectory(traj)
        self._begin()
        err = float(np.abs(self.row[L.Q] - traj.q[0]).max())
        if err > START_TOLERANCE:
            raise InputError(f"trajectory starts {np.degrees(err):.3f} deg from the measured arm pose (more than "
                             f"{np.degrees(START_TOLERANCE):.1f} deg)")
        if not np.allclose(traj.gripper[0], self._command, atol=1e-4):
            self._fingers_to(traj.gripper[0])
        cmd = self.link.command("traj", traj)
        self._hold_id = None
        tracking, completed, reason = 0.0, True, None
        self._looping += 1
        try:
            while True:
                row = self._next()
                if row[L.CMD_ID] != cmd:
                    continue
                if row[L.CMD_INDEX] == L.DONE:
                    break
                tracking = max(tracking, float(np.abs(row[L.Q] - row[L.REF]).max()))
                k = int(round(row[L.CMD_INDEX] * self.rate))
                if k < len(traj.t) and not np.allclose(traj.gripper[min(k, len(traj.t) - 1)], self._command, atol=1e-4):
                    self._fingers_to(traj.gripper[k], wait=False)
                why = monitor(self, self.time_of(row)) if monitor is not None else None
                if why:
                    self._hold()
                    self.monitor_lag_max = max(self.monitor_lag_max, self.link.available - self.link.read)
                    completed, reason = False, f"{why} at t={row[L.CMD_INDEX]:.3f} s"
                    break
            self._settle(settle, monitor, converge=completed)
        finally:
            self._looping -= 1
        return MotionResult(completed, reason, tracking)

    def time_of(self, row: np.ndarray) -> float:
        return float(row[L.CLOCK]) - self.t0

    def _settle(self, settle: float, monitor: Monitor | None, converge: bool) -> None:
        """Converge on the last reference (EGM's convergence band, at most CONVERGE_S), then hold
        ``settle`` s; monitors keep watching (their answers no longer stop anything)."""
        n_conv = int(round(CONVERGE_S * self.rate)) if converge else 0
        for _ in range(n_conv):
            if float(np.abs(self.row[L.Q] - self.row[L.REF]).max()) < CONVERGE_RAD:
                break
            row = self._next()
            if monitor is not None:
                monitor(self, self.time_of(row))
        self._hold()
        for _ in range(int(round(settle * self.rate))):
            row = self._next()
            if monitor is not None:
                monitor(self, self.time_of(row))

    def hold(self, duration: float, each: Callable[[], bool | None] | None = None) -> None:
        self._begin()
        self._hold()
        self._looping += 1
        try:
            for _ in range(int(round(duration * self.rate))):
                self._next()
                if each is not None and each():
                    return
        finally:
            self._looping -= 1

    def stream(self, context: object | None = None) -> EgmStream:
        self._hold_id = None
        return EgmStream(self, context)

    # -- grippers
    def _gripper_state(self, side: str) -> tuple[float, float]:
        arm_index(side)
        t, opening, force = self._grip[side]
        now = self.time_of(self.row)
        if now - t >= GRIPPER_REFRESH_S:
            g = self.grippers[side]
            opening, force = g.position_mm() / 2e3, g.force_n()
            self._grip[side] = (now, opening, force)
        return opening, force

    def gripper_opening(self) -> np.ndarray:
        self._sync_outside()
        return np.array([self._gripper_state(s)[0] for s in _SIDES])

    def gripper_force(self, side: str) -> float:
        self._sync_outside()
        return float(self._gripper_state(side)[1])

    def gripper_command(self) -> np.ndarray:
        return self._command.copy()

    def _fingers_to(self, fingers: np.ndarray, wait: bool = True) -> None:
        """Gripper commands as trajectory values: an opening (m per finger), at or below
        GRIP_COMMAND squeeze with the grip force."""
        for i, side in enumerate(_SIDES):
            if abs(fingers[i] - self._command[i]) < 1e-4 or fingers[i] <= GRIP_COMMAND and self._command[i] == 0.0:
                continue
            g = self.grippers[side]
            if fingers[i] <= GRIP_COMMAND:
                seq = g.start(2, self.max_grip_force)
                self._command[i] = 0.0
            else:
                seq = g.start(1, 2e3 * float(np.clip(fingers[i], 0.0, MAX_OPENING)))
                self._command[i] = float(fingers[i])
            if wait:
                g.wait(seq)
            self._grip[side] = (-np.inf, *self._grip[side][1:])

    def open_gripper(self, side: str, opening: float) -> None:
        i = arm_index(side)
        if not 0 <= opening <= MAX_OPENING:
            raise InputError(f"gripper opening must be 0..{MAX_OPENING} m")
        self._begin()
        self._hold()
        self.grippers[side].move_to(2e3 * opening)
        self._command[i] = opening
        self._grip[side] = (-np.inf, *self._grip[side][1:])
        self._sync()

    def close_gripper(self, side: str, force: float, speed: float = FINGER_SPEED, timeout: float = 2.0,
                      monitor: Callable[[], str | None] | None = None) -> GripResult:
        from lattebot.egm.rws_gripper import JOG_IN, STOP

        i = arm_index(side)
        if not 0 < force <= self.max_grip_force:
            raise InputError(f"grip force must be in (0, {self.max_grip_force}] N, got {force}")
        if not 0 < speed <= FINGER_SPEED:
            raise InputError(f"finger speed must be in (0, {FINGER_SPEED}] m/s, got {speed}")
        self._begin()
        self._hold()
        g = self.grippers[side]
        t0 = self.time_of(self.row)
        if monitor is None:
            # wall-clock wait for the acknowledgement; the gripper itself gives up after 2 s of robot time
            g.grip_in(force, timeout=max(10.0, timeout + 1.0), speed_mm_s=2e3 * speed)
            self._command[i] = 0.0
            self._grip[side] = (-np.inf, *self._grip[side][1:])
            self._sync()
            opening, f = self._gripper_state(side)
            outcome = "force" if opening > GRIP_COMMAND else "position"
            return GripResult(outcome, opening, f, self.time_of(self.row) - t0)
        # A probing close: the fingers close at `speed` (g_JogIn) until the monitor stops them (g_Stop).
        g.wait(g.start(JOG_IN, force, 2e3 * speed))
        self._command[i] = 0.0
        self._looping += 1
        try:
            for _ in range(int(round(timeout * self.rate))):
                self._next()
                why = monitor()
                if why:
                    g.wait(g.start(STOP))
                    self._grip[side] = (-np.inf, *self._grip[side][1:])
                    opening, f = self._gripper_state(side)
                    self._command[i] = opening
                    return GripResult("stopped", opening, f, self.time_of(self.row) - t0, why)
        finally:
            self._looping -= 1
        g.wait(g.start(STOP))
        raise LattebotError(f"{side} gripper did not stop within {timeout} s")

    # -- camera
    def overhead_rgbd(self) -> RGBD:
        f = self.camera.frame()
        pos = np.asarray(f.cam_pos, dtype=float) - np.array([0.0, 0.0, f.table_top_z])
        return RGBD(f.rgb, f.depth, f.fovy_deg, pos, np.asarray(f.cam_mat, dtype=float))

    # -- the job's record
    def close(self) -> dict:
        """Stop the EGM link (the sensor holds the last setpoint a moment, then goes quiet); its report."""
        if self._active is not None:
            try:
                self._begin()
            except LattebotError:
                pass
        rep = dict(self.link.close() or {})
        rep.update(rows_recorded=len(self.log), rows_not_recorded=self.rows_skipped,
                   late_stream_setpoints=self.late_setpoints, monitor_lag_max_cycles=self.monitor_lag_max,
                   realtime_note=self.link.realtime_note)
        return rep

    def record(self) -> dict[str, np.ndarray]:
        """Every row read: robot time t (s from the start), q and reference (N, 14) rad, wrenches
        (N, 2, 3) force N and torque N m (flange frames), gripper commands (N, 2) m."""
        rows = np.asarray(self.log)
        w = rows[:, L.WRENCH].reshape(-1, 2, 6)
        return {"t": rows[:, L.CLOCK] - self.t0, "q": rows[:, L.Q], "q_ref": rows[:, L.REF],
                "force": w[..., :3], "torque": w[..., 3:], "grip": np.asarray(self.log_grip)}


class RobotUnreachable(InputError):
    """The robot's interfaces did not answer: nothing was commanded."""

