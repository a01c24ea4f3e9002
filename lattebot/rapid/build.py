"""From a planned two-arm :class:`~lattebot.motion.trajectory.Trajectory` to a RAPID :class:`Program`.

1. **Stops.** An arm is at rest where its joints do not move between samples (the servo's 0.1 mrad
   re-anchoring steps at a hold, below the tolerance, do not count as motion). Each move into a
   rest ends ``fine``.
2. **Moves.** Between stops, the joint path becomes as few ``MoveAbsJ`` targets as keep the linear
   joint interpolation between them, timed as the plan, within :class:`Tolerance` of the plan at
   every sample (each joint, and the TCP position by the ABB kinematics). Targets between stops
   fly by in ``z0``. Every target is a plan sample, its ``\\T`` the plan's time to it.
3. **Synchronisation.** Where both arms move at once, their moves go into one
   ``SyncMoveOn ... SyncMoveOff`` block with shared breakpoints and ``\\ID`` numbers (the relative
   timing of two arms close together is what the plan's clearance was checked for). Motion of one
   arm alone stays independent; where the arm that moves next is not the one that moved last, both
   tasks meet at a ``WaitSyncTask`` first, so one arm waits for the other as in the plan.
4. **Grippers and loads.** A change of a gripper column is a SmartGripper action at the plan's
   time (``g_GripIn`` with the hold force when the column goes to 0, the squeeze; ``g_MoveTo`` to
   the opening otherwise), ``\\NoWait`` and followed by the plan's wait. ``GripLoad`` switches the
   vessel's load on before the arm moves with it and off at its release.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lattebot.errors import InputError
from lattebot.motion.trajectory import Trajectory, arm_slice
from lattebot.rapid.program import (START_SPEED, TASK_OF_SIDE, TASKS, Comment, Gripper, GripLoad, LoadData, Move,
                                    Program, SyncPoint, TaskProgram, ToolData, Wait)
from lattebot.robot import yumi
from lattebot.robot.abb_axes import chain_to_abb
from lattebot.robot.description import SMART_GRIPPER_COG, SMART_GRIPPER_MASS, SMART_GRIPPER_TCP_Z

SIDES = ("left", "right")
#: Joint steps (rad per sample) below this are no motion.
STILL = 1e-8
#: A burst of motion this short (samples) that moves less than half the tolerance is the servo
#: re-anchoring at a hold, not a move.
JUMP_SAMPLES = 2
#: Gripper column changes (m) below this are round-off.
GRIP_EPS = 1e-6
#: The SmartGripper's finger speed (m/s): what the plan closes at; used to flag releases the plan
#: makes faster than a real gripper opens.
SMARTGRIPPER_SPEED = 0.025
#: How far inside the tolerance the fit stays, for the rounding of the printed targets (m, rad).
PRINT_MARGIN_TCP = 5e-6
PRINT_MARGIN_JOINT = float(np.deg2rad(1e-4))
#: Gripper changes this close (s) in one rest are one action (a probe, then the squeeze).
MERGE_GAP = 0.1
TOOL_NAME = "tSmartGripper"
TASKLIST = "tl_yumi"


@dataclass(frozen=True)
class Tolerance:
    """How far the program's linear joint interpolation may leave the plan: TCP position (m) and each
    joint (rad). Defaults 0.7 mm and 0.17 deg: with the controller's z0 corners (0.3 mm, 0.03 deg)
    the robot stays within 1 mm and 0.2 deg of the plan."""

    tcp: float = 0.0007
    joint: float = float(np.deg2rad(0.17))

    def __post_init__(self) -> None:
        if not (0 < self.tcp <= 0.01 and 0 < self.joint <= np.deg2rad(2.0)):
            raise InputError("tolerance must be in (0, 10] mm at the TCP and (0, 2] deg per joint")


@dataclass(frozen=True)
class GripAction:
    """A gripper action of one arm at plan time ``t`` (s): ``closes`` (grip with force) or opens /
    moves to ``opening`` (m per finger); ``from_opening`` where the fingers were; ``plan_s`` the
    time the plan allows it before the arm moves again."""

    side: str
    t: float
    closes: bool
    opening: float
    from_opening: float
    plan_s: float


@dataclass
class ExportInfo:
    """What the exporter decided, for the report: moves per task, sync blocks, gripper actions and
    the releases the plan makes faster than a SmartGripper's rated speed."""

    plan_duration: float
    moves: dict[str, int]
    sync_blocks: list[tuple[float, float]]
    grips: list[GripAction]
    fast_releases: list[str]


def _rests(q: np.ndarray, tcp: np.ndarray, tol: Tolerance) -> np.ndarray:
    """Per step k (k -> k+1), whether the arm is still. A burst of at most JUMP_SAMPLES steps that
    stays within half the tolerance of the pose the arm came to rest at (the pose the program holds)
    is the servo re-anchoring, and still."""
    moving = np.abs(np.diff(q, axis=0)).max(axis=1) > STILL
    still = ~moving
    anchor, k, n = 0, 0, len(moving)
    while k < n:
        if not moving[k]:
            k += 1
            continue
        e = k
        while e < n and moving[e]:
            e += 1
        if (e - k <= JUMP_SAMPLES and np.abs(q[e] - q[anchor]).max() <= tol.joint / 2
                and np.linalg.norm(tcp[e] - tcp[anchor]) <= tol.tcp / 2):
            still[k:e] = True
        else:
            anchor = e  # a real move ends here: the next rest holds this pose
        k = e
    return still


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True steps as sample ranges (a, b): steps a..b-1, i.e. samples a..b."""
    out, k, n = [], 0, len(mask)
    while k < n:
        if mask[k]:
            e = k
            while e < n and mask[e]:
                e += 1
            out.append((k, e))
            k = e
        else:
            k += 1
    return out


class _Fitter:
    """Greedy fewest-targets fit of the plan's joint path within the tolerance (both arms' TCPs)."""

    def __init__(self, traj: Trajectory, tol: Tolerance) -> None:
        # fit a little inside the tolerance: the printed targets (0.0001 deg) move the TCP by a few um
        self.t, self.q = traj.t, traj.q
        self.tol = Tolerance(tol.tcp - PRINT_MARGIN_TCP, tol.joint - PRINT_MARGIN_JOINT)
        self.arms = {s: yumi.arm(s) for s in SIDES}
        self.tcp = {s: self.arms[s].fk(traj.q[:, arm_slice(s)], frame="tcp")[:, :3, 3] for s in SIDES}

    def ok(self, i: int, j: int, sides: tuple[str, ...], q0: np.ndarray | None = None) -> bool:
        """Whether one move from sample i (or from the program's pose ``q0`` there) to sample j
        stays within the tolerance for ``sides``."""
        t, q = self.t[i:j + 1], self.q[i:j + 1]
        s = ((t - t[0]) / (t[-1] - t[0]))[:, None]
        lin = (1 - s) * (q[0] if q0 is None else q0) + s * q[-1]
        for side in sides:
            sl = arm_slice(side)
            if np.abs(lin[:, sl] - q[:, sl]).max() > self.tol.joint:
                return False
            p = self.arms[side].fk(lin[:, sl], frame="tcp")[:, :3, 3]
            if np.linalg.norm(p - self.tcp[side][i:j + 1], axis=1).max() > self.tol.tcp:
                return False
        return True

    def fit(self, a: int, b: int, sides: tuple[str, ...], q_from: np.ndarray | None = None) -> list[int]:
        """Breakpoints (sample indices) after ``a`` up to and including ``b``; ``q_from`` (14,) is
        where the program stands at ``a`` (the plan's re-anchoring at a hold may differ from it)."""
        out, i = [], a
        while i < b:
            q0 = q_from if i == a else None
            step, good = 1, i + 1
            while good + step <= b and self.ok(i, good + step, sides, q0):
                good += step
                step *= 2
            lo, hi = good, min(b, good + step)
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if self.ok(i, mid, sides, q0):
                    lo = mid
                else:
                    hi = mid
            if hi != lo and hi <= b and self.ok(i, hi, sides, q0):
                lo = hi
            out.append(lo)
            i = lo
        return out


def _grip_actions(traj: Trajectory, still: dict[str, np.ndarray]) -> list[GripAction]:
    """One action per rest in which a gripper column changes (a probe and its squeeze are one grip)."""
    out = []
    for i, side in enumerate(SIDES):
        g = traj.gripper[:, i]
        change = np.abs(np.diff(g)) > GRIP_EPS
        rests = _runs(still[side])
        k = 0
        changes = _runs(change)
        while k < len(changes):
            a, b = changes[k]
            # the command changes at sample a + 1 (the step a -> a + 1)
            rest = next(((ra, rb) for ra, rb in rests if ra <= a + 1 and b <= rb), None)
            if rest is None:
                raise InputError(f"the {side} gripper moves at t = {traj.t[a + 1]:.3f} s while its arm moves; "
                                 "the export needs gripper actions while the arm stands still")
            e = k
            # a probing close and the squeeze right after it are one grip
            while (e + 1 < len(changes) and changes[e + 1][1] <= rest[1] and g[changes[e][1]] > GRIP_EPS
                   and traj.t[changes[e + 1][0]] - traj.t[changes[e][1]] <= MERGE_GAP):
                e += 1
            end = changes[e][1]
            final = float(g[end])
            before = float(g[a])
            if before <= GRIP_EPS:  # releasing a grip: the fingers were where the close stopped
                prior = g[:a][g[:a] > GRIP_EPS]
                before = float(prior[-1]) if len(prior) else 0.0
            out.append(GripAction(side, float(traj.t[a + 1]), final <= GRIP_EPS, final, before,
                                  float(traj.t[rest[1]] - traj.t[a + 1])))
            k = e + 1
    return sorted(out, key=lambda g: g.t)


def _clusters(motion: dict[str, list[tuple[int, int]]]) -> list[tuple[int, int, set[str]]]:
    """Motion intervals of both arms merged where they overlap: (first, last sample, arms)."""
    items = sorted((a, b, s) for s in SIDES for a, b in motion[s])
    out: list[list] = []
    for a, b, s in items:
        if out and a < out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
            out[-1][2].add(s)
        else:
            out.append([a, b, {s}])
    return [(a, b, s) for a, b, s in out]


#: A load schedule of one arm: (from plan time s, loaddata name, load), in time order.
LoadSchedule = list[tuple[float, str, LoadData]]
DEFAULT_LOAD_NAMES = {"left": "ldCup", "right": "ldPitcher"}


def _schedule_of(side: str, p: "LoadData | LoadSchedule") -> LoadSchedule:
    if isinstance(p, LoadData):
        return [(0.0, DEFAULT_LOAD_NAMES[side], p)]
    out = sorted(p, key=lambda x: x[0])
    if not out:
        raise InputError(f"the {side} arm's load schedule is empty")
    return out


def build_program(traj: Trajectory, payloads: "dict[str, LoadData | LoadSchedule]", hold_force: float,
                  tol: Tolerance | None = None, pour: tuple[float, float] | None = None,
                  header: list[str] | None = None, gripper_wait: str = "plan") -> tuple[Program, ExportInfo]:
    """The MultiMove program of ``traj``. ``payloads``: per arm ("left", "right") the load its
    gripper holds, or a schedule of loads by plan time (a vessel filled or emptied while held):
    the one in effect at a grip is switched on with it, a later one before the arm's move under way
    at its time or the next; ``hold_force`` (N) of every grip; ``pour``: the plan's pour window (s),
    whose sync block is commented as the nominal pour. ``gripper_wait``: "plan" keeps the plan's
    time after every gripper action; "rated" adds a ``WaitTime`` after each opening the plan makes
    faster than a SmartGripper at 25 mm/s, so the arm moves on only when the fingers can be open (the
    program then runs longer than the plan)."""
    if gripper_wait not in ("plan", "rated"):
        raise InputError(f"gripper_wait must be 'plan' or 'rated', got {gripper_wait!r}")
    tol = tol or Tolerance()
    schedules = {side: _schedule_of(side, p) for side, p in payloads.items()}
    if len(traj.t) < 2:
        raise InputError("a trajectory to export needs at least two samples")
    fit = _Fitter(traj, tol)
    t = traj.t
    still = {s: _rests(traj.q[:, arm_slice(s)], fit.tcp[s], fit.tol) for s in SIDES}
    motion = {s: _runs(~still[s]) for s in SIDES}
    grips = _grip_actions(traj, still)
    clusters = _clusters(motion)

    # Events per task: (sample, order, kind, payload); order breaks ties at one sample.
    events: dict[str, list[tuple[int, int, str, object]]] = {task: [] for task in TASKS}
    n_sync = 0
    sync_blocks = []
    last_arms: set[str] | None = None
    last_q = traj.q[0].copy()  # where the program stands, per arm (the last target)
    for a, b, arms in clusters:
        if len(arms) == 2:
            n_sync += 1
            sync_blocks.append((float(t[a]), float(t[b])))
            # shared breakpoints: every stop of either arm inside the block is one for both
            stops = sorted({a, b} | {x for s in SIDES for ra, rb in motion[s] for x in (ra, rb) if a < x < b})
            points: list[int] = []
            for s0, s1 in zip(stops[:-1], stops[1:]):
                moving = tuple(s for s in SIDES if any(ra <= s0 and s1 <= rb for ra, rb in motion[s]))
                points += fit.fit(s0, s1, moving, last_q if s0 == a else None) if moving else [s1]
            last_q = traj.q[points[-1]].copy()
            for task in TASKS:
                events[task].append((a, 1, "sync", (n_sync, points)))
        else:
            side = next(iter(arms))
            if last_arms is not None and len(last_arms) == 1 and last_arms != arms:
                for task in TASKS:
                    events[task].append((a, 0, "barrier", None))
            points = fit.fit(a, b, (side,), last_q)
            events[TASK_OF_SIDE[side]].append((a, 1, "moves", points))
            last_q[arm_slice(side)] = traj.q[points[-1], arm_slice(side)]
        last_arms = arms
    for g in grips:
        inside = next(((s0, s1) for s0, s1 in sync_blocks if s0 < g.t < s1), None)
        if inside is not None:
            raise InputError(f"the {g.side} gripper acts at t = {g.t:.3f} s while both arms move together "
                             f"({inside[0]:.3f}-{inside[1]:.3f} s); the export puts gripper actions between moves only")
        events[TASK_OF_SIDE[g.side]].append((int(np.searchsorted(t, g.t)), 2, "grip", g))
    for side, sched in schedules.items():
        for t_from, name, _ in sched[1:]:
            k = int(np.searchsorted(t, t_from))
            a = next((a for a, b, arms in clusters if side in arms and b >= k), None)
            if a is not None:
                events[TASK_OF_SIDE[side]].append((a, -1, "load", name))

    tool = ToolData((0.0, 0.0, SMART_GRIPPER_TCP_Z * 1e3), SMART_GRIPPER_MASS,
                    tuple(float(c) * 1e3 for c in SMART_GRIPPER_COG))  # type: ignore[arg-type]
    n_ident = 0
    idents: list[str] = []

    def ident(kind: str) -> str:
        nonlocal n_ident
        n_ident += 1
        idents.append(f"{kind}_{n_ident}")
        return idents[-1]

    # one ident sequence shared by both tasks: allocate in event order of the left task's syncs
    sync_names: dict[tuple[str, int], str] = {}
    programs = {}
    start_ident = ident("start")
    for task in TASKS:
        side = "left" if task == "T_ROB_L" else "right"
        sl = arm_slice(side)
        evs = sorted(events[task], key=lambda e: (e[0], e[1]))
        body: list = []
        robax, extax = chain_to_abb(traj.q[0, sl])
        body.append(Comment("untimed: to the plan's start pose, slowly; the gripper to its start opening"))
        body.append(Move(_r(robax), _r(extax), None, "fine", speed=START_SPEED))
        body.append(Gripper("g_MoveTo", float(traj.gripper[0, SIDES.index(side)]) * 1e3, nowait=False))
        body.append(GripLoad("load0"))
        body.append(SyncPoint("wait", start_ident, TASKLIST))
        clock = 0  # sample index this task's program has reached
        n_barrier = 0
        pending_load = None
        holding = False
        for sample, _, kind, data in evs:
            if kind != "grip" and pending_load is not None and sample >= clock:
                body.append(GripLoad(pending_load))
                pending_load = None
            if sample > clock:
                body.append(Wait(_dt(t, clock, sample)))
                clock = sample
            if kind == "barrier":
                n_barrier += 1
                key = ("barrier", n_barrier)
                if key not in sync_names:
                    sync_names[key] = ident("wait")
                body.append(SyncPoint("wait", sync_names[key], TASKLIST))
            elif kind == "load":
                if holding:
                    pending_load = str(data)
            elif kind == "moves":
                clock = _moves(body, traj, sl, clock, data, still[side], None)  # type: ignore[arg-type]
            elif kind == "sync":
                k, points = data  # type: ignore[misc]
                on, off = ("on", k), ("off", k)
                for key in (on, off):
                    if key not in sync_names:
                        sync_names[key] = ident(key[0])
                if pour is not None and sync_blocks[k - 1][0] <= pour[1] and pour[0] <= sync_blocks[k - 1][1]:
                    body.append(Comment("The nominal pour as a dense joint path, as the simulated brew commanded it (its "
                                        "flow corrections included), replayed open loop."))
                    body.append(Comment("The closed-loop pour (flow from the right wrist's F/T, the cup seen by the "
                                        "camera) cannot live in a fixed program: it is EGM's job."))
                body.append(SyncPoint("on", sync_names[on], TASKLIST))
                clock = _moves(body, traj, sl, clock, points, still[side], 10)
                body.append(SyncPoint("off", sync_names[off]))
            else:
                g: GripAction = data  # type: ignore[assignment]
                if g.closes:
                    body.append(Gripper("g_GripIn", hold_force=hold_force))
                    sched = schedules.get(side)
                    if sched is not None:  # the load in effect at the grip (the first one before any)
                        pending_load = next((n for t0, n, _ in reversed(sched) if t0 <= g.t), sched[0][1])
                    holding = True
                else:
                    body.append(Gripper("g_MoveTo", g.opening * 1e3))
                    extra = abs(g.opening - g.from_opening) / SMARTGRIPPER_SPEED - g.plan_s
                    if gripper_wait == "rated" and extra > 1e-9:
                        body.append(Comment(f"the SmartGripper's rated travel time: {extra:.3f} s more than the plan"))
                        body.append(Wait(round(extra + 0.0005, 3)))
                    if holding:
                        body.append(GripLoad("load0"))
                        pending_load = None
                    holding = False
        if pending_load is not None:
            body.append(GripLoad(pending_load))
        if clock < len(t) - 1:
            body.append(Wait(_dt(t, clock, len(t) - 1)))
        programs[task] = body
    info_fast = []
    for g in grips:
        need = abs(g.opening - g.from_opening) / SMARTGRIPPER_SPEED
        if not g.closes and need > g.plan_s + 1e-9:
            info_fast.append(f"{g.side} gripper at t = {g.t:.3f} s: the plan opens {abs(g.opening - g.from_opening) * 1e3:.1f} "
                             f"mm in {g.plan_s:.3f} s before moving on; a SmartGripper at 25 mm/s needs {need:.2f} s")
    tasks = {}
    for task in TASKS:
        side = "left" if task == "T_ROB_L" else "right"
        tasks[task] = TaskProgram(task, TASKLIST, TASKS, list(idents), TOOL_NAME, tool,
                                  {n: ld for _, n, ld in schedules.get(side, [])},
                                  programs[task], header=list(header or []))
    prog = Program(tasks)
    info = ExportInfo(traj.duration, {task: len(prog.moves(task)) - 1 for task in TASKS}, sync_blocks, grips, info_fast)
    return prog, info


def _r(v: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


def _dt(t: np.ndarray, i: int, j: int) -> float:
    """Plan time from sample i to sample j, as the difference of the printed absolute times (ms), so
    that rounding never accumulates."""
    return round(round(float(t[j] - t[0]), 3) - round(float(t[i] - t[0]), 3), 3)


def _moves(body: list, traj: Trajectory, sl: slice, clock: int, points: list[int], still: np.ndarray,
           first_id: int | None) -> int:
    """Append one arm's MoveAbsJ to each breakpoint; returns the sample reached."""
    n_id = first_id
    for p in points:
        robax, extax = chain_to_abb(traj.q[p, sl])
        stop = p >= len(still) or bool(still[p]) or p == points[-1]
        body.append(Move(_r(robax), _r(extax), _dt(traj.t, clock, p), "fine" if stop else "z0", n_id))
        if n_id is not None:
            n_id += 10
        clock = p
    return clock
