"""The whole job at the servo rate: every setpoint the servos were told and every sensor reading.

:class:`JobLog` is an observer of the workcell (``Workcell.observers``): it records one row per
setpoint period wherever the physics is advanced from, and calls an optional ``video`` recorder.
Other recorders hook in the same way: append a callable taking the :class:`~lattebot.sim.run.Servo`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lattebot.motion.trajectory import Trajectory
from lattebot.sim import grasp
from lattebot.sim.run import Servo


@dataclass
class JobLog:
    """The whole job at 250 Hz: servo references, measurements, grippers and F/T (both arms, sensor
    frames, as read)."""

    t: list = field(default_factory=list)
    q_ref: list = field(default_factory=list)
    qd_ref: list = field(default_factory=list)
    qdd_ref: list = field(default_factory=list)
    q: list = field(default_factory=list)
    grip: list = field(default_factory=list)
    force: list = field(default_factory=list)
    torque: list = field(default_factory=list)
    video: Callable | None = None

    def __call__(self, servo: Servo) -> None:
        c = servo.cell
        self.t.append(float(c.data.time))
        self.q_ref.append(servo.q_ref.copy())
        self.qd_ref.append(servo.qd_ref.copy())
        self.qdd_ref.append(servo.qdd_ref.copy())
        self.q.append(c.arm_q())
        self.grip.append(grasp.gripper_command(c))
        fl, fr = c.ft("left"), c.ft("right")
        self.force.append(np.stack([fl.force, fr.force]))
        self.torque.append(np.stack([fl.torque, fr.torque]))
        if self.video is not None:
            self.video(c, float(c.data.time))

    def trajectory(self) -> Trajectory:
        """The commanded trajectory of the whole job (the servo references)."""
        t = np.asarray(self.t)
        return Trajectory(t - t[0], np.asarray(self.q_ref), np.asarray(self.qd_ref), np.asarray(self.qdd_ref),
                          np.asarray(self.grip))

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(getattr(self, k)) for k in ("t", "q_ref", "q", "grip", "force", "torque")}
