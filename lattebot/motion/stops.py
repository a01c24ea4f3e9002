"""Jerk-limited motion that ends early: a stop from motion, and a guarded straight line that
decelerates to rest when told it touched.

Both are setpoint generators (Ruckig online, one call per servo period): the caller streams each
setpoint to the robot and tells the guarded line when its force guard tripped. Radians, seconds.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig

from lattebot.errors import LattebotError
from lattebot.motion.joint_move import PlanningError
from lattebot.motion.limits import JointLimits
from lattebot.motion.trajectory import arm_slice
from lattebot.robot import yumi

#: Peak TCP acceleration (m/s^2) and jerk (m/s^3) of a guarded line: after a touch the arm stops
#: within about half a millimetre and does not press the vessel into the table.
GUARDED_ACCELERATION = 0.5
GUARDED_JERK = 4.0
#: Fraction of each joint's acceleration and jerk limit that a guarded line may use.
GUARDED_JOINT_MARGIN = 0.8
#: Samples of the line's joint path (spline knots over s in [0, 1]).
GUARDED_KNOTS = 41
#: The longest a guarded line may take (s).
GUARDED_TIMEOUT_S = 20.0


def stop_from_motion(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, limits: JointLimits,
                     rate: float) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Setpoints (q, qd, qdd) that bring all joints from a moving state to rest within ``limits``
    (Ruckig's velocity interface), so that the next motion, which starts at rest, joins without a
    jerk. Nothing when already at rest; at most 2 s."""
    if np.abs(qd).max() < 1e-9 and np.abs(qdd).max() < 1e-9:
        return
    n = len(q)
    otg, inp, out = Ruckig(n, 1.0 / rate), InputParameter(n), OutputParameter(n)
    inp.control_interface = ControlInterface.Velocity
    inp.current_position, inp.current_velocity, inp.current_acceleration = q, qd, qdd
    inp.target_velocity, inp.target_acceleration = np.zeros(n), np.zeros(n)
    inp.max_velocity = limits.velocity
    inp.max_acceleration = limits.acceleration
    inp.max_jerk = limits.jerk
    for _ in range(int(2 * rate)):
        res = otg.update(inp, out)
        out.pass_to_input(inp)
        yield np.array(out.new_position), np.array(out.new_velocity), np.array(out.new_acceleration)
        if res == Result.Finished:
            break


class GuardedLine:
    """A slow straight line of one TCP from ``T0`` to ``T1`` (yumi_body) at ``speed`` m/s, timed online
    by Ruckig on the path parameter. :meth:`step` gives the next 14-joint setpoint; after
    :meth:`touched` the line decelerates to rest within the joint limits (a touch-down, not an
    emergency stop). ``done`` once it reached the goal or came to rest. Raises PlanningError when
    the line leaves the arm's reach."""

    def __init__(self, side: str, q_start: np.ndarray, T0: np.ndarray, T1: np.ndarray, speed: float,
                 limits: JointLimits, rate: float) -> None:
        from scipy.interpolate import CubicSpline

        self.sl = sl = arm_slice(side)
        arm = yumi.arm(side)
        self.length = length = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        self.q_hold = np.asarray(q_start, dtype=float).copy()
        self.done = length < 1e-4
        self.is_touched = False
        self.max_steps = int(GUARDED_TIMEOUT_S * rate)
        if self.done:
            return
        s_grid = np.linspace(0.0, 1.0, GUARDED_KNOTS)
        psi = float(arm.sew_angle(q_start[sl]))
        qs, seed = [], q_start[sl]
        for sv in s_grid:
            T = T0.copy()
            T[:3, 3] = T0[:3, 3] + sv * (T1[:3, 3] - T0[:3, 3])
            try:
                seed = arm.ik_nearest(T, seed, frame="tcp", psi=psi)
            except LattebotError as exc:
                raise PlanningError(str(exc)) from None
            qs.append(seed)
        self.path = CubicSpline(s_grid, np.array(qs), axis=0)  # q(s); not clamped: dq/ds is not 0 at the ends
        self.otg, self.inp, self.out = Ruckig(1, 1.0 / rate), InputParameter(1), OutputParameter(1)
        inp = self.inp
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
        inp.max_velocity = [speed / length]
        # Less than GUARDED_ACCELERATION/JERK where the joints move fast along this line (the path's
        # dq/ds), so that they stay inside GUARDED_JOINT_MARGIN of their limits.
        q_s = np.abs(self.path(s_grid, 1)).max(axis=0)
        lim = limits.arm(side)
        m = GUARDED_JOINT_MARGIN
        inp.max_acceleration = [min(GUARDED_ACCELERATION / length, float(np.min(m * lim.acceleration / np.maximum(q_s, 1e-9))))]
        inp.max_jerk = [min(GUARDED_JERK / length, float(np.min(m * lim.jerk / np.maximum(q_s, 1e-9))))]

    def touched(self) -> None:
        """The guard felt contact: decelerate to rest from here."""
        if not self.is_touched:
            self.is_touched = True
            self.inp.control_interface = ControlInterface.Velocity
            self.inp.target_velocity, self.inp.target_acceleration = [0.0], [0.0]

    def step(self, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next setpoint (14 each), the other arm at ``q_ref``'s values."""
        res = self.otg.update(self.inp, self.out)
        self.out.pass_to_input(self.inp)
        sv, sd, sdd = self.out.new_position[0], self.out.new_velocity[0], self.out.new_acceleration[0]
        q = q_ref.copy()
        q[self.sl] = self.path(min(max(sv, 0.0), 1.0))
        qd, qdd = np.zeros(len(q)), np.zeros(len(q))
        qd[self.sl] = self.path(sv, 1) * sd
        qdd[self.sl] = self.path(sv, 2) * sd * sd + self.path(sv, 1) * sdd
        if res == Result.Finished or (self.is_touched and abs(sd) < 1e-9 and abs(sdd) < 1e-9):
            self.done = True
        return q, qd, qdd
