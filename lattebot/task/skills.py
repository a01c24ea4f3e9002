"""The recipe's skills on a :class:`~lattebot.task.cell.Cell`: plan from the measured state with
:mod:`lattebot.motion`, check against the :class:`~lattebot.task.world.World`, execute, sense.

Every function takes ``(cell, world, state)`` first (or the subset it needs) and raises
:class:`StepFailed` when it cannot do its job; the robot is then at rest. Poses named ``_table`` are
in the table frame, others in yumi_body (m); forces in N.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from lattebot.errors import LattebotError
from lattebot.latte.pitcher import Pitcher
from lattebot.motion import cartesian, planner
from lattebot.motion.collision import CollisionModel
from lattebot.motion.ik_select import ik_near as _ik_near
from lattebot.motion.joint_move import PlanningError
from lattebot.motion.limits import CartesianLimits, default_limits
from lattebot.motion.trajectory import DEFAULT_RATE, Trajectory, arm_slice
from lattebot.robot import yumi
from lattebot.robot.description import SMART_GRIPPER_MASS
from lattebot.robot.frames import BODY_ABOVE_TABLE as BODY_Z
from lattebot.robot.frames import GRAVITY  # noqa: F401  (re-exported for the steps)
from lattebot.robot.frames import body_to_table, table_to_body
from lattebot.robot.geometry import transform
from lattebot.task.cell import GRIP_COMMAND, Cell, Monitor, Wrench
from lattebot.task.escape import EscapeModel, completed_part, escape_clear
from lattebot.task.recipe import APPROACH_HEIGHT, BrewReport, Event
from lattebot.task.scenario import Scenario
from lattebot.task.world import DOWN, Clash, World, held_capsule

#: Cartesian limits of the approach, lift and place lines (m/s, m/s^2, m/s^3; rad/s ...). The seed's
#: CoppeliaSim values (0.13 m/s^2, 0.1 m/s^3) make a 7 cm line take 2.5 s; these are still well
#: inside what the joints allow, which every line is checked against.
LINE_LIMITS = CartesianLimits(0.20, 0.6, 4.0, 1.5, 4.0, 30.0)
#: Arm angles tried first for each arm (rad): elbows out and down, clear of the body and the gripper.
PREFERRED_PSI = {"left": math.radians(-150.0), "right": math.radians(150.0)}
#: The joint limits the brew plans with: 98 % of the velocity, 95 % of the acceleration and 90 % of
#: the jerk limits, so that the whole job's 250 Hz servo references (resampled, joined step to step)
#: stay inside the full limits that the report checks.
PLANNING_LIMITS = dataclasses.replace(default_limits(), velocity=default_limits().velocity * 0.98,
                                      acceleration=default_limits().acceleration * 0.95,
                                      jerk=default_limits().jerk * 0.9)
#: The last-resort detour: each moving arm first to this TCP position on its own side, tool down
#: (table frame, m; y mirrored for the right arm).
WIDE_VIA = (0.33, 0.25, 0.28)
#: Vessel each arm carries.
VESSEL_OF = {"left": "cup", "right": "pitcher"}
#: A held vessel's capsule reaches this far beyond its rim (m).
HELD_CAPSULE_MARGIN = 0.005
#: A gripper closed with a measured opening above this (m) holds something.
HOLDS_SOMETHING = 0.001
#: A move may pour this much milk (ml) out of the held pitcher on its way, by the pour model: a
#: wrist that swings the pitcher a few degrees past its onset of flow for a moment spills drops.
MOVE_SPILL_ML = 1.0
_POUR_MODEL = Pitcher()


class StepFailed(LattebotError):
    """A step could not be completed; the robot stopped in a safe state."""


@dataclass
class BrewState:
    """What the recipe knows between steps: the scenario, the report being filled, its sensing
    (F/T biases, where the cup is, what was weighed) and its planning models."""

    scenario: Scenario
    report: BrewReport
    t0: float
    progress: Callable[[str], None] | None = None
    ft_bias: dict = field(default_factory=lambda: {"left": np.zeros(3), "right": np.zeros(3)})
    #: The capsule model every move is planned with (held vessels attached).
    cm: CollisionModel = field(default_factory=CollisionModel)
    #: At the pour the arms work close together by design: no penetration of the capsules there,
    #: and the world's meshes have the last word.
    pour_cm: CollisionModel = field(default_factory=lambda: CollisionModel(clearance=0.0))
    cup_xy: np.ndarray | None = None
    shot_ml: float = 0.0
    milk_ml: float = 0.0
    #: The milk in the pitcher the right hand holds (ml, as weighed: at the lift, less what the pour
    #: weighed); None while the right hand holds no pitcher. Every move keeps it in
    #: (:func:`check_milk_stays_in`).
    pitcher_milk_ml: float | None = None
    results: dict = field(default_factory=dict)
    #: In a safe stop every line and joint move is an escape (:mod:`lattebot.task.escape`): it may
    #: start where the failure left the arms, too close to something, if it gets no closer.
    escaping: bool = False
    #: The joint moves and lines executed so far (what ran of each), in order: the way back for a
    #: safe stop that cannot plan its way home.
    trail: list = field(default_factory=list)


# ----------------------------------------------------------------------------------------- clock
def now(cell: Cell, st: BrewState) -> float:
    return cell.time() - st.t0


def event(cell: Cell, st: BrewState, kind: str, detail: str) -> None:
    st.report.events.append(Event(round(now(cell, st), 3), kind, detail))


# ----------------------------------------------------------------------------------------- sensing
def tcp_pose(cell: Cell, side: str) -> np.ndarray:
    """The TCP pose (4, 4) in yumi_body from the measured joints."""
    return yumi.arm(side).fk(cell.measured_q()[arm_slice(side)], frame="tcp")


def tcp_pose_table(cell: Cell, side: str) -> np.ndarray:
    return body_to_table(tcp_pose(cell, side))


def ft_world(cell: Cell, side: str) -> Wrench:
    """One raw F/T reading rotated into yumi_body axes (torque about the flange origin)."""
    w = cell.wrench(side)
    R = cell.flange_pose(side)[:3, :3]
    return Wrench(R @ w.force, R @ w.torque, "yumi_body")


def force_world(cell: Cell, st: BrewState, side: str) -> np.ndarray:
    """The flange force in yumi_body axes (N), the calibrated bias removed."""
    w = cell.wrench(side)
    return cell.flange_pose(side)[:3, :3] @ (w.force - st.ft_bias[side])


def hold_and_read(cell: Cell, settle: float, duration: float, read: Callable[[], None]) -> None:
    """Hold still ``settle`` s, then ``duration`` s calling ``read()`` after every period (one hold)."""
    n_settle, n = int(round(settle * cell.rate)), int(round(duration * cell.rate))
    count = [0]

    def each() -> None:
        count[0] += 1
        if count[0] > n_settle:
            read()

    cell.hold((n_settle + n) / cell.rate, each=each)


def payload_kg(cell: Cell, side: str, bias: np.ndarray | None = None, duration: float = 0.3,
               settle: float = 0.15) -> float:
    """The held payload (kg): still ``settle`` s, then the vertical F/T force over ``duration`` s as a
    mass, the sensor's ``bias`` (sensor frame, N) and the tool load (the smart gripper's tooldata
    mass) removed. The one payload reader."""
    b = np.zeros(3) if bias is None else np.asarray(bias, dtype=float)
    f: list = []

    def read() -> None:
        w = cell.wrench(side)
        f.append((cell.flange_pose(side)[:3, :3] @ (w.force - b))[2])

    hold_and_read(cell, settle, duration, read)
    return float(-np.mean(f) / GRAVITY - SMART_GRIPPER_MASS)


def payload(cell: Cell, st: BrewState, side: str, duration: float = 0.3, settle: float = 0.15) -> float:
    """:func:`payload_kg` with the calibrated bias."""
    return payload_kg(cell, side, st.ft_bias[side], duration, settle)


# ----------------------------------------------------------------------------------------- planning
def held_sides(cell: Cell) -> frozenset[str]:
    """The sides whose gripper is commanded closed."""
    return frozenset(s for s, c in zip(("left", "right"), cell.gripper_command()) if c <= GRIP_COMMAND)


def path_clear(cell: Cell, world: World, q: np.ndarray, stride: int = 5, props: dict | None = None):  # type: ignore[no-untyped-def]
    """The world's first clash along q (N, 14) with the grippers as they are now, or None."""
    return world.path_clear(q, cell.gripper_opening(), held_sides(cell), stride, props)


def hold_capsule(world: World, st: BrewState, side: str) -> None:
    """Attach the vessel this arm holds to the capsule model (HELD_CAPSULE_MARGIN beyond its rim)."""
    vessel = VESSEL_OF[side]
    g = world.cup_geometry if vessel == "cup" else world.pitcher_geometry
    st.cm.hold(side, held_capsule(world.grips.of(vessel), g.outer_radius + HELD_CAPSULE_MARGIN, g.height))


def execute(cell: Cell, st: BrewState, traj: Trajectory, what: str, monitor: Monitor | None = None) -> None:
    r = cell.execute(traj, monitor)
    st.report.max_tracking_error_rad = max(st.report.max_tracking_error_rad, r.tracking_max)
    st.trail.append(traj if r.completed else completed_part(traj, cell.measured_q()))
    if not r.completed:
        raise StepFailed(f"{what} stopped: {r.reason}")


def static_clear(cell: Cell, world: World, st: BrewState, side: str, q_arm: np.ndarray) -> bool:
    q = cell.measured_q()
    q[arm_slice(side)] = q_arm
    return path_clear(cell, world, q[None, :], 1) is None and not st.cm.check(q[None, :])


def ik_near(cell: Cell, world: World, st: BrewState, side: str, T_table: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """An IK solution for a TCP pose (table frame) nearest ``q_ref`` (7,), clear of the world and the
    capsules (:func:`lattebot.motion.ik_select.ik_near`). Raises StepFailed."""
    q = _ik_near(side, table_to_body(T_table), q_ref, PREFERRED_PSI[side],
                 lambda qa: static_clear(cell, world, st, side, qa))
    if q is None:
        raise StepFailed(f"the {side} arm cannot reach {np.round(T_table[:3, 3], 3).tolist()} m (table frame) "
                         "with this tool orientation")
    return q


def _checks(cell: Cell, world: World, st: BrewState) -> tuple[CollisionModel, Callable[[np.ndarray], Clash | None]]:
    """The capsule model and the world's path check a motion from the measured joints is planned
    with: the ordinary ones, or an escape's in a safe stop."""
    if not st.escaping:
        return st.cm, lambda q: path_clear(cell, world, q)
    return (EscapeModel(st.cm, cell.measured_q()),
            lambda q: escape_clear(lambda qq, stride: path_clear(cell, world, qq, stride), q))


def check_path(cell: Cell, world: World, st: BrewState, q: np.ndarray, what: str) -> None:
    """Refuse a joint path (N, 14) from the measured joints that the capsules or the world say
    touches or comes too close to something: StepFailed before anything moves (the grasp's short
    lines, which are planned outside :func:`line`, come here)."""
    cm, clear = _checks(cell, world, st)
    hits = cm.check(q, stride=planner.COLLISION_STRIDE)
    if hits:
        k, pair, d = hits[0]
        a, b = pair.split(" / ")
        how = f"{-d * 1e3:.2f} mm inside" if d < 0 else f"{d * 1e3:.2f} mm from"
        raise StepFailed(f"cannot plan {what}: {a} would come {how} {b} at {k / cell.rate:.2f} s (it must keep "
                         f"{cm.limit(pair) * 1e3:.0f} mm)")
    clash = clear(q)
    if clash is not None:
        raise StepFailed(f"cannot plan {what}: {clash}")


def plan_joint_move(cell: Cell, world: World, st: BrewState, q_goal: np.ndarray, what: str) -> planner.JointPlan:
    """A checked joint move from the measured joints, detouring around clashes. Raises StepFailed."""

    def wide(side: str, q_arm: np.ndarray) -> np.ndarray | None:
        x, y, z = WIDE_VIA
        try:
            return ik_near(cell, world, st, side, transform(DOWN, np.array([x, y if side == "left" else -y, z])), q_arm)
        except StepFailed:
            return None

    cm, clear = _checks(cell, world, st)

    def clear_and_milk_in(q: np.ndarray) -> Clash | str | None:
        # a path that would tip the pitcher's milk out is a clash too: the planner detours around it
        return clear(q) or milk_spill(world, st, q)

    try:
        return planner.plan_clear_joint_move(cell.measured_q(), q_goal, PLANNING_LIMITS, st.scenario.speed, cm,
                                             cell.gripper_command(), clear_and_milk_in, wide)
    except PlanningError as exc:
        raise StepFailed(f"cannot plan {what}: {exc}") from None


def joint_move(cell: Cell, world: World, st: BrewState, q_goal: np.ndarray, what: str,
               monitor: Monitor | None = None, plan: planner.JointPlan | None = None) -> None:
    """A checked joint move from the measured joints (detouring around clashes), executed; ``plan``
    one :func:`plan_joint_move` made from the same joints, if any."""
    if plan is None:
        plan = plan_joint_move(cell, world, st, q_goal, what)
    if plan.detour == "raised":
        event(cell, st, "detour", f"{what}: {plan.avoided}; went through a raised via point")
    elif plan.detour == "wide":
        event(cell, st, "detour", f"{what}: {plan.avoided}; went out wide on each arm's side first")
    execute(cell, st, plan.trajectory, what, monitor)


def line(cell: Cell, world: World, st: BrewState, side: str, T_goal_table: np.ndarray, what: str,
         monitor: Monitor | None = None) -> None:
    """A straight TCP line under LINE_LIMITS to a table-frame pose, checked and executed."""
    q0 = cell.measured_q()
    other = "right" if side == "left" else "left"
    cm, clear = _checks(cell, world, st)
    try:
        traj = cartesian.move_to_pose(side, q0[arm_slice(side)], table_to_body(T_goal_table),
                                      q_other=q0[arm_slice(other)], limits=LINE_LIMITS,
                                      joint_limits=PLANNING_LIMITS, speed=st.scenario.speed, psi_goal=None,
                                      gripper=cell.gripper_command(), collisions=cm)
    except PlanningError as exc:
        raise StepFailed(f"cannot plan {what}: {exc}") from None
    clash = clear(traj.q)
    if clash is not None:
        raise StepFailed(f"cannot plan {what}: {clash}")
    check_milk_stays_in(world, st, traj.q, what)
    execute(cell, st, traj, what, monitor)


def pitcher_tilts(world: World, q_right: np.ndarray) -> np.ndarray:
    """The pitcher's tilt from upright (deg) held in the right gripper at joints (N, 7) rad."""
    T = yumi.arm("right").fk(np.atleast_2d(q_right), frame="tcp") @ np.linalg.inv(world.grips.pitcher)
    return np.degrees(np.arccos(np.clip(T[:, 2, 2], -1.0, 1.0)))


def milk_poured_on_the_way(st: BrewState, tilts_deg: np.ndarray, dt: float) -> float:
    """The milk (ml) the held pitcher would pour at these tilts (deg), one every ``dt`` s, by the pour
    model (the flow at each tilt for the milk still in it)."""
    milk = float(st.pitcher_milk_ml or 0.0)
    out = 0.0
    for tilt in tilts_deg:
        if milk <= 0.0:
            break
        vol = min(_POUR_MODEL.flow(float(tilt), milk) * dt, milk)
        out, milk = out + vol, milk - vol
    return out


def milk_spill(world: World, st: BrewState, q: np.ndarray, rate: float = DEFAULT_RATE) -> str | None:
    """Why a joint path (N, 14) at ``rate`` Hz would pour the held pitcher's milk out on the way (joint
    interpolation can turn a wrist through a steep tilt between two upright ends), or None if it
    keeps it in (less than :data:`MOVE_SPILL_ML`)."""
    if st.pitcher_milk_ml is None or st.escaping:
        return None
    stride = 5
    tilt = pitcher_tilts(world, q[::stride, 7:])
    ml = milk_poured_on_the_way(st, tilt, stride / rate)
    if ml <= MOVE_SPILL_ML:
        return None
    return (f"the pitcher would tilt {tilt.max():.0f} deg on the way and pour {ml:.0f} ml of its "
            f"{st.pitcher_milk_ml:.0f} ml of milk out")


def check_milk_stays_in(world: World, st: BrewState, q: np.ndarray, what: str) -> None:
    """Refuse a joint path (N, 14) that would tip the held pitcher's milk out: StepFailed, nothing moves."""
    why = milk_spill(world, st, q)
    if why is not None:
        raise StepFailed(f"cannot plan {what}: {why}")


def move_above(cell: Cell, world: World, st: BrewState, side: str, T_grasp_table: np.ndarray, what: str,
               height: float = APPROACH_HEIGHT) -> None:
    T = T_grasp_table.copy()
    T[2, 3] += height
    q = cell.measured_q()
    q[arm_slice(side)] = ik_near(cell, world, st, side, T, q[arm_slice(side)])
    joint_move(cell, world, st, q, what)


def shifted(T: np.ndarray, dp: np.ndarray) -> np.ndarray:
    T = T.copy()
    T[:3, 3] += dp
    return T


def retreat(cell: Cell, world: World, st: BrewState, side: str, height: float = APPROACH_HEIGHT) -> None:
    T = tcp_pose(cell, side)
    T[2, 3] += BODY_Z + height
    line(cell, world, st, side, T, f"retreating the {side} gripper")


def held_vessel_pose(cell: Cell, world: World, side: str) -> np.ndarray:
    """Where the vessel a gripper holds is, from its TCP and the grip (4, 4, table frame): what the
    robot can know of it without looking."""
    return tcp_pose_table(cell, side) @ np.linalg.inv(world.grips.of(VESSEL_OF[side]))


def holds_something(cell: Cell, side: str) -> bool:
    i = 0 if side == "left" else 1
    return side in held_sides(cell) and cell.gripper_opening()[i] > HOLDS_SOMETHING
