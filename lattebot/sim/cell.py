"""The robot cell on the MuJoCo workcell: :class:`lattebot.task.cell.Cell` for the recipe.

:class:`MujocoCell` drives the physics only through the servos (:class:`lattebot.sim.run.Servo`,
250 Hz setpoints interpolated at every 1 kHz physics step) and reads only what a YuMi cell reads:
joints, the controller's flange pose, the wrist F/T sensors (noise and bias as configured), the
grippers and the overhead camera. The simulated world's processes are observers, installed when the
episode starts and outside the recipe:

- ``observers`` (the workcell's list): called with the servo after every setpoint period, wherever
  the physics is advanced from: the whole-job log, a video, the espresso machine filling the cup.
- ``stream_observers``: called once for every setpoint of a stream, after the recipe has read that
  setpoint's sensors (``observer(context, k, last)``): the pour's milk transfer, which changes the
  vessels' masses and so must not run between a physics step and its sensor reading.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from lattebot.errors import InputError, LattebotError
from lattebot.motion.trajectory import DEFAULT_RATE, Trajectory
from lattebot.robot.frames import table_to_body
from lattebot.sim import grasp
from lattebot.sim.run import RunConfig, Servo, execute, unexpected_contacts
from lattebot.sim.scene import SIDES, Workcell
from lattebot.task.cell import FINGER_SPEED, RGBD, GripResult, Monitor, MotionResult, Wrench, arm_index

_SITE = {"left": "ft_l", "right": "ft_r"}


class EspressoMachine:
    """The machine's spout as a device: :meth:`pull_shot` starts a shot; an observer of every servo
    period (installed with the cell) fills the vessel under the spout at ``flow_ml_s``. The shot goes
    into the cup's liquid mass (what the wrist feels), every ``update_every`` periods and at its end."""

    def __init__(self, cell: Workcell, flow_ml_s: float, density: float, update_every: int = 10) -> None:
        self.cell, self.flow_ml_s, self.density, self.update_every = cell, flow_ml_s, density, update_every
        self.target_ml = 0.0
        self.dispensed_ml = 0.0
        self._k = 0
        self.running = False

    def pull_shot(self, ml: float) -> None:
        if not (np.isfinite(ml) and 0 < ml <= 120):
            raise InputError(f"an espresso shot must be 0..120 ml, got {ml}")
        self.target_ml, self.dispensed_ml, self._k, self.running = float(ml), 0.0, 0, True

    def shot_done(self) -> bool:
        return not self.running

    def __call__(self, servo: Servo) -> None:
        if not self.running:
            return
        self.dispensed_ml = min(self.target_ml, self.dispensed_ml + self.flow_ml_s / servo.rate)
        self._k += 1
        if self._k % self.update_every == 0 or self.dispensed_ml >= self.target_ml:
            self.cell.set_liquid("cup", self.dispensed_ml, self.density)
        if self.dispensed_ml >= self.target_ml:
            self.running = False


class MujocoStream:
    """Setpoints one at a time on one servo (the references carry over from setpoint to setpoint)."""

    def __init__(self, cell: "MujocoCell", context: object | None) -> None:
        self.cell = cell
        self.servo = Servo(cell.workcell, cell.rate)
        self.servo.reset_to_measured()
        self.context = context
        self._pending: int | None = None
        self._k = 0

    def _flush(self, last: bool) -> None:
        if self._pending is not None and self.context is not None:
            for observe in self.cell.stream_observers:
                observe(self.context, self._pending, last)
        self._pending = None

    def send(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, fingers: np.ndarray | None = None) -> str | None:
        self._flush(last=False)
        self.cell._holding = None
        self.servo.period(q, qd, qdd, fingers)
        if self.context is not None:
            self._pending, self._k = self._k, self._k + 1
        _, over = unexpected_contacts(self.cell.workcell, self.cell.contact_limit)
        if over:
            a, b, f = max(over, key=lambda x: x[2])
            return f"{a} touched {b} with {f:.1f} N"
        return None

    def end_context(self) -> None:
        self._flush(last=True)
        self.context = None


class MujocoCell:
    """:class:`lattebot.task.cell.Cell` on a :class:`~lattebot.sim.scene.Workcell`."""

    def __init__(self, workcell: Workcell, rate: float = DEFAULT_RATE, espresso_flow_ml_s: float = 8.0,
                 coffee_density: float = 1000.0) -> None:
        self.workcell = workcell
        self.rate = float(rate)
        self.ft_force_noise = float(workcell.config.ft.force_noise)
        # The servos get the plan with its speeds and accelerations each period: no kicks.
        self.ft_transient_readings = 0
        self.max_grip_force = float(workcell.config.grip_force)
        self.contact_limit = RunConfig().contact_limit
        self.espresso = EspressoMachine(workcell, espresso_flow_ml_s, coffee_density)
        self.stream_observers: list[Callable[[object, int, bool], None]] = []
        self._holding: Servo | None = None

    @property
    def observers(self) -> list:
        """The per-period observers (see the module docstring); append recorders here."""
        return self.workcell.observers

    def install(self) -> None:
        """Start the episode's processes: the espresso machine (after any recorder already added)."""
        if self.espresso not in self.workcell.observers:
            self.workcell.observers.append(self.espresso)

    # -- clock, joints, sensors
    def time(self) -> float:
        return float(self.workcell.data.time)

    def link_loss(self, window_s: float = 1.0) -> float:
        return 0.0  # the recipe steps the physics itself: no cycle goes missing

    def measured_q(self) -> np.ndarray:
        return self.workcell.arm_q()

    def flange_pose(self, side: str) -> np.ndarray:
        import mujoco

        arm_index(side)
        w = self.workcell
        sid = mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_SITE, _SITE[side])
        T = np.eye(4)
        T[:3, :3] = w.data.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = w.data.site_xpos[sid]
        return table_to_body(T)

    def wrench(self, side: str) -> Wrench:
        return self.workcell.ft(side)

    # -- motion
    def execute(self, traj: Trajectory, monitor: Monitor | None = None, settle: float = 0.0) -> MotionResult:
        self._holding = None
        on = None if monitor is None else (lambda _w, t: monitor(self, t))
        r = execute(self.workcell, traj, RunConfig(rate=self.rate, hold_after=settle), on_setpoint=on,
                    start="measured")
        self.last_run = r
        return MotionResult(r.completed, r.stop_reason, r.tracking_max, r.stable)

    def hold(self, duration: float, each: Callable[[], bool | None] | None = None) -> None:
        servo = Servo(self.workcell, self.rate)
        servo.hold(duration, each=each)
        self._holding = servo

    def stream(self, context: object | None = None) -> MujocoStream:
        return MujocoStream(self, context)

    # -- grippers
    def gripper_opening(self) -> np.ndarray:
        return self.workcell.gripper_opening()

    def gripper_force(self, side: str) -> float:
        w = self.workcell
        return float(-w.data.actuator_force[w.finger_actuators[arm_index(side)]].mean())

    def gripper_command(self) -> np.ndarray:
        return grasp.gripper_command(self.workcell)

    def open_gripper(self, side: str, opening: float) -> None:
        self._holding = None
        grasp.open_gripper(self.workcell, side, opening)

    def close_gripper(self, side: str, force: float, speed: float = FINGER_SPEED, timeout: float = 2.0,
                      monitor: Callable[[], str | None] | None = None) -> GripResult:
        if monitor is None:
            self._holding = None
            r = grasp.close_gripper(self.workcell, side, force=force, speed=speed, timeout=timeout)
            return GripResult(r.outcome, r.opening, r.force, r.duration)
        # A probing close: the fingers stop where the monitor says. It continues the servo of a hold
        # that came straight before it (the arms keep the reference they were holding).
        i = arm_index(side)
        if not 0 < speed <= FINGER_SPEED:
            raise InputError(f"finger speed must be in (0, {FINGER_SPEED}] m/s, got {speed}")
        w = self.workcell
        servo = self._holding or Servo(w, self.rate)
        self._holding = None
        fingers = servo.fingers.copy()
        target = float(w.gripper_opening()[i])
        for k in range(int(round(timeout * servo.rate))):
            target -= speed / servo.rate
            fingers[i] = target
            servo.period(servo.q_ref, np.zeros(14), np.zeros(14), fingers)
            why = monitor()
            if why:
                opening = float(w.gripper_opening()[i])
                fingers[i] = opening  # stop the fingers where they are
                servo.hold(0.02, fingers)
                return GripResult("stopped", opening, self.gripper_force(side), (k + 1) / servo.rate, why)
        raise LattebotError(f"{side} gripper did not stop within {timeout} s")

    # -- camera
    def overhead_rgbd(self) -> RGBD:
        from lattebot.sim.perception import overhead_rgbd

        return overhead_rgbd(self.workcell)


assert set(SIDES) == set(_SITE)
