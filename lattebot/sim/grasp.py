"""The smart grippers' actuation in the workcell: close with a force, open to an opening.

- :func:`close_gripper`: close one gripper at the smart gripper's speed until the fingers push with
  the requested force (an object is held) or reach the requested opening (nothing there).
- :func:`open_gripper`: open one gripper and wait until it is there.
- :func:`gripper_command`: what each gripper was last told, as trajectory values.

What the recipe does with them (guarded approach, re-centring grasp, slip watch, payload from the
F/T sensor) is :mod:`lattebot.task.grasping`, on any robot cell. Openings in metres per finger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lattebot.errors import InputError, LattebotError
from lattebot.sim.run import Servo
from lattebot.sim.scene import GRIPPER_KP, SIDES, Workcell
from lattebot.task.cell import FINGER_SPEED

#: A close that reaches this fraction of the asked force holds something.
FORCE_REACHED = 0.95


@dataclass(frozen=True)
class CloseResult:
    """How a close ended: ``"force"`` (holding something, ``opening`` m per finger) or ``"position"``
    (reached the requested opening: nothing between the fingers); finger force (N), time (s)."""

    outcome: str
    opening: float
    force: float
    duration: float


def _side_index(side: str) -> int:
    if side not in SIDES:
        raise InputError(f"arm side must be 'left' or 'right', got {side!r}")
    return SIDES.index(side)


def close_gripper(cell: Workcell, side: str, force: float = 20.0, until_opening: float = 0.0005,
                  speed: float = FINGER_SPEED, timeout: float = 2.0, servo: Servo | None = None) -> CloseResult:
    """Close one gripper, arms holding still, until the finger force reaches ``force`` (N) or the
    opening reaches ``until_opening`` (m). On force, the fingers keep squeezing with ``force``."""
    i = _side_index(side)
    limit = float(cell.config.grip_force)
    if not 0 < force <= limit:
        raise InputError(f"grip force must be in (0, {limit}] N, got {force}")
    servo = servo or Servo(cell)
    fingers = servo.fingers.copy()
    target = float(cell.gripper_opening()[i])
    t = 0.0
    while t < timeout:
        target -= speed / servo.rate
        fingers[i] = target
        servo.period(servo.q_ref, np.zeros(14), np.zeros(14), fingers)
        t += 1.0 / servo.rate
        opening = float(cell.gripper_opening()[i])
        f = float(-cell.data.actuator_force[cell.finger_actuators[i]].mean())
        if f >= FORCE_REACHED * force and opening > until_opening:
            fingers[i] = opening - force / GRIPPER_KP
            servo.hold(0.1, fingers)
            f = float(-cell.data.actuator_force[cell.finger_actuators[i]].mean())
            return CloseResult("force", float(cell.gripper_opening()[i]), f, t + 0.1)
        if opening <= until_opening:
            return CloseResult("position", opening, f, t)
    raise LattebotError(f"{side} gripper did not close within {timeout} s")


def open_gripper(cell: Workcell, side: str, opening: float = 0.02, servo: Servo | None = None) -> None:
    """Release: open one gripper to ``opening`` (m per finger) and wait until it is there."""
    i = _side_index(side)
    if not 0 <= opening <= 0.025:
        raise InputError("gripper opening must be 0..0.025 m")
    servo = servo or Servo(cell)
    fingers = servo.fingers.copy()
    fingers[i] = opening
    servo.hold(1.0, fingers, each=lambda: abs(cell.gripper_opening()[i] - opening) < 2e-4)


def gripper_command(cell: Workcell) -> np.ndarray:
    """The grippers' current commands (2,) as trajectory values: an opening (m), 0 while squeezing."""
    c = cell.data.ctrl[cell.finger_actuators[:, 0]]
    return np.where(c < 0, 0.0, np.clip(c, 0.0, 0.025))
