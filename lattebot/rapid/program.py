"""The RAPID MultiMove program as plain values, its text, and its timing.

A :class:`Program` holds one instruction list per YuMi motion task (``T_ROB_L``, ``T_ROB_R``) and
the data both declare (task list, tool, loads). :func:`module_text` writes one task's module;
:mod:`lattebot.rapid.grammar` parses it back into the same values. :func:`schedule` is the timing
model both the exporter and the checks use: each task runs its instructions in order, a ``MoveAbsJ``
takes its ``\\T``, a ``WaitTime`` its seconds, gripper instructions (always ``\\NoWait``) and
``GripLoad`` no time; ``WaitSyncTask``, ``SyncMoveOn`` and ``SyncMoveOff`` start both tasks at the
later of their arrival times, and synchronised moves with the same ``\\ID`` start together and take
the longer ``\\T``.

Units in the program: degrees (jointtarget), mm (gripper positions, tool and load data), kg, N, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lattebot.robot.abb_axes import UNUSED_AXIS, abb_to_chain

TASKS = ("T_ROB_L", "T_ROB_R")
SIDE_OF_TASK = {"T_ROB_L": "left", "T_ROB_R": "right"}
TASK_OF_SIDE = {v: k for k, v in SIDE_OF_TASK.items()}
#: Decimals printed for joint angles (deg), durations (s) and gripper positions (mm).
ANGLE_DECIMALS = 4
TIME_DECIMALS = 3
MM_DECIMALS = 2
#: Speed argument of the timed moves (ignored by the controller when \T is given) and of the
#: untimed move to the start pose.
TIMED_SPEED = "v1000"
START_SPEED = "v100"


@dataclass(frozen=True)
class Move:
    """``MoveAbsJ [[robax],[extax]] [\\ID:=id] \\NoEOffs, speed [\\T:=duration], zone, tool;``
    robax/extax in degrees as printed; ``duration`` None for the untimed move to the start pose."""

    robax: tuple[float, ...]
    extax: tuple[float, ...]
    duration: float | None
    zone: str
    id: int | None = None
    speed: str = TIMED_SPEED

    def q(self) -> np.ndarray:
        """The target in chain order (rad)."""
        return abb_to_chain(np.array(self.robax), np.array(self.extax))


@dataclass(frozen=True)
class Wait:
    """``WaitTime seconds;``"""

    seconds: float


@dataclass(frozen=True)
class SyncPoint:
    """``WaitSyncTask ident, tasks;`` (kind "wait"), ``SyncMoveOn ident, tasks;`` ("on") or
    ``SyncMoveOff ident;`` ("off")."""

    kind: str
    ident: str
    tasks: str | None = None


@dataclass(frozen=True)
class Gripper:
    """A SmartGripper instruction: ``g_GripIn \\holdForce:=N \\NoWait;`` or ``g_MoveTo mm \\NoWait;``
    (``g_GripOut`` parses too; the plan never grips outwards)."""

    name: str
    position_mm: float | None = None
    hold_force: float | None = None
    nowait: bool = True


@dataclass(frozen=True)
class GripLoad:
    """``GripLoad name;`` (``load0``: nothing held)."""

    load: str


@dataclass(frozen=True)
class Comment:
    text: str


Instruction = Move | Wait | SyncPoint | Gripper | GripLoad | Comment


@dataclass(frozen=True)
class LoadData:
    """RAPID loaddata: mass (kg), centre of gravity (mm) in the tool frame; spot load (no inertia)."""

    mass: float
    cog_mm: tuple[float, float, float]

    def literal(self) -> str:
        c = ",".join(_num(v, 1) for v in self.cog_mm)
        return f"[{_num(self.mass, 3)},[{c}],[1,0,0,0],0,0,0]"


@dataclass(frozen=True)
class ToolData:
    """RAPID tooldata of a robot-held tool: TCP (mm) in the flange frame, tool load (kg, mm)."""

    tcp_mm: tuple[float, float, float]
    mass: float
    cog_mm: tuple[float, float, float]

    def literal(self) -> str:
        t = ",".join(_num(v, 1) for v in self.tcp_mm)
        c = ",".join(_num(v, 1) for v in self.cog_mm)
        return f"[TRUE,[[{t}],[1,0,0,0]],[{_num(self.mass, 3)},[{c}],[1,0,0,0],0,0,0]]"


@dataclass
class TaskProgram:
    """One task's module: its declarations and its instructions (the first is the untimed move to
    the start pose, then the start rendezvous)."""

    task: str
    tasklist: str
    tasks: tuple[str, ...]
    syncidents: list[str]
    tool_name: str
    tool: ToolData
    loads: dict[str, LoadData]
    body: list[Instruction] = field(default_factory=list)
    header: list[str] = field(default_factory=list)
    module: str = "LatteJob"


@dataclass
class Program:
    """Both tasks' modules, keyed by task name."""

    tasks: dict[str, TaskProgram]

    def moves(self, task: str) -> list[Move]:
        return [i for i in self.tasks[task].body if isinstance(i, Move)]


def _num(v: float, decimals: int) -> str:
    """A RAPID num literal: fixed decimals, trailing zeros dropped, never '-0'."""
    if v == UNUSED_AXIS:
        return "9E9"
    s = f"{v:.{decimals}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def jointtarget_literal(robax, extax) -> str:  # type: ignore[no-untyped-def]
    r = ",".join(_num(v, ANGLE_DECIMALS) for v in robax)
    e = ",".join(_num(v, ANGLE_DECIMALS) for v in extax)
    return f"[[{r}],[{e}]]"


def instruction_text(ins: Instruction, tool: str) -> str:
    if isinstance(ins, Move):
        ident = f" \\ID:={ins.id}" if ins.id is not None else ""
        timed = f" \\T:={_num(ins.duration, TIME_DECIMALS)}" if ins.duration is not None else ""
        return (f"MoveAbsJ {jointtarget_literal(ins.robax, ins.extax)}{ident} \\NoEOffs, "
                f"{ins.speed}{timed}, {ins.zone}, {tool};")
    if isinstance(ins, Wait):
        return f"WaitTime {_num(ins.seconds, TIME_DECIMALS)};"
    if isinstance(ins, SyncPoint):
        if ins.kind == "wait":
            return f"WaitSyncTask {ins.ident}, {ins.tasks};"
        if ins.kind == "on":
            return f"SyncMoveOn {ins.ident}, {ins.tasks};"
        return f"SyncMoveOff {ins.ident};"
    if isinstance(ins, Gripper):
        nowait = " \\NoWait" if ins.nowait else ""
        if ins.name == "g_MoveTo":
            return f"g_MoveTo {_num(ins.position_mm, MM_DECIMALS)}{nowait};"
        force = f" \\holdForce:={_num(ins.hold_force, 1)}" if ins.hold_force is not None else ""
        return f"{ins.name}{force}{nowait};"
    if isinstance(ins, GripLoad):
        return f"GripLoad {ins.load};"
    return f"! {ins.text}"


def module_text(tp: TaskProgram) -> str:
    """The module of one task, as RobotStudio loads it."""
    lines = [f"MODULE {tp.module}"]
    lines += [f"    ! {h}" if h else "    !" for h in tp.header]
    names = ",".join(f'["{t}"]' for t in tp.tasks)
    lines.append(f"    PERS tasks {tp.tasklist}{{{len(tp.tasks)}}} := [{names}];")
    for s in tp.syncidents:
        lines.append(f"    VAR syncident {s};")
    lines.append(f"    TASK PERS tooldata {tp.tool_name} := {tp.tool.literal()};")
    for name, ld in tp.loads.items():
        lines.append(f"    TASK PERS loaddata {name} := {ld.literal()};")
    lines.append("")
    lines.append("    PROC main()")
    for ins in tp.body:
        lines.append("        " + instruction_text(ins, tp.tool_name))
    lines.append("    ENDPROC")
    lines.append("ENDMODULE")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------- timing
@dataclass(frozen=True)
class Timed:
    """A move with its place in the program's time: start and end (s from the start rendezvous)."""

    task: str
    index: int
    move: Move
    start: float
    end: float


@dataclass
class Schedule:
    """The program in time: each task's timed moves, its other instructions with their start time
    (s), and the total time (s, from the start rendezvous to the last task's end)."""

    moves: dict[str, list[Timed]]
    marks: dict[str, list[tuple[float, Instruction]]]
    total: float


def schedule(program: Program) -> Schedule:
    """Every timed move of both tasks with its start and end time (s, from the start rendezvous
    after the untimed move to the start pose), and the program's total time. Raises ValueError when
    the tasks' sync points do not pair up (the lint reports why)."""
    bodies = {t: program.tasks[t].body for t in TASKS}
    pos = {t: 0 for t in TASKS}
    clock = {t: 0.0 for t in TASKS}
    started = False
    in_sync = False
    out: dict[str, list[Timed]] = {t: [] for t in TASKS}
    marks: dict[str, list[tuple[float, Instruction]]] = {t: [] for t in TASKS}

    def advance(task: str) -> Instruction | None:
        """Run ``task`` up to its next sync point (or, in a sync block, its next synchronised move);
        returns that instruction (not yet executed), None at the end."""
        body = bodies[task]
        while pos[task] < len(body):
            ins = body[pos[task]]
            if isinstance(ins, SyncPoint):
                return ins
            if isinstance(ins, Move):
                if not started:  # the untimed move to the start pose, before the clock starts
                    pos[task] += 1
                    continue
                if in_sync:
                    return ins
                out[task].append(Timed(task, pos[task], ins, clock[task], clock[task] + float(ins.duration or 0.0)))
                clock[task] += float(ins.duration or 0.0)
            elif isinstance(ins, Wait):
                if started:
                    clock[task] += ins.seconds
            elif started and isinstance(ins, (Gripper, GripLoad)):
                marks[task].append((clock[task], ins))
            pos[task] += 1
        return None

    while True:
        nxt = {t: advance(t) for t in TASKS}
        if all(v is None for v in nxt.values()):
            break
        a, b = nxt[TASKS[0]], nxt[TASKS[1]]
        if a is None or b is None or type(a) is not type(b):
            raise ValueError(f"the tasks diverge: {TASKS[0]} reaches {a}, {TASKS[1]} reaches {b}")
        if isinstance(a, Move):
            t0 = max(clock.values())
            dur = max(float(a.duration or 0.0), float(b.duration or 0.0))
            for t, m in nxt.items():
                out[t].append(Timed(t, pos[t], m, t0, t0 + dur))  # type: ignore[arg-type]
                clock[t] = t0 + dur
                pos[t] += 1
            continue
        if a.kind != b.kind or a.ident != b.ident:  # type: ignore[union-attr]
            raise ValueError(f"the tasks meet different sync points: {a} and {b}")
        t0 = max(clock.values()) if started else 0.0
        for t in TASKS:
            clock[t] = t0
            pos[t] += 1
        started = True
        in_sync = {"on": True, "off": False}.get(a.kind, in_sync)  # type: ignore[union-attr]
    return Schedule(out, marks, max(clock.values()))
