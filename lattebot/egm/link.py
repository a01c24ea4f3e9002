"""The EGM link of a robot cell: the sensor in its own process, driven by commands, paced by the robot.

A real-time EGM sensor must answer every ``EgmRobot`` within the 4 ms cycle whatever the computer is
doing (planning a pour takes seconds of CPU). So the cell's sensor runs in a child process
(:class:`EgmLink`), with SCHED_FIFO priority where it is allowed: an
:class:`~lattebot.egm.sensor.EgmSensorServer` whose setpoint source is a :class:`CommandSource`
that the cell steers through a pipe:

- ``hold``: answer every message with the last setpoint (the arm stands; also between motions,
  while the recipe plans);
- ``traj``: a planned :class:`Trajectory`, played at the robot's clock from the first message after
  the command (the setpoint *for that moment*, as ``lattebot egm`` does), then held at its end;
- ``stream``: one setpoint per robot cycle from a queue the cell fills; an empty queue repeats the
  last setpoint (counted as a late setpoint).

Every cycle (both arms' messages of one robot clock) becomes one row of a shared ring buffer: the
robot's clock, measured joints of both arms, the reference sent, both wrist wrenches, motor and EGM
state, which command and which of its samples answered it. The cell reads the rows in order: its
clock, monitors and measurements follow the robot's messages, one row per 4 ms of robot time.
The sensor wakes the cell with a byte on a non-blocking pipe, never with anything that would make it
wait for the cell (a ``multiprocessing.Event``'s ``set()`` waits until every waiter has woken up:
on a loaded machine that held the real-time sensor for milliseconds behind the ordinary-priority
recipe, and the next answer missed its cycle).

Units: rad, rad/s, N, N m (flange frames), s of the robot's clock.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import select
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from lattebot.egm.messages import Reference, RobotState
from lattebot.egm.streamer import Setpoint, StreamConfig
from lattebot.errors import LattebotError
from lattebot.motion.trajectory import SIDES, Trajectory, arm_slice

#: Ring row layout (float64 columns).
CLOCK, CMD_ID, CMD_INDEX, LATE, MOTORS, EGM = 0, 1, 2, 3, 4, 5
Q, REF, WRENCH = slice(6, 20), slice(20, 34), slice(34, 46)
N_FIELDS = 46
#: Rows kept (32 s at 250 Hz): a motion reads them in order as they come; between motions the cell
#: only needs the newest.
RING_ROWS = 8192
#: ``CMD_INDEX``: a trajectory's robot time since its start (s), a stream's setpoint number (with LATE
#: set: the queue was empty and the last one was sent again); DONE: the trajectory has played to its
#: end (its last sample is held); EMPTY: the stream's queue was empty before its first setpoint.
DONE, EMPTY = -1.0, -2.0


#: A motion's first setpoint may be this far (rad) from the reference held before it (EGM's start
#: tolerance, 0.5 deg); the difference fades out over BLEND_S s.
START_TOLERANCE, BLEND_S = np.radians(0.5), 0.1


class LinkError(LattebotError):
    """The EGM link to the robot is not (or no longer) there: nothing more can be commanded."""


@dataclass(frozen=True)
class LinkConfig:
    """Where the sensor listens (``bind``, each arm's UDP port; 0 lets the OS choose), the lost-link
    timeout (s), how long to wait for the robot (s), ``pause_limit``: with the virtual YuMi, how long
    (s, wall clock) a controller may be silent when its own clock stopped with it (None: every silence
    over ``link_timeout`` is a lost link, as on a real YuMi), the lag bound (deg) and real-time
    priority (None: ordinary scheduling)."""

    bind: str = "127.0.0.1"
    port_left: int = 6511
    port_right: int = 6512
    link_timeout: float = 0.1
    wait_timeout: float = 10.0
    pause_limit: float | None = None
    lag_bound_deg: float = 2.0
    realtime: int | None = None


class CommandSource:
    """The child's setpoint source (see the module docstring); ``info`` describes its last answer."""

    def __init__(self, conn) -> None:  # type: ignore[no-untyped-def]
        self.conn = conn
        self.mode, self.cmd_id = "hold", 0
        self.last: Setpoint | None = None
        self.traj: Trajectory | None = None
        self.t_start: float | None = None
        self.queue: deque = deque()
        self.popped = EMPTY  # the number of the stream's last setpoint sent
        self.offset: np.ndarray | None = None
        #: Per robot time (s since the stream's start): (command, sample index, late), the last few.
        self.info: dict[float, tuple[int, float, float]] = {}
        self.answers: dict[float, Setpoint] = {}
        self.newest = -np.inf
        self.late = 0
        self.quit = threading.Event()

    def _drain(self) -> None:
        while self.conn.poll(0):
            msg = self.conn.recv()
            kind = msg[0]
            if kind == "quit":
                self.quit.set()
            elif kind == "sp":
                if msg[1] == self.cmd_id and self.mode == "stream":
                    self.queue.append((msg[2], Setpoint(msg[3], msg[4])))
            else:
                self.mode, self.cmd_id = kind, msg[1]
                self.traj = msg[2] if kind == "traj" else None
                self.t_start = None
                self.queue.clear()
                self.offset = None
                self.popped = EMPTY

    def _blend(self, sp: Setpoint, tau: float) -> Setpoint:
        """A motion planned from the measured joints starts where the arm is, a servo error away from
        the reference it was holding: that offset (at most the start tolerance) fades out over
        BLEND_S, so the references stay smooth (no step into the first setpoint)."""
        if self.offset is None:
            off = self.last.q - sp.q
            self.offset = off if np.abs(off).max() <= START_TOLERANCE else np.zeros(14)
        w = _quintic_down(tau / BLEND_S)
        if w == 0.0:
            return sp
        return Setpoint(sp.q + w * self.offset, sp.qd)

    def __call__(self, t: float, feedback: Mapping[str, RobotState]) -> Setpoint:
        key = round(t, 6)
        if key in self.answers:  # the other arm's message of a cycle already answered
            return self.answers[key]
        if key < self.newest:  # an arm's message of a cycle older than one answered: no new setpoint
            return self.last
        self.newest = key
        self._drain()
        if self.last is None:
            q = np.concatenate([feedback[s].q for s in SIDES])
            self.last = Setpoint(q, np.zeros(14))
        index, late = 0.0, 0.0
        if self.mode == "traj" and self.traj is not None:
            if self.t_start is None:
                self.t_start = t
            tt = t - self.t_start
            if tt > self.traj.duration + 1e-9:
                index = DONE
                self.last = Setpoint(self.traj.q[-1], np.zeros(14))
            else:
                s = self.traj.at(np.array([self.traj.t[0] + tt]))
                index = tt
                self.last = self._blend(Setpoint(s.q[0], s.qd[0]), tt)
        elif self.mode == "stream":
            if self.queue:
                n, sp = self.queue.popleft()
                index, self.last = float(n), self._blend(sp, n * 0.004)
                self.popped = index
            else:
                # The row names the last setpoint sent, again: the row of the cycle that sent it may
                # never be published (one arm's message lost), and the cell waits for that number.
                index, late = self.popped, 1.0
                self.late += 1
                self.last = Setpoint(self.last.q, np.zeros(14))
        else:
            self.last = Setpoint(self.last.q, np.zeros(14))
        self.info[key] = (self.cmd_id, index, late)
        self.answers[key] = self.last
        if len(self.info) > 64:
            del self.info[next(iter(self.info))]
            del self.answers[next(iter(self.answers))]
        return self.last


def _quintic_down(x: float) -> float:
    """1 at 0, 0 at 1 and beyond, with zero slope and curvature at both ends."""
    x = min(max(x, 0.0), 1.0)
    return 1.0 - x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)


class _Publisher:
    """Turns answered messages into ring rows: one row per robot clock, from both arms' messages of
    that clock and the references answered to them (a backlog read arm by arm keeps them apart; a
    clock that one arm's message never reached is dropped, counted in ``incomplete``)."""

    def __init__(self, streamer, source: CommandSource, ring, counter, wake: int) -> None:  # type: ignore[no-untyped-def]
        self.streamer, self.source = streamer, source
        self.ring = np.frombuffer(ring, dtype=np.float64).reshape(RING_ROWS, N_FIELDS)
        self.counter, self.wake = counter, wake
        self.published = -np.inf
        self.pending: dict[float, dict[str, tuple[RobotState, np.ndarray]]] = {}
        self.incomplete = 0

    def __call__(self, side: str, state: RobotState, ref: Reference) -> None:
        clock = state.clock
        if clock <= self.published:
            return
        self.pending.setdefault(clock, {})[side] = (state, ref.q.copy())
        if len(self.pending[clock]) < len(SIDES):
            return
        for c in sorted(self.pending):
            if c > clock:
                break
            both = self.pending.pop(c)
            if len(both) < len(SIDES):
                self.incomplete += 1
                continue
            self._publish(c, both)
        self.published = clock

    def _publish(self, clock: float, both: dict[str, tuple[RobotState, np.ndarray]]) -> None:
        row = np.zeros(N_FIELDS)
        # The cycle's answer was decided at its first message (a backlog may have been read since).
        cmd, index, late = self.source.info.get(round(clock - (self.streamer.t0 or 0.0), 6), (0, 0.0, 0.0))
        row[CLOCK], row[CMD_ID], row[CMD_INDEX], row[LATE] = clock, cmd, index, late
        row[MOTORS] = float(all(both[s][0].motors_on for s in SIDES))
        row[EGM] = float(all(both[s][0].egm_running for s in SIDES))
        for s in SIDES:
            state, ref = both[s]
            row[Q][arm_slice(s)] = state.q
            row[REF][arm_slice(s)] = ref
            if state.wrench is not None:
                row[WRENCH][0 if s == "left" else 6:][:6] = state.wrench
        n = self.counter.value
        self.ring[n % RING_ROWS] = row
        self.counter.value = n + 1
        try:
            os.write(self.wake, b"\0")
        except OSError:  # the pipe is full (the cell is behind; it finds the rows in the ring) or gone
            pass


def exit_with_parent() -> None:
    """A helper process's watchdog: end this process when the one that started it is gone."""
    import os

    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def _child(cmd_conn, out_conn, ring, counter, wake: int, config: LinkConfig) -> None:  # type: ignore[no-untyped-def]
    from lattebot.egm.realtime import use_fifo

    from lattebot.egm.sensor import EgmSensorServer, SensorConfig
    from lattebot.egm.streamer import Streamer

    note = None
    try:
        # Above the controller and the recipe: an answer must never wait for either of them.
        use_fifo(min(99, config.realtime + 10) if config.realtime else None)
    except LattebotError as exc:
        note = str(exc)
    exit_with_parent()  # its thread at the sensor's priority: it takes the interpreter lock too
    source = CommandSource(cmd_conn)
    streamer = Streamer(source, StreamConfig(lag_bound_deg=config.lag_bound_deg, hold_s=0.0))
    try:
        server = EgmSensorServer(streamer, SensorConfig(config.bind, config.port_left, config.port_right,
                                                        config.link_timeout, config.wait_timeout,
                                                        pause_limit=config.pause_limit))
    except LattebotError as exc:
        out_conn.send(("error", str(exc)))
        return
    server.on_answer = publisher = _Publisher(streamer, source, ring, counter, wake)
    server.keep_rows = False
    out_conn.send(("ports", server.ports, note))
    # No garbage collector pauses in a 4 ms loop (its objects are short-lived and acyclic).
    gc.collect()
    gc.disable()
    report = server.run(stop_event=source.quit)
    report["late_stream_setpoints"] = source.late
    report["cycles_one_arm_missed"] = publisher.incomplete
    report["realtime_note"] = note
    out_conn.send(("report", report))


class EgmLink:
    """The parent's end: starts the sensor process, sends commands, reads the rows."""

    def __init__(self, config: LinkConfig) -> None:
        # fork: the child needs nothing but this module (spawn would re-import the caller's script)
        ctx = mp.get_context("fork")
        self.config = config
        self._ring = ctx.RawArray("d", RING_ROWS * N_FIELDS)
        self.ring = np.frombuffer(self._ring, dtype=np.float64).reshape(RING_ROWS, N_FIELDS)
        self._counter = ctx.RawValue("q", 0)
        # The sensor's wake-up call: a byte per row, written without ever blocking the sensor.
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._cmd_recv, self._cmd = ctx.Pipe(duplex=False)
        self._out, out_send = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=_child, args=(self._cmd_recv, out_send, self._ring, self._counter, self._wake_w,
                                                     config), daemon=True, name="lattebot-egm-sensor")
        self.proc.start()
        if not self._out.poll(30.0):
            self.proc.kill()
            raise LinkError("the EGM sensor process did not start within 30 s")
        msg = self._out.recv()
        if msg[0] == "error":
            self.proc.join(5)
            raise LinkError(msg[1])
        self.ports: dict[str, int] = msg[1]
        self.realtime_note: str | None = msg[2]
        self.read = 0  # rows consumed
        self.report: dict | None = None
        self._cmd_id = 0

    # -- commands
    def command(self, kind: str, payload: object = None) -> int:
        """Switch the sensor to ``hold``, ``traj`` (payload: the Trajectory) or ``stream``; the id."""
        self._cmd_id += 1
        self._send((kind, self._cmd_id, payload))
        return self._cmd_id

    def setpoint(self, cmd_id: int, n: int, q: np.ndarray, qd: np.ndarray) -> None:
        self._send(("sp", cmd_id, n, np.asarray(q, dtype=float), np.asarray(qd, dtype=float)))

    def _send(self, msg: tuple) -> None:
        try:
            self._cmd.send(msg)
        except (BrokenPipeError, OSError):
            raise LinkError(self._why()) from None

    # -- rows
    @property
    def available(self) -> int:
        return int(self._counter.value)

    def latest(self, timeout: float) -> np.ndarray:
        """The newest row (skipping any not read), waiting up to ``timeout`` s for the first."""
        if self.available == 0:
            self.next(timeout)
        self.read = self.available
        return self.ring[(self.read - 1) % RING_ROWS].copy()

    def next(self, timeout: float = 0.5) -> np.ndarray:
        """The next row in order; raises :class:`LinkError` when none comes within ``timeout`` s."""
        end = time.monotonic() + timeout
        while True:
            self._drain_wake()  # before looking: a row published after the look wakes the select
            n = self.available
            if n > self.read:
                if n - self.read > RING_ROWS - 16:
                    raise LinkError(f"fell {n - self.read} cycles behind the robot (more than the ring holds)")
                row = self.ring[self.read % RING_ROWS].copy()
                self.read += 1
                return row
            left = end - time.monotonic()
            if left <= 0 or not self.proc.is_alive() and self.available == n:
                raise LinkError(self._why(timeout))
            if self._wake_r < 0:
                time.sleep(min(left, 0.005))
            else:
                select.select([self._wake_r], [], [], min(left, 0.05))

    def _drain_wake(self) -> None:
        if self._wake_r < 0:
            return
        try:
            while os.read(self._wake_r, 4096):
                pass
        except (BlockingIOError, OSError):
            pass

    def _why(self, timeout: float | None = None) -> str:
        rep = self.close()
        if rep and rep.get("reason"):
            return f"EGM link ended: {rep['reason']}"
        return f"no EgmRobot cycle within {timeout:g} s" if timeout else "the EGM sensor process ended"

    def close(self, timeout: float = 3.0) -> dict | None:
        """Stop the sensor (it holds the last setpoint for a moment) and return its report."""
        if self.report is None and self.proc.pid is not None:
            try:
                self._cmd.send(("quit",))
            except (BrokenPipeError, OSError):
                pass
            if self._out.poll(timeout):
                try:
                    msg = self._out.recv()
                    if msg[0] == "report":
                        self.report = msg[1]
                except EOFError:
                    pass
            self.proc.join(timeout)
            if self.proc.is_alive():
                self.proc.kill()
                self.proc.join(1)
            self.report = self.report or {}
        if self._wake_r >= 0 and not self.proc.is_alive():
            os.close(self._wake_r)
            os.close(self._wake_w)
            self._wake_r = self._wake_w = -1
        return self.report
