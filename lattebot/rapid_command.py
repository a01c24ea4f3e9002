"""``lattebot rapid``: the planned job as YuMi's RAPID MultiMove modules.

    lattebot rapid --trajectory out/brew/trajectory.csv --out out/brew/rapid [--scenario FILE.toml] [--replay]

Writes DIR/T_ROB_L.mod and DIR/T_ROB_R.mod (one module per motion task) and prints a JSON summary:
moves, sync blocks, gripper actions, the program's total time against the plan's, the round trip
and the largest deviation from the plan. ``--replay`` also executes the program (linear joint
interpolation with its \\T durations) in the MuJoCo workcell and checks it against the joint limits
and the clearance model. Exit 0 when written (and the replay, if asked, passed), 3 when the replay
failed, 2 on bad input (nothing written). Design and loading into RobotStudio: docs/rapid.md.

This module sits above the simulation: the vessels' loads come from the workcell's bodies.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from lattebot.arguments import real
from lattebot.errors import InputError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("rapid", help="export a planned trajectory as YuMi RAPID modules (T_ROB_L, T_ROB_R)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trajectory", required=True, metavar="FILE.csv", help="trajectory CSV (lattebot brew or plan)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for T_ROB_L.mod and T_ROB_R.mod")
    p.add_argument("--scenario", metavar="FILE.toml", help="the scenario the trajectory was planned for "
                   "(vessel loads, props for --replay; default: the shipped one)")
    p.add_argument("--report", metavar="FILE.json", help="the brew's report.json (the pour's window for the "
                   "module's comments; default: report.json beside the trajectory, if there)")
    p.add_argument("--tcp-tolerance", type=real, default=0.7, metavar="MM",
                   help="largest TCP deviation of the program from the plan (mm, default 0.7)")
    p.add_argument("--joint-tolerance", type=real, default=0.17, metavar="DEG",
                   help="largest joint deviation of the program from the plan (deg, default 0.17)")
    p.add_argument("--gripper-wait", choices=["plan", "rated"], default="plan",
                   help="plan: the plan's time after each gripper action (default; the program's time is the "
                        "plan's); rated: wait after each opening until a SmartGripper at 25 mm/s can be open")
    p.add_argument("--replay", action="store_true", help="also replay the program in the MuJoCo workcell")
    p.set_defaults(func=run)


def _report(path: Path | None) -> dict:
    if path is None or not path.is_file():
        return {}
    try:
        d = json.loads(path.read_text())
    except (ValueError, OSError):
        return {}
    return d if isinstance(d, dict) else {}


def _pour_window(report: dict) -> tuple[float, float] | None:
    try:
        pour = next(s for s in report.get("steps", []) if s.get("name") == "pour")
        return float(pour["start_s"]), float(pour["end_s"])
    except (StopIteration, KeyError, TypeError, ValueError, AttributeError):
        return None


def write_modules(traj, out: Path, scenario=None, report: dict | None = None,  # type: ignore[no-untyped-def]
                  tol=None, source: str = "", gripper_wait: str = "plan") -> dict:
    """Export ``traj`` (a Trajectory) to ``out``/T_ROB_L.mod, T_ROB_R.mod; returns the summary.
    With the brew's ``report``, the loads follow the vessels' contents and the pour is commented;
    without it, each vessel's load is its heaviest."""
    from lattebot.rapid.export import export
    from lattebot.rapid.program import LoadData
    from lattebot.sim.replay import brew_load_schedule, held_loads
    from lattebot.sim.scene import SceneConfig
    from lattebot.task.scenario import load_scenario

    scenario = scenario or load_scenario(None)
    report = report or {}
    try:
        sched = brew_load_schedule(scenario, report)
    except (TypeError, ValueError, KeyError, ZeroDivisionError):
        sched = None
    if sched is not None:
        loads: dict = {side: [(t0, name, LoadData(m, cog)) for t0, name, (m, cog) in entries]
                       for side, entries in sched.items()}
        load_line = "Loads follow the vessels: cup empty, with the espresso, with the milk; pitcher full, then poured."
    else:
        loads = {side: LoadData(m, cog) for side, (m, cog) in held_loads(scenario).items()}
        load_line = "Loads: the heaviest each vessel gets while held (no brew report: contents unknown)."
    header = ["lattebot: the planned latte job for ABB YuMi (IRB 14000), both arms (MultiMove).",
              f"Plan: {source or 'trajectory'} ({traj.duration:.3f} s); scenario {Path(scenario.source).name}.",
              "Joint targets in degrees: robax = ABB axes 1-6, extax.eax_a = axis 7; see docs/rapid.md.",
              load_line,
              "Not in this program: the closed-loop pour (EGM), the camera, the F/T checks and recovery."]
    if gripper_wait == "rated":
        header.append("Gripper openings wait for a SmartGripper at 25 mm/s: the program runs longer than the plan.")
    return export(traj, Path(out), loads, float(SceneConfig().grip_force), tol, _pour_window(report), header,
                  gripper_wait)


def run(args: argparse.Namespace) -> int:
    from lattebot.motion.trajectory import Trajectory
    from lattebot.rapid.build import Tolerance
    from lattebot.task.scenario import load_scenario

    if not (np.isfinite(args.tcp_tolerance) and np.isfinite(args.joint_tolerance)):
        raise InputError("tolerances must be numbers (mm, deg)")
    from lattebot.outputs import output_dir

    out = output_dir(args.out, "--out")  # refused before any work; nothing is created yet
    tol = Tolerance(args.tcp_tolerance * 1e-3, float(np.deg2rad(args.joint_tolerance)))
    traj = Trajectory.from_csv(args.trajectory)
    scenario = load_scenario(args.scenario)
    report = Path(args.report) if args.report else Path(args.trajectory).with_name("report.json")
    if args.report and not report.is_file():
        raise InputError(f"--report {args.report!r} does not exist")
    summary = write_modules(traj, out, scenario, _report(report), tol, source=Path(args.trajectory).name,
                            gripper_wait=args.gripper_wait)
    code = 0
    if args.replay:
        summary["replay"] = replay_check(out, traj, scenario, progress=True)
        code = 0 if summary["replay"]["ok"] else 3
    print(json.dumps(summary, indent=2))
    for w in summary["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    return code


def replay_check(out: Path, plan, scenario, progress: bool = False) -> dict:  # type: ignore[no-untyped-def]
    """Parse the written modules, interpolate them, check limits and clearance, run them in MuJoCo."""
    from lattebot.rapid.export import parse_program
    from lattebot.rapid.program import TASKS
    from lattebot.rapid.roundtrip import replay_checks, replay_trajectory
    from lattebot.sim.replay import replay

    program, _ = parse_program({t: (out / f"{t}.mod").read_text() for t in TASKS})
    traj = replay_trajectory(program)
    checks = replay_checks(traj, plan)
    sim = replay(traj, scenario, progress=progress)
    ok = not checks.problems and sim["completed"] and sim["unexpected_contacts"] == 0
    return {"ok": ok, "problems": checks.problems,
            "min_clearance_mm": round(checks.clearance * 1e3, 3), "min_clearance_pair": checks.clearance_pair,
            "plan_min_clearance_mm": round(checks.plan_clearance * 1e3, 3),
            "peak_velocity_fraction": round(checks.peak_velocity_fraction, 4), "workcell": sim}


def brew_modules(out: Path, scenario, report: dict) -> dict:  # type: ignore[no-untyped-def]
    """The brew's hook: ``out``/rapid/T_ROB_L.mod, T_ROB_R.mod from ``out``/trajectory.csv, exactly
    as ``lattebot rapid`` writes them. A program that fails its checks is reported, not written."""
    from lattebot.errors import LattebotError
    from lattebot.motion.trajectory import Trajectory

    try:
        s = write_modules(Trajectory.from_csv(out / "trajectory.csv"), out / "rapid", scenario, report,
                          source="trajectory.csv")
    except LattebotError as exc:
        print(f"warning: no RAPID modules: {exc}", file=sys.stderr)
        return {"written": False, "error": str(exc)}
    report.setdefault("files", []).extend(f"rapid/{Path(f).name}" for f in s["files"])
    return {"written": True, "program_time_s": s["program_time_s"], "plan_time_s": s["plan_time_s"],
            "moves": s["moves"], "deviation": s["deviation"], "warnings": s["warnings"]}
