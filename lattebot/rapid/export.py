"""Export a planned trajectory as YuMi's two RAPID modules, checked before anything is written.

:func:`export` refuses a trajectory that breaks a joint position or velocity limit, builds the
program (:mod:`lattebot.rapid.build`), writes each module's text, parses it back with the grammar,
lints it, round-trips every target against the plan and measures the replay's deviation from the
plan; only when all of that passes are ``T_ROB_L.mod`` and ``T_ROB_R.mod`` written, each to a
temporary file in the output folder and then renamed, so a failure leaves no partial module.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from lattebot.errors import InputError, JointLimitError
from lattebot.motion.limits import default_limits
from lattebot.motion.trajectory import Trajectory, joint_names
from lattebot.rapid.build import ExportInfo, Tolerance, build_program
from lattebot.rapid.grammar import parse_module
from lattebot.rapid.lint import lint
from lattebot.rapid.program import TASKS, LoadData, Program, module_text, schedule
from lattebot.rapid.roundtrip import deviation, replay_trajectory, round_trip
from lattebot.robot.description import PAYLOAD_LIMIT


def check_plan(traj: Trajectory, tol: float = 1e-6) -> None:
    """Refuse a plan past a joint position limit, or past a velocity limit between samples."""
    lim = default_limits()
    names = joint_names()
    bad = np.argwhere((traj.q < lim.lower - tol) | (traj.q > lim.upper + tol))
    if len(bad):
        k, j = bad[0]
        raise JointLimitError(f"the trajectory puts {names[j]} at {traj.q[k, j]:.4f} rad at t = {traj.t[k]:.3f} s, "
                              f"outside its limits [{lim.lower[j]:.4f}, {lim.upper[j]:.4f}]; plan within the limits first")
    if len(traj.t) > 1:
        v = np.abs(np.diff(traj.q, axis=0)) / np.diff(traj.t)[:, None]
        over = v > lim.velocity * (1 + 1e-3) + tol
        if over.any():
            k, j = np.argwhere(over)[0]
            raise JointLimitError(f"the trajectory moves {names[j]} at {v[k, j]:.3f} rad/s at t = {traj.t[k]:.3f} s, "
                                  f"above its limit {lim.velocity[j]:.3f} rad/s")


def parse_program(texts: dict[str, str]) -> tuple[Program, dict[str, set[str]]]:
    """Both modules' text -> the parsed program and the tools each task's moves use."""
    tasks, used = {}, {}
    for task in TASKS:
        tasks[task], used[task] = parse_module(texts[task], task, source=f"{task}.mod")
    return Program(tasks), used


def _check_payloads(payloads: dict) -> None:
    for side, p in payloads.items():
        for ld in ([p] if isinstance(p, LoadData) else [x[2] for x in p]):
            if not (np.isfinite(ld.mass) and 0 < ld.mass <= PAYLOAD_LIMIT):
                raise InputError(f"the {side} arm's payload {ld.mass} kg is outside (0, {PAYLOAD_LIMIT}] kg (YuMi's limit)")


def export(traj: Trajectory, out: Path, payloads: dict, hold_force: float,
           tol: Tolerance | None = None, pour: tuple[float, float] | None = None,
           header: list[str] | None = None, gripper_wait: str = "plan") -> dict:
    """Write ``out``/T_ROB_L.mod and T_ROB_R.mod for ``traj`` (``payloads``: per arm a LoadData or a
    load schedule, see :func:`lattebot.rapid.build.build_program`); returns the export summary (moves,
    sync blocks, timing, round trip, deviation). Raises :class:`InputError` (or a
    :class:`JointLimitError`) before writing anything when the plan or the program fails a check."""
    tol = tol or Tolerance()
    if not 0 < hold_force <= 20.0:
        raise InputError(f"the grip's hold force must be in (0, 20] N (the SmartGripper's range), got {hold_force}")
    _check_payloads(payloads)
    check_plan(traj)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    program, info = build_program(traj, payloads, hold_force, tol, pour, header)
    texts = {task: module_text(program.tasks[task]) for task in TASKS}
    parsed, used = parse_program(texts)
    problems = lint(parsed, used)
    if problems:
        raise InputError(f"the exported program fails the lint ({len(problems)} problems): {problems[0]}")
    rt = round_trip(parsed, traj)
    if not rt.ok:
        raise InputError(f"the exported targets differ from the plan by {rt.max_joint_deg:.6f} deg, more than the "
                         f"printed precision {rt.precision_deg} deg")
    replay = replay_trajectory(parsed)
    dev = deviation(replay, traj)
    if dev.tcp > tol.tcp or dev.joint > tol.joint:
        raise InputError(f"the program leaves the plan by {dev.tcp * 1e3:.3f} mm / {np.rad2deg(dev.joint):.4f} deg, "
                         f"more than the tolerance {tol.tcp * 1e3:.2f} mm / {np.rad2deg(tol.joint):.2f} deg")
    total = schedule(parsed).total
    rated_total = None
    if gripper_wait == "rated":
        # the checks above ran on the plan-timed program; the rated one differs only by the waits
        # added after the fast releases: it must parse and lint as well
        program, _ = build_program(traj, payloads, hold_force, tol, pour, header, gripper_wait="rated")
        texts = {task: module_text(program.tasks[task]) for task in TASKS}
        rated, used = parse_program(texts)
        problems = lint(rated, used)
        if problems:
            raise InputError(f"the exported program fails the lint ({len(problems)} problems): {problems[0]}")
        rated_total = schedule(rated).total
    _write_atomically(out, {f"{task}.mod": texts[task] for task in TASKS})
    out_summary = summary(info, total, rt, dev, tol, out)
    if rated_total is not None:
        out_summary["plan_timed_program_time_s"] = out_summary["program_time_s"]
        out_summary["program_time_s"] = round(rated_total, 3)
        out_summary["time_difference_percent"] = round(100.0 * (rated_total - info.plan_duration) / info.plan_duration, 3)
        out_summary["gripper_wait"] = "rated"
    return out_summary


def summary(info: ExportInfo, total: float, rt, dev, tol: Tolerance, out: Path) -> dict:  # type: ignore[no-untyped-def]
    plan = info.plan_duration
    return {
        "files": [str(out / f"{task}.mod") for task in TASKS],
        "moves": info.moves,
        "sync_blocks_s": [[round(a, 3), round(b, 3)] for a, b in info.sync_blocks],
        "gripper_actions": [{"arm": g.side, "t_s": round(g.t, 3), "action": "g_GripIn" if g.closes else "g_MoveTo",
                             "opening_mm": round(g.opening * 1e3, 2)} for g in info.grips],
        "plan_time_s": round(plan, 3),
        "program_time_s": round(total, 3),
        "time_difference_percent": round(100.0 * (total - plan) / plan, 3) if plan > 0 else 0.0,
        "tolerance": {"tcp_mm": tol.tcp * 1e3, "joint_deg": round(float(np.rad2deg(tol.joint)), 4)},
        "deviation": {"tcp_mm": round(dev.tcp * 1e3, 4), "tcp_at_s": round(dev.tcp_at, 3),
                      "joint_deg": round(float(np.rad2deg(dev.joint)), 4), "joint_at_s": round(dev.joint_at, 3)},
        "round_trip": {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in asdict(rt).items()},
        "warnings": list(info.fast_releases),
    }


def _write_atomically(out: Path, files: dict[str, str]) -> None:
    """Each file to a temporary name in ``out`` first, then all renamed: a failure leaves none."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder {str(out)!r}: {exc.strerror or exc}") from None
    temps: list[tuple[str, Path]] = []
    try:
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out)
            temps.append((name, Path(tmp)))
            with os.fdopen(fd, "w", newline="\n") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        for name, tmp in temps:
            os.replace(tmp, out / name)
    except OSError as exc:
        for _, tmp in temps:
            tmp.unlink(missing_ok=True)
        raise InputError(f"cannot write the RAPID modules to {str(out)!r}: {exc.strerror or exc}") from None
