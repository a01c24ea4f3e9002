"""Offline checks of a MultiMove program that RobotStudio would otherwise be the first to find.

:func:`lint` returns every problem as one line (empty: the program passes):

- both tasks declare the same task list (``PERS tasks``, YuMi's two motion tasks) and the same
  ``syncident`` names, and use only declared ones, in the same sync sequence;
- each ``SyncMoveOn ... SyncMoveOff`` block holds the same number of moves in both tasks, with the
  same ``\\ID`` sequence (unique, increasing), every move in it has an ``\\ID``;
- no ``\\ID`` stands outside a sync block;
- every target is inside the arm's joint limits (the URDF's), unused external axes are ``9E9``;
- timed moves have a positive ``\\T``, gripper positions are 0-25 mm, hold forces (0, 20] N, every
  ``GripLoad`` names a declared load (or ``load0``), every move uses the declared tool.
"""

from __future__ import annotations

import numpy as np

from lattebot.rapid.program import SIDE_OF_TASK, TASKS, Gripper, GripLoad, Move, Program, SyncPoint
from lattebot.robot import yumi
from lattebot.robot.abb_axes import unused_external_axes_ok

#: Slack for targets printed at the limit (deg): the printed precision.
LIMIT_SLACK_DEG = 0.5e-4
MAX_HOLD_FORCE = 20.0
MAX_GRIPPER_MM = 25.0


def _sync_blocks(body) -> tuple[list[tuple[str, list[int | None]]], list[str]]:  # type: ignore[no-untyped-def]
    """(SyncMoveOn ident, the \\ID of each move inside) per block, and structural problems."""
    blocks, problems, current = [], [], None
    for ins in body:
        if isinstance(ins, SyncPoint) and ins.kind == "on":
            if current is not None:
                problems.append(f"SyncMoveOn {ins.ident} inside the sync block of {current[0]}")
            current = (ins.ident, [])
        elif isinstance(ins, SyncPoint) and ins.kind == "off":
            if current is None:
                problems.append(f"SyncMoveOff {ins.ident} without a SyncMoveOn")
            else:
                blocks.append(current)
                current = None
        elif isinstance(ins, SyncPoint) and current is not None:
            problems.append(f"WaitSyncTask {ins.ident} inside the sync block of {current[0]}")
        elif isinstance(ins, Move):
            if current is not None:
                current[1].append(ins.id)
            elif ins.id is not None:
                problems.append(f"a MoveAbsJ with \\ID:={ins.id} outside a sync block")
    if current is not None:
        problems.append(f"the sync block of {current[0]} is never switched off")
    return blocks, problems


def lint(program: Program, tools_used: dict[str, set[str]] | None = None) -> list[str]:
    """Every problem of ``program`` (see the module docstring); ``tools_used`` (per task, from the
    parser) adds the tool-name check."""
    out: list[str] = []
    missing = [t for t in TASKS if t not in program.tasks]
    if missing:
        return [f"no module for task {', '.join(missing)}"]
    L, R = (program.tasks[t] for t in TASKS)
    for tp in (L, R):
        if tuple(tp.tasks) != TASKS:
            out.append(f"{tp.task}: the task list {tp.tasklist} is {list(tp.tasks)}, YuMi's motion tasks are {list(TASKS)}")
    if (L.tasklist, tuple(L.tasks)) != (R.tasklist, tuple(R.tasks)):
        out.append(f"the tasks declare different task lists: {L.tasklist}{list(L.tasks)} and {R.tasklist}{list(R.tasks)}")
    if list(L.syncidents) != list(R.syncidents):
        only_l = sorted(set(L.syncidents) - set(R.syncidents))
        only_r = sorted(set(R.syncidents) - set(L.syncidents))
        out.append(f"the tasks declare different syncidents (only {L.task}: {only_l}, only {R.task}: {only_r}"
                   + (", or in another order)" if not (only_l or only_r) else ")"))
    seqs = {}
    for tp in (L, R):
        points = [i for i in tp.body if isinstance(i, SyncPoint)]
        seqs[tp.task] = [(p.kind, p.ident) for p in points]
        for p in points:
            if p.ident not in tp.syncidents:
                out.append(f"{tp.task}: syncident {p.ident} is used but not declared")
            if p.tasks is not None and p.tasks != tp.tasklist:
                out.append(f"{tp.task}: {p.ident} names the task list {p.tasks}, the declared one is {tp.tasklist}")
        dup = sorted({x for x in seqs[tp.task] if seqs[tp.task].count(x) > 1})
        if dup:
            out.append(f"{tp.task}: sync points used more than once: {dup}")
    if seqs[L.task] != seqs[R.task]:
        k = next((i for i, (a, b) in enumerate(zip(seqs[L.task], seqs[R.task])) if a != b),
                 min(len(seqs[L.task]), len(seqs[R.task])))
        a = seqs[L.task][k] if k < len(seqs[L.task]) else None
        b = seqs[R.task][k] if k < len(seqs[R.task]) else None
        out.append(f"the tasks' sync sequences differ at sync point {k + 1}: {L.task} {a}, {R.task} {b}")
    blocks = {}
    for tp in (L, R):
        blocks[tp.task], problems = _sync_blocks(tp.body)
        out += [f"{tp.task}: {p}" for p in problems]
        for ident, ids in blocks[tp.task]:
            if any(i is None for i in ids):
                out.append(f"{tp.task}: a move without \\ID in the sync block of {ident}")
            real = [i for i in ids if i is not None]
            if real != sorted(set(real)):
                out.append(f"{tp.task}: the \\IDs in the sync block of {ident} are not unique and increasing")
    for (il, idl), (ir, idr) in zip(blocks[L.task], blocks[R.task]):
        if len(idl) != len(idr):
            out.append(f"sync block {il}: {L.task} has {len(idl)} moves, {R.task} {len(idr)}")
        elif idl != idr:
            k = next(i for i, (a, b) in enumerate(zip(idl, idr)) if a != b)
            out.append(f"sync block {il}: the \\ID sequences differ at move {k + 1} ({idl[k]} and {idr[k]})")
    if len(blocks[L.task]) != len(blocks[R.task]):
        out.append(f"{L.task} has {len(blocks[L.task])} sync blocks, {R.task} {len(blocks[R.task])}")
    for tp in (L, R):
        arm = yumi.arm(SIDE_OF_TASK[tp.task])
        lo, hi = np.rad2deg(arm.lower) - LIMIT_SLACK_DEG, np.rad2deg(arm.upper) + LIMIT_SLACK_DEG
        moves = [i for i in tp.body if isinstance(i, Move)]
        for n, m in enumerate(moves, 1):
            deg = np.rad2deg(m.q())
            bad = np.flatnonzero((deg < lo) | (deg > hi))
            for j in bad[:1]:
                out.append(f"{tp.task}: move {n} puts {arm.joint_names[j]} at {deg[j]:.4f} deg, outside "
                           f"[{lo[j] + LIMIT_SLACK_DEG:.4f}, {hi[j] - LIMIT_SLACK_DEG:.4f}]")
            if not unused_external_axes_ok(np.array(m.extax)):
                out.append(f"{tp.task}: move {n} has external axes eax_b..eax_f {list(m.extax[1:])}, unused ones must be 9E9")
            if n > 1 and not (m.duration is not None and m.duration > 0):
                out.append(f"{tp.task}: move {n} has no positive \\T")
        for ins in tp.body:
            if isinstance(ins, Gripper):
                if ins.position_mm is not None and not 0 <= ins.position_mm <= MAX_GRIPPER_MM:
                    out.append(f"{tp.task}: {ins.name} {ins.position_mm} mm is outside 0-{MAX_GRIPPER_MM:.0f} mm")
                if ins.hold_force is not None and not 0 < ins.hold_force <= MAX_HOLD_FORCE:
                    out.append(f"{tp.task}: {ins.name} hold force {ins.hold_force} N is outside (0, {MAX_HOLD_FORCE:.0f}] N")
            if isinstance(ins, GripLoad) and ins.load != "load0" and ins.load not in tp.loads:
                out.append(f"{tp.task}: GripLoad {ins.load} is not a declared loaddata")
        if tools_used is not None:
            other = sorted(tools_used.get(tp.task, set()) - {tp.tool_name})
            if other:
                out.append(f"{tp.task}: moves use undeclared tools {other}")
    return out
