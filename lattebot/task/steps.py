"""The recipe's steps but the pour (:mod:`lattebot.task.pour`): each a function of
``(cell, world, state)`` that returns a typed result or raises :class:`StepFailed`.

Everything is sensed the way a YuMi cell senses it: the cup by the overhead camera, masses by the
wrist F/T sensors, a grasp by the gripper's opening and force. Table frame (m) unless a name says
otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lattebot.latte.vessels import COFFEE_DENSITY, MILK_DENSITY  # noqa: F401  (the pour weighs milk by it)
from lattebot.motion.joint_move import PlanningError
from lattebot.robot import yumi
from lattebot.robot.description import SMART_GRIPPER_MASS
from lattebot.robot.frames import BODY_ABOVE_TABLE as BODY_Z
from lattebot.robot.frames import table_to_body
from lattebot.robot.geometry import transform
from lattebot.task import perception, recipe
from lattebot.task.recipe import StepResult
from lattebot.task.cell import MAX_OPENING, Cell
from lattebot.task.cup_grasp import CupGraspPlan, plan_cup_grasp
from lattebot.task.grasping import ForceGuard, SlipMonitor, centred_grasp, guarded_approach, guarded_descent
from lattebot.task.pour_plan import rot_z
from lattebot.task.skills import (GRAVITY, BrewState, StepFailed, check_path, event, ft_world, held_vessel_pose,
                                  hold_and_read, hold_capsule, holds_something, ik_near, joint_move, line, move_above,
                                  payload, plan_joint_move, retreat, shifted, static_clear, tcp_pose)
from lattebot.task.world import World

#: A calibrated F/T bias above this (N) is reported as a fault.
FT_BIAS_REPORTED = 0.1
#: Still time before (s) and during (s) the F/T calibration.
CALIBRATION_SETTLE_S, CALIBRATION_S = 0.1, 0.3
#: Still time (s) before a guarded approach: the force guard's baseline must be still.
APPROACH_SETTLE_S = 0.3
#: The gripper opening (m per finger) a grasp starts from, and a release opening for a safe stop.
GRASP_OPENING = MAX_OPENING
SAFE_STOP_OPENING = 0.02
#: A cup the camera finds this far (m) from its scenario place is a fault worth reporting.
CUP_MISPLACED = 0.01
#: A put-down line ends this far (m) above where the grasp lifted from.
PUT_DOWN_ABOVE = 0.003
#: Where the cup waits under the espresso spout: rim this far below the spout (m), its axis this far
#: in front of (towards the robot from) the spout: the gripper holding the handle then clears the
#: machine's head; the shot lands 2 cm off the cup's centre.
SPOUT_GAP = 0.06
SPOUT_OFFSET = 0.02
#: How far (m) the cup is drawn straight out from under the group head (-x) after the shot.
DRAW_OUT = 0.12
#: Waiting for the shot, in holds of this long (s).
SHOT_WAIT_S = 0.2
#: A lifted pitcher lighter than this fraction of its empty mass was not lifted.
PITCHER_LIFT_MIN = 0.9
#: Handle directions tried, in order, when the cup is served (rad): to the guest's side first.
SERVE_YAWS = tuple(math.radians(a) for a in (180, 135, -135, 90, -90, 45, -45, 0))
#: Force (N) on the wrist that tells a vessel being set down has touched the table, the speed (m/s)
#: of that last, guarded descent, and the height (m) above its place at which it starts: a vessel
#: that slid in the grip hangs a few mm low (<= 2 mm with the no-slip contacts; 2 cm when grips crept).
SET_DOWN_FORCE = 2.0
SET_DOWN_SPEED = 0.015
SET_DOWN_FROM = 0.02
#: The last part (m) of a set-down's descent and its speed (m/s): a vessel that touches down there
#: (where it stands, or early when it slid in the grip: the pitcher after a pour by up to 5.6 mm in a
#: campaign of random cups) presses on it with < 10 N; one touching at SET_DOWN_SPEED hits with ~20 N.
SET_DOWN_SLOW_FROM = 0.008
SET_DOWN_SLOW_SPEED = 0.003
#: Baseline of the set-down's force guard (s).
SET_DOWN_BASELINE_S = 0.1
#: A served cup whose rim the camera sees tilted more than this (deg) has not been served.
SERVED_TILT_MAX_DEG = 10.0
#: A vessel whose bottom is this close (m) to the table rests on it.
ON_TABLE = 0.005


# ----------------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Calibration(StepResult):
    DETAIL = "biases compensated"
    bias_left: np.ndarray
    bias_right: np.ndarray


@dataclass(frozen=True)
class CupFound(StepResult):
    DETAIL = "cup at ({position[0]:.4f}, {position[1]:.4f}) m"
    position: np.ndarray


@dataclass(frozen=True)
class CupGrasped(StepResult):
    DETAIL = "attempt {attempt}: {mass_g:.0f} g (expected {expected_g:.0f} g), off centre {off_centre_mm:+.1f} mm"
    attempt: int
    mass_kg: float
    expected_kg: float
    off_centre_m: float


@dataclass(frozen=True)
class PitcherPicked(StepResult):
    DETAIL = "pitcher {mass_g:.0f} g, {milk_ml:.0f} ml of milk by weight"
    mass_kg: float
    milk_ml: float


@dataclass(frozen=True)
class ShotAndPitcher(StepResult):
    DETAIL = "espresso {shot_ml:.1f} ml by weight; {pitcher.detail}"
    shot_ml: float
    pitcher: PitcherPicked


@dataclass(frozen=True)
class Served(StepResult):
    DETAIL = "cup served at ({position[0]:.3f}, {position[1]:.3f}) m, {tilt} (camera)"
    position: np.ndarray
    tilt_deg: float

    @property
    def tilt(self) -> str:
        return "rim tilt not measured" if np.isnan(self.tilt_deg) else f"{self.tilt_deg:.1f} deg from upright"


@dataclass(frozen=True)
class Home(StepResult):
    DETAIL = "both arms home"


# ----------------------------------------------------------------------------------------- steps
def calibrate(cell: Cell, world: World, st: BrewState) -> Calibration:
    """Each sensor's force bias, sensor frame: the reading minus the gripper's known tool load."""
    samples: dict[str, list] = {"left": [], "right": []}

    def read() -> None:
        for side in samples:
            samples[side].append(cell.wrench(side).force)

    hold_and_read(cell, CALIBRATION_SETTLE_S, CALIBRATION_S, read)
    for side in ("left", "right"):
        R = cell.flange_pose(side)[:3, :3]
        expected = R.T @ np.array([0.0, 0.0, -SMART_GRIPPER_MASS * GRAVITY])
        bias = np.mean(samples[side], axis=0) - expected
        st.ft_bias[side] = bias
        if np.linalg.norm(bias) > FT_BIAS_REPORTED:
            event(cell, st, "fault detected", f"{side} F/T sensor reads {np.linalg.norm(bias):.2f} N off the "
                  "gripper's tool load: bias compensated")
    return Calibration(st.ft_bias["left"].copy(), st.ft_bias["right"].copy())


def _locate(cell: Cell, world: World) -> np.ndarray:
    try:
        return perception.locate_cup_in(cell.overhead_rgbd(), world.cup_geometry).position
    except perception.NotFoundError as exc:
        raise StepFailed(f"the overhead camera cannot see the cup: {exc}") from None


def _believe_cup_at(world: World, st: BrewState, xy: np.ndarray) -> None:
    world.place("cup", transform(rot_z(st.scenario.cup.yaw), np.array([xy[0], xy[1], 0.0])))


def locate_cup(cell: Cell, world: World, st: BrewState) -> CupFound:
    pos = _locate(cell, world)
    st.cup_xy = pos[:2]
    _believe_cup_at(world, st, st.cup_xy)
    st.report.cup_position_estimated = [round(float(pos[0]), 5), round(float(pos[1]), 5)]
    d = float(np.hypot(*(pos[:2] - [st.scenario.cup.x, st.scenario.cup.y])))
    if d > CUP_MISPLACED:
        event(cell, st, "fault detected", f"the cup is {d * 100:.1f} cm from where the scenario put it; "
              "grasping it where the camera sees it")
    return CupFound(pos)


def _cup_grasp_pose(world: World, st: BrewState, cup_xy: np.ndarray) -> np.ndarray:
    T_cup = transform(rot_z(st.scenario.cup.yaw), np.array([cup_xy[0], cup_xy[1], 0.0]))
    return T_cup @ world.grips.cup


def _cup_left_behind(cell: Cell, world: World) -> bool:
    """Camera check after the lift: the overhead camera still finds a cup rim at its height on the
    table (it would not if the cup had come along)."""
    try:
        perception.locate_cup_in(cell.overhead_rgbd(), world.cup_geometry)
    except perception.NotFoundError:
        return False
    return True


def _plan_cup_grasp(cell: Cell, world: World, st: BrewState, T_table: np.ndarray) -> CupGraspPlan:
    """Where above the handle the left arm goes so that its descent and lift are clear
    (:func:`lattebot.task.cup_grasp.plan_cup_grasp`, as the scenario check decides), in the capsule
    model and in the world's."""
    def world_check(q: np.ndarray, phase: str) -> str | None:
        fingers, held = cell.gripper_opening(), frozenset()
        if phase == "lift":  # the fingers closed on the handle; the cup goes with the gripper
            fingers[0], held = world.cup_geometry.handle_width / 2, frozenset({"left"})
        clash = world.path_clear(q, fingers, held)
        return None if clash is None else str(clash)

    try:
        return plan_cup_grasp("left", table_to_body(T_table), cell.measured_q(), st.cm, cell.gripper_command(),
                              lambda qa: static_clear(cell, world, st, "left", qa), st.scenario.speed, cell.rate,
                              world_check)
    except PlanningError as exc:
        raise StepFailed(f"cannot plan the cup grasp: {exc}") from None


def grasp_cup(cell: Cell, world: World, st: BrewState) -> CupGrasped:
    g = world.cup_geometry
    expected = world.vessel_mass("cup")  # the cup's specification (empty)
    xy = st.cup_xy
    for attempt in range(1, recipe.MAX_GRASP_ATTEMPTS + 1):
        T = _cup_grasp_pose(world, st, xy)
        cell.open_gripper("left", GRASP_OPENING)
        plan = _plan_cup_grasp(cell, world, st, T)
        if plan.tried > 1:
            event(cell, st, "detour", f"cup grasp: from the nearest {plan.tried - 1} arm configuration(s) above the "
                  "handle the descent or the lift would collide; took the next")
        q = cell.measured_q()
        q[:7] = plan.q_above
        joint_move(cell, world, st, q, "moving above the cup handle")
        cell.hold(APPROACH_SETTLE_S)  # let the arm settle: the force guard's baseline must be still
        check = grasp_check(cell, world, st)
        app = guarded_approach(cell, "left", table_to_body(T), clearance=recipe.APPROACH_HEIGHT, check=check)
        for a in app.attempts:
            if not a.reached:
                event(cell, st, "stop", f"cup approach: {a.reason}; {a.change}")
        if not app.reached:
            raise StepFailed("the cup approach kept meeting an abnormal force")
        cg = centred_grasp(cell, "left", g.handle_width, check=check)
        if cg.corrections:
            event(cell, st, "regrasp", f"uneven grip on the cup handle, {cg.offsets[0] * 1e3:+.1f} mm off centre: "
                  f"re-centred {cg.corrections}x")
        if cg.close is None:
            event(cell, st, "regrasp", f"attempt {attempt}: the gripper closed on nothing")
            retreat(cell, world, st, "left")
            xy = _locate(cell, world)[:2]
            _believe_cup_at(world, st, xy)
            continue
        slip = SlipMonitor("left", cg.close.opening)
        T_up = tcp_pose(cell, "left")
        T_up[2, 3] += recipe.LIFT_HEIGHT
        T_up[2, 3] += BODY_Z
        line(cell, world, st, "left", T_up, "lifting the cup", monitor=slip)
        m = payload(cell, st, "left")
        err = (m - expected) / expected
        seen = not _cup_left_behind(cell, world)
        if abs(err) <= recipe.PAYLOAD_TOLERANCE and not slip.slipped and seen:
            return CupGrasped(attempt, m, expected, cg.offsets[-1])
        why = ("slipped" if slip.slipped else f"weighs {m * 1e3:.0f} g, expected {expected * 1e3:.0f} g"
               if abs(err) > recipe.PAYLOAD_TOLERANCE else "the camera sees the cup left behind")
        event(cell, st, "regrasp", f"cup grasp attempt {attempt} failed: {why}")
        _put_down_and_release(cell, world, st, "left", recipe.LIFT_HEIGHT)
        xy = _locate(cell, world)[:2]
        _believe_cup_at(world, st, xy)
    raise StepFailed(f"could not grasp the cup in {recipe.MAX_GRASP_ATTEMPTS} attempts")


def grasp_check(cell: Cell, world: World, st: BrewState):  # type: ignore[no-untyped-def]
    """The check of a grasp's short lines (:data:`lattebot.task.grasping.PathCheck`): the capsules and
    the world, as every other motion (:func:`lattebot.task.skills.check_path`)."""
    return lambda q, what: check_path(cell, world, st, q, what)


def _put_down_and_release(cell: Cell, world: World, st: BrewState, side: str, depth: float) -> None:
    T = tcp_pose(cell, side)
    T[2, 3] += BODY_Z - depth + PUT_DOWN_ABOVE
    line(cell, world, st, side, T, "putting the cup back down")
    cell.open_gripper(side, GRASP_OPENING)
    retreat(cell, world, st, side)


def espresso_and_pitcher(cell: Cell, world: World, st: BrewState) -> ShotAndPitcher:
    """The cup under the spout, the shot pulled; meanwhile the right arm picks up the pitcher."""
    cup_g = world.cup_geometry
    spout = world.site("espresso_spout")
    cup_origin = np.array([spout[0] - SPOUT_OFFSET, spout[1], spout[2] - SPOUT_GAP - cup_g.height])
    T_cup = transform(rot_z(math.pi), cup_origin)  # handle towards the robot, away from the machine
    q = cell.measured_q()
    q[:7] = ik_near(cell, world, st, "left", T_cup @ world.grips.cup, q[:7])
    hold_capsule(world, st, "left")
    what = "bringing the cup under the espresso spout"
    try:
        direct = plan_joint_move(cell, world, st, q, what)
    except StepFailed:
        # In front of the spout first, then straight in, the way it is drawn out: beside the machine
        # the joint move swept the held cup through its housing (10-60 N) and no via point avoided it.
        T_front = T_cup.copy()
        T_front[0, 3] -= DRAW_OUT
        q[:7] = ik_near(cell, world, st, "left", T_front @ world.grips.cup, q[:7])
        joint_move(cell, world, st, q, "bringing the cup in front of the espresso spout")
        line(cell, world, st, "left", T_cup @ world.grips.cup, "sliding the cup under the espresso spout")
    else:
        joint_move(cell, world, st, q, what, plan=direct)
    target = st.scenario.espresso_ml
    cell.espresso.pull_shot(target)
    pitcher = pick_pitcher(cell, world, st)
    while not cell.espresso.shot_done():
        cell.hold(SHOT_WAIT_S)
    m = payload(cell, st, "left")
    empty = world.vessel_mass("cup")
    expected = empty + target * COFFEE_DENSITY * 1e-6
    if abs(m - expected) > recipe.PAYLOAD_TOLERANCE * expected:
        raise StepFailed(f"after the shot the cup weighs {m * 1e3:.0f} g, expected {expected * 1e3:.0f} g")
    st.shot_ml = (m - empty) / (COFFEE_DENSITY * 1e-6)
    # Draw the cup straight out from under the group head before going anywhere else.
    T = tcp_pose(cell, "left")
    T[2, 3] += BODY_Z
    T[0, 3] -= DRAW_OUT
    line(cell, world, st, "left", T, "drawing the cup out from under the spout")
    return ShotAndPitcher(st.shot_ml, pitcher)


def _pitcher_place(world: World, st: BrewState) -> np.ndarray:
    p = st.scenario.pitcher
    return transform(rot_z(p.yaw), np.array([p.x, p.y, 0.0])) @ world.grips.pitcher


def pick_pitcher(cell: Cell, world: World, st: BrewState) -> PitcherPicked:
    p = st.scenario.pitcher
    T = _pitcher_place(world, st)
    cell.open_gripper("right", GRASP_OPENING)
    move_above(cell, world, st, "right", T, "moving above the pitcher handle")
    cell.hold(APPROACH_SETTLE_S)
    app = guarded_approach(cell, "right", table_to_body(T), clearance=recipe.APPROACH_HEIGHT,
                           check=grasp_check(cell, world, st))
    if not app.reached:
        raise StepFailed("the pitcher approach kept meeting an abnormal force")
    closed = cell.close_gripper("right", cell.max_grip_force)
    if closed.outcome != "force":
        event(cell, st, "fault detected", "the right gripper closed on nothing where the pitcher should be")
        retreat(cell, world, st, "right")
        raise StepFailed("no pitcher at its place: the gripper closed on nothing; put the milk pitcher "
                         f"at ({p.x:.2f}, {p.y:.2f}) m and brew again")
    T_up = tcp_pose(cell, "right")
    T_up[2, 3] += BODY_Z + recipe.LIFT_HEIGHT
    line(cell, world, st, "right", T_up, "lifting the pitcher")
    m = payload(cell, st, "right")
    empty = world.vessel_mass("pitcher")  # the pitcher's specification
    recipe.check_payload(m, "the milk pitcher")
    if m < empty * PITCHER_LIFT_MIN:
        raise StepFailed(f"the pitcher lift failed: the sensor feels {m * 1e3:.0f} g")
    st.milk_ml = (m - empty) / (MILK_DENSITY * 1e-6)
    st.pitcher_milk_ml = st.milk_ml
    hold_capsule(world, st, "right")
    return PitcherPicked(m, st.milk_ml)


# ----------------------------------------------------------------------------------------- serve, home
def serve(cell: Cell, world: World, st: BrewState) -> Served:
    """The pitcher back to its place first (it is between the cup and the serving spot), then the cup
    onto the coaster with the first handle direction the left arm can set it down with; the camera
    checks that it stands there."""
    T_pit = _pitcher_place(world, st)
    up = np.array([0.0, 0.0, recipe.APPROACH_HEIGHT])
    q = cell.measured_q()
    q[7:] = ik_near(cell, world, st, "right", shifted(T_pit, up), q[7:])
    joint_move(cell, world, st, q, "carrying the pitcher back to its place")
    set_down(cell, world, st, "right", T_pit, "pitcher")
    q = cell.measured_q()
    q[7:] = yumi.HOME["right"]
    joint_move(cell, world, st, q, "taking the right arm home, out of the cup's way")
    s = world.site("serving_spot")
    q = cell.measured_q()
    for yaw in SERVE_YAWS:
        T_cup = transform(rot_z(yaw), np.array([s[0], s[1], s[2]])) @ world.grips.cup
        capsule = st.cm.held["left"]
        try:
            q[:7] = ik_near(cell, world, st, "left", shifted(T_cup, up), q[:7])
            st.cm.hold("left", None)  # on the table the cup's capsule would touch it by design
            ik_near(cell, world, st, "left", T_cup, q[:7])
            break
        except StepFailed:
            continue
        finally:
            st.cm.hold("left", capsule)
    else:
        raise StepFailed(f"the left arm cannot set the cup down at the serving spot ({s[0]:.2f}, {s[1]:.2f}) m")
    joint_move(cell, world, st, q, "carrying the cup to the serving spot")
    set_down(cell, world, st, "left", T_cup, "cup")
    try:
        det = perception.locate_cup_in(cell.overhead_rgbd(), world.cup_geometry)
    except perception.NotFoundError as exc:
        raise StepFailed(f"the camera does not see the cup standing at the serving spot: {exc}") from None
    if det.tilt_deg > SERVED_TILT_MAX_DEG:
        raise StepFailed(f"the cup's rim is {det.tilt_deg:.0f} deg off level at the serving spot")
    return Served(det.position, det.tilt_deg)


def set_down(cell: Cell, world: World, st: BrewState, side: str, T_grasp: np.ndarray, what: str) -> None:
    """Lower a held vessel onto the table under a force guard: the descent stops when the wrist
    feels the table (a vessel that slid in the grip touches down early), then release, retreat."""
    st.cm.hold(side, None)  # near the table the world's meshes check the vessel, not its capsule
    line(cell, world, st, side, shifted(T_grasp, np.array([0.0, 0.0, SET_DOWN_FROM])), f"lowering the {what}")
    forces: list = []
    torques: list = []

    def read() -> None:
        w = ft_world(cell, side)
        forces.append(w.force)
        torques.append(w.torque)

    cell.hold(SET_DOWN_BASELINE_S, each=read)
    guard = ForceGuard(side, np.mean(forces, axis=0), np.mean(torques, axis=0), force_limit=SET_DOWN_FORCE)
    guarded_descent(cell, side, table_to_body(T_grasp), guard, SET_DOWN_SPEED, f"setting the {what} down",
                    slow_from=SET_DOWN_SLOW_FROM, slow_speed=SET_DOWN_SLOW_SPEED)
    world.place("cup" if side == "left" else "pitcher", held_vessel_pose(cell, world, side))
    cell.open_gripper(side, GRASP_OPENING)
    if side == "right":
        st.pitcher_milk_ml = None
    retreat(cell, world, st, side)


def home(cell: Cell, world: World, st: BrewState) -> Home:
    st.cm.hold("left", None)
    st.cm.hold("right", None)
    joint_move(cell, world, st, np.concatenate([yumi.HOME["left"], yumi.HOME["right"]]), "returning home")
    return Home()
