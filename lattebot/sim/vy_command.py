"""``lattebot virtual-yumi``: the MuJoCo workcell playing a YuMi controller over EGM on loopback.

    lattebot virtual-yumi [--scenario FILE.toml] [--start out/brew/trajectory.csv] [--port-left 6511] [--port-right 6512]
                          [--drop 0.01] [--stall-at 2.0] [--reorder 0.01] [--duplicate 0.01]
                          [--motors-off-at 5.0] [--report vy.json]

It sends EgmRobot for both arms at 250 Hz to the sensor (``lattebot egm``) and follows the answers
(timing model: lattebot/sim/virtual_yumi.py and docs/egm.md). With --rws-port it also serves the
SmartGrippers' RAPID variables over Robot Web Services (lattebot/sim/virtual_rws.py), the way the
RAPID modules of ``lattebot egm --write-rapid`` expose them on a real YuMi; with --camera-port, the
overhead RGB-D camera as a frame source (lattebot/sim/virtual_camera.py). With --scenario it is
that brew scenario's workcell (props, faults), and with --rws-port its espresso machine on the
controller's I/O and the milk poured whenever the pitcher tilts (lattebot/sim/virtual_devices.py):
what `lattebot brew --cell egm --virtual` starts. It listens and sends on loopback only
unless --bind names another interface. It ends after --duration s of robot time, or --idle-exit s
after the sensor's last answer, or on Ctrl-C, and prints a JSON summary (reply times, missed cycles,
faults injected, largest joint step against the velocity limit).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import lattebot.sim  # noqa: F401  (MUJOCO_GL default before MuJoCo loads)


def cmd_virtual_yumi(args: argparse.Namespace) -> int:
    import threading

    from lattebot.sim import scene
    from lattebot.sim.virtual_yumi import Faults, VirtualYumi, VirtualYumiConfig

    from lattebot.outputs import output_file

    if args.report:
        output_file(args.report, "--report", (".json",))
    if args.log:
        output_file(args.log, "--log", (".npz",))
    for name in ("rws_port", "camera_port"):
        port = getattr(args, name)
        if port is not None and not 0 <= port <= 65535:
            from lattebot.errors import InputError

            raise InputError(f"--{name.replace('_', '-')} must be 0..65535 (0: any free port), got {port}")
    faults = Faults(args.drop, args.reorder, args.duplicate, args.stall_at, args.stall_ms / 1e3, args.motors_off_at,
                    args.stuck_at, args.cut_at, args.garbage_at, args.seed)
    config = VirtualYumiConfig(args.sensor, args.port_left, args.port_right, args.bind, delay_cycles=args.delay_cycles,
                               filter_hz=args.filter_hz, duration=args.duration, idle_exit=args.idle_exit,
                               wait_exit=args.wait, faults=faults,
                               **({} if args.collision_limit is None else {"collision_limit": args.collision_limit or None}))
    if args.bind not in ("127.0.0.1", "localhost", "::1"):
        print(f"warning: serving on {args.bind}, not only loopback", file=sys.stderr)
    start_q = None
    if args.start:
        from lattebot.motion.trajectory import Trajectory

        start_q = Trajectory.from_csv(args.start).q[0]
    cell, devices = _workcell(args.scenario)
    snapshot = camera = None
    if args.camera_port is not None:
        from lattebot.sim.virtual_camera import CameraServer, StateSnapshot

        snapshot = StateSnapshot(cell)
        camera = _serve(lambda: CameraServer(cell, snapshot, args.bind, args.camera_port), "--camera-port",
                        args.camera_port)
    from lattebot.egm.realtime import use_fifo

    # After the camera's process (it renders: it must not run real-time), before the RWS threads:
    # they share the interpreter lock and the variables' lock with the 4 ms loop, and one preempted
    # at ordinary priority while holding either held the loop up for tens of milliseconds.
    use_fifo(args.realtime)
    variables = rws = None
    if args.rws_port is not None:
        from lattebot.sim.virtual_rws import RapidVariables, RwsServer

        variables = RapidVariables()
        rws = _serve(lambda: RwsServer(variables, args.bind, args.rws_port), "--rws-port", args.rws_port)
        devices = _devices(cell, variables, args.scenario)
    vy = VirtualYumi(cell, config, start_q, variables, snapshot, devices)
    print(f"virtual YuMi: EgmRobot at 250 Hz to {args.sensor}:{args.port_left} (left) and :{args.port_right} "
          f"(right)" + (f"; RWS (grippers) at {rws.url}" if rws else "")
          + (f"; overhead camera at {camera.url}" if camera else ""), file=sys.stderr, flush=True)
    stop = threading.Event()
    try:
        result = vy.run(stop)
    except KeyboardInterrupt:
        stop.set()
        return 0
    finally:
        if rws is not None:
            rws.close()
        if camera is not None:
            camera.close()
    summary = result.summary()
    pour = next((d for d in devices if hasattr(d, "executed")), None)
    executed = pour.executed() if pour is not None else None
    if args.scenario:
        summary["world"] = {  # what only the simulated world knows, for the brew's report
            "cup_position": [round(float(v), 5) for v in cell.body_position("cup")[:2]],
            "poured_ml": executed["poured_ml"] if executed else 0.0,
            "spilled_ml": executed["spilled_ml"] if executed else 0.0,
            "after_pour_ml": executed["after_pour_ml"] if executed else 0.0,
            "cup_ml": float(cell.liquid_ml["cup"]), "espresso_shots": sum(getattr(d, "shots", 0) for d in devices)}
    text = json.dumps(summary, indent=2)
    from lattebot.outputs import make_dir, write_bytes, write_text

    if args.report:
        make_dir(Path(args.report).parent, "--report")
        write_text(args.report, text)
    if args.log:
        import io

        import numpy as np

        buf = io.BytesIO()
        pour_arrays = {f"pour_{k}": v for k, v in (executed or {}).items() if isinstance(v, np.ndarray)}
        np.savez_compressed(buf, t=result.t, q=result.q, y=result.y, r=result.r, reply_s=result.reply_s, **pour_arrays)
        make_dir(Path(args.log).parent, "--log")
        write_bytes(args.log, buf.getvalue())
    print(text)
    return 0


def _workcell(scenario_path: str | None):  # type: ignore[no-untyped-def]
    """The workcell: the scenario's (as the in-process brew builds it, faults included) or the bare one."""
    from lattebot.sim import scene

    if scenario_path is None:
        return scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse")), []
    from lattebot.sim.brew import inject_faults, scene_config
    from lattebot.task.scenario import load_scenario

    sc = load_scenario(scenario_path)
    cell = scene.Workcell.build(scene_config(sc))
    inject_faults(cell, sc.faults)
    return cell, []


def _devices(cell, variables, scenario_path: str | None) -> list:  # type: ignore[no-untyped-def]
    """With RWS: the espresso machine on the controller's I/O and, in a scenario's workcell, the milk."""
    from lattebot.sim.virtual_devices import EspressoIO, WorldPour
    from lattebot.sim.world import workcell_grips
    from lattebot.task import recipe
    from lattebot.task.pour import POUR_STATION

    devices: list = [EspressoIO(cell, variables, recipe.ESPRESSO_FLOW_ML_S)]
    if scenario_path is not None:
        g = workcell_grips(cell)
        devices.append(WorldPour(cell, (g.cup, g.pitcher), POUR_STATION.frame_yaw))
    return devices


def _serve(make, what: str, port: int):  # type: ignore[no-untyped-def]
    from lattebot.errors import InputError

    try:
        return make()
    except OSError as exc:
        raise InputError(f"cannot serve {what} {port}: {exc.strerror or exc}; pick another port (0: any free)") from None


def _prob(text: str) -> float:
    from lattebot.arguments import real

    v = real(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"a probability must be 0..1 (0.01 = 1 %), got {text}")
    return v


def add_parser(sub: argparse._SubParsersAction) -> None:
    from lattebot.arguments import integer, real

    p = sub.add_parser("virtual-yumi", help="the MuJoCo workcell as an EGM robot controller on loopback",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sensor", default="127.0.0.1", help="the EGM sensor's address (default loopback)")
    p.add_argument("--port-left", type=integer, default=6511, help="sensor's port for the left arm (default 6511)")
    p.add_argument("--port-right", type=integer, default=6512, help="sensor's port for the right arm (default 6512)")
    p.add_argument("--bind", default="127.0.0.1", help="local interface to send from (default loopback)")
    p.add_argument("--scenario", metavar="FILE.toml",
                   help="build the workcell of this brew scenario (cup, pitcher, machine, faults); with --rws-port "
                        "also the espresso machine on the controller's I/O and the milk's pour")
    p.add_argument("--start", help="trajectory CSV whose first sample the arms start at (default: the ready pose)")
    p.add_argument("--duration", type=real, help="stop after this many seconds of robot time")
    p.add_argument("--idle-exit", type=real, default=1.0, help="stop this many s after the sensor's last answer")
    p.add_argument("--wait", type=real, help="stop if the sensor never answers within this many s")
    p.add_argument("--delay-cycles", type=integer, default=1, help="reference delay line, cycles of 4 ms (default 1)")
    p.add_argument("--filter-hz", type=real, default=20.0, help="reference low-pass cutoff, Hz (default 20)")
    p.add_argument("--collision-limit", type=real, metavar="N",
                   help="motion supervision: a robot contact above this force (N) stops the arms and ends EGM "
                        "(default: the in-process cell's unexpected-contact limit, 15 N; 0: off)")
    g = p.add_argument_group("faults (robot times in s)")
    g.add_argument("--drop", type=_prob, default=0.0, help="probability each packet is lost, each way")
    g.add_argument("--reorder", type=_prob, default=0.0, help="probability a message goes out after the next one")
    g.add_argument("--duplicate", type=_prob, default=0.0, help="probability a message is sent twice")
    g.add_argument("--stall-at", type=real, help="stop sending for --stall-ms from this robot time")
    g.add_argument("--stall-ms", type=real, default=20.0, help="stall length (ms, default 20)")
    g.add_argument("--motors-off-at", type=real, help="motors off (brakes) at this robot time")
    g.add_argument("--stuck-at", type=real, help="arms stop following the references (motors on) at this time")
    g.add_argument("--cut-at", type=real, help="stop sending for good at this robot time (a lost link)")
    g.add_argument("--garbage-at", type=real, help="send one malformed packet per arm at this robot time")
    g.add_argument("--seed", type=integer, default=0, help="random seed of the packet faults")
    p.add_argument("--rws-port", type=integer, metavar="PORT",
                   help="also serve the grippers over RWS on this port of --bind (0: any free port, printed)")
    p.add_argument("--camera-port", type=integer, metavar="PORT",
                   help="also serve the overhead RGB-D camera (GET /camera/overhead, an .npz) on this port")
    p.add_argument("--realtime", type=integer, metavar="PRIORITY",
                   help="run with real-time scheduling (SCHED_FIFO, 1..99); needs root or CAP_SYS_NICE")
    p.add_argument("--report", help="write the JSON summary here too")
    p.add_argument("--log", help="write per-cycle arrays (t, q, y, r, reply_s) to this .npz")
    p.set_defaults(func=cmd_virtual_yumi)
