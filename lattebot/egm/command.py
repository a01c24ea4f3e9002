"""``lattebot egm``: stream a planned trajectory to a YuMi (or ``lattebot virtual-yumi``) over EGM.

    lattebot egm --trajectory out/brew/trajectory.csv [--bind 127.0.0.1] [--port-left 6511]
                 [--port-right 6512] [--log DIR]
    lattebot egm --trajectory out/brew/trajectory.csv --write-rapid DIR --sensor-address 192.168.125.50

Exit status: 0 the trajectory was streamed and its last setpoint held; 3 a safe stop (lost link,
motors off, EGM stopped, lagging feedback, malformed message: the last commanded position is held
and the reason printed); 2 refused before any motion (bad trajectory, robot not at the start,
motors off, EGM not running, no robot within --wait).
"""

from __future__ import annotations

import argparse
import json
import sys


def cmd_egm(args: argparse.Namespace) -> int:
    from lattebot.egm.streamer import StreamConfig, Streamer, TrajectorySource, refuse_trajectory
    from lattebot.errors import InputError
    from lattebot.motion.trajectory import Trajectory

    from lattebot.outputs import output_dir

    # Output folders are checked before anything else happens.
    if args.write_rapid:
        output_dir(args.write_rapid, "--write-rapid")
    if args.log:
        output_dir(args.log, "--log")
    traj = Trajectory.from_csv(args.trajectory)
    refuse_trajectory(traj)
    if args.write_rapid:
        from lattebot.egm.rapid import write_rapid

        paths = write_rapid(args.write_rapid, args.sensor_address, {"left": args.port_left, "right": args.port_right},
                            traj)
        print("wrote " + ", ".join(str(p) for p in paths))
        return 0
    from lattebot.egm.sensor import EgmSensorServer, SensorConfig

    from lattebot.egm.realtime import use_fifo

    use_fifo(args.realtime)
    if args.link_timeout > 0.1:
        raise InputError("--link-timeout may be at most 0.1 s (100 ms without a message is a lost link)")
    config = StreamConfig(lag_bound_deg=args.lag_bound, hold_s=args.hold)
    server = EgmSensorServer(Streamer(TrajectorySource(traj), config),
                             SensorConfig(args.bind, args.port_left, args.port_right, args.link_timeout, args.wait),
                             log_dir=args.log)
    print(f"EGM sensor on {args.bind}: left arm port {server.ports['left']}, right arm port {server.ports['right']}; "
          f"waiting for both arms (up to {args.wait:g} s)", file=sys.stderr, flush=True)
    bar = None

    def progress(t: float) -> None:
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=round(traj.duration, 2), unit="s", desc="streaming", file=sys.stderr,
                       bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s of robot time")
        bar.n = round(min(t, traj.duration), 2)
        bar.refresh()

    try:
        report = server.run(progress=None if args.quiet else progress)
    except KeyboardInterrupt:
        report = server.report()
        report["phase"], report["reason"] = "stopped", "interrupted (Ctrl-C)"
    finally:
        if bar is not None:
            bar.close()
    print(json.dumps(report, indent=2))
    phase, reason = report["phase"], report["reason"]
    if phase == "done":
        print(f"streamed {traj.duration:.2f} s to both arms and held the last setpoint", file=sys.stderr)
        return 0
    if phase == "refused":
        print(f"lattebot egm: refused, nothing was commanded: {reason}", file=sys.stderr)
        return 2
    print(f"lattebot egm: safe stop, holding the last commanded position: {reason}", file=sys.stderr)
    return 3


def add_parser(sub: argparse._SubParsersAction) -> None:
    from lattebot.arguments import integer, real

    p = sub.add_parser(
        "egm", help="stream a trajectory to a YuMi over EGM (the sensor side; UDP, 250 Hz, joint mode)",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trajectory", required=True, help="trajectory CSV (lattebot plan/brew; rad, chain order)")
    p.add_argument("--bind", default="127.0.0.1", help="interface address to listen on (default loopback)")
    p.add_argument("--port-left", type=integer, default=6511, help="left arm's UDP port (default 6511; 0: any free)")
    p.add_argument("--port-right", type=integer, default=6512, help="right arm's UDP port (default 6512; 0: any free)")
    p.add_argument("--log", help="folder for egm_log.csv (every message and answer, degrees) and report.json")
    p.add_argument("--wait", type=real, default=30.0, help="seconds to wait for both arms (default 30)")
    p.add_argument("--link-timeout", type=real, default=0.1, help="seconds without a message = lost link (default 0.1)")
    p.add_argument("--lag-bound", type=real, default=2.0,
                   help="safe stop when the feedback is further than this (deg) from every reference of the "
                        "last 100 ms (default 2)")
    p.add_argument("--hold", type=real, default=0.5, help="seconds to hold the last setpoint at the end (default 0.5)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--realtime", type=integer, metavar="PRIORITY",
                   help="run with real-time scheduling (SCHED_FIFO, 1..99); needs root or CAP_SYS_NICE")
    p.add_argument("--write-rapid", metavar="DIR",
                   help="instead of streaming: write the controller's RAPID modules (EGM_L.mod, EGM_R.mod) and "
                        "UdpUc devices (SIO_egm.cfg) for this trajectory into DIR")
    p.add_argument("--sensor-address", default="192.168.125.50",
                   help="with --write-rapid: this computer's address as the controller sees it")
    p.set_defaults(func=cmd_egm)
