"""A Lark grammar for the subset of RAPID the exporter writes, and the parser back to the values of
:mod:`lattebot.rapid.program`.

The subset: one module with ``PERS tasks``, ``VAR syncident``, ``TASK PERS tooldata`` / ``loaddata``
declarations and a ``PROC main()`` of ``MoveAbsJ`` (jointtarget literal, optional ``\\ID``,
``\\NoEOffs``, speed with optional ``\\T``, zone, tool), ``WaitTime``, ``WaitSyncTask``,
``SyncMoveOn``, ``SyncMoveOff``, ``g_GripIn`` / ``g_GripOut`` (``\\holdForce``, ``\\NoWait``),
``g_MoveTo`` and ``GripLoad``. Keywords are case-insensitive as in RAPID; ``!`` starts a comment.
Anything else is a syntax error, with its line and column.
"""

from __future__ import annotations

import functools

from lark import Lark, Transformer, v_args
from lark.exceptions import LarkError, UnexpectedInput

from lattebot.errors import InputError
from lattebot.rapid.program import (Gripper, GripLoad, LoadData, Move, SyncPoint, TaskProgram, ToolData,
                                    Wait)

GRAMMAR = r"""
start: "MODULE"i NAME decl* proc "ENDMODULE"i

?decl: pers_tasks | var_syncident | tool_decl | load_decl
pers_tasks: "PERS"i "tasks"i NAME "{" INT "}" ":=" "[" task_ref ("," task_ref)* "]" ";"
task_ref: "[" STRING "]"
var_syncident: "VAR"i "syncident"i NAME ";"
tool_decl: "TASK"i "PERS"i "tooldata"i NAME ":=" "[" BOOL "," "[" pos "," orient "]" "," load "]" ";"
load_decl: "TASK"i "PERS"i "loaddata"i NAME ":=" load ";"
load: "[" num "," pos "," orient "," num "," num "," num "]"
pos: "[" num "," num "," num "]"
orient: "[" num "," num "," num "," num "]"

proc: "PROC"i "main"i "(" ")" stmt* "ENDPROC"i
?stmt: move | waittime | waitsync | syncon | syncoff | gripin | gripout | moveto | gripload
move: "MoveAbsJ"i jointtarget move_id? "\\NoEOffs"i "," NAME timed? "," NAME "," NAME ";"
move_id: "\\ID"i ":=" INT
timed: "\\T"i ":=" num
jointtarget: "[" "[" num "," num "," num "," num "," num "," num "]" "," "[" num "," num "," num "," num "," num "," num "]" "]"
waittime: "WaitTime"i num ";"
waitsync: "WaitSyncTask"i NAME "," NAME ";"
syncon: "SyncMoveOn"i NAME "," NAME ";"
syncoff: "SyncMoveOff"i NAME ";"
gripin: "g_GripIn"i hold? NOWAIT? ";"
gripout: "g_GripOut"i hold? NOWAIT? ";"
hold: "\\holdForce"i ":=" num
moveto: "g_MoveTo"i num NOWAIT? ";"
gripload: "GripLoad"i NAME ";"

NOWAIT: "\\NoWait"i
BOOL.2: "TRUE"i | "FALSE"i
num: SIGNED_NUMBER
NAME: /[A-Za-z][A-Za-z0-9_]*/
STRING: /"[^"\n]*"/
COMMENT: /![^\n]*/

%import common.SIGNED_NUMBER
%import common.INT
%import common.WS
%ignore WS
%ignore COMMENT
"""


@functools.lru_cache(maxsize=1)
def parser() -> Lark:
    return Lark(GRAMMAR, parser="lalr", maybe_placeholders=False)


@v_args(inline=True)
class _ToProgram(Transformer):
    def num(self, tok):  # type: ignore[no-untyped-def]
        return float(tok)

    def pos(self, *v):  # type: ignore[no-untyped-def]
        return tuple(v)

    def orient(self, *v):  # type: ignore[no-untyped-def]
        return tuple(v)

    def load(self, mass, cog, aom, ix, iy, iz):  # type: ignore[no-untyped-def]
        return ("load", mass, cog, aom, (ix, iy, iz))

    def task_ref(self, s):  # type: ignore[no-untyped-def]
        return str(s)[1:-1]

    def pers_tasks(self, name, count, *refs):  # type: ignore[no-untyped-def]
        return ("tasks", str(name), int(count), tuple(refs))

    def var_syncident(self, name):  # type: ignore[no-untyped-def]
        return ("syncident", str(name))

    def tool_decl(self, name, robhold, tcp, orient, load):  # type: ignore[no-untyped-def]
        return ("tool", str(name), str(robhold).upper() == "TRUE", tcp, orient, load)

    def load_decl(self, name, load):  # type: ignore[no-untyped-def]
        return ("loaddata", str(name), load)

    def jointtarget(self, *v):  # type: ignore[no-untyped-def]
        return tuple(v[:6]), tuple(v[6:])

    def move_id(self, i):  # type: ignore[no-untyped-def]
        return ("id", int(i))

    def timed(self, v):  # type: ignore[no-untyped-def]
        return ("T", v)

    def move(self, jt, *rest):  # type: ignore[no-untyped-def]
        ident = next((r[1] for r in rest if isinstance(r, tuple) and r[0] == "id"), None)
        T = next((r[1] for r in rest if isinstance(r, tuple) and r[0] == "T"), None)
        speed, zone, tool = [str(r) for r in rest if not isinstance(r, tuple)]
        return Move(jt[0], jt[1], T, zone, ident, speed), tool

    def waittime(self, v):  # type: ignore[no-untyped-def]
        return Wait(v)

    def waitsync(self, ident, tasks):  # type: ignore[no-untyped-def]
        return SyncPoint("wait", str(ident), str(tasks))

    def syncon(self, ident, tasks):  # type: ignore[no-untyped-def]
        return SyncPoint("on", str(ident), str(tasks))

    def syncoff(self, ident):  # type: ignore[no-untyped-def]
        return SyncPoint("off", str(ident))

    def hold(self, v):  # type: ignore[no-untyped-def]
        return ("hold", v)

    def _grip(self, name, rest):  # type: ignore[no-untyped-def]
        force = next((r[1] for r in rest if isinstance(r, tuple)), None)
        return Gripper(name, None, force, any(not isinstance(r, tuple) for r in rest))

    def gripin(self, *rest):  # type: ignore[no-untyped-def]
        return self._grip("g_GripIn", rest)

    def gripout(self, *rest):  # type: ignore[no-untyped-def]
        return self._grip("g_GripOut", rest)

    def moveto(self, v, *rest):  # type: ignore[no-untyped-def]
        return Gripper("g_MoveTo", v, None, bool(rest))

    def gripload(self, name):  # type: ignore[no-untyped-def]
        return GripLoad(str(name))

    def proc(self, *stmts):  # type: ignore[no-untyped-def]
        return ("proc", stmts)


def parse_module(text: str, task: str, source: str = "<module>") -> tuple[TaskProgram, set[str]]:
    """Parse one task's module. Returns the task program and the set of tool names its moves use.
    Raises :class:`InputError` with the line and column of a syntax error."""
    try:
        tree = parser().parse(text)
    except UnexpectedInput as exc:
        line = text.splitlines()[exc.line - 1] if 0 < getattr(exc, "line", 0) <= len(text.splitlines()) else ""
        raise InputError(f"{source}:{exc.line}:{exc.column}: not in the exported RAPID subset: "
                         f"{line.strip()[:80]!r}") from None
    except LarkError as exc:
        raise InputError(f"{source}: not in the exported RAPID subset: {exc}") from None
    module_name = str(tree.children[0])
    items = [_ToProgram().transform(c) for c in tree.children[1:]]
    tasklist, tasks, idents, tool_name, tool, loads = "", (), [], "", None, {}
    body: list = []
    tools_used: set[str] = set()
    for it in items:
        if it[0] == "tasks":
            _, tasklist, count, tasks = it
            if count != len(tasks):
                raise InputError(f"{source}: PERS tasks {tasklist}{{{count}}} lists {len(tasks)} tasks")
        elif it[0] == "syncident":
            idents.append(it[1])
        elif it[0] == "tool":
            _, tool_name, _, tcp, _, ld = it
            tool = ToolData(tcp, ld[1], ld[2])
        elif it[0] == "loaddata":
            loads[it[1]] = LoadData(it[2][1], it[2][2])
        elif it[0] == "proc":
            for s in it[1]:
                if isinstance(s, tuple):
                    body.append(s[0])
                    tools_used.add(s[1])
                else:
                    body.append(s)
    if tool is None:
        raise InputError(f"{source}: no tooldata declared")
    tp = TaskProgram(task, tasklist, tuple(tasks), idents, tool_name, tool, loads, body, module=module_name)
    return tp, tools_used
