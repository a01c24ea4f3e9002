"""Execute a :class:`~lattebot.motion.trajectory.Trajectory` in the workcell.

The controller works like ABB's EGM path: setpoints at 250 Hz (the trajectory resampled), which the
joint servos interpolate (cubic Hermite on position and velocity) at every physics step (1 kHz by
default). Each servo is a PD on the interpolated setpoint plus inverse-dynamics feedforward of the
setpoint (MuJoCo ``mj_inverse`` on a contact-free copy of the model, with the current liquid masses),
fed through one MuJoCo position actuator per joint, so the actuator force is the joint torque and is
clamped at the URDF effort limit.

Recorded at every setpoint: joint reference and measurement, torques, both flange F/T sensors,
gripper reference, opening and finger force, robot contact forces. A robot contact that is not a
finger on a prop with a normal force above ``RunConfig.contact_limit`` is an unexpected contact: the
arms stop where they are (hold the measured pose), as YuMi's collision detection does, and the result
says where and when. Non-finite state or a runaway velocity stops the run as unstable.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lattebot.errors import InputError, JointLimitError
from lattebot.motion.trajectory import Trajectory
from lattebot.sim.scene import SIDES, Workcell

#: Trajectory gripper values at or below this (m) mean "grip": close with the full grip force.
GRIP_COMMAND = 0.0005
#: Finger actuator target used to squeeze (m, below the closed stop so the force clamp decides).
SQUEEZE_TARGET = -0.02
#: Joint speeds above this (rad/s) mean the simulation ran away.
RUNAWAY_SPEED = 50.0
#: A run refuses setpoints that accelerate a joint faster than this many times the planner's default
#: acceleration limit (motion/limits.py: full speed in 0.4 s, so here full speed in 40 ms). ABB does not
#: publish YuMi's acceleration limits; the planner's are deliberately gentle, and the sim's own quintic
#: moves (grasp.joint_move) reach up to about 4.4 times them on short moves.
ACCELERATION_FACTOR = 10.0
#: Longest trajectory a run accepts (s): 250 Hz setpoints for 15 minutes (docs/limits.md).
MAX_RUN_DURATION = 900.0


@dataclass(frozen=True)
class RunConfig:
    """Execution settings: setpoint rate (Hz), unexpected-contact normal-force limit (N), whether to
    stop on it, how long to hold after the end or a stop (s), and the joint limit tolerance (rad)."""

    rate: float = 250.0
    contact_limit: float = 15.0
    stop_on_contact: bool = True
    hold_after: float = 0.2
    limit_tolerance: float = 1e-6

    def __post_init__(self) -> None:
        if not (10.0 <= self.rate <= 1000.0):
            raise InputError(f"setpoint rate must be 10..1000 Hz, got {self.rate}")
        if not self.contact_limit > 0:
            raise InputError("contact force limit must be positive (N)")
        if not self.hold_after >= 0:
            raise InputError("hold time must be >= 0 s")


@dataclass(frozen=True)
class ContactEvent:
    """An unexpected contact: time (s), the robot body and what it touched, normal force (N)."""

    t: float
    robot_body: str
    other_body: str
    force: float


@dataclass(frozen=True)
class RunResult:
    """What happened. Arrays are per setpoint: t (K,) s; q_ref, q (K, 14) rad; tau (K, 14) N m;
    ft_force, ft_torque (K, 2, 3) N, N m in each flange frame (left, right, noisy as read);
    gripper_ref, gripper (K, 2) m; finger_force (K, 2) N (closing force, positive squeezes);
    contact_force (K,) N (largest unexpected robot contact normal force)."""

    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    ft_force: np.ndarray
    ft_torque: np.ndarray
    gripper_ref: np.ndarray
    gripper: np.ndarray
    finger_force: np.ndarray
    contact_force: np.ndarray
    contacts: tuple[ContactEvent, ...]
    completed: bool
    stop_reason: str | None
    stable: bool

    @property
    def tracking_error(self) -> np.ndarray:
        """q - q_ref (K, 14) rad, during the trajectory."""
        return self.q - self.q_ref

    @property
    def tracking_rms(self) -> float:
        """RMS joint tracking error over all joints and setpoints (rad)."""
        return float(np.sqrt(np.mean(self.tracking_error**2)))

    @property
    def tracking_max(self) -> float:
        return float(np.max(np.abs(self.tracking_error)))

    def summary(self) -> dict:
        return {
            "completed": self.completed,
            "stable": self.stable,
            "stop_reason": self.stop_reason,
            "duration_s": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "tracking_rms_mrad": 1e3 * self.tracking_rms,
            "tracking_max_mrad": 1e3 * self.tracking_max,
            "max_unexpected_contact_N": float(self.contact_force.max()) if len(self.contact_force) else 0.0,
            "contacts": [vars(c) for c in self.contacts[:20]],
        }


class Servo:
    """The joint servos and grippers of a workcell: advances the physics one setpoint period at a time.

    ``period(q1, qd1, qdd1, fingers)`` moves the references from the previous setpoint to the new one
    (rad, rad/s, rad/s^2, 14 each) over 1/rate seconds; ``fingers`` (2,) are finger actuator targets
    (m, left and right gripper; below 0 squeezes).
    """

    def __init__(self, cell: Workcell, rate: float = 250.0) -> None:
        import mujoco

        self.cell = cell
        m = cell.model
        self.dt = float(m.opt.timestep)
        self.rate = rate
        self.substeps = max(1, int(round(1.0 / (rate * self.dt))))
        if abs(self.substeps * self.dt * rate - 1.0) > 1e-6:
            raise InputError(f"setpoint period 1/{rate} s is not a whole number of {self.dt} s physics steps")
        self.kp = m.actuator_gainprm[cell.arm_actuators, 0].copy()
        self.kv = -m.actuator_biasprm[cell.arm_actuators, 2].copy()
        self._id_model = copy.copy(m)
        self._id_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self._id_data = mujoco.MjData(self._id_model)
        self.q_ref = cell.arm_q()
        self.qd_ref = np.zeros(14)
        self.qdd_ref = np.zeros(14)
        self.ff = self.feedforward(self.q_ref, self.qd_ref, self.qdd_ref)
        self.fingers = cell.data.ctrl[cell.finger_actuators[:, 0]].copy()

    def feedforward(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Inverse-dynamics joint torques (14,) N m for the arms at (q, qd, qdd), current masses."""
        import mujoco

        c, m, d = self.cell, self._id_model, self._id_data
        src = c.model
        m.body_mass[:] = src.body_mass
        m.body_ipos[:] = src.body_ipos
        m.body_inertia[:] = src.body_inertia
        d.qpos[:] = c.data.qpos
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        d.qpos[c.arm_qadr] = q
        d.qvel[c.arm_dofadr] = qd
        d.qacc[c.arm_dofadr] = qdd
        mujoco.mj_inverse(m, d)
        return d.qfrc_inverse[c.arm_dofadr].copy()

    def reset_to_measured(self) -> None:
        """Aim the servos at the measured pose, at rest (after a stop or a teleport)."""
        self.q_ref = self.cell.arm_q()
        self.qd_ref = np.zeros(14)
        self.qdd_ref = np.zeros(14)
        self.ff = self.feedforward(self.q_ref, self.qd_ref, self.qdd_ref)

    def period(self, q1: np.ndarray, qd1: np.ndarray, qdd1: np.ndarray, fingers: np.ndarray | None = None) -> None:
        import mujoco

        c, m, d = self.cell, self.cell.model, self.cell.data
        q0, qd0, ff0 = self.q_ref, self.qd_ref, self.ff
        ff1 = self.feedforward(q1, qd1, qdd1)
        if fingers is not None:
            self.fingers = np.asarray(fingers, dtype=float)
            d.ctrl[c.finger_actuators[:, 0]] = self.fingers
            d.ctrl[c.finger_actuators[:, 1]] = self.fingers
        h = 1.0 / self.rate
        n = self.substeps
        for i in range(n):
            s = i / n  # the reference at the start of each physics step (its time now)
            s2, s3 = s * s, s * s * s
            q = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * h * qd0 + (3 * s2 - 2 * s3) * q1 + (s3 - s2) * h * qd1
            qd = ((6 * s2 - 6 * s) * q0 + (6 * s - 6 * s2) * q1) / h + (3 * s2 - 4 * s + 1) * qd0 + (3 * s2 - 2 * s) * qd1
            ff = (1 - s) * ff0 + s * ff1
            # Position actuator: kp (ctrl - q) - kv qd  ==  kp (q_ref - q) + kv (qd_ref - qd) + ff.
            d.ctrl[c.arm_actuators] = q + (ff + self.kv * qd) / self.kp
            mujoco.mj_step(m, d)
        self.q_ref, self.qd_ref, self.qdd_ref, self.ff = q1, qd1, qdd1, ff1
        for observe in c.observers:
            observe(self)

    def hold(self, duration: float, fingers: np.ndarray | None = None,
             each: Callable[[], bool | None] | None = None) -> None:
        """Hold the current references for ``duration`` s; ``each()`` after every period may return
        True to stop early."""
        for _ in range(int(round(duration * self.rate))):
            self.period(self.q_ref, np.zeros(14), np.zeros(14), fingers)
            if each is not None and each():
                return


def finger_targets(gripper: np.ndarray) -> np.ndarray:
    """Trajectory gripper openings (2,) m -> finger actuator targets: a closed command squeezes."""
    g = np.asarray(gripper, dtype=float)
    return np.where(g <= GRIP_COMMAND, SQUEEZE_TARGET, g)


def check_trajectory(traj: Trajectory, tol: float = 1e-6) -> None:
    """Refuse a trajectory that commands past a joint position or velocity limit, or a gripper
    opening outside 0..25 mm. Raises :class:`JointLimitError` / :class:`InputError`."""
    from lattebot.robot import yumi

    lo = np.concatenate([yumi.arm(s).lower for s in SIDES])
    hi = np.concatenate([yumi.arm(s).upper for s in SIDES])
    vmax = np.concatenate([yumi.arm(s).max_velocity for s in SIDES])
    names = [n for s in SIDES for n in yumi.arm(s).joint_names]
    bad = np.where((traj.q < lo - tol) | (traj.q > hi + tol))
    if len(bad[0]):
        i, j = bad[0][0], bad[1][0]
        raise JointLimitError(f"trajectory sample {i} (t={traj.t[i]:.3f} s) puts {names[j]} at {traj.q[i, j]:.4f} rad, "
                              f"outside its limits [{lo[j]:.4f}, {hi[j]:.4f}]")
    bad = np.where(np.abs(traj.qd) > vmax * (1 + 1e-3) + tol)
    if len(bad[0]):
        i, j = bad[0][0], bad[1][0]
        raise JointLimitError(f"trajectory sample {i} (t={traj.t[i]:.3f} s) moves {names[j]} at {traj.qd[i, j]:.3f} "
                              f"rad/s, above its limit {vmax[j]:.3f} rad/s")
    if np.any(traj.gripper < -tol) or np.any(traj.gripper > 0.025 + tol):
        raise InputError("trajectory gripper openings must be 0..0.025 m")
    if traj.duration > MAX_RUN_DURATION:
        raise InputError(f"trajectory lasts {traj.duration:.6g} s, more than the {MAX_RUN_DURATION:g} s cap on one "
                         "run (docs/limits.md); split it")


def check_commanded(sp: Trajectory, rate: float, tol: float = 1e-6) -> None:
    """Refuse setpoints that the servos would have to follow faster than a joint's velocity or
    acceleration limit, judged from the positions and times themselves (any number of rows).

    ``sp`` are the setpoints as :func:`execute` sends them, one every ``1/rate`` s, starting and
    ending at rest (the servos hold still before and after). Per period: the mean velocity
    ``dq / h`` must stay within the velocity limit and the mean acceleration ``d(qd) / h`` within
    :data:`ACCELERATION_FACTOR` times the planner's acceleration limit; both are lower
    bounds of the peaks the servos see, so a trajectory within its limits always passes.
    """
    from lattebot.motion.limits import default_limits

    lim = default_limits()
    names = [n for s in SIDES for n in _joint_names(s)]
    h = 1.0 / rate
    if len(sp.t) < 2:
        return
    mean_v = np.diff(sp.q, axis=0) / h
    bad = np.argwhere(np.abs(mean_v) > lim.velocity * (1 + 1e-3) + tol)
    if len(bad):
        k, j = bad[0]
        raise JointLimitError(
            f"trajectory moves {names[j]} by {sp.q[k + 1, j] - sp.q[k, j]:+.4g} rad between t={sp.t[k]:.4f} s and "
            f"{sp.t[k + 1]:.4f} s: {abs(mean_v[k, j]):.4g} rad/s, above its {lim.velocity[j]:.3f} rad/s limit; "
            "slow it down (lattebot plan makes moves within the limits)")
    qd = np.vstack([np.zeros(14), sp.qd[1:], np.zeros(14)])  # the servos start and end at rest
    mean_a = np.diff(qd, axis=0) / h
    amax = lim.acceleration * ACCELERATION_FACTOR
    bad = np.argwhere(np.abs(mean_a) > amax * (1 + 1e-3) + tol)
    if len(bad):
        k, j = bad[0]
        t = sp.t[min(int(k), len(sp.t) - 1)]
        raise JointLimitError(
            f"trajectory accelerates {names[j]} at {abs(mean_a[k, j]):.4g} rad/s^2 near t={t:.4f} s, above its "
            f"{amax[j]:.3f} rad/s^2 cap ({ACCELERATION_FACTOR:g} x the planner's limit, docs/limits.md); give it more time "
            "(lattebot plan makes moves within the limits)")


def _joint_names(side: str) -> tuple[str, ...]:
    from lattebot.robot import yumi

    return yumi.arm(side).joint_names


class _Recorder:
    def __init__(self, n: int) -> None:
        self.n = 0
        z = lambda *s: np.zeros((n, *s))  # noqa: E731
        self.t, self.q_ref, self.q, self.tau = z(), z(14), z(14), z(14)
        self.ft_force, self.ft_torque = z(2, 3), z(2, 3)
        self.gripper_ref, self.gripper, self.finger_force, self.contact_force = z(2), z(2), z(2), z()

    def add(self, cell: Workcell, t: float, q_ref: np.ndarray, grip_ref: np.ndarray, contact: float) -> None:
        k = self.n
        d = cell.data
        self.t[k] = t
        self.q_ref[k] = q_ref
        self.q[k] = d.qpos[cell.arm_qadr]
        self.tau[k] = d.actuator_force[cell.arm_actuators]
        for i, side in enumerate(SIDES):
            w = cell.ft(side)
            self.ft_force[k, i], self.ft_torque[k, i] = w.force, w.torque
        self.gripper_ref[k] = grip_ref
        self.gripper[k] = cell.gripper_opening()
        self.finger_force[k] = -d.actuator_force[cell.finger_actuators].mean(axis=1)
        self.contact_force[k] = contact
        self.n += 1

    def result(self, contacts: list[ContactEvent], completed: bool, reason: str | None, stable: bool) -> RunResult:
        n = self.n
        return RunResult(self.t[:n], self.q_ref[:n], self.q[:n], self.tau[:n], self.ft_force[:n], self.ft_torque[:n],
                         self.gripper_ref[:n], self.gripper[:n], self.finger_force[:n], self.contact_force[:n],
                         tuple(contacts), completed, reason, stable)


def unexpected_contacts(cell: Workcell, limit: float) -> tuple[float, list[tuple[str, str, float]]]:
    """Largest normal force (N) of a robot contact that is not a finger touching a prop, and the
    contacts above ``limit`` as (robot body, other body, force)."""
    import mujoco

    m, d = cell.model, cell.data
    if d.ncon == 0:
        return 0.0, []
    g = np.asarray(d.contact.geom)[: d.ncon]
    body = m.geom_bodyid[g]
    robot = cell.robot_mask[body]
    finger_prop = (cell.finger_mask[body[:, 0]] & cell.prop_mask[body[:, 1]]) | (
        cell.finger_mask[body[:, 1]] & cell.prop_mask[body[:, 0]])
    idx = np.flatnonzero((robot[:, 0] | robot[:, 1]) & ~finger_prop)
    worst, over = 0.0, []
    f6 = np.zeros(6)
    for i in idx:
        mujoco.mj_contactForce(m, d, int(i), f6)
        f = abs(f6[0])
        worst = max(worst, f)
        if f > limit:
            b1, b2 = int(body[i, 0]), int(body[i, 1])
            if not robot[i, 0]:
                b1, b2 = b2, b1
            over.append((m.body(b1).name, m.body(b2).name, f))
    return worst, over


def execute(cell: Workcell, traj: Trajectory, config: RunConfig | None = None,
            on_setpoint: Callable[[Workcell, float], str | None] | None = None,
            start: str = "teleport") -> RunResult:
    """Run ``traj`` in ``cell``. ``start="teleport"`` puts the arms at the first sample at rest first;
    ``"measured"`` requires them to be within 1 mrad of it already. ``on_setpoint(cell, t)`` is called
    after every setpoint (video frames, monitors); during the trajectory, a string it returns is a
    stop reason: the arms stop there as on an unexpected contact (a force guard uses this).
    Returns a :class:`RunResult`; never raises on physics."""
    config = config or RunConfig()
    check_trajectory(traj, config.limit_tolerance)
    sp = traj.sample(config.rate) if len(traj.t) > 1 else traj
    check_commanded(sp, config.rate, config.limit_tolerance)
    if start == "teleport":
        cell.set_arm_q(traj.q[0])
        cell.data.ctrl[cell.finger_actuators[:, 0]] = finger_targets(traj.gripper[0])
        cell.data.ctrl[cell.finger_actuators[:, 1]] = finger_targets(traj.gripper[0])
    elif start == "measured":
        err = np.abs(cell.arm_q() - traj.q[0]).max()
        if err > 1e-3:
            raise InputError(f"trajectory starts {err:.4f} rad from the measured arm pose (more than 1 mrad)")
    else:
        raise InputError(f"start must be 'teleport' or 'measured', got {start!r}")
    servo = Servo(cell, config.rate)
    servo.reset_to_measured()
    servo.q_ref = sp.q[0].copy()
    hold_n = int(round(config.hold_after * config.rate))
    rec = _Recorder(len(sp.t) + hold_n + 1)
    contacts: list[ContactEvent] = []
    t0 = float(cell.data.time)
    completed, reason, stable = True, None, True
    worst, over = unexpected_contacts(cell, config.contact_limit) if start == "teleport" else (0.0, [])
    rec.add(cell, t0, sp.q[0], sp.gripper[0], worst)
    if over:  # placed in contact: nothing may move from there
        contacts.extend(ContactEvent(t0, a, b, f) for a, b, f in over)
        if config.stop_on_contact:
            a, b, f = max(over, key=lambda x: x[2])
            completed, reason = False, f"unexpected contact at the start: {a} touches {b} with {f:.1f} N"
    period = 1.0 / config.rate
    for k in range(1, len(sp.t) if completed else 0):
        servo.period(sp.q[k], sp.qd[k], sp.qdd[k], finger_targets(sp.gripper[k]))
        t = t0 + k * period
        ok, why = _healthy(cell)
        worst, over = unexpected_contacts(cell, config.contact_limit)
        rec.add(cell, t, sp.q[k], sp.gripper[k], worst)
        stop = on_setpoint(cell, t) if on_setpoint is not None else None
        if not ok:
            completed, reason, stable = False, why, False
            break
        if over:
            contacts.extend(ContactEvent(t, a, b, f) for a, b, f in over)
            if config.stop_on_contact:
                a, b, f = max(over, key=lambda x: x[2])
                completed, reason = False, f"unexpected contact: {a} touched {b} with {f:.1f} N at t={t - t0:.3f} s"
                break
        if stop:
            completed, reason = False, f"{stop} at t={t - t0:.3f} s"
            break
    if stable:
        servo.reset_to_measured() if not completed else None
        for i in range(hold_n):
            servo.period(servo.q_ref, np.zeros(14), np.zeros(14))
            ok, why = _healthy(cell)
            worst, over = unexpected_contacts(cell, config.contact_limit)
            t = float(cell.data.time)
            rec.add(cell, t, servo.q_ref, sp.gripper[-1], worst)
            if on_setpoint is not None:
                on_setpoint(cell, t)
            if not ok:
                stable, completed, reason = False, False, why
                break
            if over and completed:
                contacts.extend(ContactEvent(t, a, b, f) for a, b, f in over)
                if config.stop_on_contact:
                    a, b, f = max(over, key=lambda x: x[2])
                    completed = False
                    reason = f"unexpected contact during the final hold: {a} touched {b} with {f:.1f} N at t={t - t0:.3f} s"
    return rec.result(contacts, completed, reason, stable)


def _healthy(cell: Workcell) -> tuple[bool, str | None]:
    d = cell.data
    if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
        return False, "simulation went non-finite (NaN)"
    v = float(np.max(np.abs(d.qvel[cell.arm_dofadr])))
    if v > RUNAWAY_SPEED:
        return False, f"simulation unstable: a joint reached {v:.0f} rad/s"
    return True, None
