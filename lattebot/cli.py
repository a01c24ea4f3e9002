"""The ``lattebot`` command line.

Units: metres, radians, seconds. Joint order: the URDF chain order of one arm, ABB axes
1, 2, 7, 3, 4, 5, 6 (URDF yumi_joint_1_r, _2_r, _7_r, _3_r, _4_r, _5_r, _6_r).
Frames: poses are in ``yumi_body`` (the robot base); ``flange`` is ABB tool0 (URDF gripper_<s>_base),
``tcp`` the smart-gripper TCP 114.2 mm along the flange z axis.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import warnings
from typing import Sequence

import numpy as np

from lattebot.errors import InputError, LattebotError
from lattebot.arguments import integer, real

FRAMES_HELP = __doc__.split("\n\n", 1)[1]
#: Largest position a pose argument may name (m from yumi_body); YuMi reaches about 0.6 m.
MAX_POSITION = 10.0
#: The files each command owns in its --out folder (removed at the start of a run, written atomically).
PLAN_FILES = ("trajectory.csv", "joints_left.png", "joints_right.png")
WORKSPACE_FILES = ("workspace.png", "workspace_sections.png", "reachability.csv")
DEMO_FILES = ("kinematics_demo.png",)
#: Caps on ``lattebot workspace --samples`` (configurations per arm): docs/limits.md.
WORKSPACE_SAMPLES = (100, 10_000_000)


def _arm(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from lattebot.robot import yumi
    from lattebot.robot.description import load_description
    from lattebot.robot.ik import IKArm

    if args.reference == "z":
        return yumi.arm(args.arm, args.model)
    return IKArm(load_description().arm(args.arm, args.model), reference=args.reference)


def _pose_json(T: np.ndarray) -> dict:
    from lattebot.robot.geometry import matrix_to_quat

    return {
        "position_m": [round(float(v), 12) for v in T[:3, 3]],
        "quaternion_wxyz": [round(float(v), 12) for v in matrix_to_quat(T[:3, :3])],
        "matrix": [[round(float(v), 12) for v in row] for row in T],
    }


def cmd_fk(args: argparse.Namespace) -> int:
    arm = _arm(args)
    q = np.array(args.q, dtype=float)
    if not np.all(np.isfinite(q)):
        raise InputError("joint angles must be finite numbers (rad)")
    if np.any(np.abs(q) > 100.0):
        raise InputError(f"joint angles must be radians within +-100 (the limits are within +-{np.abs(arm.upper).max():.2f}); "
                         "degrees given?")
    if not arm.within_limits(q):
        bad = [n for n, v, lo, hi in zip(arm.joint_names, q, arm.lower, arm.upper) if not lo <= v <= hi]
        print(f"warning: outside joint limits: {', '.join(bad)}", file=sys.stderr)
    out = {
        "arm": args.arm,
        "model": args.model,
        "frame": args.frame,
        "joint_names": list(arm.joint_names),
        "q_rad": q.tolist(),
        **_pose_json(arm.fk(q, frame=args.frame)),
        "arm_angle_rad": float(arm.sew_angle(q)),
        "within_limits": bool(arm.within_limits(q)),
    }
    print(json.dumps(out, indent=2))
    return 0


def _margin(arm, Q: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.minimum(Q - arm.lower, arm.upper - Q).min(axis=1)


def _pose(values: Sequence[float], what: str) -> np.ndarray:
    """4x4 pose from a user's X Y Z QW QX QY QZ: finite position within 10 m, unit quaternion
    (normalised with a note if it is off by more than 1e-6, refused beyond 1 %)."""
    from lattebot.robot.geometry import pose_matrix, unit_quaternion

    v = np.array(values, dtype=float)
    if not np.all(np.isfinite(v[:3])) or np.any(np.abs(v[:3]) > MAX_POSITION):
        raise InputError(f"{what} position must be finite metres within +-{MAX_POSITION:g} m of yumi_body")
    quat, note = unit_quaternion(v[3:], f"{what} quaternion")
    if note:
        print(f"note: {note}", file=sys.stderr)
    return pose_matrix(v[:3], quat)


def cmd_ik(args: argparse.Namespace) -> int:
    from lattebot.robot.geometry import check_arm_angle

    arm = _arm(args)
    T = _pose(args.pose, "--pose")
    psi = None if args.psi is None else check_arm_angle(args.psi, "--psi (the arm angle)")
    out: dict = {"arm": args.arm, "model": args.model, "frame": args.frame, "joint_names": list(arm.joint_names)}
    if psi is not None:
        sols = arm.ik_solutions(T, psi, frame=args.frame)
        out["arm_angle_rad"] = psi
        out["solutions"] = [
            {"q_rad": q.tolist(), "residual": float(r), "near_singular": bool(s), "limit_margin_rad": float(m)}
            for q, r, s, m in zip(sols.q, sols.residual, sols.near_singular, _margin(arm, sols.q))
        ]
    else:
        feasible, best = [], None
        for a in np.deg2rad(np.arange(-180, 180, 5.0)):
            Q = arm.ik(T, a, frame=args.frame)
            if len(Q):
                feasible.append(round(float(np.rad2deg(a)), 1))
                m = _margin(arm, Q)
                k = int(np.argmax(m))
                if best is None or m[k] > best[2]:
                    best = (float(a), Q[k], float(m[k]))
        out["feasible_arm_angles_deg"] = feasible
        out["best"] = None if best is None else {
            "arm_angle_rad": best[0], "q_rad": best[1].tolist(), "limit_margin_rad": best[2]}
    print(json.dumps(out, indent=2))
    if not out.get("solutions", out.get("best")):
        where = f"at arm angle {psi:.4g} rad" if psi is not None else "at any arm angle (every 5 deg tried)"
        print(f"lattebot ik: no solution inside the joint limits {where}; try another arm angle, "
              "orientation or position (lattebot reach X Y Z shows what each arm can reach)", file=sys.stderr)
        return 2
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Kinematics demo: both arms reach a cup pose above the table, every arm angle, with a figure."""
    from tqdm import tqdm

    from lattebot import outputs
    from lattebot.report.kinematics_figure import plot_arms
    from lattebot.robot import yumi

    out_dir = outputs.output_dir(args.out)
    outputs.remove_owned(out_dir, DEMO_FILES)
    rows, shown = [], {}
    for side, y in (("left", 0.15), ("right", -0.15)):
        arm = yumi.arm(side)
        # Gripper pointing forward and level, as when holding a cup upright, 40 cm in front of the body.
        # TCP approach (z) forward along +x, fingers closing sideways: the cup stays upright.
        T = np.eye(4)
        T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
        T[:3, 3] = [0.40, y, 0.25]
        best = None
        for psi in tqdm(np.deg2rad(np.arange(-180, 180, 2.0)), desc=f"{side} arm: arm angles", unit="psi"):
            Q = arm.ik(T, psi, frame="tcp")
            for q in Q:
                margin = float(np.minimum(q - arm.lower, arm.upper - q).min())
                rows.append((side, float(np.rad2deg(psi)), margin))
                if best is None or margin > best[1]:
                    best = (q, margin, psi)
        if best is not None:
            shown[side] = best
    for side, (q, margin, psi) in shown.items():
        print(f"{side:5s} arm: best arm angle {np.rad2deg(psi):7.1f} deg, limit margin {np.rad2deg(margin):5.1f} deg, "
              f"q = {np.round(q, 3).tolist()}")
    n = {s: sum(1 for r in rows if r[0] == s) for s in ("left", "right")}
    print(f"solutions over 180 arm angles: left {n['left']}, right {n['right']}")
    path = out_dir / DEMO_FILES[0]
    with outputs.atomic_path(path) as tmp:
        plot_arms({s: v[0] for s, v in shown.items()}, tmp)
    print(f"wrote {path}")
    return 0


def _config(text: str, what: str) -> np.ndarray:
    """14 joint angles from 'home' or 14 comma- or space-separated numbers (rad)."""
    from lattebot import outputs
    from lattebot.robot import yumi

    if text.strip().lower() == "home":
        return np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
    parts = text.replace(",", " ").split()
    values = []
    for v in parts:
        try:
            values.append(float(v))
        except ValueError:
            raise InputError(f"{what} must be 'home' or 14 numbers (rad), left arm then right; "
                             f"{outputs.shown(v, 30)} is not a number") from None
    if len(values) != 14:
        raise InputError(f"{what} must be 'home' or 14 numbers (rad), left arm then right; got {len(values)}")
    q = np.array(values)
    if not np.all(np.isfinite(q)):
        raise InputError(f"{what} must be finite numbers (rad)")
    return q


def cmd_plan(args: argparse.Namespace) -> int:
    from lattebot import outputs
    from lattebot.motion.cartesian import move_to_pose
    from lattebot.motion.limits import check_speed
    from lattebot.motion.planner import plan_joint_move, verify
    from lattebot.motion.trajectory import arm_slice
    from lattebot.report.trajectory_plots import plot_arm

    if args.line and args.to is not None:
        raise InputError("give either --to CONFIG (a joint move) or --line X Y Z QW QX QY QZ (a straight-line move), "
                         "not both")
    if not args.line and args.to is None:
        raise InputError("give --to CONFIG for a joint move or --line X Y Z QW QX QY QZ for a Cartesian move")
    check_speed(args.speed)
    start = _config(args.from_, "--from")
    goal = None if args.line else _config(args.to, "--to")
    T = _pose(args.line, "--line") if args.line else None
    out = outputs.output_dir(args.out)
    outputs.remove_owned(out, PLAN_FILES)
    if T is not None:
        other = "right" if args.arm == "left" else "left"
        traj = move_to_pose(args.arm, start[arm_slice(args.arm)], T, q_other=start[arm_slice(other)],
                            speed=args.speed)
    else:
        traj = plan_joint_move(start, goal, speed=args.speed, synchronize=not args.independent)
    violations = verify(traj)
    if violations:  # the planner never returns one; if it ever did, nothing is written
        raise InputError(f"the planned move fails its own check: {violations[0]}")
    traj.to_csv(out / "trajectory.csv")
    for side in ("left", "right"):
        with outputs.atomic_path(out / f"joints_{side}.png") as tmp:
            plot_arm(traj, side, tmp)
    print(json.dumps({"duration_s": traj.duration, "samples": len(traj.t), "violations": [],
                      "files": [str(out / n) for n in PLAN_FILES]}, indent=2))
    return 0


def cmd_reach(args: argparse.Namespace) -> int:
    from lattebot.motion.workspace import reach

    out = []
    p = np.array([args.x, args.y, args.z])
    if not np.all(np.isfinite(p)) or np.any(np.abs(p) > MAX_POSITION):
        raise InputError(f"X Y Z must be finite metres within +-{MAX_POSITION:g} m of yumi_body")
    for side in ("left", "right"):
        r = reach(side, p, upright=args.upright, clearance=True)
        out.append({"arm": side, "reachable": r.reachable,
                    "blocked_by": r.blocked_by,
                    "limit_margin_deg": None if not r.reachable else round(float(np.rad2deg(r.margin)), 2),
                    "arm_angle_deg": None if r.psi is None else round(float(np.rad2deg(r.psi)), 1),
                    "yaw_deg": None if r.yaw is None else round(float(np.rad2deg(r.yaw)), 1),
                    "sigma_min": r.sigma_min, "q_rad": None if r.q is None else r.q.tolist()})
    print(json.dumps({"tcp_position_m": [args.x, args.y, args.z], "upright": args.upright, "arms": out}, indent=2))
    if not any(a["reachable"] for a in out):
        why = "; ".join(f"{a['arm']} arm: {a['blocked_by'] or 'out of reach or joint limits'}" for a in out)
        print(f"lattebot reach: no arm can put its TCP there clear of the body and the table ({why})", file=sys.stderr)
        return 2
    return 0


def cmd_workspace(args: argparse.Namespace) -> int:
    from lattebot.motion.workspace import sample_pointing_down, sample_workspace, voxel_table
    from lattebot.report.workspace_figures import plot_sections, plot_views

    from lattebot import outputs

    lo, hi = WORKSPACE_SAMPLES
    if not lo <= args.samples <= hi:
        raise InputError(f"--samples must be {lo:,} to {hi:,} configurations per arm (the cap, docs/limits.md), "
                         f"got {outputs.shown(args.samples)}")
    out = outputs.output_dir(args.out)
    outputs.remove_owned(out, WORKSPACE_FILES)
    samples = [sample_workspace(side, args.samples, progress=True) for side in ("left", "right")]
    down = {side: sample_pointing_down(side, args.samples // 4) for side in ("left", "right")}
    with outputs.atomic_path(out / "workspace.png") as tmp:
        plot_views(samples, tmp)
    with outputs.atomic_path(out / "workspace_sections.png") as tmp:
        plot_sections(down, tmp)
    table, columns = voxel_table(samples)
    with outputs.atomic_path(out / "reachability.csv") as tmp:
        np.savetxt(tmp, table, delimiter=",", header=",".join(columns), comments="",
                   fmt=["%.3f"] * 3 + ["%d"] * (len(columns) - 3))
    summary = {s.side: {"samples": len(s.positions), "pointing_down_fraction": float(s.pointing_down.mean()),
                        "tcp_extent_m": [s.positions.min(0).round(3).tolist(), s.positions.max(0).round(3).tolist()]}
               for s in samples}
    print(json.dumps({"arms": summary, "files": [str(out / n) for n in
                                                  ("workspace.png", "workspace_sections.png", "reachability.csv")]},
                     indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lattebot",
        description="An ABB YuMi that plans, proves, simulates and pours a latte.",
        epilog=FRAMES_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def arm_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--arm", choices=["left", "right"], default="right", help="which arm (default right)")
        p.add_argument("--model", choices=["abb", "urdf"], default="abb",
                       help="abb: ABB controller kinematics (default, = RobotStudio); urdf: the ROS URDF as written")
        p.add_argument("--frame", default="flange", help="flange (ABB tool0, default), tcp, or a URDF link name")
        p.add_argument("--reference", choices=["z", "y", "x"], default="z",
                       help="arm-angle reference direction in the arm base frame (RobotStudio's setting)")

    p = sub.add_parser("fk", help="forward kinematics: pose of a frame for 7 joint angles (rad)",
                       epilog=FRAMES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    arm_options(p)
    p.add_argument("q", nargs=7, type=real, metavar="Q", help="joint angles in radians, chain order")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("ik", help="inverse kinematics: every configuration for a pose and arm angle",
                       epilog=FRAMES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    arm_options(p)
    p.add_argument("--pose", nargs=7, type=real, required=True, metavar=("X", "Y", "Z", "QW", "QX", "QY", "QZ"),
                   help="target position (m) and unit quaternion (w, x, y, z) in yumi_body")
    p.add_argument("--psi", type=real, default=None,
                   help="ABB arm angle (rad). Without it, every 5 deg is tried and the best solution reported")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("plan", help="plan a jerk-limited joint move or straight-line move; CSV and plots",
                       epilog=FRAMES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--from", dest="from_", default="home", metavar="CONFIG",
                   help="start: 'home' or 14 joint angles (rad), left arm then right (default home)")
    p.add_argument("--to", metavar="CONFIG", help="goal of a joint move: 'home' or 14 joint angles (rad)")
    p.add_argument("--line", nargs=7, type=real, metavar=("X", "Y", "Z", "QW", "QX", "QY", "QZ"),
                   help="goal TCP pose of a straight-line move of --arm (m, unit quaternion) in yumi_body")
    p.add_argument("--arm", choices=["left", "right"], default="right", help="the arm for --line (default right)")
    p.add_argument("--speed", type=real, default=1.0, help="speed override 0.01..1 (default 1)")
    p.add_argument("--independent", action="store_true", help="let each arm finish on its own time")
    p.add_argument("--out", default="out/plan", help="output folder (default out/plan)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("reach", help="which arm can put its TCP at X Y Z (m, yumi_body), and how well")
    p.add_argument("x", type=real)
    p.add_argument("y", type=real)
    p.add_argument("z", type=real)
    p.add_argument("--upright", action="store_true", help="gripper pointing down (holding a cup upright)")
    p.set_defaults(func=cmd_reach)

    p = sub.add_parser("workspace", help="sample both arms' workspace; figures and a reachability table")
    p.add_argument("--samples", type=integer, default=1_000_000, help="configurations per arm (default 1e6)")
    p.add_argument("--out", default="out/workspace", help="output folder (default out/workspace)")
    p.set_defaults(func=cmd_workspace)

    from lattebot.latte import command as pour_command

    pour_command.add_parser(sub)
    from lattebot.sim import command as sim_command

    sim_command.add_parsers(sub)
    from lattebot import brew_command

    brew_command.add_parser(sub)
    from lattebot import rapid_command

    rapid_command.add_parser(sub)
    from lattebot.campaign import command as campaign_command

    campaign_command.add_parser(sub)
    from lattebot.egm import command as egm_command
    from lattebot.sim import vy_command

    egm_command.add_parser(sub)
    vy_command.add_parser(sub)
    from lattebot.view import command as view_command

    view_command.add_parser(sub)

    p = sub.add_parser("demo", help="kinematics demo: both arms hold a cup pose, over all arm angles")
    p.add_argument("--out", default="out", help="folder for the figure (default ./out)")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status: 0 done, 2 bad input (one line on stderr),
    3 a run that stopped safely (sim, brew)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        # NumPy's RuntimeWarnings (overflow in a hostile input, say) are kept back: shown after a
        # successful run, dropped when the input is refused with its one-line error.
        warnings.simplefilter("always", RuntimeWarning)
        code = _run(args)
    for w in caught:
        if not issubclass(w.category, RuntimeWarning) or code == 0:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return code


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except LattebotError as exc:
        print(f"lattebot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"lattebot {args.command}: error: the input is nested too deeply (docs/limits.md lists the caps)",
              file=sys.stderr)
        return 2
    except BrokenPipeError:  # `lattebot ik ... | head`: the reader left; nothing to report
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")
        return 0
    except OSError as exc:
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"lattebot {args.command}: error: cannot write or read{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
