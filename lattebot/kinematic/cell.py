"""A kinematic robot cell: :class:`lattebot.task.cell.Cell` with perfect tracking and simple,
explicit plants, for running the same recipe in seconds.

The arms are where they are told, exactly, one setpoint per period (no dynamics). The rest is
modelled just enough for every sensor the recipe reads to tell the truth of this little world:

- wrist F/T: the gripper's tool load and a held vessel's weight (shell + liquid), a vessel pushed
  into the table, a finger touching a handle first (the push across the jaws), an injected
  obstacle; white noise from a seeded generator;
- grippers: fingers move at the smart gripper's speed; a handle between them stops them (its
  width), off-centre handles touch one finger first; a closed grip holds the vessel rigidly;
- the overhead camera: an RGB-D frame ray-cast against the table and the cup's rim
  (:mod:`lattebot.kinematic.render`);
- the espresso machine fills a cup held under its spout; a pour moves milk by the pour model
  (:func:`lattebot.latte.transfer.transfer_step`) at the pitcher's real tilt.

Faults (:class:`KinematicFaults`): a missing pitcher, a cup that slips out on the lift, a cup turned
from its scenario yaw (an uneven grip), an obstacle over a place (an unexpected force).
Frames: table frame for the world's truth, yumi_body for kinematics, as everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from lattebot.errors import InputError, JointLimitError, LattebotError
from lattebot.latte.transfer import transfer_step
from lattebot.latte.vessels import COFFEE_DENSITY, MILK_DENSITY
from lattebot.motion.trajectory import DEFAULT_RATE, Trajectory, arm_slice
from lattebot.robot import yumi
from lattebot.robot.description import PAYLOAD_LIMIT, SMART_GRIPPER_COG, SMART_GRIPPER_MASS
from lattebot.robot.frames import GRAVITY, body_to_table
from lattebot.robot.geometry import transform
from lattebot.task.cell import FINGER_SPEED, GRIP_COMMAND, MAX_OPENING, RGBD, GripResult, Monitor, MotionResult, Wrench, arm_index
from lattebot.task.pour_plan import PourPlan, lip_local, rot_z
from lattebot.task.scenario import Scenario

from .world import KinematicWorld

#: Stiffness (N/m) of a vessel against the table, of a handle against a finger, of an obstacle.
TABLE_STIFFNESS = 5000.0
HANDLE_STIFFNESS = 500.0
OBSTACLE_STIFFNESS = 2000.0
#: Finger position gain (N/m): a squeezing finger's force per metre past the object's face.
GRIP_STIFFNESS = 2000.0
#: A TCP this close (m) across the jaws' other axes to a vessel's grasp point has its handle between
#: the fingers.
IN_JAWS = 0.008
#: A vessel under the espresso spout: its axis this close (m, horizontally) to the spout.
UNDER_SPOUT = 0.04
#: A slipping cup falls out once lifted this far (m).
SLIP_AFTER_LIFT = 0.01
_SIDES = ("left", "right")
_VESSEL = {"left": "cup", "right": "pitcher"}


@dataclass(frozen=True)
class KinematicFaults:
    """``pitcher_missing``; ``cup_slips``: the cup falls out of the grip on every lift;
    ``cup_yaw_error`` (rad): the cup stands turned from its scenario yaw; ``obstacle``: an
    axis-aligned box (x0, x1, y0, y1, z0, z1) table frame (m) that pushes back on a TCP inside it."""

    pitcher_missing: bool = False
    cup_slips: bool = False
    cup_yaw_error: float = 0.0
    obstacle: tuple[float, float, float, float, float, float] | None = None


class KinematicEspresso:
    """The espresso machine: a shot fills the vessel under the spout at ``flow_ml_s``."""

    def __init__(self, cell: "KinematicCell", flow_ml_s: float) -> None:
        self.cell, self.flow_ml_s = cell, flow_ml_s
        self.target_ml = self.dispensed_ml = 0.0
        self.spilled_ml = 0.0

    def pull_shot(self, ml: float) -> None:
        if not (np.isfinite(ml) and 0 < ml <= 120):
            raise InputError(f"an espresso shot must be 0..120 ml, got {ml}")
        self.target_ml, self.dispensed_ml = float(ml), 0.0

    def shot_done(self) -> bool:
        return self.dispensed_ml >= self.target_ml

    def period(self, dt: float) -> None:
        if self.shot_done():
            return
        ml = min(self.flow_ml_s * dt, self.target_ml - self.dispensed_ml)
        self.dispensed_ml += ml
        spout = self.cell.world.site("espresso_spout")
        cup = self.cell.poses["cup"][:3, 3]
        if np.hypot(*(cup[:2] - spout[:2])) < UNDER_SPOUT and cup[2] < spout[2]:
            self.cell.liquid["cup"] += ml
        else:
            self.spilled_ml += ml


class KinematicStream:
    def __init__(self, cell: "KinematicCell", context: object | None) -> None:
        self.cell, self.context = cell, context
        self.k = 0

    def send(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, fingers: np.ndarray | None = None) -> str | None:
        self.cell._setpoint(np.asarray(q, dtype=float))
        if isinstance(self.context, PourPlan):
            self.cell._pour_sample(self.context, self.k)
            self.k += 1
        return None

    def end_context(self) -> None:
        self.context = None


class KinematicCell:
    """:class:`lattebot.task.cell.Cell` on a kinematic world built from a scenario (see the module)."""

    def __init__(self, scenario: Scenario, world: KinematicWorld | None = None, faults: KinematicFaults = KinematicFaults(),
                 rate: float = DEFAULT_RATE, ft_force_noise: float = 0.05, ft_torque_noise: float = 0.002,
                 espresso_flow_ml_s: float = 8.0, seed: int = 0) -> None:
        self.world = world or KinematicWorld(scenario)
        self.faults = faults
        self.rate = float(rate)
        self.ft_force_noise, self.ft_torque_noise = ft_force_noise, ft_torque_noise
        self.ft_transient_readings = 0  # white noise only
        #: A constant force bias of each sensor (sensor frame, N): a miscalibrated sensor.
        self.ft_bias = {"left": np.zeros(3), "right": np.zeros(3)}
        self.max_grip_force = 20.0
        self.espresso = KinematicEspresso(self, espresso_flow_ml_s)
        self._rng = np.random.default_rng(seed)
        self.t = 0.0
        self.q = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
        self.opening = np.full(2, 0.02)
        self.command = np.full(2, 0.02)
        self.squeeze = np.zeros(2)
        self.held: list[str | None] = [None, None]
        self._grip_in_hand: list[np.ndarray | None] = [None, None]
        c, p = scenario.cup, scenario.pitcher
        self.poses = {"cup": transform(rot_z(c.yaw + faults.cup_yaw_error), np.array([c.x, c.y, 0.0])),
                      "pitcher": transform(rot_z(p.yaw), np.array([p.x, p.y, 0.0]))}
        self.present = {"cup": True, "pitcher": not faults.pitcher_missing}
        self.liquid = {"cup": 0.0, "pitcher": scenario.pitcher_milk_ml}
        self.spilled_ml = 0.0
        self._lift_from: float | None = None
        self._probe_force = np.zeros(3)
        #: The executed pour as this world knows it (per sample), for the latte simulation.
        self.pour_record: dict | None = None
        self.observers: list[Callable[["KinematicCell"], None]] = []

    # -- clock, joints, sensors
    def time(self) -> float:
        return self.t

    def link_loss(self, window_s: float = 1.0) -> float:
        return 0.0  # perfect tracking, no link

    def measured_q(self) -> np.ndarray:
        return self.q.copy()

    def _tcp(self, side: str) -> np.ndarray:
        return body_to_table(yumi.arm(side).fk(self.q[arm_slice(side)], frame="tcp"))

    def flange_pose(self, side: str) -> np.ndarray:
        arm_index(side)
        return yumi.arm(side).fk(self.q[arm_slice(side)], frame="flange")

    def _mass(self, vessel: str) -> float:
        density = COFFEE_DENSITY if vessel == "cup" else MILK_DENSITY
        return self.world.vessel_mass(vessel) + self.liquid[vessel] * 1e-6 * density

    def wrench(self, side: str) -> Wrench:
        """The load on the flange (sensor frame): weights, contacts, noise."""
        i = arm_index(side)
        F_flange = self.flange_pose(side)
        R, p_f = F_flange[:3, :3], body_to_table(F_flange)[:3, 3]
        forces = [(p_f + R @ np.asarray(SMART_GRIPPER_COG), np.array([0.0, 0.0, -SMART_GRIPPER_MASS * GRAVITY]))]
        tcp = self._tcp(side)
        vessel = self.held[i]
        if vessel is not None:
            pose = self.poses[vessel]
            com = pose[:3, :3] @ self.world.vessel_com(vessel, self.liquid[vessel], COFFEE_DENSITY if vessel == "cup" else MILK_DENSITY) + pose[:3, 3]
            forces.append((com, np.array([0.0, 0.0, -self._mass(vessel) * GRAVITY])))
            if pose[2, 3] < 0.0:  # pushed into the table
                forces.append((pose[:3, 3], np.array([0.0, 0.0, -TABLE_STIFFNESS * pose[2, 3]])))
        forces.append((tcp[:3, 3], self._obstacle_force(tcp[:3, 3])))
        forces.append((tcp[:3, 3], self._probe_force if i == self._probe_side else np.zeros(3)))
        f = sum(F for _, F in forces)
        tau = sum(np.cross(r - p_f, F) for r, F in forces)
        f = R.T @ f + self.ft_bias[side] + self._rng.normal(0.0, self.ft_force_noise, 3)
        tau = R.T @ tau + self._rng.normal(0.0, self.ft_torque_noise, 3)
        return Wrench(f, tau, f"flange_{side[0]}")

    _probe_side = -1

    def _obstacle_force(self, p: np.ndarray) -> np.ndarray:
        box = self.faults.obstacle
        if box is None:
            return np.zeros(3)
        x0, x1, y0, y1, z0, z1 = box
        if x0 < p[0] < x1 and y0 < p[1] < y1 and z0 < p[2] < z1:
            return np.array([0.0, 0.0, OBSTACLE_STIFFNESS * (z1 - p[2])])
        return np.zeros(3)

    # -- motion
    def _period(self) -> None:
        dt = 1.0 / self.rate
        self.t += dt
        for i in range(2):  # free fingers move towards their command
            if self.held[i] is None and self._probe_side != i:
                target = self.command[i]
                step = FINGER_SPEED * dt
                self.opening[i] += float(np.clip(target - self.opening[i], -step, step))
        self.espresso.period(dt)
        for observe in self.observers:
            observe(self)

    def _setpoint(self, q: np.ndarray) -> None:
        self.q = q.copy()
        for i, side in enumerate(_SIDES):
            vessel = self.held[i]
            if vessel is None:
                continue
            self.poses[vessel] = self._tcp(side) @ self._grip_in_hand[i]
            if vessel == "cup" and self.faults.cup_slips and self._lift_from is not None \
                    and self.poses["cup"][2, 3] > self._lift_from + SLIP_AFTER_LIFT:
                self._drop(i)
        self._period()

    def _drop(self, i: int) -> None:
        """The held vessel falls out of the fingers onto the table, upright where it is."""
        vessel = self.held[i]
        pose = self.poses[vessel].copy()
        yaw = math.atan2(pose[1, 0], pose[0, 0])
        self.poses[vessel] = transform(rot_z(yaw), np.array([pose[0, 3], pose[1, 3], 0.0]))
        self.held[i] = None
        self._grip_in_hand[i] = None
        self.opening[i] = 0.0

    def _check(self, traj: Trajectory) -> None:
        lo = np.concatenate([yumi.arm(s).lower for s in _SIDES])
        hi = np.concatenate([yumi.arm(s).upper for s in _SIDES])
        if np.any(traj.q < lo - 1e-6) or np.any(traj.q > hi + 1e-6):
            raise JointLimitError("trajectory commands past a joint limit")
        if np.abs(self.q - traj.q[0]).max() > 1e-3:
            raise InputError("trajectory does not start at the measured joints (within 1 mrad)")

    def execute(self, traj: Trajectory, monitor: Monitor | None = None, settle: float = 0.0) -> MotionResult:
        self._check(traj)
        sp = traj.sample(self.rate) if len(traj.t) > 1 else traj
        for k in range(1, len(sp.t)):
            self.command = np.where(sp.gripper[k] <= GRIP_COMMAND, 0.0, sp.gripper[k])
            self._setpoint(sp.q[k])
            why = monitor(self, self.t) if monitor is not None else None
            if why:
                self.hold(settle)
                return MotionResult(False, f"{why} at t={self.t:.3f} s", 0.0)
        self.hold(settle)
        return MotionResult(True, None, 0.0)

    def hold(self, duration: float, each: Callable[[], bool | None] | None = None) -> None:
        for _ in range(int(round(duration * self.rate))):
            self._setpoint(self.q)
            if each is not None and each():
                return

    def stream(self, context: object | None = None) -> KinematicStream:
        return KinematicStream(self, context)

    def _pour_sample(self, plan: PourPlan, k: int) -> None:
        Rp, pp = self.poses["pitcher"][:3, :3], self.poses["pitcher"][:3, 3]
        Rc, pc = self.poses["cup"][:3, :3], self.poses["cup"][:3, 3]
        R_tcp = [self._tcp(s)[:3, :3] for s in _SIDES]
        grips = (self.world.grips.cup, self.world.grips.pitcher)
        s, vol, into = transfer_step(plan.pitcher, plan.cup, Rp, pp, Rc, pc, R_tcp, grips, self.liquid["pitcher"],
                                     self.liquid["cup"], lip_local(plan.pitcher), float(plan.level[0]),
                                     rot_z(plan.station.frame_yaw), 1.0 / self.rate)
        self.liquid["pitcher"] -= vol
        if into:
            self.liquid["cup"] += vol
        else:
            self.spilled_ml += vol
        if k == 0 or self.pour_record is None:
            self.pour_record = {f: [] for f in ("t", "x", "y", "height", "flow", "cup_tilt")}
        for f, v in zip(self.pour_record, (k / self.rate, s.x, s.y, s.height, s.flow, s.cup_tilt)):
            self.pour_record[f].append(v)

    # -- grippers
    def gripper_opening(self) -> np.ndarray:
        return self.opening.copy()

    def gripper_force(self, side: str) -> float:
        return float(self.squeeze[arm_index(side)])

    def gripper_command(self) -> np.ndarray:
        return self.command.copy()

    def open_gripper(self, side: str, opening: float) -> None:
        i = arm_index(side)
        if not 0 <= opening <= MAX_OPENING:
            raise InputError("gripper opening must be 0..0.025 m")
        if self.held[i] is not None:
            vessel = self.held[i]
            self.held[i] = None
            self._grip_in_hand[i] = None
            if self.poses[vessel][2, 3] > 0.0:  # let go above the table: it drops onto it
                pose = self.poses[vessel]
                self.poses[vessel] = transform(pose[:3, :3], np.array([pose[0, 3], pose[1, 3], 0.0]))
        self.command[i], self.squeeze[i] = opening, 0.0
        self.hold(1.0, each=lambda: abs(self.opening[i] - opening) < 2e-4)

    def _handle_between(self, side: str) -> tuple[str, float, float] | None:
        """The vessel whose handle is between this gripper's fingers: (vessel, its width across the
        jaws, its centre's offset along the closing axis from the TCP, m), or None."""
        from lattebot.task.grasping import closing_axis

        tcp = self._tcp(side)
        axis = closing_axis(self, side)
        vessel = _VESSEL[side]
        if not self.present[vessel] or self.held[arm_index(side)] is not None:
            return None
        target = self.poses[vessel] @ self.world.grips.of(vessel)
        d = target[:3, 3] - tcp[:3, 3]
        along = float(d @ axis)
        across = d - along * axis
        width = self.world.cup_geometry.handle_width if vessel == "cup" else 0.014
        if np.linalg.norm(across) > IN_JAWS or abs(along) > MAX_OPENING:
            return None
        return vessel, width, along

    def close_gripper(self, side: str, force: float, speed: float = FINGER_SPEED, timeout: float = 2.0,
                      monitor: Callable[[], str | None] | None = None) -> GripResult:
        i = arm_index(side)
        if not 0 < force <= self.max_grip_force:
            raise InputError(f"grip force must be in (0, {self.max_grip_force}] N, got {force}")
        between = self._handle_between(side)
        axis = None
        if between is not None:
            from lattebot.task.grasping import closing_axis

            axis = closing_axis(self, side)
        self._probe_side = i
        try:
            dt = 1.0 / self.rate
            for k in range(int(round(timeout * self.rate))):
                self.opening[i] = max(0.0, self.opening[i] - speed * dt)
                self._probe_force, self.squeeze[i] = np.zeros(3), 0.0
                if between is not None:
                    _, width, along = between
                    near = abs(along) + width / 2 - self.opening[i]  # the nearer finger's depth into it
                    far = width / 2 - abs(along) - self.opening[i]  # and its twin's
                    if far > 0:
                        self.squeeze[i] = GRIP_STIFFNESS * far
                    if near > 0 and abs(along) > 1e-6:  # the fingers' pushes across the jaws, net
                        lateral = HANDLE_STIFFNESS * (near - max(far, 0.0))
                        self._probe_force = lateral * math.copysign(1.0, along) * axis
                self._setpoint(self.q)
                if monitor is not None:
                    why = monitor()
                    if why:
                        self.command[i] = self.opening[i]  # the fingers stop where they are
                        self.hold(0.02)
                        return GripResult("stopped", float(self.opening[i]), self.gripper_force(side), (k + 1) * dt, why)
                elif self.squeeze[i] > 0:  # both fingers on it: the force-controlled grip holds
                    self.opening[i] = width / 2
                    self.squeeze[i], self.command[i] = force, 0.0
                    self._probe_force = np.zeros(3)
                    self._attach(i, between[0])
                    self.hold(0.1)
                    return GripResult("force", float(self.opening[i]), force, (k + 1) * dt + 0.1)
                if self.opening[i] <= GRIP_COMMAND:
                    self.command[i] = 0.0
                    return GripResult("position", float(self.opening[i]), 0.0, (k + 1) * dt)
        finally:
            self._probe_side = -1
            self._probe_force = np.zeros(3)
        raise LattebotError(f"{side} gripper did not stop within {timeout} s")

    def _attach(self, i: int, vessel: str) -> None:
        """A closed grip holds the vessel rigidly, centred between the fingers."""
        side = _SIDES[i]
        pose = self._tcp(side) @ np.linalg.inv(self.world.grips.of(vessel))
        if self._mass(vessel) > PAYLOAD_LIMIT + 1e-9:
            raise LattebotError(f"the {vessel} is over the payload limit")
        self.poses[vessel] = pose
        self.held[i] = vessel
        self._grip_in_hand[i] = np.linalg.inv(self.world.grips.of(vessel))
        self._lift_from = float(pose[2, 3])

    # -- camera
    def overhead_rgbd(self) -> RGBD:
        from .render import render_overhead

        return render_overhead(self.poses["cup"], self.world.cup_geometry, self.liquid["cup"])
