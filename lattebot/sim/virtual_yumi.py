"""A virtual YuMi controller: the MuJoCo workcell speaking EGM on loopback.

Like a real IRC5 running ``EGMRunJoint`` on both arm tasks, it sends one ``EgmRobot`` per arm every
4 ms (250 Hz) from its own UDP sockets to the sensor's ports, and moves the arms to the references
that come back.

Timing model (per cycle k, robot clock t_k = k T, T = 1/rate):

1. the newest ``EgmSensor`` received before t_k (by sequence number; normally the answer to message
   k-1) becomes the arm's reference r_k; with no new one the previous reference stays;
2. the controller samples the arms and sends ``EgmRobot`` k: measured joints, planned joints (the
   filtered reference y_k), motor, EGM (MCI) and RAPID state, the wrist F/T sensor's wrench;
3. r_k passes a delay line of ``delay_cycles`` cycles and a first-order low-pass with cutoff
   ``filter_hz`` (EGMActJoint's ``\\LpFilter``), y_k = y_{k-1} + a (r_{k-d} - y_{k-1}),
   a = 1 - exp(-2 pi f_c T); each step of y is limited to the joint velocity limit x T and y to the
   joint limits (the controller's own supervision);
4. the joint servos (:class:`~lattebot.sim.run.Servo`, 1 kHz physics) follow y over [t_k, t_k+1].

With the defaults (1 cycle of delay, 20 Hz) a reference takes effect 2 cycles after the message it
answers plus the filter's 8 ms time constant: about 4 cycles (16 ms) of lag at constant speed.
The speed reference (``speedRef``) is not used, as with ``\\PosCorrGain:=1``.

The cycle is paced by the wall clock but never catches up in bursts: when the physics runs late the
robot clock simply falls behind the wall clock. Reply times are measured from each message's send
to the kernel's arrival timestamp of the answer; an answer that has not arrived when the next
message goes out missed its cycle.

Faults (:class:`Faults`) are injected on the wire and in the arm: lost packets either way, a
communication stall, reordered or duplicated messages, motors off, arms that stop following,
the link cut for good, a malformed packet.
"""

from __future__ import annotations

import gc
import math
import select
import socket
import struct
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from lattebot.egm.messages import MalformedMessage, RobotState, decode_reference, encode_robot
from lattebot.errors import InputError
from lattebot.motion.limits import default_limits
from lattebot.motion.trajectory import SIDES, arm_slice
from lattebot.sim.run import RunConfig, Servo, unexpected_contacts
from lattebot.sim.scene import Workcell
from lattebot.sim.virtual_rws import RapidVariables

# Linux's SO_TIMESTAMPNS (the socket module does not export it): arrival times from the kernel.
_SO_TIMESTAMPNS = 35


@dataclass(frozen=True)
class Faults:
    """Probabilities per packet (drop: each way; reorder: a message goes out after the next one;
    duplicate: sent twice), robot times (s) of one-off events, and the random seed."""

    drop: float = 0.0
    reorder: float = 0.0
    duplicate: float = 0.0
    stall_at: float | None = None
    stall_s: float = 0.02
    motors_off_at: float | None = None
    stuck_at: float | None = None
    cut_at: float | None = None
    garbage_at: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop", "reorder", "duplicate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InputError(f"fault probability {name} must be 0..1")
        if not (self.stall_s >= 0 and math.isfinite(self.stall_s)):
            raise InputError("stall duration must be a finite number of seconds >= 0")
        if self.seed < 0:
            raise InputError(f"fault seed must be >= 0, got {self.seed}")
        for name in ("stall_at", "motors_off_at", "stuck_at", "cut_at", "garbage_at"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise InputError(f"fault time {name} must be a finite robot time >= 0 s, got {v}")


@dataclass(frozen=True)
class VirtualYumiConfig:
    """Where the sensor listens, the local interface to send from (loopback by default), cycle rate
    (Hz), the reference delay (cycles) and low-pass cutoff (Hz), when to end: after ``duration``
    s of robot time, or ``idle_exit`` s of robot time after the last answer (the controller's own
    clock: a controller process held up by its host does not take that for a silent sensor), or ``wait_exit`` s (wall)
    without any answer at all."""

    sensor: str = "127.0.0.1"
    port_left: int = 6511
    port_right: int = 6512
    bind: str = "127.0.0.1"
    rate: float = 250.0
    delay_cycles: int = 1
    filter_hz: float = 20.0
    duration: float | None = None
    idle_exit: float = 1.0
    wait_exit: float | None = None
    faults: Faults = Faults()
    #: Motion supervision (YuMi's collision detection): a robot contact other than a finger on a prop
    #: above this normal force (N) stops the arms where they are and ends EGM and RAPID, as the
    #: in-process cell's unexpected contact; None: no supervision.
    collision_limit: float | None = RunConfig().contact_limit

    def __post_init__(self) -> None:
        if self.collision_limit is not None and not (math.isfinite(self.collision_limit) and self.collision_limit > 0):
            raise InputError(f"the collision limit must be a positive force in N, got {self.collision_limit}")
        if not 50.0 <= self.rate <= 1000.0:
            raise InputError("EGM rate must be 50..1000 Hz")
        if not 0 <= self.delay_cycles <= 50:
            raise InputError("delay must be 0..50 cycles")
        if not 0 < self.filter_hz <= self.rate / 2:
            raise InputError(f"filter cutoff must be in (0, {self.rate / 2}] Hz")
        for name in ("duration", "wait_exit"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive number of seconds, got {v}")
        if not (self.idle_exit > 0 and (math.isfinite(self.idle_exit) or self.idle_exit == math.inf)):
            raise InputError(f"idle exit must be a positive number of seconds, got {self.idle_exit}")
        for p in (self.port_left, self.port_right):
            if not 1 <= p <= 65535:
                raise InputError(f"the sensor's UDP port must be 1..65535, got {p}")


@dataclass
class VirtualYumiResult:
    """Per cycle: robot time t (K,) s, measured q (K, 14) rad, the filtered command y (K, 14) and
    the raw reference r (K, 14) (NaN before the first); counters and reply times (s)."""

    t: np.ndarray
    q: np.ndarray
    y: np.ndarray
    r: np.ndarray
    sent: int
    received: int
    counts: dict = field(default_factory=dict)
    #: Per delivered message, in order: reply time (s), NaN when no answer came before the next
    #: message, -1 when the answer was lost to an injected drop.
    reply_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    references_outside_limits: int = 0
    late_cycles: int = 0
    #: Longest wall-clock time between two cycles (s): 4 ms unless this process was held up.
    longest_cycle_s: float = 0.0
    #: The motion supervision's stop: robot time (s), the robot body, what it touched, the force (N).
    supervision: dict | None = None

    def max_step_ratio(self) -> float:
        """Largest per-cycle measured joint step over (velocity limit x cycle time): above ~1 a jump."""
        if len(self.t) < 2:
            return 0.0
        vmax = default_limits().velocity
        dt = np.diff(self.t)[:, None]
        return float(np.max(np.abs(np.diff(self.q, axis=0)) / (vmax * dt)))

    def in_session(self) -> np.ndarray:
        """The reply times (s, NaN = missed) between the first and the last answered message: the
        messages before the sensor started answering and after it finished are not its misses."""
        r = self.reply_s
        ok = np.flatnonzero(r >= 0)
        if not len(ok):
            return np.zeros(0)
        r = r[ok[0]:ok[-1] + 1]
        return r[(r >= 0) | np.isnan(r)]

    def summary(self) -> dict:
        session = self.in_session()
        missed = int(np.isnan(session).sum())
        rs = session[~np.isnan(session)] * 1e3
        pct = (lambda p: float(np.percentile(rs, p))) if len(rs) else (lambda p: float("nan"))
        return {
            "cycles": int(len(self.t)), "robot_time_s": float(self.t[-1]) if len(self.t) else 0.0,
            "messages_sent": self.sent, "references_received": self.received, **self.counts,
            "reply_ms": {"median": pct(50), "p1": pct(1), "p99": pct(99), "p99.9": pct(99.9),
                         "max": float(rs.max()) if len(rs) else float("nan"),
                         "spread_p1_p99": pct(99) - pct(1)},
            "replies_missing_their_cycle": missed, "messages_expecting_a_reply": int(len(session)),
            "missed_fraction": missed / len(session) if len(session) else 0.0,
            "cycles_started_late": self.late_cycles, "longest_cycle_ms": 1e3 * self.longest_cycle_s,
            "references_outside_limits": self.references_outside_limits,
            "max_step_over_velocity_limit": self.max_step_ratio(),
            "motion_supervision": self.supervision,
        }


class VirtualYumi:
    """Binds one UDP socket per arm on ``config.bind`` (port chosen by the OS) at construction."""

    def __init__(self, cell: Workcell, config: VirtualYumiConfig | None = None, start_q: np.ndarray | None = None,
                 variables: RapidVariables | None = None, snapshot=None,  # type: ignore[no-untyped-def]
                 devices: list | None = None) -> None:
        from lattebot.sim.virtual_devices import SmartGrippers

        self.cell = cell
        self.snapshot = snapshot  # a virtual_camera.StateSnapshot to publish the state to, each cycle
        self.config = config or VirtualYumiConfig()
        self.grippers = SmartGrippers(cell, variables, self.config.rate) if variables is not None else None
        #: Devices with ``cycle(t)``, run after each cycle's physics (virtual_devices: espresso, pour).
        self.devices = list(devices or [])
        if start_q is not None:
            cell.set_arm_q(np.asarray(start_q, dtype=float))
        self.socks: dict[str, socket.socket] = {}
        for side in SIDES:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind((self.config.bind, 0))
            except OSError as exc:
                s.close()
                self.close()
                raise InputError(f"cannot bind {self.config.bind}: {exc.strerror}") from None
            try:
                s.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self._kernel_ts = True
            except OSError:
                self._kernel_ts = False
            s.setblocking(False)
            self.socks[side] = s
        self.targets = {"left": (self.config.sensor, self.config.port_left),
                        "right": (self.config.sensor, self.config.port_right)}
        self.rng = np.random.default_rng(self.config.faults.seed)

    def close(self) -> None:
        for s in self.socks.values():
            s.close()

    def _recv(self, sock: socket.socket) -> tuple[bytes, float] | None:
        try:
            buf, anc, _, _ = sock.recvmsg(65536, 64)
        except BlockingIOError:
            return None
        ts = time.time()
        for level, kind, data in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= 16:
                sec, nsec = struct.unpack("qq", data[:16])
                ts = sec + 1e-9 * nsec
        return buf, ts

    def run(self, stop_event=None) -> VirtualYumiResult:  # type: ignore[no-untyped-def]
        cfg, f, cell = self.config, self.config.faults, self.cell
        T = 1.0 / cfg.rate
        lim = default_limits()
        servo = Servo(cell, cfg.rate)
        servo.reset_to_measured()
        y = cell.arm_q()
        v = np.zeros(14)
        ref = y.copy()
        have_ref = np.zeros(2, dtype=bool)
        ref_seq = {s: -1 for s in SIDES}
        delay = deque([y.copy()] * cfg.delay_cycles)
        alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.filter_hz * T)
        rows_t, rows_q, rows_y, rows_r = [], [], [], []
        counts = dict(dropped_out=0, dropped_in=0, reordered=0, duplicated=0, stalled_cycles=0,
                      malformed_replies=0, stale_replies=0, garbage_sent=0)
        held: dict[str, bytes | None] = {s: None for s in SIDES}
        send_ts = {s: 0.0 for s in SIDES}
        pending: dict[str, int | None] = {s: None for s in SIDES}  # index into reply of the open message
        reply: list[float] = []  # per delivered message: reply time (s), NaN never in its cycle, -1 lost
        sent = received = outside = late = 0
        longest, last_cycle = 0.0, None
        seq = 0
        motors_on, following, egm_on = True, True, True
        garbage_done = False
        first_reply = last_reply = None
        supervision = None
        wall0 = time.monotonic()
        deadline = wall0
        k = 0
        # No garbage collector pauses in the 4 ms loop (what it allocates is short-lived and acyclic).
        gc.collect()
        gc.disable()
        try:
            while True:
                # 1. wait for the cycle, collecting answers (kernel-timestamped)
                while True:
                    now = time.monotonic()
                    ready, _, _ = select.select(list(self.socks.values()), [], [], max(0.0, deadline - now))
                    for side, sock in self.socks.items():
                        if sock not in ready:
                            continue
                        while (got := self._recv(sock)) is not None:
                            buf, ts = got
                            if f.drop and self.rng.random() < f.drop:
                                counts["dropped_in"] += 1
                                if pending[side] is not None:
                                    reply[pending[side]] = -1.0  # lost on the wire, not late
                                    pending[side] = None
                                continue
                            try:
                                r = decode_reference(buf)
                            except MalformedMessage:
                                counts["malformed_replies"] += 1
                                continue
                            received += 1
                            last_reply = k  # the cycle (the robot's clock, not the wall's: see idle_exit)
                            first_reply = first_reply or time.monotonic()
                            if pending[side] is not None:
                                reply[pending[side]] = ts - send_ts[side]
                                pending[side] = None
                            if r.seqno <= ref_seq[side]:
                                counts["stale_replies"] += 1
                                continue
                            ref_seq[side] = r.seqno
                            s = arm_slice(side)
                            if np.any(r.q < lim.lower[s] - 1e-9) or np.any(r.q > lim.upper[s] + 1e-9):
                                outside += 1
                            ref[s] = r.q
                            have_ref[SIDES.index(side)] = True
                    if time.monotonic() >= deadline:
                        break
                t = k * T
                now = time.monotonic()
                if last_cycle is not None:
                    longest = max(longest, now - last_cycle)
                last_cycle = now
                if stop_event is not None and stop_event.is_set():
                    break
                if cfg.duration is not None and t > cfg.duration:
                    break
                now = time.monotonic()
                if last_reply is not None and (k - last_reply) * T > cfg.idle_exit:
                    break
                if first_reply is None and cfg.wait_exit is not None and now - wall0 > cfg.wait_exit:
                    break
                # faults that change the arm's state
                if f.motors_off_at is not None and t >= f.motors_off_at and motors_on:
                    motors_on, following, egm_on = False, False, False
                    servo.reset_to_measured()  # brakes: hold where the arm is
                if f.stuck_at is not None and t >= f.stuck_at and following:
                    following = False
                    servo.reset_to_measured()
                # 2. sample and send
                q_meas = cell.arm_q()
                stalled = f.stall_at is not None and f.stall_at <= t < f.stall_at + f.stall_s
                cut = f.cut_at is not None and t >= f.cut_at
                if stalled:
                    counts["stalled_cycles"] += 1
                pending = {s: None for s in SIDES}  # an answer after the next message missed its cycle
                if not (stalled or cut):
                    seq += 1
                    for side in SIDES:
                        s = arm_slice(side)
                        w = cell.ft(side)
                        st = RobotState(seq, int(round(t * 1e3)), t, q_meas[s], y[s], motors_on, egm_on, egm_on,
                                        np.concatenate([w.force, w.torque]))
                        buf = encode_robot(st)
                        if f.garbage_at is not None and t >= f.garbage_at and not garbage_done:
                            buf = b"\x0a\xff\xff\x01"  # a header field whose length runs past the end
                            counts["garbage_sent"] += 1
                        out = [buf]
                        if f.duplicate and self.rng.random() < f.duplicate:
                            out.append(buf)
                            counts["duplicated"] += 1
                        if held[side] is not None:
                            out.append(held[side])  # the held-back message, now behind its successor
                            held[side] = None
                        elif f.reorder and self.rng.random() < f.reorder:
                            held[side] = out.pop(0)
                            counts["reordered"] += 1
                        delivered = False
                        for b in out:
                            if f.drop and self.rng.random() < f.drop:
                                counts["dropped_out"] += 1
                                continue
                            if b is buf and not delivered:
                                send_ts[side] = time.time()  # before the send: the answer may beat us back
                            self.socks[side].sendto(b, self.targets[side])
                            sent += 1
                            delivered = delivered or b is buf
                        if delivered:
                            pending[side] = len(reply)
                            reply.append(float("nan"))
                    if f.garbage_at is not None and t >= f.garbage_at:
                        garbage_done = True
                fingers = self.grippers.cycle(t) if self.grippers is not None else None
                # 3. delay line and filter, 4. physics
                delay.append(ref.copy())
                r_k = delay.popleft()
                if following:
                    step = np.clip(alpha * (r_k - y), -lim.velocity * T, lim.velocity * T)
                    y_new = np.clip(y + step, lim.lower, lim.upper)
                    v_new = (y_new - y) / T
                    servo.period(y_new, v_new, (v_new - v) / T, fingers)
                    y, v = y_new, v_new
                else:
                    servo.hold(T, fingers)
                    y, v = servo.q_ref.copy(), np.zeros(14)
                for device in self.devices:
                    device.cycle(t)
                if cfg.collision_limit is not None and following and supervision is None:
                    _, over = unexpected_contacts(cell, cfg.collision_limit)
                    if over:  # the controller stops the arms and the program: EGM ends
                        following, egm_on = False, False
                        servo.reset_to_measured()
                        body, other, force = max(over, key=lambda c: c[2])
                        supervision = {"t": round(t, 3), "robot_body": body, "touched": other,
                                       "force_n": round(float(force), 2)}
                if self.snapshot is not None:
                    self.snapshot.publish(t, cell.data.qpos)
                rows_t.append(t)
                rows_q.append(q_meas)
                rows_y.append(y.copy())
                rows_r.append(np.where(np.repeat(have_ref, 7), ref, np.nan))
                k += 1
                deadline += T
                now = time.monotonic()
                if now > deadline:
                    late += 1
                    deadline = now
        finally:
            gc.enable()
            self.close()
        return VirtualYumiResult(np.array(rows_t), np.array(rows_q).reshape(-1, 14), np.array(rows_y).reshape(-1, 14),
                                 np.array(rows_r).reshape(-1, 14), sent, received, counts, np.array(reply),
                                 outside, late, longest, supervision)
