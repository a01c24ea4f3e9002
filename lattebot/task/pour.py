"""The pour step: both arms through the planned pour, the flow closed-loop on the right wrist's F/T.

The pour is planned offline (:mod:`lattebot.task.pour_plan`) at the pour station, both arms' joint
paths checked against each other and the world; it is streamed one setpoint at a time with small
online corrections of the pitcher's pose (:mod:`lattebot.task.flow_control`: its turn in the grip
and the milk actually left, from the weighed flow; and the cup's place in the hand, from the
camera). The recipe knows what it weighed; what was actually poured is the cell's business.

Table frame (m) for poses, degrees for tilts, ml for volumes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from lattebot.errors import LattebotError
from lattebot.motion import cartesian
from lattebot.motion.joint_move import PlanningError, move_to_config
from lattebot.motion.stops import stop_from_motion
from lattebot.motion.trajectory import Trajectory, arm_slice
from lattebot.robot import yumi
from lattebot.robot.description import SMART_GRIPPER_MASS
from lattebot.robot.frames import table_to_body
from lattebot.task import perception
from lattebot.task.cell import Cell
from lattebot.task.recipe import StepResult
from lattebot.task.flow_control import (FlowController, PourWeigher, ThreeStageLowPass,
                                        planned_vertical_accelerations, turn_about)
from lattebot.task.pour_plan import (LEAD_IN_S, LEFT_IN_PITCHER_ML, PLAN_RATE, PourPlan, PourStation, plan_pour,
                                     robot_program, spout_direction)
from lattebot.task.skills import (GRAVITY, PLANNING_LIMITS, PREFERRED_PSI, BrewState, StepFailed, event, force_world,
                                  held_sides, hold_capsule, ik_near, joint_move, milk_spill, tcp_pose)
from lattebot.task.scenario import Scenario
from lattebot.task.steps import MILK_DENSITY
from lattebot.task.world import World

#: Where the pour happens: the pitcher on the cup's right (world -y), the cup's handle towards the robot
#: (world -x), out of the stream's path along y.
POUR_STATION = PourStation(centre=(0.40, 0.05, 0.15), frame_yaw=math.pi, cup_yaw=0.0)
#: Smoothings (s) of the spout's sideways path the pour is planned with, the sharpest first; height
#: and tilt are always smoothed by 0.1 s. With the robot's barista parameters the rosetta's wiggle is
#: followed at 0.07 s; the heart needs 0.1 s (its lift and cut failed at 0.07 s on every layout
#: tried), so it is planned at 0.1 s straight away.
POUR_SMOOTHING_S = (0.07, 0.1)
POUR_SMOOTHING_BY_PATTERN_S = {"heart": (0.1,)}
#: The pour's setpoint at which the wrist sensor is tared: at rest, before the lead-in ends.
TARE_SAMPLE = int(round((LEAD_IN_S - 0.1) * PLAN_RATE))
#: A held cup found this far (m) from where its grip should hold it moves the pitcher's path along.
HELD_CUP_SHIFT_MIN = 0.001
#: Arm-angle grid (deg) of the pour-start search, and how many options per arm are paired.
POUR_PSI_STEP_DEG = 20
POUR_OPTIONS_PER_ARM = 6
#: Pour samples between the offline checks: the reachability search, the capsule and coarse mesh
#: check, the vessels' poses of the coarse and the fine mesh checks.
POUR_SEARCH_STRIDE = 5
POUR_COARSE_PROPS_STRIDE = 25
POUR_FINE_PROPS_STRIDE = 12
#: Weight of the joint-limit margin against the elbows' spread in ranking pour configurations.
POUR_MARGIN_WEIGHT = 0.1
#: How the pitcher leaves the cup after the pour: first backed away along the pour direction and
#: raised, tilted back by (m, m, deg), then stood upright further out and higher (m, m).
BACK_AWAY = (0.08, 0.04, 25.0)
STAND_UPRIGHT = (0.12, 0.06)
#: A pour must weigh within this share of its plan (low, high): less, and the milk went elsewhere
#: (tipped out on the way, or it stayed in a pitcher that turned in the gripper); more, and the
#: flow control lost the pour (over a lossy link: the cup brims and the lip dips into the milk).
POUR_WEIGHED_RANGE = (0.8, 1.25)
#: Finger targets (m) while both grippers squeeze through the pour.
SQUEEZE = np.array([-0.02, -0.02])


@dataclass(frozen=True)
class ExecutedPour:
    """What the recipe measured of the pour it executed, per 250 Hz sample: time (s), the planned
    poured volume (ml), the weighed one (ml), the commanded tilt (deg), the wrist's vertical force
    (N, bias compensated), the estimated in-hand turn and milk correction (deg)."""

    t: np.ndarray
    target: np.ndarray
    weighed: np.ndarray
    tilt_cmd: np.ndarray
    fz: np.ndarray
    sag: np.ndarray
    milk_corr: np.ndarray
    weighed_ml: float
    planned_ml: float
    max_correction_deg: float


@dataclass(frozen=True)
class Poured(StepResult):
    DETAIL = ("poured {pour.weighed_ml:.1f} ml by F/T (planned {pour.planned_ml:.1f}); max flow correction "
              "{pour.max_correction_deg:.1f} deg; program smoothed by {smoothing_s:.2f} s")
    pour: ExecutedPour
    smoothing_s: float


@dataclass(frozen=True)
class PourStart:
    """Both arms' configuration at the start of the pour (14,), the right arm's arm angle (rad) and
    the nominal joint trajectories of the whole pour (left, right)."""

    q: np.ndarray
    psi_right: float
    nominal: tuple[Trajectory, Trajectory]


def _program(pattern: str):  # type: ignore[no-untyped-def]
    if pattern.lower().endswith((".svg", ".txt", ".csv")):
        from lattebot.latte import drawing, drawing_pour

        return drawing_pour.drawing_program(drawing.load_strokes(pattern))
    return robot_program(pattern)


#: The up-front pour check plans with this much less milk (ml) than the scenario puts in the
#: pitcher: the pour plans with the milk the wrist weighs, which may read a little less.
WEIGHING_MARGIN_ML = 5.0


def check_pour(scenario: Scenario) -> PourPlan:
    """What of the pour can be checked before the robot moves (raises InputError naming it): the
    drawing (a named pattern, or a file that must exist and parse within its caps), whether the milk
    in the pitcher is enough for it (less WEIGHING_MARGIN_ML), and whether the cup holds the shot and
    the pour. Returns the nominal plan (with the scenario's shot; the step replans with the weighed one)."""
    from lattebot.errors import InputError

    try:
        program = _program(scenario.pattern)
        need = program.volume_ml + LEFT_IN_PITCHER_ML + WEIGHING_MARGIN_ML
        if scenario.pitcher_milk_ml < need:
            raise InputError(f"it pours {program.volume_ml:.0f} ml, and with {LEFT_IN_PITCHER_ML:.0f} ml that stay in "
                             f"the pitcher and {WEIGHING_MARGIN_ML:.0f} ml for the weighing the pitcher needs at least "
                             f"{need:.0f} ml; it holds {scenario.pitcher_milk_ml:.0f} (set pitcher_milk_ml >= "
                             f"{math.ceil(need)})")
        sigma = POUR_SMOOTHING_BY_PATTERN_S.get(scenario.pattern, POUR_SMOOTHING_S)[-1]
        return plan_pour(program, scenario.pitcher_milk_ml - WEIGHING_MARGIN_ML,
                         dataclasses.replace(POUR_STATION, smoothing_s=sigma), espresso_ml=scenario.espresso_ml)
    except RecursionError:
        raise InputError(f"the pattern {scenario.pattern!r} nests too deep to read") from None
    except InputError as exc:
        raise InputError(f"the pour of {scenario.pattern!r} cannot be made: {exc}") from None


def pour(cell: Cell, world: World, st: BrewState) -> Poured:
    program = _program(st.scenario.pattern)
    # As sharp as the arms can follow: the pour's smoothing rounds a rosetta's 3 Hz wiggle and a
    # heart's flow edges away, so the least smoothing that both arms follow on time is used.
    failures = []
    for sigma in POUR_SMOOTHING_BY_PATTERN_S.get(st.scenario.pattern, POUR_SMOOTHING_S):
        station = dataclasses.replace(POUR_STATION, smoothing_s=sigma)
        plan = plan_pour(program, st.milk_ml, station, espresso_ml=st.shot_ml)
        try:
            start = pour_start(cell, world, st, plan)
            break
        except StepFailed as exc:
            failures.append(f"{sigma:.2f} s: {exc}")
    else:
        raise StepFailed("the arms cannot follow this pour at any smoothing; " + "; ".join(failures))
    # The cup first, then the pitcher: their paths would cross if both went at once.
    q = cell.measured_q()
    q[:7] = start.q[:7]
    joint_move(cell, world, st, q, "holding the cup out for the pour")
    cup_shift = _cup_in_hand_shift(cell, world, st, float(plan.level[0]))
    st.cm.hold("left", None)  # from here the pour model keeps the pitcher clear of the cup
    joint_move(cell, world, st, start.q, "bringing the pitcher to the cup")
    executed = run_pour(cell, world, st, plan, start, cup_shift)
    st.pitcher_milk_ml = max(0.0, st.milk_ml - executed.weighed_ml)
    low, high = POUR_WEIGHED_RANGE
    if not low * executed.planned_ml <= executed.weighed_ml <= high * executed.planned_ml:
        where = "the milk went elsewhere" if executed.weighed_ml < low * executed.planned_ml else "the flow ran away"
        raise StepFailed(f"the pour weighed {executed.weighed_ml:.0f} ml of the {executed.planned_ml:.0f} ml planned "
                         f"({low:.0%}-{high:.0%} make the latte): {where}")
    # Back away from the cup along the pour direction, then stand the pitcher upright. The
    # capsules are too coarse this close to the cup: the world's meshes check these moves.
    st.cm.hold("right", None)
    away = -spout_direction(plan.station.frame_yaw)
    back, up, tilt_back = BACK_AWAY
    Tp = plan.pitcher_pose(len(plan.t) - 1, max(0.0, float(plan.pitcher_tilt[-1]) - tilt_back))
    Tp[:3, 3] += back * away + np.array([0.0, 0.0, up])
    q = cell.measured_q()
    q[7:] = ik_near(cell, world, st, "right", Tp @ world.grips.pitcher, q[7:])
    joint_move(cell, world, st, q, "backing the pitcher away from the cup")
    out, up = STAND_UPRIGHT
    Tp = plan.pitcher_pose(len(plan.t) - 1, 0.0)
    Tp[:3, 3] += out * away + np.array([0.0, 0.0, up])
    q = cell.measured_q()
    q[7:] = ik_near(cell, world, st, "right", Tp @ world.grips.pitcher, q[7:])
    joint_move(cell, world, st, q, "standing the pitcher upright")
    hold_capsule(world, st, "right")
    hold_capsule(world, st, "left")
    return Poured(executed, sigma)


def _arm_options(side: str, grip: np.ndarray, pose, plan: PourPlan, keep: int = POUR_OPTIONS_PER_ARM,  # type: ignore[no-untyped-def]
                 starts: list[tuple[float, np.ndarray]] | None = None) -> list:
    """The IK branches and arm angles from which ``side`` follows the whole pour on time (every
    POUR_SEARCH_STRIDE-th sample), best first: elbows out to the sides, then joint-limit margin.
    ``starts``: the (arm angle, configuration) pairs to try at the pour's start (default: every IK
    solution at every POUR_PSI_STEP_DEG of arm angle)."""
    times = plan.t[::POUR_SEARCH_STRIDE]
    tcp = np.array([table_to_body(pose(k) @ grip) for k in range(0, len(plan.t), POUR_SEARCH_STRIDE)])
    arm = yumi.arm(side)
    if starts is None:
        psis = [float(PREFERRED_PSI[side] + d) for d in np.deg2rad(np.arange(0, 360, POUR_PSI_STEP_DEG))]
        starts = [(psi, q0) for psi in psis for q0 in arm.ik(tcp[0], psi, frame="tcp")]
    found = []
    for psi, q0 in starts:
        if not arm.within_limits(q0):
            continue
        try:
            traj, scale = cartesian.follow_path(side, q0, times, tcp, psi=np.full(len(times), psi), collisions=False)
        except (PlanningError, LattebotError):
            continue
        if scale < 0.999:
            continue
        qa = traj.q[:, arm_slice(side)]
        margin = float(np.minimum(qa - arm.lower, arm.upper - qa).min())
        # Elbows out to the sides keep the two arms apart in front of the robot.
        elbow = arm.fk(qa[::25], frame=f"yumi_link_4_{side[0]}")[:, 1, 3]
        out = float(elbow.min() if side == "left" else -elbow.max())
        found.append((out + POUR_MARGIN_WEIGHT * margin, q0, psi, qa))
    if not found:
        raise StepFailed(f"the {side} arm cannot follow the pour on time from the pour station")
    return sorted(found, key=lambda f: -f[0])[:keep]


def pour_start(cell: Cell, world: World, st: BrewState, plan: PourPlan) -> PourStart:
    """The best pair of arm configurations that keeps the arms clear of each other and of the world
    throughout the pour (capsules without margin, then the world's meshes on coarse and fine samples)."""
    g = world.grips
    options = {"left": _arm_options("left", g.cup, plan.cup_pose, plan),
               "right": _arm_options("right", g.pitcher, plan.pitcher_pose, plan)}
    held = dict(st.cm.held)
    # Near the cup the capsules are too coarse (they would overlap by design): the world's own
    # geometry checks the vessels against the other arm instead.
    st.cm.hold("left", None)
    st.cm.hold("right", None)
    why = []
    fingers, held_now = cell.gripper_opening(), held_sides(cell)

    def vessels_along(stride: int) -> dict[str, np.ndarray]:
        sel = range(0, len(plan.t), stride)
        return {"cup": np.array([plan.cup_pose(k) for k in sel]), "pitcher": np.array([plan.pitcher_pose(k) for k in sel])}

    coarse, fine = vessels_along(POUR_COARSE_PROPS_STRIDE), vessels_along(POUR_FINE_PROPS_STRIDE)
    q_now = cell.measured_q()

    def tips_on_the_way(qr: np.ndarray) -> str | None:
        # The pitcher's joint move to the pour start (the cup's comes first and the left arm stands
        # meanwhile, so it does not change this one) must keep the milk in: a wrist turning through a
        # steep tilt between two near-upright ends would pour it out.
        move = move_to_config(q_now, np.concatenate([q_now[:7], qr]), PLANNING_LIMITS, st.scenario.speed)
        return milk_spill(world, st, move.q)

    # First the pairs whose direct move there keeps the milk in; the others need the joint planner
    # to detour on the way (it refuses a path that tips the milk out), so they come last.
    tips = [tips_on_the_way(right[1]) for right in options["right"]]
    why.extend(f"bringing the pitcher to the cup: {t}" for t in tips if t is not None)
    pairs = [(left, right, tip) for left in options["left"] for right, tip in zip(options["right"], tips)]
    ordered = [(l, r) for l, r, t in pairs if t is None] + [(l, r) for l, r, t in pairs if t is not None]
    for (_, ql, psil, qal), (_, qr, psir, qar) in ordered:
        both = np.hstack([qal, qar])[::POUR_SEARCH_STRIDE]
        hits = st.pour_cm.check(both)
        if hits:
            why.append(hits[0][1])
            continue
        clash = world.path_clear(both, fingers, held_now, 1, props=coarse)
        if clash is not None:
            why.append(str(clash))
            continue
        full = _pour_trajectories(world, plan, ql, psil, qr, psir)
        if full is None:
            why.append("cannot follow the pour on time at the full rate")
            continue
        # The full-rate joint paths again, every 50 ms: a wrist folding onto its own gripper
        # between the coarse samples above would stop the pour.
        step = POUR_FINE_PROPS_STRIDE
        clash = world.path_clear(np.hstack([full[0].q[::step, :7], full[1].q[::step, 7:]]), fingers, held_now, 1,
                                 props=fine)
        if clash is not None:
            why.append(str(clash))
            continue
        st.cm.hold("right", held["right"])
        return PourStart(np.concatenate([ql, qr]), psir, full)
    st.cm.hold("left", held["left"])
    st.cm.hold("right", held["right"])
    raise StepFailed("no pair of arm configurations keeps the arms clear of each other through the pour "
                     f"(first problems: {'; '.join(sorted(set(why))[:3])})")


def _pour_trajectories(world: World, plan: PourPlan, ql: np.ndarray, psil: float, qr: np.ndarray,
                       psir: float) -> tuple[Trajectory, Trajectory] | None:
    """Both arms' joint trajectories (250 Hz) through the whole pour, or None if either would have
    to be slowed down to respect its joint limits."""
    out = []
    for side, q0, psi, grip, pose in (("left", ql, psil, world.grips.cup, plan.cup_pose),
                                       ("right", qr, psir, world.grips.pitcher, plan.pitcher_pose)):
        tcp = np.array([table_to_body(pose(k) @ grip) for k in range(len(plan.t))])
        try:
            traj, scale = cartesian.follow_path(side, q0, plan.t, tcp, psi=np.full(len(plan.t), psi),
                                                joint_limits=PLANNING_LIMITS, collisions=False)
        except (PlanningError, LattebotError):
            return None
        if scale < 0.999:
            return None
        out.append(traj)
    return out[0], out[1]


def _cup_in_hand_shift(cell: Cell, world: World, st: BrewState, level: float) -> np.ndarray:
    """Where the held cup's milk surface centre is against where its grip should hold it (m, table
    frame), as the overhead camera sees its rim: the cup slides and turns in the fingers when the wrist
    turns it, and the pitcher's path follows it. ``level`` (m above the cup body's bottom): the milk's
    surface at the pour's start, the pour frame's origin, which the cup's axis puts under the rim's
    centre leaning by the rim's slope (a 0.8 deg turn: 0.7 mm). Zero (with a warning) when the rim is
    not in view."""
    from lattebot.robot.frames import BODY_ABOVE_TABLE as BODY_Z

    T_tcp = tcp_pose(cell, "left")
    T_tcp[2, 3] += BODY_Z
    expected = T_tcp @ np.linalg.inv(world.grips.cup)
    try:
        det = perception.locate_held_cup(cell.overhead_rgbd(), expected, world.cup_geometry)
    except perception.NotFoundError as exc:
        event(cell, st, "warning", f"the camera cannot check the cup in the hand ({exc}); pouring on the plan")
        return np.zeros(3)
    # The rim's centre is 50 mm above the surface's: the cup's lean in the fingers, which the rim's
    # slope shows, moves the surface centre off the rim's (without it the robot's heart and tulip
    # landed 0.8 mm to the side of their cups' axes).
    surface = det.axis_offset(world.cup_geometry.height - level)
    shift = expected[:3, :3] @ np.array([surface[0], surface[1], 0.0])
    if np.linalg.norm(shift) > HELD_CUP_SHIFT_MIN:
        lean = math.degrees(math.atan(float(np.hypot(*det.slope))))
        event(cell, st, "correction", f"the cup sits {np.linalg.norm(shift) * 1e3:.1f} mm off in the hand at its "
                                      f"milk's surface (camera: its rim {np.hypot(*det.offset) * 1e3:.1f} mm off, "
                                      f"{det.rim_height_error * 1e3:+.1f} mm in height, leaning {lean:.1f} deg); "
                                      "the pitcher's path follows it")
        return shift
    return np.zeros(3)


def run_pour(cell: Cell, world: World, st: BrewState, plan: PourPlan, start: PourStart,
             cup_shift: np.ndarray) -> ExecutedPour:
    """Stream the planned pour with the flow and cup corrections; ``cup_shift`` (m, table frame):
    where the camera found the held cup against its grip, which the pitcher's path follows."""
    nominal_l, nominal_r = start.nominal
    arm_r = yumi.arm("right")
    rate = PLAN_RATE
    dt = 1.0 / rate
    delta_prev = np.zeros(7)
    delta_v_prev = np.zeros(7)
    pivot = world.grips.pitcher[:3, 3]  # the jaws hold the handle here (pitcher frame)
    rec: dict[str, list] = {k: [] for k in ("t", "target", "weighed", "tilt_cmd", "fz", "sag", "milk_corr")}
    n = len(plan.t)
    max_corr = 0.0
    com = world.vessel_com("pitcher", st.milk_ml, MILK_DENSITY)
    weigher = PourWeigher(*planned_vertical_accelerations(plan, world.grips.pitcher, com, rate), SMART_GRIPPER_MASS,
                          TARE_SAMPLE, MILK_DENSITY, GRAVITY, rate)
    control = FlowController(plan, plan.pitcher, TARE_SAMPLE, rate)
    shift_filter = ThreeStageLowPass(rate, (3,))
    stream = cell.stream(context=plan)
    # The wrist's vertical force (N, bias compensated), read right after each setpoint.
    fz_raw = float(force_world(cell, st, "right")[2])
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
            # The pitcher's pose tilted about the lip for the milk, then with the grip turned back by
            # the sag about the jaws' axis (the pitcher's y through the grip), which corrects the
            # lip's place as well as the tilt.
            pose = plan.pitcher_pose(k, float(plan.pitcher_tilt[k]) + applied_milk)
            pose[:3, 3] += shift
            T_p = table_to_body(pose @ turn_about(pivot, applied_sag) @ world.grips.pitcher)
            try:
                delta = arm_r.ik_nearest(T_p, q_nom[7:], frame="tcp", psi=start.psi_right) - q_nom[7:]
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
        stop = stream.send(q_cmd, qd_cmd, qdd_cmd, SQUEEZE)
        if stop is not None:
            raise StepFailed(f"unexpected contact during the pour: {stop} at t = {k * dt:.2f} s")
        fz_raw = float(force_world(cell, st, "right")[2])
        for key, v in (("t", k * dt), ("target", plan.poured[k]), ("weighed", weighed), ("tilt_cmd", tilt_cmd),
                       ("fz", fz_raw), ("sag", control.sag), ("milk_corr", control.milk_corr)):
            rec[key].append(v)
    stream.end_context()
    for q, qd, qdd in stop_from_motion(q_cmd, qd_cmd, qdd_cmd, PLANNING_LIMITS, rate):
        stream.send(q, qd, qdd, SQUEEZE)
    arrays = {k: np.asarray(v) for k, v in rec.items()}
    return ExecutedPour(**arrays, weighed_ml=weigher.weighed, planned_ml=float(plan.poured[-1]),
                        max_correction_deg=max_corr)
