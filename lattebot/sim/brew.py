"""``lattebot brew`` executed in the workcell: a whole latte, both arms, sensing and recovery.

The recipe (:mod:`lattebot.task.recipe`) in order: calibrate the F/T sensors (bias against the
gripper's known tool load), locate the cup with the overhead camera, grasp it with the left arm
(guarded approach, re-centring grasp, weight and camera checks, regrasp), hold it under the espresso
spout while the right arm picks up the milk pitcher and weighs it, pour the pattern with both arms
(:mod:`lattebot.task.pour_plan`; flow closed-loop on the right wrist's F/T), serve the cup, put the
pitcher back and go home.

Every motion is planned by :mod:`lattebot.motion` from the *measured* state and executed by
:func:`lattebot.sim.run.execute`; the pour is planned offline for both arms and executed with small
online corrections of the pitcher's pose (:mod:`lattebot.sim.flow_control`: its turn in the grip and
the milk actually left, from the weighed flow; and the cup's place in the hand, from the camera). Everything the servos are told, and
everything the sensors say, is logged at 250 Hz for the whole job (:class:`JobLog`).

Frames: table frame (m) for the workcell, ``yumi_body`` = table + 0.1 m in z for the kinematics.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lattebot.errors import InputError, LattebotError
from lattebot.motion import cartesian, planner
from lattebot.motion.collision import Capsule, CollisionModel, table_height
from lattebot.motion.joint_move import PlanningError
from lattebot.motion.limits import CartesianLimits, default_limits
from lattebot.motion.trajectory import Trajectory, arm_slice
from lattebot.robot import yumi
from lattebot.robot.description import SMART_GRIPPER_MASS
from lattebot.robot.geometry import transform
from lattebot.sim import grasp, perception
from lattebot.sim.flow_control import (FlowController, PourWeigher, ThreeStageLowPass, planned_vertical_accelerations,
                                       turn_about)
from lattebot.sim.milk_transfer import MilkTransfer
from lattebot.sim.run import RunConfig, Servo, execute, unexpected_contacts
from lattebot.sim.scene import COFFEE_DENSITY, FTConfig, GRAVITY, MILK_DENSITY, SceneConfig, Workcell
from lattebot.task import recipe
from lattebot.task.pour_plan import (LEAD_IN_S, PLAN_RATE, PourPlan, PourStation, plan_pour, rot_x, rot_z,
                                     spout_direction)
from lattebot.task.recipe import BrewReport, Event, StepRecord
from lattebot.task.scenario import Placement, Scenario

#: yumi_body is this far above the table frame (m), from the URDF.
BODY_Z = -table_height()
#: Tool pointing down, fingers closing along the prop's y axis (rotation in the prop's frame).
DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: Tool pointing along the prop's +x (horizontal), fingers closing along its y, tool y up.
BEHIND = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Lean of the cup grip about the closing axis (rad), and dip of the pitcher grip below horizontal.
CUP_GRIP_LEAN = math.radians(30.0)
PITCHER_GRIP_DIP = math.radians(40.0)
#: Milk the pitcher holds beyond what the recipe pours (ml): a pitcher cannot pour itself empty.
MILK_RESERVE_ML = 60.0


#: Cartesian limits of the approach, lift and place lines (m/s, m/s^2, m/s^3; rad/s ...). The seed's
#: CoppeliaSim values (0.13 m/s^2, 0.1 m/s^3) make a 7 cm line take 2.5 s; these are still well
#: inside what the joints allow, which every line is checked against.
LINE_LIMITS = CartesianLimits(0.20, 0.6, 4.0, 1.5, 4.0, 30.0)
#: Arm angles tried first for each arm (rad): elbows out and down, clear of the body and the gripper.
PREFERRED_PSI = {"left": math.radians(-150.0), "right": math.radians(150.0)}
#: Where the cup waits under the espresso spout: rim this far below the spout (m).
SPOUT_GAP = 0.06
#: The cup's axis stands this far in front of (towards the robot from) the spout (m): the gripper
#: holding the handle then clears the machine's head; the shot lands 2 cm off the cup's centre.
SPOUT_OFFSET = 0.02
#: The pour's setpoint at which the wrist sensor is tared: at rest, before the lead-in ends.
TARE_SAMPLE = int(round((LEAD_IN_S - 0.1) * 250))


#: Where the pour happens: the pitcher on the cup's right (world -y), the cup's handle towards the robot
#: (world -x), out of the stream's path along y.
POUR_STATION = PourStation(centre=(0.40, 0.05, 0.15), frame_yaw=math.pi, cup_yaw=0.0)


#: Handle directions tried, in order, when the cup is served (rad): to the guest's side first.
SERVE_YAWS = tuple(math.radians(a) for a in (180, 135, -135, 90, -90, 45, -45, 0))


#: The joint limits the brew plans with: 98 % of the velocity, 95 % of the acceleration and 90 % of
#: the jerk limits, so that the whole job's 250 Hz servo references (resampled, joined step to step)
#: stay inside the full limits that the report checks.
PLANNING_LIMITS = dataclasses.replace(default_limits(), velocity=default_limits().velocity * 0.98,
                                      acceleration=default_limits().acceleration * 0.95,
                                      jerk=default_limits().jerk * 0.9)


#: Force (N) on the wrist that tells a vessel being set down has touched the table, and the speed
#: (m/s) of that last, guarded descent.
SET_DOWN_FORCE = 2.0
SET_DOWN_SPEED = 0.015
#: Height (m) above its place at which a vessel's guarded descent starts.
SET_DOWN_FROM = 0.02

#: A held cup found this far (m) from where its grip should hold it moves the pitcher's path along.
HELD_CUP_SHIFT_MIN = 0.001


#: Smoothings (s) of the spout's sideways path the pour is planned with, the sharpest first (see
#: Brew.pour); height and tilt are always smoothed by 0.1 s. With the robot's barista parameters
#: (pour_plan.robot_program) the rosetta's wiggle is followed at 0.07 s; the heart needs 0.1 s (its
#: lift and cut failed at 0.07 s on every layout tried), so it is planned at 0.1 s straight away.
POUR_SMOOTHING_S = (0.07, 0.1)
POUR_SMOOTHING_BY_PATTERN_S = {"heart": (0.1,)}


class StepFailed(LattebotError):
    """A step could not be completed; the robot stopped in a safe state."""


# ----------------------------------------------------------------------------------------- logging
@dataclass
class JobLog:
    """The whole job at 250 Hz: servo references, measurements, grippers and F/T (both arms)."""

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


# ----------------------------------------------------------------------------------------- geometry
def to_body(T_table: np.ndarray) -> np.ndarray:
    """Table frame pose -> yumi_body pose."""
    T = T_table.copy()
    T[2, 3] -= BODY_Z
    return T


def site_in_body(cell: Workcell, site: str) -> np.ndarray:
    """A site's position in its body's frame (m), read from the compiled workcell."""
    import mujoco

    sid = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_SITE, site)
    return cell.model.site_pos[sid].copy()


@dataclass(frozen=True)
class Grips:
    """Where each gripper holds its prop: the TCP pose in the prop's body frame (4, 4)."""

    cup: np.ndarray
    pitcher: np.ndarray

    @classmethod
    def of(cls, cell: Workcell) -> "Grips":
        # Cup: the fingers reach over the handle's bar from above, the TCP 15 mm above its centre,
        # the tool leaning CUP_GRIP_LEAN towards the cup so the wrist stands outside the cup.
        cup = site_in_body(cell, "cup_handle") + [0.0, 0.0, 0.015]
        # Pitcher: from behind the handle, the tool pointing at the pitcher PITCHER_GRIP_DIP below
        # horizontal. Tilting the pitcher to pour then turns the wrist about the grip instead of
        # swinging it over the cup, as a grip from above would.
        return cls(transform(DOWN @ rot_x(CUP_GRIP_LEAN), cup),
                   transform(BEHIND @ rot_x(PITCHER_GRIP_DIP), site_in_body(cell, "pitcher_handle")))


def held_capsule(grip: np.ndarray, radius: float, height: float) -> Capsule:
    """The held vessel as a capsule in the TCP frame: its axis from ``radius`` above the bottom (so
    the capsule ends at the bottom's plane) to the rim."""
    inv = np.linalg.inv(grip)
    a = inv[:3, :3] @ np.array([0.0, 0.0, min(radius, height)]) + inv[:3, 3]
    b = inv[:3, :3] @ np.array([0.0, 0.0, height]) + inv[:3, 3]
    return Capsule(a, b, radius)


# ----------------------------------------------------------------------------------------- the job
class Brew:
    """One brew: the workcell, the scenario, the log, the report. :meth:`run` does it all."""

    def __init__(self, scenario: Scenario, video: Callable | None = None, progress: Callable | None = None,
                 visual_meshes: str = "coarse") -> None:
        self.scenario = scenario
        f = scenario.faults
        true_cup = Placement(scenario.cup.x + f.cup_offset[0], scenario.cup.y + f.cup_offset[1], scenario.cup.yaw)
        # A miscalibrated sensor: a constant force bias along the sensor's z, ft_bias times the static
        # reading of the gripper with the full pitcher.
        bias = (0.0, 0.0, float(f.ft_bias) * (SMART_GRIPPER_MASS + 0.385) * GRAVITY)
        self.config = SceneConfig(visual_meshes=visual_meshes, cup=true_cup, pitcher=scenario.pitcher,
                                  machine=scenario.machine, serving=scenario.serving,
                                  pitcher_milk_ml=scenario.milk_ml + MILK_RESERVE_ML,
                                  ft=FTConfig(force_bias=bias, seed=scenario.seed))
        self.cell = Workcell.build(self.config)
        self._inject_faults()
        self.grips = Grips.of(self.cell)
        self.log = JobLog(video=video)
        self.cell.observers.append(self.log)
        self.report = BrewReport(pattern=scenario.pattern)
        self.report.cup_position_true = [round(true_cup.x, 5), round(true_cup.y, 5)]
        self.progress = progress
        self.ft_bias = {"left": np.zeros(3), "right": np.zeros(3)}
        self.cm = CollisionModel()
        # At the pour the arms work close together by design: no penetration of the capsules there,
        # and the workcell's meshes (checked in clashes) have the last word.
        self.pour_cm = CollisionModel(clearance=0.0)
        self.executed_pour: dict | None = None
        self.t0 = float(self.cell.data.time)

    # -- faults
    def _inject_faults(self) -> None:
        import mujoco

        f = self.scenario.faults
        m = self.cell.model
        if f.cup_friction != 1.0:
            cup = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup")
            for g in range(m.ngeom):
                if m.geom_bodyid[g] == cup:
                    m.geom_friction[g, 0] *= f.cup_friction
        if f.pitcher_missing:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pitcher_free")
            qa = m.jnt_qposadr[j]
            self.cell.data.qpos[qa:qa + 3] = [-0.25, -0.55, 0.0]  # on the table's back corner, out of the way
            mujoco.mj_forward(m, self.cell.data)

    # -- bookkeeping
    def now(self) -> float:
        return float(self.cell.data.time) - self.t0

    def event(self, kind: str, detail: str) -> None:
        self.report.events.append(Event(round(self.now(), 3), kind, detail))

    def q(self) -> np.ndarray:
        return self.cell.arm_q()

    def _hold_capsule(self, side: str) -> None:
        """Attach the vessel this arm holds to the capsule model (5 mm beyond its rim)."""
        vessel, grip = (("cup", self.grips.cup) if side == "left" else ("pitcher", self.grips.pitcher))
        g = self.cell.config.cup_geometry if vessel == "cup" else self.cell.config.pitcher_geometry
        self.cm.hold(side, held_capsule(grip, g.outer_radius + 0.005, g.height))

    # -- the workcell's own geometry as a path check (the machine, props, table)
    def clashes(self, q: np.ndarray, stride: int = 5, props: dict[str, np.ndarray] | None = None) -> str | None:
        """First robot contact with the workcell's geometry (machine, table, a prop not held) along
        q (N, 14), checked every ``stride`` samples in a scratch copy of the state; None if clear.
        ``props`` may give the cup's and pitcher's body poses (N, 4, 4, table frame) along q."""
        import mujoco

        m = self.cell.model
        if not hasattr(self, "_scratch"):
            self._scratch = d = mujoco.MjData(m)
            # robot-robot pairs in contact at the ready pose (finger pads on their gripper...) are not clashes
            mujoco.mj_resetDataKeyframe(m, d, 0)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            self._resting_pairs = {(int(m.geom_bodyid[d.contact[i].geom1]), int(m.geom_bodyid[d.contact[i].geom2]))
                                   for i in range(d.ncon)}
            self._hand_bodies = []
            for i in range(2):
                fingers = {int(m.dof_bodyid[a]) for a in self.cell.finger_dofadr[i]}
                self._hand_bodies.append(fingers | {int(m.body_parentid[b]) for b in fingers})
        d = self._scratch
        d.qpos[:] = self.cell.data.qpos
        idx = list(range(0, len(q), stride)) + [len(q) - 1]
        held = {i for i, c in enumerate(grasp.gripper_command(self.cell)) if c <= 0.0005}
        props = dict(props or {})
        # A vessel in a closed gripper moves with it: its pose along q from the TCP and the grip.
        for i, (side, vessel) in enumerate((("left", "cup"), ("right", "pitcher"))):
            if i in held and vessel not in props and self.cell.gripper_opening()[i] > 0.001:
                tcp = yumi.arm(side).fk(q[:, arm_slice(side)], frame="tcp")
                tcp[:, 2, 3] += BODY_Z
                props[vessel] = tcp @ np.linalg.inv(getattr(self.grips, vessel))
        quat = np.zeros(4)
        for k in idx:
            d.qpos[self.cell.arm_qadr] = q[k]
            for name, poses in props.items():
                qa = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{name}_free")]
                mujoco.mju_mat2Quat(quat, poses[k][:3, :3].flatten())
                d.qpos[qa:qa + 3] = poses[k][:3, 3]
                d.qpos[qa + 3:qa + 7] = quat
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            for i in range(d.ncon):
                c = d.contact[i]
                b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
                r1, r2 = self.cell.robot_mask[b1], self.cell.robot_mask[b2]
                if not (r1 or r2):
                    continue
                # Any penetration of the static environment or of the robot itself counts (active
                # contacts: the physics pushes back at once); 1 mm of slack for the props.
                env = c.exclude == 0 and r1 != r2 and not self.cell.prop_mask[b2 if r1 else b1]
                if c.dist > (0.0 if env or (r1 and r2) else -0.001):
                    continue
                if r1 and r2:  # within the robot: a link folding onto its own gripper or arm
                    if (b1, b2) in self._resting_pairs or (b2, b1) in self._resting_pairs:
                        continue
                    return f"{m.body(b1).name} would touch {m.body(b2).name} at sample {k}"
                robot, other = (b1, b2) if r1 else (b2, b1)
                name = m.body(other).name
                holder = 0 if name.startswith("cup") else 1 if name.startswith("pitcher") else None
                if holder is not None and robot in self._hand_bodies[holder] and (holder in held or self.cell.finger_mask[robot]):
                    continue  # a gripper on the prop it holds (or is about to grasp)
                return f"{m.body(robot).name} would touch {name} at sample {k}"
        return None

    # -- motion primitives (plan from the measured state, then execute)
    def _execute(self, traj: Trajectory, what: str, on_setpoint=None) -> None:  # type: ignore[no-untyped-def]
        r = execute(self.cell, traj, RunConfig(hold_after=0.0), on_setpoint=on_setpoint, start="measured")
        self.report.max_tracking_error_rad = max(self.report.max_tracking_error_rad, r.tracking_max)
        if not r.completed:
            raise StepFailed(f"{what} stopped: {r.stop_reason}")

    def joint_move(self, q_goal: np.ndarray, what: str, on_setpoint=None) -> None:  # type: ignore[no-untyped-def]
        q0 = self.q()
        try:
            traj = planner.plan_joint_move(q0, q_goal, PLANNING_LIMITS, speed=self.scenario.speed, collisions=self.cm)
        except PlanningError as exc:
            traj = self._detour(q0, q_goal, str(exc), what)
        else:
            traj = dataclasses.replace(traj, gripper=np.tile(grasp.gripper_command(self.cell), (len(traj.t), 1)))
            clash = self.clashes(traj.q)
            if clash is not None:
                traj = self._detour(q0, q_goal, clash, what)
        self._execute(traj, what, on_setpoint)

    def _detour(self, q0: np.ndarray, q_goal: np.ndarray, clash: str, what: str) -> Trajectory:
        """A joint move through a via point: each moving arm's TCP raised and drawn in towards the body."""
        grip = grasp.gripper_command(self.cell)
        for lift, pull in ((0.10, 0.0), (0.10, 0.08), (0.18, 0.08), (0.18, 0.15), (0.10, -0.08), (0.25, 0.0)):
            via = q0.copy()
            ok = True
            for side in ("left", "right"):
                sl = arm_slice(side)
                if np.abs(q_goal[sl] - q0[sl]).max() < 1e-6:
                    continue
                arm = yumi.arm(side)
                T0, T1 = arm.fk(q0[sl], frame="tcp"), arm.fk(q_goal[sl], frame="tcp")
                T = T0.copy()
                T[:3, 3] = 0.5 * (T0[:3, 3] + T1[:3, 3])
                T[2, 3] = max(T0[2, 3], T1[2, 3]) + lift
                T[0, 3] -= pull
                try:
                    via[sl] = arm.ik_nearest(T, 0.5 * (q0[sl] + q_goal[sl]), frame="tcp")
                except LattebotError:
                    ok = False
                    break
            if not ok:
                continue
            traj = self._through(q0, via, q_goal, grip)
            if traj is not None:
                self.event("detour", f"{what}: {clash}; went through a raised via point")
                return traj
        # Last resort: each moving arm first to a wide, high pose on its own side (tool down).
        via = q0.copy()
        for side in ("left", "right"):
            sl = arm_slice(side)
            if np.abs(q_goal[sl] - q0[sl]).max() < 1e-6:
                continue
            y = 0.25 if side == "left" else -0.25
            try:
                via[sl] = self.ik_near(side, transform(DOWN, np.array([0.33, y, 0.28])), q0[sl])
            except StepFailed:
                break
        else:
            traj = self._through(q0, via, q_goal, grip)
            if traj is not None:
                self.event("detour", f"{what}: {clash}; went out wide on each arm's side first")
                return traj
        raise StepFailed(f"cannot plan {what}: {clash} and no via point avoids it")

    def _through(self, q0: np.ndarray, via: np.ndarray, q_goal: np.ndarray, grip: np.ndarray) -> Trajectory | None:
        """A move through one via point (stopping there) if it passes every check, else None."""
        from lattebot.motion.joint_move import move_through

        try:
            traj = move_through(np.stack([q0, via, q_goal]), PLANNING_LIMITS, speed=self.scenario.speed)
        except (LattebotError, InputError):
            return None
        traj = dataclasses.replace(traj, gripper=np.tile(grip, (len(traj.t), 1)))
        if not planner.verify(traj, collisions=self.cm) and self.clashes(traj.q) is None:
            return traj
        return None

    def line(self, side: str, T_goal_table: np.ndarray, what: str, on_setpoint=None) -> None:  # type: ignore[no-untyped-def]
        q0 = self.q()
        other = "right" if side == "left" else "left"
        try:
            traj = cartesian.move_to_pose(side, q0[arm_slice(side)], to_body(T_goal_table), q_other=q0[arm_slice(other)],
                                          limits=LINE_LIMITS, joint_limits=PLANNING_LIMITS,
                                          speed=self.scenario.speed, psi_goal=None,
                                          gripper=grasp.gripper_command(self.cell), collisions=self.cm)
        except PlanningError as exc:
            raise StepFailed(f"cannot plan {what}: {exc}") from None
        clash = self.clashes(traj.q)
        if clash is not None:
            raise StepFailed(f"cannot plan {what}: {clash}")
        self._execute(traj, what, on_setpoint)

    def ik_near(self, side: str, T_table: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """An IK solution for a TCP pose (table frame): the preferred arm angle first, then others,
        with a joint-limit margin, nearest to ``q_ref`` (7,). Raises StepFailed."""
        arm = yumi.arm(side)
        T = to_body(T_table)
        best, best_cost = None, np.inf
        for d in np.deg2rad([0, 15, -15, 30, -30, 45, -45, 60, -60, 90, -90, 120, -120, 180]):
            psi = PREFERRED_PSI[side] + d
            try:
                solutions = arm.ik(T, psi, frame="tcp")
            except LattebotError:  # out of reach at this arm angle
                continue
            for q in solutions:
                margin = float(np.minimum(q - arm.lower, arm.upper - q).min())
                if margin < 0.08:
                    continue
                cost = float(np.abs(q - q_ref).sum()) + 2.0 * abs(d)
                if cost < best_cost and self._static_clear(side, q):
                    best, best_cost = q, cost
            if best is not None and abs(d) >= math.radians(30):
                break
        if best is None:
            raise StepFailed(f"the {side} arm cannot reach {np.round(T_table[:3, 3], 3).tolist()} m (table frame) "
                             "with this tool orientation")
        return best

    def _static_clear(self, side: str, q_arm: np.ndarray) -> bool:
        q = self.q()
        q[arm_slice(side)] = q_arm
        return self.clashes(q[None, :], 1) is None and not self.cm.check(q[None, :])

    def move_above(self, side: str, T_grasp: np.ndarray, what: str, height: float = recipe.APPROACH_HEIGHT) -> None:
        T = T_grasp.copy()
        T[2, 3] += height
        q = self.q()
        q[arm_slice(side)] = self.ik_near(side, T, q[arm_slice(side)])
        self.joint_move(q, what)

    # -- sensing
    def calibrate_ft(self) -> None:
        """Each sensor's force bias, sensor frame: the reading minus the gripper's known tool load."""
        servo = Servo(self.cell)
        samples: dict[str, list] = {"left": [], "right": []}

        def read() -> None:
            for side in samples:
                samples[side].append(self.cell.ft(side).force)

        servo.hold(0.1)
        servo.hold(0.3, each=read)
        for side in ("left", "right"):
            R = self.cell.flange_rotation(side)
            expected = R.T @ np.array([0.0, 0.0, -SMART_GRIPPER_MASS * GRAVITY])
            bias = np.mean(samples[side], axis=0) - expected
            self.ft_bias[side] = bias
            if np.linalg.norm(bias) > 0.1:
                self.event("fault detected", f"{side} F/T sensor reads {np.linalg.norm(bias):.2f} N off the "
                           "gripper's tool load: bias compensated")

    def force_world(self, side: str) -> np.ndarray:
        """The flange force in world axes (N), bias compensated."""
        w = self.cell.ft(side)
        return self.cell.flange_rotation(side) @ (w.force - self.ft_bias[side])

    def payload(self, side: str, duration: float = 0.3) -> float:
        """The held payload (kg) from the compensated F/T force at rest, the tool load removed."""
        servo = Servo(self.cell)
        servo.hold(0.15)
        f: list = []
        servo.hold(duration, each=lambda: f.append(self.force_world(side)[2]) and None)
        return float(-np.mean(f) / GRAVITY - SMART_GRIPPER_MASS)

    def locate_cup(self) -> np.ndarray:
        try:
            det = perception.locate_cup_in_cell(self.cell)
        except perception.NotFoundError as exc:
            raise StepFailed(f"the overhead camera cannot see the cup: {exc}") from None
        return det.position

    # -- steps
    def step(self, name: str, fn: Callable[[], str]) -> None:
        rec = StepRecord(name, round(self.now(), 3))
        self.report.steps.append(rec)
        try:
            rec.detail = fn() or ""
            rec.ok = True
        except (StepFailed, PlanningError, InputError) as exc:
            rec.detail = str(exc)
            raise StepFailed(f"{name}: {exc}") from None
        finally:
            rec.end_s = round(self.now(), 3)
            if self.progress is not None:
                self.progress(name)

    def cup_grasp_pose(self, cup_xy: np.ndarray) -> np.ndarray:
        T_cup = transform(rot_z(self.scenario.cup.yaw), np.array([cup_xy[0], cup_xy[1], 0.0]))
        return T_cup @ self.grips.cup

    def grasp_cup(self) -> str:
        g = self.cell.config.cup_geometry
        expected = self.cell.vessel_mass("cup")  # the cup's specification (empty)
        xy = self.cup_xy
        for attempt in range(1, recipe.MAX_GRASP_ATTEMPTS + 1):
            T = self.cup_grasp_pose(xy)
            grasp.open_gripper(self.cell, "left", 0.025)
            self.move_above("left", T, "moving above the cup handle")
            Servo(self.cell).hold(0.3)  # let the arm settle: the force guard's baseline must be still
            app = grasp.guarded_approach(self.cell, "left", to_body(T), clearance=recipe.APPROACH_HEIGHT)
            for a in app.attempts:
                if not a.reached:
                    self.event("stop", f"cup approach: {a.reason}; {a.change}")
            if not app.reached:
                raise StepFailed("the cup approach kept meeting an abnormal force")
            cg = grasp.centred_grasp(self.cell, "left", g.handle_width)
            if cg.corrections:
                self.event("regrasp", f"uneven grip on the cup handle, {cg.offsets[0] * 1e3:+.1f} mm off centre: "
                           f"re-centred {cg.corrections}x")
            if cg.close is None:
                self.event("regrasp", f"attempt {attempt}: the gripper closed on nothing")
                self._retreat("left")
                xy = self.locate_cup()[:2]
                continue
            slip = grasp.SlipMonitor("left", cg.close.opening)
            T_up = grasp.tcp_pose(self.cell, "left")
            T_up[2, 3] += recipe.LIFT_HEIGHT
            T_up[2, 3] += BODY_Z
            self.line("left", T_up, "lifting the cup", on_setpoint=slip)
            m = self.payload("left")
            err = (m - expected) / expected
            seen = self._cup_follows_gripper()
            if abs(err) <= recipe.PAYLOAD_TOLERANCE and not slip.slipped and seen:
                return (f"attempt {attempt}: {m * 1e3:.0f} g (expected {expected * 1e3:.0f} g), "
                        f"off centre {cg.offsets[-1] * 1e3:+.1f} mm")
            why = ("slipped" if slip.slipped else f"weighs {m * 1e3:.0f} g, expected {expected * 1e3:.0f} g"
                   if abs(err) > recipe.PAYLOAD_TOLERANCE else "the camera sees the cup left behind")
            self.event("regrasp", f"cup grasp attempt {attempt} failed: {why}")
            self._put_down_and_release("left", recipe.LIFT_HEIGHT)
            xy = self.locate_cup()[:2]
        raise StepFailed(f"could not grasp the cup in {recipe.MAX_GRASP_ATTEMPTS} attempts")

    def _cup_follows_gripper(self) -> bool:
        """Camera check after the lift: the overhead camera no longer finds a cup rim at its height on
        the table (it would if the cup had stayed behind)."""
        try:
            perception.locate_cup_in_cell(self.cell)
        except perception.NotFoundError:
            return True
        return False

    def _retreat(self, side: str, height: float = recipe.APPROACH_HEIGHT) -> None:
        T = grasp.tcp_pose(self.cell, side)
        T[2, 3] += BODY_Z + height
        self.line(side, T, f"retreating the {side} gripper")

    def _put_down_and_release(self, side: str, depth: float) -> None:
        T = grasp.tcp_pose(self.cell, side)
        T[2, 3] += BODY_Z - depth + 0.003
        self.line(side, T, "putting the cup back down")
        grasp.open_gripper(self.cell, side, 0.025)
        self._retreat(side)

    # .. espresso and pitcher, at the same time
    def espresso_and_pitcher(self) -> str:
        cup_g = self.cell.config.cup_geometry
        spout = self.cell.site_position("espresso_spout")
        cup_origin = np.array([spout[0] - SPOUT_OFFSET, spout[1], spout[2] - SPOUT_GAP - cup_g.height])
        T_cup = transform(rot_z(math.pi), cup_origin)  # handle towards the robot, away from the machine
        T_tcp = T_cup @ self.grips.cup
        q = self.q()
        q[:7] = self.ik_near("left", T_tcp, q[:7])
        self._hold_capsule("left")
        self.joint_move(q, "bringing the cup under the espresso spout")
        shot = {"ml": 0.0, "k": 0}
        target = self.scenario.espresso_ml

        def dispense(servo: Servo) -> None:
            if shot["ml"] >= target:
                return
            shot["ml"] = min(target, shot["ml"] + recipe.ESPRESSO_FLOW_ML_S / servo.rate)
            shot["k"] += 1
            if shot["k"] % 10 == 0 or shot["ml"] >= target:
                self.cell.set_liquid("cup", shot["ml"], COFFEE_DENSITY)

        self.cell.observers.append(dispense)
        try:
            pitcher_detail = self.pick_pitcher()
            while shot["ml"] < target:
                Servo(self.cell).hold(0.2)
        finally:
            self.cell.observers.remove(dispense)
        m = self.payload("left")
        expected = self.cell.vessel_mass("cup", with_liquid=False) + target * COFFEE_DENSITY * 1e-6
        if abs(m - expected) > recipe.PAYLOAD_TOLERANCE * expected:
            raise StepFailed(f"after the shot the cup weighs {m * 1e3:.0f} g, expected {expected * 1e3:.0f} g")
        self.shot_ml = (m - self.cell.vessel_mass("cup", with_liquid=False)) / (COFFEE_DENSITY * 1e-6)
        # Draw the cup straight out from under the group head before going anywhere else.
        T = grasp.tcp_pose(self.cell, "left")
        T[2, 3] += BODY_Z
        T[0, 3] -= 0.12
        self.line("left", T, "drawing the cup out from under the spout")
        return f"espresso {self.shot_ml:.1f} ml by weight; {pitcher_detail}"

    def pick_pitcher(self) -> str:
        p = self.scenario.pitcher
        T = transform(rot_z(p.yaw), np.array([p.x, p.y, 0.0])) @ self.grips.pitcher
        grasp.open_gripper(self.cell, "right", 0.025)
        self.move_above("right", T, "moving above the pitcher handle")
        Servo(self.cell).hold(0.3)
        app = grasp.guarded_approach(self.cell, "right", to_body(T), clearance=recipe.APPROACH_HEIGHT)
        if not app.reached:
            raise StepFailed("the pitcher approach kept meeting an abnormal force")
        closed = grasp.close_gripper(self.cell, "right")
        if closed.outcome != "force":
            self.event("fault detected", "the right gripper closed on nothing where the pitcher should be")
            self._retreat("right")
            raise StepFailed("no pitcher at its place: the gripper closed on nothing; put the milk pitcher "
                             f"at ({p.x:.2f}, {p.y:.2f}) m and brew again")
        T_up = grasp.tcp_pose(self.cell, "right")
        T_up[2, 3] += BODY_Z + recipe.LIFT_HEIGHT
        self.line("right", T_up, "lifting the pitcher")
        m = self.payload("right")
        empty = self.cell.vessel_mass("pitcher", with_liquid=False)  # the pitcher's specification
        recipe.check_payload(m, "the milk pitcher")
        if m < empty * 0.9:
            raise StepFailed(f"the pitcher lift failed: the sensor feels {m * 1e3:.0f} g")
        self.milk_ml = (m - empty) / (MILK_DENSITY * 1e-6)
        self._hold_capsule("right")
        return f"pitcher {m * 1e3:.0f} g, {self.milk_ml:.0f} ml of milk by weight"

    # .. the pour
    def pour(self) -> str:
        from lattebot.task.pour_plan import robot_program

        program = robot_program(self.scenario.pattern) if not self.scenario.pattern.endswith(
            (".svg", ".txt", ".csv")) else _drawing_program(self.scenario.pattern)
        # As sharp as the arms can follow: the pour's smoothing rounds a rosetta's 3 Hz wiggle and a
        # heart's flow edges away, so the least smoothing that both arms follow on time is used.
        failures = []
        for sigma in POUR_SMOOTHING_BY_PATTERN_S.get(self.scenario.pattern, POUR_SMOOTHING_S):
            station = dataclasses.replace(POUR_STATION, smoothing_s=sigma)
            plan = plan_pour(program, self.milk_ml, station, espresso_ml=self.shot_ml)
            try:
                q_start = self._pour_start(plan)
                break
            except StepFailed as exc:
                failures.append(f"{sigma:.2f} s: {exc}")
        else:
            raise StepFailed("the arms cannot follow this pour at any smoothing; " + "; ".join(failures))
        # The cup first, then the pitcher: their paths would cross if both went at once.
        q = self.q()
        q[:7] = q_start[:7]
        self.joint_move(q, "holding the cup out for the pour")
        cup_shift = self._cup_in_hand_shift()
        self.cm.hold("left", None)  # from here the pour model keeps the pitcher clear of the cup
        self.joint_move(q_start, "bringing the pitcher to the cup")
        self._run_pour(plan, cup_shift)
        # Back away from the cup along the pour direction, then stand the pitcher upright. The
        # capsules are too coarse this close to the cup: the workcell's meshes check these moves.
        self.cm.hold("right", None)
        away = -spout_direction(plan.station.frame_yaw)
        Tp = plan.pitcher_pose(len(plan.t) - 1, max(0.0, float(plan.pitcher_tilt[-1]) - 25.0))
        Tp[:3, 3] += 0.08 * away + np.array([0.0, 0.0, 0.04])
        q = self.q()
        q[7:] = self.ik_near("right", Tp @ self.grips.pitcher, q[7:])
        self.joint_move(q, "backing the pitcher away from the cup")
        Tp = plan.pitcher_pose(len(plan.t) - 1, 0.0)
        Tp[:3, 3] += 0.12 * away + np.array([0.0, 0.0, 0.06])
        q = self.q()
        q[7:] = self.ik_near("right", Tp @ self.grips.pitcher, q[7:])
        self.joint_move(q, "standing the pitcher upright")
        self._hold_capsule("right")
        self._hold_capsule("left")
        ex = self.executed_pour
        return (f"poured {ex['poured_ml']:.1f} ml (planned {plan.poured[-1]:.1f}), by F/T {ex['weighed_ml']:.1f} ml; "
                f"max flow correction {ex['max_correction_deg']:.1f} deg; program smoothed by {sigma:.2f} s")

    def _pour_start(self, plan: PourPlan) -> np.ndarray:
        """Both arms' configuration at the start of the pour: for each arm, the IK branches and arm
        angles that can follow the whole pour on time (offline, every 5th sample), then the best pair
        that keeps the arms clear of each other and of the workcell throughout."""
        q = self.q()
        times = plan.t[::5]
        options: dict[str, list] = {}
        for side, grip, pose in (("left", self.grips.cup, plan.cup_pose), ("right", self.grips.pitcher, plan.pitcher_pose)):
            tcp = np.array([to_body(pose(k) @ grip) for k in range(0, len(plan.t), 5)])
            arm = yumi.arm(side)
            found = []
            for d in np.deg2rad(np.arange(0, 360, 20)):
                psi = float(PREFERRED_PSI[side] + d)
                for q0 in arm.ik(tcp[0], psi, frame="tcp"):
                    if not arm.within_limits(q0):
                        continue
                    try:
                        traj, scale = cartesian.follow_path(side, q0, times, tcp, psi=np.full(len(times), psi),
                                                            collisions=False)
                    except (PlanningError, LattebotError):
                        continue
                    if scale < 0.999:
                        continue
                    qa = traj.q[:, arm_slice(side)]
                    margin = float(np.minimum(qa - arm.lower, arm.upper - qa).min())
                    # Elbows out to the sides keep the two arms apart in front of the robot.
                    elbow = arm.fk(qa[::25], frame=f"yumi_link_4_{side[0]}")[:, 1, 3]
                    out = float(elbow.min() if side == "left" else -elbow.max())
                    found.append((out + 0.1 * margin, q0, psi, qa))
            if not found:
                raise StepFailed(f"the {side} arm cannot follow the pour on time from the pour station")
            options[side] = sorted(found, key=lambda f: -f[0])[:6]
        held = dict(self.cm.held)
        # Near the cup the capsules are too coarse (they would overlap by design): the workcell's own
        # geometry checks the vessels against the other arm instead.
        self.cm.hold("left", None)
        self.cm.hold("right", None)
        why = []

        def vessels_along(stride: int) -> dict[str, np.ndarray]:
            sel = range(0, len(plan.t), stride)
            return {"cup": np.array([plan.cup_pose(k) for k in sel]),
                    "pitcher": np.array([plan.pitcher_pose(k) for k in sel])}

        coarse, fine = vessels_along(25), vessels_along(12)
        for _, ql, psil, qal in options["left"]:
            for _, qr, psir, qar in options["right"]:
                both = np.hstack([qal, qar])[::5]
                hits = self.pour_cm.check(both)
                if hits:
                    why.append(hits[0][1])
                    continue
                clash = self.clashes(both, 1, props=coarse)
                if clash is not None:
                    why.append(clash)
                    continue
                full = self._pour_trajectories(plan, ql, psil, qr, psir)
                if full is None:
                    why.append("cannot follow the pour on time at the full rate")
                    continue
                # The full-rate joint paths again, every 50 ms: a wrist folding onto its own gripper
                # between the coarse samples above would stop the pour.
                clash = self.clashes(np.hstack([full[0].q[::12, :7], full[1].q[::12, 7:]]), 1, props=fine)
                if clash is not None:
                    why.append(clash)
                    continue
                self.pour_psi_right = psir
                self.pour_nominal = full
                self.cm.hold("right", held["right"])
                return np.concatenate([ql, qr])
        self.cm.hold("left", held["left"])
        self.cm.hold("right", held["right"])
        raise StepFailed("no pair of arm configurations keeps the arms clear of each other through the pour "
                         f"(first problems: {'; '.join(sorted(set(why))[:3])})")

    def _come_to_rest(self, servo: Servo, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Bring the arms from a commanded state to rest under the planning limits (Ruckig, velocity
        interface), so that the next motion, which starts at rest, joins it without a jerk."""
        from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig

        if np.abs(qd).max() < 1e-9 and np.abs(qdd).max() < 1e-9:
            return
        otg, inp, out = Ruckig(14, 1.0 / servo.rate), InputParameter(14), OutputParameter(14)
        inp.control_interface = ControlInterface.Velocity
        inp.current_position, inp.current_velocity, inp.current_acceleration = q, qd, qdd
        inp.target_velocity, inp.target_acceleration = np.zeros(14), np.zeros(14)
        inp.max_velocity = PLANNING_LIMITS.velocity
        inp.max_acceleration = PLANNING_LIMITS.acceleration
        inp.max_jerk = PLANNING_LIMITS.jerk
        for _ in range(int(2 * servo.rate)):
            res = otg.update(inp, out)
            out.pass_to_input(inp)
            servo.period(np.array(out.new_position), np.array(out.new_velocity), np.array(out.new_acceleration),
                         servo.fingers)
            if res == Result.Finished:
                break

    def _pour_trajectories(self, plan: PourPlan, ql: np.ndarray, psil: float, qr: np.ndarray,
                           psir: float) -> tuple[Trajectory, Trajectory] | None:
        """Both arms' joint trajectories (250 Hz) through the whole pour, or None if either would have
        to be slowed down to respect its joint limits."""
        out = []
        for side, q0, psi, grip, pose in (("left", ql, psil, self.grips.cup, plan.cup_pose),
                                           ("right", qr, psir, self.grips.pitcher, plan.pitcher_pose)):
            tcp = np.array([to_body(pose(k) @ grip) for k in range(len(plan.t))])
            try:
                traj, scale = cartesian.follow_path(side, q0, plan.t, tcp, psi=np.full(len(plan.t), psi),
                                                    joint_limits=PLANNING_LIMITS, collisions=False)
            except (PlanningError, LattebotError):
                return None
            if scale < 0.999:
                return None
            out.append(traj)
        return out[0], out[1]

    def _planned_vertical_accelerations(self, plan: PourPlan) -> tuple[np.ndarray, np.ndarray]:
        """The planned vertical accelerations of the right TCP and of the held pitcher's centre of mass
        (shell and milk, from the workcell's model of the vessel)."""
        import mujoco

        m = self.cell.model
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pitcher")
        lb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pitcher_liquid")
        shell, milk = float(m.body_mass[b]), float(m.body_mass[lb])
        com = (shell * m.body_ipos[b] + milk * (m.body_pos[lb] + m.body_ipos[lb])) / (shell + milk)
        return planned_vertical_accelerations(plan, self.grips.pitcher, com, PLAN_RATE)

    def _cup_in_hand_shift(self) -> np.ndarray:
        """Where the held cup is against where its grip should hold it (m, table frame), as the
        overhead camera sees its rim: the cup slides in the fingers when the wrist turns it, and the
        pitcher's path follows it. Zero (with a warning) when the rim is not in view."""
        T_tcp = grasp.tcp_pose(self.cell, "left")
        T_tcp[2, 3] += BODY_Z
        expected = T_tcp @ np.linalg.inv(self.grips.cup)
        try:
            det = perception.locate_held_cup(self.cell, expected)
        except perception.NotFoundError as exc:
            self.event("warning", f"the camera cannot check the cup in the hand ({exc}); pouring on the plan")
            return np.zeros(3)
        shift = expected[:3, :3] @ np.array([det.offset[0], det.offset[1], 0.0])
        if np.linalg.norm(shift) > HELD_CUP_SHIFT_MIN:
            self.event("correction", f"the cup sits {np.linalg.norm(shift) * 1e3:.1f} mm off in the hand "
                                         "(camera); the pitcher's path follows it")
            return shift
        return np.zeros(3)

    def _run_pour(self, plan: PourPlan, cup_shift: np.ndarray) -> None:
        """Execute the planned pour; ``cup_shift`` (m, table frame): where the camera found the held
        cup against its grip, which the pitcher's path follows."""
        cell, pitcher = self.cell, plan.pitcher
        nominal_l, nominal_r = self.pour_nominal
        servo = Servo(cell)
        servo.reset_to_measured()
        arms = {s: yumi.arm(s) for s in ("left", "right")}
        psi_r = self.pour_psi_right
        delta_prev = np.zeros(7)
        delta_v_prev = np.zeros(7)
        plant = MilkTransfer(cell, plan, (self.grips.cup, self.grips.pitcher), 250.0)
        pivot = self.grips.pitcher[:3, 3]  # the jaws hold the handle here (pitcher frame)
        rec: dict[str, list] = {k: [] for k in ("t", "x", "y", "height", "flow", "cup_tilt", "target", "weighed",
                                                "tilt_cmd", "cup_in_hand", "pitcher_in_hand", "contact", "fz",
                                                "plan_x", "plan_y", "plan_height", "sag", "milk_corr")}

        n = len(plan.t)
        max_corr = 0.0
        dt = 1.0 / 250.0
        frame = rot_z(plan.station.frame_yaw)
        plan_local = (plan.lip - np.asarray(plan.station.centre)) @ frame
        plan_height = plan.lip[:, 2] - (plan.station.centre[2] + plan.level - plan.level[0])
        weigher = PourWeigher(*self._planned_vertical_accelerations(plan), SMART_GRIPPER_MASS, TARE_SAMPLE,
                              MILK_DENSITY, GRAVITY, 250.0)
        control = FlowController(plan, pitcher, TARE_SAMPLE, 250.0)
        shift_filter = ThreeStageLowPass(250.0, (3,))
        # The wrist's vertical force (N, bias compensated), read right after each physics step: the
        # workcell's liquid update recomputes the state, and a sensor read after it is not a measurement.
        fz_raw = float(self.force_world("right")[2])
        for k in range(n):
            weighed = weigher.update(k, fz_raw)
            applied_sag, applied_milk = control.update(k, weighed, weigher.tared)
            applied = applied_sag + applied_milk
            max_corr = max(max_corr, abs(applied))
            tilt_cmd = max(0.0, plan.pitcher_tilt[k] + applied)
            shift = shift_filter.update(cup_shift)  # the pitcher's path follows the cup in the hand
            # The nominal pour (planned offline, inside the limits) plus the flow correction: the right
            # arm's joints for the corrected pitcher pose, nearest the nominal ones.
            q_nom = np.concatenate([nominal_l.q[k, :7], nominal_r.q[k, 7:]])
            qd_nom = np.concatenate([nominal_l.qd[k, :7], nominal_r.qd[k, 7:]])
            qdd_nom = np.concatenate([nominal_l.qdd[k, :7], nominal_r.qdd[k, 7:]])
            delta = np.zeros(7)
            control.predict(tilt_cmd, weighed, weigher.tared)
            if abs(applied) > 1e-6 or shift.any():
                # The pitcher's pose tilted about the lip for the milk, then with the grip turned back
                # by the sag about the jaws' axis (the pitcher's y through the grip), which corrects
                # the lip's place as well as the tilt.
                pose = plan.pitcher_pose(k, float(plan.pitcher_tilt[k]) + applied_milk)
                pose[:3, 3] += shift
                T_p = to_body(pose @ turn_about(pivot, applied_sag) @ self.grips.pitcher)
                try:
                    delta = arms["right"].ik_nearest(T_p, q_nom[7:], frame="tcp", psi=psi_r) - q_nom[7:]
                except LattebotError as exc:
                    raise StepFailed(f"the pour's flow correction left the right arm's reach at t = {k * dt:.2f} s "
                                     f"(pitcher tilt {tilt_cmd:.1f} deg): {exc}") from None
            delta_v = (delta - delta_prev) / dt
            delta_a = (delta_v - delta_v_prev) / dt
            delta_prev, delta_v_prev = delta, delta_v
            q_cmd, qd_cmd, qdd_cmd = q_nom.copy(), qd_nom.copy(), qdd_nom.copy()
            q_cmd[7:] += delta
            qd_cmd[7:] += delta_v
            qdd_cmd[7:] += delta_a
            servo.period(q_cmd, qd_cmd, qdd_cmd, np.array([-0.02, -0.02]))
            worst, over = unexpected_contacts(cell, RunConfig().contact_limit)
            if over:
                a, b_, f = max(over, key=lambda x: x[2])
                raise StepFailed(f"unexpected contact during the pour: {a} touched {b_} with {f:.1f} N "
                                 f"at t = {k * dt:.2f} s")
            fz_raw = float(self.force_world("right")[2])
            # the plant: milk leaves the real (simulated) pitcher by the pour model, at its real tilt
            ps = plant.step(k, last=k == n - 1)
            for key, v in (("t", k * dt), ("x", ps.x), ("y", ps.y), ("height", ps.height), ("flow", ps.flow),
                           ("cup_tilt", ps.cup_tilt), ("target", plan.poured[k]), ("weighed", weighed),
                           ("tilt_cmd", tilt_cmd), ("cup_in_hand", ps.cup_in_hand),
                           ("pitcher_in_hand", ps.pitcher_in_hand), ("contact", worst),
                           ("fz", fz_raw), ("plan_x", plan_local[k, 0]), ("plan_y", plan_local[k, 1]),
                           ("plan_height", plan_height[k]), ("sag", control.sag),
                           ("milk_corr", control.milk_corr)):
                rec[key].append(v)
        self._come_to_rest(servo, q_cmd, qd_cmd, qdd_cmd)
        poured = float(np.sum(rec["flow"]) * dt)
        self.executed_pour = {k: np.asarray(v) for k, v in rec.items()}
        self.executed_pour.update(poured_ml=poured, spilled_ml=plant.spilled_ml, weighed_ml=weigher.weighed,
                                  max_correction_deg=max_corr, planned_ml=float(plan.poured[-1]), cup_ml=plant.cup_ml)
        self.report.poured_ml = round(poured, 2)
        self.report.spilled_ml = round(plant.spilled_ml, 2)

    # .. serve, return, home
    def serve(self) -> str:
        """The pitcher back to its place first (it is between the cup and the serving spot), then
        the cup onto the coaster with the first handle direction the left arm can set it down with."""
        p = self.scenario.pitcher
        T_pit = transform(rot_z(p.yaw), np.array([p.x, p.y, 0.0])) @ self.grips.pitcher
        up = np.array([0.0, 0.0, recipe.APPROACH_HEIGHT])
        q = self.q()
        q[7:] = self.ik_near("right", _shift(T_pit, up), q[7:])
        self.joint_move(q, "carrying the pitcher back to its place")
        self._set_down("right", T_pit, "pitcher")
        q = self.q()
        q[7:] = yumi.HOME["right"]
        self.joint_move(q, "taking the right arm home, out of the cup's way")
        s = self._serving_spot()
        q = self.q()
        for yaw in SERVE_YAWS:
            T_cup = transform(rot_z(yaw), np.array([s[0], s[1], s[2]])) @ self.grips.cup
            capsule = self.cm.held["left"]
            try:
                q[:7] = self.ik_near("left", _shift(T_cup, up), q[:7])
                self.cm.hold("left", None)  # on the table the cup's capsule would touch it by design
                self.ik_near("left", T_cup, q[:7])
                break
            except StepFailed:
                continue
            finally:
                self.cm.hold("left", capsule)
        else:
            raise StepFailed(f"the left arm cannot set the cup down at the serving spot ({s[0]:.2f}, {s[1]:.2f}) m")
        self.joint_move(q, "carrying the cup to the serving spot")
        self._set_down("left", T_cup, "cup")
        served = self.cell.body_position("cup")
        tilt = math.degrees(math.acos(float(np.clip(self._body_z("cup")[2], -1, 1))))
        if tilt > 10.0:
            raise StepFailed(f"the cup stands {tilt:.0f} deg off upright at the serving spot")
        return f"cup served at ({served[0]:.3f}, {served[1]:.3f}) m, {tilt:.1f} deg from upright"

    def _body_z(self, name: str) -> np.ndarray:
        import mujoco

        b = mujoco.mj_name2id(self.cell.model, mujoco.mjtObj.mjOBJ_BODY, name)
        return self.cell.data.xmat[b].reshape(3, 3)[:, 2].copy()

    def _set_down(self, side: str, T_grasp: np.ndarray, what: str) -> None:
        """Lower a held vessel onto the table under a force guard: the descent stops when the wrist
        feels the table (a vessel that slid in the grip touches down early), then release, retreat."""
        self.cm.hold(side, None)  # near the table the meshes check the vessel, not its capsule
        # The guarded descent starts this high: a vessel that slid in the grip hangs a few mm low
        # (measured: <= 2 mm with the no-slip contacts; 2 cm when the grips crept).
        above = _shift(T_grasp, np.array([0.0, 0.0, SET_DOWN_FROM]))
        self.line(side, above, f"lowering the {what}")
        servo = Servo(self.cell)
        forces: list = []
        torques: list = []

        def read() -> None:
            w = self.cell.ft_world(side)
            forces.append(w.force)
            torques.append(w.torque)

        servo.hold(0.1, each=read)
        guard = grasp.ForceGuard(side, np.mean(forces, axis=0), np.mean(torques, axis=0), force_limit=SET_DOWN_FORCE)
        self._guarded_descent(side, T_grasp, guard, f"setting the {what} down")
        grasp.open_gripper(self.cell, side, 0.025)
        self._retreat(side)

    def _guarded_descent(self, side: str, T_goal: np.ndarray, guard, what: str) -> bool:  # type: ignore[no-untyped-def]
        """A slow straight line of one TCP to ``T_goal`` (table frame), timed online by Ruckig on the
        path parameter: when ``guard`` feels contact the line decelerates to rest within the joint
        limits (a touch-down, not an emergency stop). Returns whether it touched."""
        from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig
        from scipy.interpolate import CubicSpline

        sl = arm_slice(side)
        arm = yumi.arm(side)
        q_start = self.q()
        T0 = grasp.tcp_pose(self.cell, side)
        T1 = to_body(T_goal)
        length = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        if length < 1e-4:
            return False
        s_grid = np.linspace(0.0, 1.0, 41)
        psi = float(arm.sew_angle(q_start[sl]))
        qs, seed = [], q_start[sl]
        for sv in s_grid:
            T = T0.copy()
            T[:3, 3] = T0[:3, 3] + sv * (T1[:3, 3] - T0[:3, 3])
            try:
                seed = arm.ik_nearest(T, seed, frame="tcp", psi=psi)
            except LattebotError as exc:
                raise StepFailed(f"cannot plan {what}: {exc}") from None
            qs.append(seed)
        path = CubicSpline(s_grid, np.array(qs), axis=0)  # q(s); not clamped: dq/ds is not 0 at the ends
        otg, inp, out = Ruckig(1, 1.0 / 250.0), InputParameter(1), OutputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
        inp.max_velocity = [SET_DOWN_SPEED / length]
        # Up to 0.5 m/s^2 and 4 m/s^3 at the TCP, so that after the touch the arm stops within about
        # half a millimetre and does not press the vessel into the table; less where the joints move
        # fast along this line (the path's dq/ds), so that they stay inside 80 % of their limits.
        q_s = np.abs(path(s_grid, 1)).max(axis=0)
        lim = PLANNING_LIMITS.arm(side)
        a_s = min(0.5 / length, float(np.min(0.8 * lim.acceleration / np.maximum(q_s, 1e-9))))
        j_s = min(4.0 / length, float(np.min(0.8 * lim.jerk / np.maximum(q_s, 1e-9))))
        inp.max_acceleration = [a_s]
        inp.max_jerk = [j_s]

        servo = Servo(self.cell)
        servo.reset_to_measured()
        touched = False
        for _ in range(int(20 * 250)):
            if not touched and guard(self.cell, float(self.cell.data.time)) is not None:
                touched = True
                inp.control_interface = ControlInterface.Velocity
                inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
            res = otg.update(inp, out)
            out.pass_to_input(inp)
            sv, sd, sdd = out.new_position[0], out.new_velocity[0], out.new_acceleration[0]
            q = servo.q_ref.copy()
            q[sl] = path(min(max(sv, 0.0), 1.0))
            qd, qdd = np.zeros(14), np.zeros(14)
            qd[sl] = path(sv, 1) * sd
            qdd[sl] = path(sv, 2) * sd * sd + path(sv, 1) * sdd
            servo.period(q, qd, qdd)
            if res == Result.Finished or (touched and abs(sd) < 1e-9 and abs(sdd) < 1e-9):
                break
        return touched

    def _serving_spot(self) -> np.ndarray:
        return self.cell.body_position("serving_spot")

    def home(self) -> str:
        self.cm.hold("left", None)
        self.cm.hold("right", None)
        q = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
        self.joint_move(q, "returning home")
        return "both arms home"

    def safe_stop(self) -> None:
        """After a failure: put down what is held where it is safe, open, go home (best effort)."""
        try:
            # The capsules are too coarse this close to the other vessel; the meshes still check.
            self.cm.hold("left", None)
            self.cm.hold("right", None)
            for i, side in reversed(list(enumerate(("left", "right")))):
                closed = grasp.gripper_command(self.cell)[i] <= 0.0005
                if closed and self.cell.gripper_opening()[i] > 0.001:  # closed on something: it holds it
                    self._set_down_held(side)
                elif closed:
                    grasp.open_gripper(self.cell, side, 0.02)
            self.home()
        except (LattebotError, InputError) as exc:
            self.event("stop", f"safe stop could not finish: {exc}; the arms hold still")

    def _set_down_held(self, side: str) -> None:
        vessel = "cup" if side == "left" else "pitcher"
        self.cm.hold(side, None)
        pos = self.cell.body_position(vessel)
        if pos[2] < 0.005:  # resting on the table already
            grasp.open_gripper(self.cell, side, 0.025)
            self._retreat(side)
            return
        T = grasp.tcp_pose(self.cell, side)
        T[2, 3] += BODY_Z
        T[2, 3] -= pos[2]
        self._set_down(side, T, vessel)
        self.event("stop", f"the {vessel} was set down on the table at ({pos[0]:.2f}, {pos[1]:.2f}) m")

    # -- the whole job
    def run(self) -> BrewReport:
        rep = self.report
        try:
            self.step("calibrate F/T", lambda: self.calibrate_ft() or "biases compensated")
            self.step("locate cup", self._locate)
            self.step("grasp cup", self.grasp_cup)
            self.step("espresso + pick pitcher", self.espresso_and_pitcher)
            self.step("pour", self.pour)
            self.step("serve", self.serve)
            self.step("home", self.home)
            rep.success = True
        except StepFailed as exc:
            rep.failure = str(exc)
            self.event("stop", f"aborted: {exc}")
            self.safe_stop()
        rep.cycle_time_s = round(self.now(), 3)
        return rep

    def _locate(self) -> str:
        pos = self.locate_cup()
        self.cup_xy = pos[:2]
        self.report.cup_position_estimated = [round(float(pos[0]), 5), round(float(pos[1]), 5)]
        d = float(np.hypot(*(pos[:2] - [self.scenario.cup.x, self.scenario.cup.y])))
        if d > 0.01:
            self.event("fault detected", f"the cup is {d * 100:.1f} cm from where the scenario put it; "
                       "grasping it where the camera sees it")
        return f"cup at ({pos[0]:.4f}, {pos[1]:.4f}) m"


def _shift(T: np.ndarray, dp: np.ndarray) -> np.ndarray:
    T = T.copy()
    T[:3, 3] += dp
    return T


def _drawing_program(path: str):  # type: ignore[no-untyped-def]
    from lattebot.latte import drawing

    return drawing.drawing_program(drawing.load_strokes(path))
