"""EGM streaming benchmark: a whole brew's trajectory streamed to the virtual YuMi over loopback.

Run from the repository root::

    .venv/bin/lattebot brew --no-video --out /tmp/egm_brew          # the default brew (~45 s of robot time)
    .venv/bin/python benchmarks/bench_egm.py --trajectory /tmp/egm_brew/trajectory.csv [--json PATH]
        [--drop 0.01 ...]   # any lattebot virtual-yumi fault option is passed on

Two processes, as on a real cell: ``lattebot egm`` (the sensor, ports from the OS) and
``lattebot virtual-yumi`` (the controller, 250 Hz). Measured:

- the references against the plan at the robot's clock (what the sensor sent for robot time t);
- tracking: the virtual YuMi's measured joints against the plan, raw and after removing the best
  constant lag, and, as the peer in the same run, the in-process executor (``lattebot sim``'s
  ``run.execute``) on the same trajectory and the same workcell;
- reply times (message sent -> answer's kernel arrival timestamp) and their spread, answers that
  missed their 4 ms cycle, the sensor's own processing time, and the virtual YuMi's late cycles;
- the machine's load (this is a shared 2-core machine: timing figures depend on it).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _bench_util import machine_info  # noqa: E402

import lattebot.sim  # noqa: E402,F401
from lattebot.motion.trajectory import Trajectory  # noqa: E402

LATTEBOT = [sys.executable, "-m", "lattebot.cli"]


def stream(traj_path: str, work: Path, vy_args: list[str], rt: list[str]) -> tuple[dict, dict, dict, float]:
    sensor = subprocess.Popen([*LATTEBOT, "egm", *rt, "--trajectory", traj_path, "--port-left", "0", "--port-right", "0",
                               "--quiet", "--log", str(work / "sensor"), "--wait", "60"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = sensor.stderr.readline()
    ports = re.findall(r"port (\d+)", line)
    if len(ports) != 2:
        sensor.kill()
        raise SystemExit(f"sensor did not start: {line}{sensor.stderr.read()}")
    t0 = time.perf_counter()
    vy = subprocess.run([*LATTEBOT, "virtual-yumi", *rt, "--port-left", ports[0], "--port-right", ports[1],
                         "--start", traj_path, "--idle-exit", "0.5", "--wait", "60", "--log", str(work / "vy.npz"),
                         *vy_args], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    out, err = sensor.communicate(timeout=60)
    if vy.returncode != 0:
        raise SystemExit(f"virtual-yumi failed: {vy.stderr[-2000:]}")
    report = json.loads(out)
    report["exit_status"] = sensor.returncode
    report["message"] = err.strip().splitlines()[-1] if err.strip() else ""
    return report, json.loads(vy.stdout), dict(np.load(work / "vy.npz")), wall


def plan_at(traj: Trajectory, t: np.ndarray) -> np.ndarray:
    """The plan's q (len(t), 14) at times t (s from its start; any order, repeats allowed)."""
    u, inv = np.unique(np.clip(t, 0.0, traj.duration), return_inverse=True)
    return traj.at(traj.t[0] + u).q[inv]


def plan_error(log_csv: Path, traj: Trajectory) -> float:
    """Worst |reference - plan(t)| (deg) over every streamed (not held) answer."""
    from lattebot.egm.axes import abb_deg_to_chain

    data = np.genfromtxt(log_csv, delimiter=",", skip_header=1, dtype=None, encoding=None)
    worst = 0.0
    for side, sl in (("left", slice(0, 7)), ("right", slice(7, 14))):
        rows = [r for r in data if r[0] == side and int(r[5]) == 0 and float(r[2]) <= traj.duration]
        t = np.array([float(r[2]) for r in rows])
        ref = abb_deg_to_chain(np.array([[float(v) for v in list(r)[13:20]] for r in rows]))
        plan = plan_at(traj, t)[:, sl]
        worst = max(worst, float(np.degrees(np.abs(ref - plan).max())))
    return worst


def tracking(t: np.ndarray, q: np.ndarray, traj: Trajectory, t_start: float) -> dict:
    """Measured joints against the plan over the plan's span: raw, and with the best constant lag."""
    inside = (t >= t_start) & (t <= t_start + traj.duration)
    tt, qq = t[inside] - t_start, q[inside]
    out = {}
    best = None
    for lag_cycles in range(0, 16):
        plan = plan_at(traj, tt - lag_cycles * 0.004)
        err = np.degrees(np.abs(qq - plan))
        rms = float(np.sqrt(np.mean(err**2)))
        if lag_cycles == 0:
            out.update(raw_rms_deg=rms, raw_max_deg=float(err.max()))
        if best is None or rms < best[1]:
            best = (lag_cycles, rms, float(err.max()))
    out.update(best_lag_ms=4.0 * best[0], lag_removed_rms_deg=best[1], lag_removed_max_deg=best[2])
    return out


def in_process(traj: Trajectory) -> dict:
    from lattebot.sim import run, scene

    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    t0 = time.perf_counter()
    res = run.execute(cell, traj, run.RunConfig(stop_on_contact=False), start="teleport")
    wall = time.perf_counter() - t0
    inside = res.t - res.t[0] <= traj.duration
    out = tracking(res.t[inside] - res.t[0], res.q[inside], traj, 0.0)
    out["wall_s"] = wall
    out["completed"] = res.completed
    return out


def figure(path: str, log: dict, traj: Trajectory, t_start: float, title: str) -> None:
    """Reply-time histogram, and the joint that moves fastest: plan, reference and measured."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lattebot.motion.trajectory import joint_names
    from lattebot.report.trajectory_plots import save_figure

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    r = log["reply_s"]
    ok = r[r >= 0] * 1e3
    ok = ok[np.isfinite(ok)]
    a.hist(ok, bins=np.linspace(0, max(4.5, float(ok.max()) if len(ok) else 4.5), 90), color="tab:blue")
    a.axvline(4.0, color="tab:red", lw=1, label="4 ms cycle")
    a.set_yscale("log")
    a.set_xlabel("reply time (ms): message sent -> answer arrived")
    a.set_ylabel("messages")
    a.set_title(title, fontsize=9)
    a.legend()
    j = int(np.argmax(np.abs(traj.qd).max(axis=0)))
    k = int(np.argmax(np.abs(traj.qd[:, j])))
    tc = traj.t[k] - traj.t[0]
    t = log["t"] - t_start
    sel = (t > tc - 0.25) & (t < tc + 0.25)
    tt = np.linspace(max(0.0, tc - 0.25), min(traj.duration, tc + 0.25), 400)
    b.plot(tt, np.degrees(plan_at(traj, tt)[:, j]), color="k", lw=1, label="plan")
    b.plot(t[sel], np.degrees(log["r"][sel, j]), ".", ms=3, color="tab:orange", label="reference received")
    b.plot(t[sel], np.degrees(log["q"][sel, j]), color="tab:blue", lw=1.5, label="measured")
    b.set_xlabel("robot time (s)")
    b.set_ylabel(f"{joint_names()[j]} (deg)")
    b.set_title(f"the fastest moment of the brew ({np.degrees(abs(traj.qd[k, j])):.0f} deg/s)", fontsize=9)
    b.legend(fontsize=8)
    save_figure(fig, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trajectory", default="/tmp/egm_brew/trajectory.csv")
    ap.add_argument("--json", help="write the figures here too")
    ap.add_argument("--figure", help="write a PNG: reply-time histogram and the fastest joint's tracking")
    ap.add_argument("--fifo", type=int, metavar="PRIORITY",
                    help="run both ends with real-time scheduling (their --realtime PRIORITY, SCHED_FIFO), as an "
                         "EGM sensor on a shared machine would be run; needs root or CAP_SYS_NICE")
    args, vy_args = ap.parse_known_args()
    traj = Trajectory.from_csv(args.trajectory)
    machine_before = machine_info()
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        rt = ["--realtime", str(args.fifo)] if args.fifo else []
        report, vy, log, wall = stream(args.trajectory, work, vy_args, rt)
        ref_err = plan_error(work / "sensor" / "egm_log.csv", traj)
    # The sensor's robot time 0 is the controller clock of the start message: the first cycle at
    # which both arms had reported, i.e. the virtual YuMi's first reply arrives one cycle later.
    r = log["r"]
    first = int(np.flatnonzero(~np.isnan(r[:, 7]))[0])  # the right arm's message started the stream
    t_start = float(log["t"][first - 1]) if first > 0 else 0.0
    egm_track = tracking(log["t"], log["q"], traj, t_start)
    peer = in_process(traj)
    figures = {
        "trajectory": args.trajectory, "trajectory_s": traj.duration, "fault_options": vy_args,
        "scheduling": f"SCHED_FIFO {args.fifo}" if args.fifo else "default (SCHED_OTHER, nice 0)",
        "sensor_exit_status": report["exit_status"], "sensor_phase": report["phase"], "sensor_reason": report["reason"],
        "references_vs_plan_max_deg": ref_err,
        "tracking_egm": egm_track, "tracking_in_process": peer,
        "tracking_rms_ratio_egm_over_in_process": egm_track["raw_rms_deg"] / peer["raw_rms_deg"],
        "lag_removed_rms_ratio_egm_over_in_process": egm_track["lag_removed_rms_deg"] / peer["lag_removed_rms_deg"],
        "virtual_yumi": vy, "sensor": {k: report[k] for k in ("reply_processing_us", "largest_gap_between_messages_ms",
                                                             "stale_or_duplicate_messages", "clamped_references")},
        "wall_s_streaming": wall,
        "machine_before": machine_before, "machine_after": machine_info(),
    }
    if args.figure:
        figure(args.figure, log, traj, t_start, f"{figures['scheduling']}, faults: {' '.join(vy_args) or 'none'}")
    text = json.dumps(figures, indent=2)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(text)
    rm = vy["reply_ms"]
    print(f"scheduling: {figures['scheduling']}")
    print(f"streamed {traj.duration:.1f} s: sensor {report['phase']} (exit {report['exit_status']}); "
          f"references vs plan max {ref_err:.2e} deg")
    print(f"tracking vs plan: EGM rms {egm_track['raw_rms_deg']:.3f} deg (max {egm_track['raw_max_deg']:.3f}), "
          f"lag {egm_track['best_lag_ms']:.0f} ms removed rms {egm_track['lag_removed_rms_deg']:.3f}; in-process rms "
          f"{peer['raw_rms_deg']:.3f} deg (max {peer['raw_max_deg']:.3f}); ratio "
          f"{figures['tracking_rms_ratio_egm_over_in_process']:.0f}x raw, "
          f"{figures['lag_removed_rms_ratio_egm_over_in_process']:.0f}x with each one's lag removed")
    print(f"reply ms: median {rm['median']:.3f}, p1 {rm['p1']:.3f}, p99 {rm['p99']:.3f}, p99.9 {rm['p99.9']:.3f}, "
          f"max {rm['max']:.2f}; missed their 4 ms cycle: {vy['replies_missing_their_cycle']} of "
          f"{vy['messages_expecting_a_reply']} ({100 * vy['missed_fraction']:.2f} %); virtual YuMi late cycles "
          f"{vy['cycles_started_late']}, longest cycle {vy['longest_cycle_ms']:.1f} ms")
    print(f"load average before {machine_before['loadavg_1_5_15']}, after {figures['machine_after']['loadavg_1_5_15']} "
          f"on {machine_before['cpu_count']} cores")


if __name__ == "__main__":
    main()
