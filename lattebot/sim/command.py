"""``lattebot scene`` and ``lattebot sim`` subcommands (wired into lattebot/cli.py).

    lattebot scene --out scene.xml                       # the generated MJCF, for MuJoCo's viewer
    lattebot sim --trajectory trajectory.csv --video out.mp4 [--camera front --camera overhead]

``sim`` replays a planned trajectory (the CSV of lattebot.motion) in the workcell at 250 Hz setpoints
and 1 kHz physics, prints a JSON report (tracking error, stop reason, unexpected contacts, F/T
extremes) and exits 0 when the run completed, 3 when it stopped (unexpected contact, instability).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from pathlib import Path

import lattebot.sim  # noqa: F401  (MUJOCO_GL default before MuJoCo loads)
from lattebot.arguments import integer, real


def _config(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from lattebot.sim import scene

    return scene.SceneConfig(model=args.model, visual_meshes=args.meshes, shadows=args.shadows)


#: Video frame limits (docs/limits.md): pixels per camera and frames per second.
VIDEO_WIDTH = (64, 1280)
VIDEO_HEIGHT = (64, 960)
VIDEO_FPS = (1, 60)


def cmd_scene(args: argparse.Namespace) -> int:
    from lattebot import outputs
    from lattebot.sim import scene

    out = outputs.output_file(args.out, "scene --out", suffixes=(".xml", ".mjcf"))
    xml = scene.build_mjcf(_config(args))
    outputs.write_text(out, xml)
    print(f"wrote {out} ({len(xml)} bytes); open it with `python -m mujoco.viewer --mjcf {out}`")
    return 0


def _check_sim_args(args: argparse.Namespace) -> None:
    from lattebot import outputs
    from lattebot.errors import InputError

    for name, value, (lo, hi) in (("--width", args.width, VIDEO_WIDTH), ("--height", args.height, VIDEO_HEIGHT),
                                  ("--fps", args.fps, VIDEO_FPS)):
        if not lo <= value <= hi:
            raise InputError(f"{name} must be {lo} to {hi}, got {outputs.shown(value)}")
    if not (math.isfinite(args.contact_limit) and 0 < args.contact_limit <= 1e6):
        raise InputError(f"--contact-limit must be a force above 0 and at most 1e6 N, got {outputs.shown(args.contact_limit)}")
    if args.video is not None:
        outputs.output_file(args.video, "--video", suffixes=(".mp4",))
    if args.report is not None:
        outputs.output_file(args.report, "--report", suffixes=(".json",))
    if args.video is not None and args.report is not None and \
            os.path.abspath(args.video) == os.path.abspath(args.report):
        raise InputError("--video and --report name the same file")


#: Every how many setpoints (250 Hz) the motion is checked against the body, as the planner does
#: (20 ms); for trajectories over 60 s the stride grows so that at most MAX_BODY_SAMPLES distinct
#: configurations are checked (the body check costs a few ms each).
BODY_CHECK_STRIDE = 5
MAX_BODY_SAMPLES = 3000


def _check_poses(traj, rate: float) -> None:  # type: ignore[no-untyped-def]
    """Refuse, before anything moves, a trajectory that starts or ends with the arms inside each
    other, the table or the body, or that passes an arm through the body on the way.

    Arm-arm and table pairs use the planner's clearance model at contact (what ``lattebot plan``
    refuses); during the motion the workcell's own contacts stop the run (exit 3). The workcell
    ignores the torso for distal links (its convex hull would swallow the ready pose), so the body is
    checked here all along the motion; and because the planner's convex body parts over-fill the
    concave torso, a body overlap they find is confirmed on the torso mesh itself."""
    import numpy as np

    from lattebot.errors import InputError
    from lattebot.motion.collision import CollisionModel

    cm = CollisionModel()
    last = len(traj.t) - 1
    for label, k in (("starts", 0), ("ends", last)):
        q = traj.q[k:k + 1]
        hits = sorted((float(v[0]), p) for p, v in cm.distances(q).items() if v[0] < 0.0)
        for depth, pair in hits:
            if pair.endswith("/ yumi_body") and not _inside_body(cm, q[0], pair.split(" / ")[0]):
                continue
            raise InputError(f"the trajectory {label} in collision (t={traj.t[k]:.3f} s): {pair} overlap by "
                             f"{-depth * 1000:.1f} mm; give a pose clear of the body, the table and the other arm")
    sp = traj.sample(rate) if len(traj.t) > 1 else traj  # the setpoints as the servos get them
    stride = max(BODY_CHECK_STRIDE, -(-len(sp.t) // MAX_BODY_SAMPLES))
    idx = np.unique(np.append(np.arange(0, len(sp.t), stride), len(sp.t) - 1))
    # Holds repeat one configuration: check each distinct one once.
    _, first = np.unique(np.round(sp.q[idx], 9), axis=0, return_index=True)
    idx = idx[np.sort(first)]
    body = {p: v for p, v in cm.distances(sp.q[idx]).items() if p.endswith("/ yumi_body")}
    flagged = sorted({(int(i), p) for p, v in body.items() for i in np.flatnonzero(v < 0.0)})
    for i, pair in flagged[:MAX_BODY_CONFIRMATIONS]:
        k = int(idx[i])
        if _inside_body(cm, sp.q[k], pair.split(" / ")[0]):
            raise InputError(f"the trajectory passes {pair.split(' / ')[0]} through yumi_body at t={sp.t[k]:.3f} s; "
                             "plan the move with lattebot plan, which keeps the arms clear of the body")


#: At most this many body overlaps of the planner's model are confirmed on the mesh per run.
MAX_BODY_CONFIRMATIONS = 400


def _inside_body(cm, q14, link: str) -> bool:  # type: ignore[no-untyped-def]
    """Whether any surface point of ``link`` (ABB link 4..7 or gripper_<s>) at q14 lies inside the
    torso's collision mesh (ray-crossing parity)."""
    import numpy as np

    from lattebot.motion.trajectory import arm_slice
    from lattebot.robot import yumi
    from lattebot.robot.description import load_description
    from lattebot.robot.mesh import load_stl_triangles

    side = "left" if link.endswith("_l") else "right"
    frame, pts = next((f, p) for n, f, p in cm.surfaces[side] if n == link)
    T = yumi.arm(side).fk(q14[arm_slice(side)], frame=frame)
    world = pts @ T[:3, :3].T + T[:3, 3]
    tri = load_stl_triangles(load_description().links["yumi_body"].collision_mesh)
    d = np.array([0.8, 0.5, 0.3]) / np.linalg.norm([0.8, 0.5, 0.3])  # a direction no face is parallel to
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    h = np.cross(d, e2)
    a = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(a) > 1e-12
    v0, e1, e2, h, a = v0[ok], e1[ok], e2[ok], h[ok], a[ok]
    s = world[:, None, :] - v0[None]
    u = np.einsum("nij,ij->ni", s, h) / a
    qv = np.cross(s, e1[None])
    v = (qv @ d) / a
    t = np.einsum("ij,nij->ni", e2, qv) / a
    crossings = ((u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)).sum(axis=1)
    return bool(np.any(crossings % 2 == 1))


def cmd_sim(args: argparse.Namespace) -> int:
    from lattebot import outputs
    from lattebot.motion.trajectory import Trajectory
    from lattebot.sim import render, run, scene

    _check_sim_args(args)
    traj = Trajectory.from_csv(args.trajectory)
    config = run.RunConfig(contact_limit=args.contact_limit)
    run.check_trajectory(traj, config.limit_tolerance)
    run.check_commanded(traj.sample(config.rate) if len(traj.t) > 1 else traj, config.rate, config.limit_tolerance)
    _check_poses(traj, config.rate)
    for path in (args.video, args.report):  # a failed run leaves no old video or report behind
        if path is not None:
            outputs.remove_owned(Path(path).parent, [Path(path).name])
    cell = scene.Workcell.build(_config(args))
    with contextlib.ExitStack() as stack:
        writer = None
        if args.video:
            tmp = stack.enter_context(outputs.atomic_path(args.video))
            writer = render.VideoWriter(cell, tmp, tuple(args.camera or ["front", "overhead"]),
                                        args.width, args.height, args.fps, shadows=args.shadows)
            stack.callback(writer.close)  # runs before the rename: the video is complete first
        result = run.execute(cell, traj, config, on_setpoint=writer)
    report = result.summary()
    report["ft_max_force_N"] = {s: float(abs(result.ft_force[:, i]).max()) for i, s in enumerate(("left", "right"))}
    if writer is not None:
        report["video"] = str(args.video)
        report["video_frames"] = writer.frames
    if args.report:
        outputs.write_text(args.report, json.dumps(report, indent=2))
    print(json.dumps(report, indent=2))
    if not result.completed:
        print(f"stopped: {result.stop_reason}", file=sys.stderr)
        return 3
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=["abb", "urdf"], default="abb",
                   help="kinematic model of the simulated arms (default abb, what the planner uses)")
    p.add_argument("--meshes", choices=["fine", "coarse"], default="fine", help="visual meshes")
    p.add_argument("--shadows", action="store_true",
                   help="render shadows (about 4x slower per frame with software GL; off by default)")


def add_parsers(subparsers) -> None:  # type: ignore[no-untyped-def]
    """Add ``scene`` and ``sim`` to the lattebot CLI's subparsers."""
    p = subparsers.add_parser("scene", help="write the generated MuJoCo workcell (MJCF)")
    p.add_argument("--out", required=True, help="output .xml file (replaced atomically)")
    _common(p)
    p.set_defaults(func=cmd_scene)

    p = subparsers.add_parser("sim", help="replay a trajectory CSV in the MuJoCo workcell")
    p.add_argument("--trajectory", required=True, help="trajectory CSV (lattebot.motion format)")
    p.add_argument("--video", help="write an MP4 of the run here")
    p.add_argument("--camera", action="append", choices=["front", "overhead"],
                   help="camera(s) for the video, side by side (default: front and overhead)")
    p.add_argument("--width", type=integer, default=640, help="video width per camera, 64..1280 px (default 640)")
    p.add_argument("--height", type=integer, default=480, help="video height, 64..960 px (default 480)")
    p.add_argument("--fps", type=integer, default=25, help="video frames per second, 1..60 (default 25)")
    p.add_argument("--contact-limit", type=real, default=15.0,
                   help="unexpected-contact normal force that stops the arms (N)")
    p.add_argument("--report", help="also write the JSON report to this .json file (checked before the run)")
    _common(p)
    p.set_defaults(func=cmd_sim)


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry for testing: ``python -m lattebot.sim.command sim ...``."""
    from lattebot.errors import LattebotError

    parser = argparse.ArgumentParser(prog="lattebot")
    add_parsers(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except LattebotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
