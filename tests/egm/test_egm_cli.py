"""``lattebot egm`` and ``lattebot virtual-yumi`` as commands: exit codes, one-line errors, the RAPID
modules, and each command against the other end over loopback."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading

import numpy as np
import pytest
from egm_helpers import cell, host_stalled, traj  # noqa: F401 (fixtures)

from lattebot.cli import main
from lattebot.egm.sensor import EgmSensorServer, SensorConfig
from lattebot.egm.streamer import StreamConfig, Streamer, TrajectorySource
from lattebot.sim.virtual_yumi import Faults, VirtualYumi, VirtualYumiConfig


@pytest.fixture(scope="module")
def csv(tmp_path_factory, traj):  # type: ignore[no-untyped-def]
    return str(traj.to_csv(tmp_path_factory.mktemp("egm") / "trajectory.csv"))


def test_malformed_trajectory_is_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n")
    assert main(["egm", "--trajectory", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "header must be" in err[0]


def test_trajectory_past_a_joint_limit_is_refused(tmp_path, traj, capsys):
    from lattebot.motion.limits import default_limits
    from lattebot.motion.trajectory import Trajectory

    q = traj.q.copy()
    q[10:, 0] = default_limits().upper[0] + 0.05
    path = Trajectory(traj.t, q, traj.qd, traj.qdd, traj.gripper).to_csv(tmp_path / "far.csv")
    assert main(["egm", "--trajectory", str(path), "--port-left", "0", "--port-right", "0"]) == 2
    assert "refused before start" in capsys.readouterr().err


def test_bad_realtime_priority_is_a_one_line_error(csv, capsys):
    assert main(["egm", "--trajectory", csv, "--realtime", "0"]) == 2
    assert "priority must be 1..99" in capsys.readouterr().err


def test_no_robot_within_wait(csv, capsys):
    assert main(["egm", "--trajectory", csv, "--port-left", "0", "--port-right", "0", "--wait", "0.3",
                 "--quiet"]) == 2
    assert "no EgmRobot message from the left and right arm" in capsys.readouterr().err


def test_write_rapid(tmp_path, csv, traj):
    assert main(["egm", "--trajectory", csv, "--write-rapid", str(tmp_path), "--sensor-address", "10.0.0.5"]) == 0
    left = (tmp_path / "EGM_L.mod").read_text()
    for word in ("EGMSetupUC ROB_L", "\\Joint", "EGMActJoint", "\\J7:=egm_cond", "EGMRunJoint", "\\SampleRate:=4"):
        assert word in left
    # the start jointtarget: ABB axes 1-6 in robax, axis 7 in eax_a, degrees
    deg = np.degrees(traj.q[0, :7])
    robax = ",".join(f"{v:.4f}" for v in deg[[0, 1, 3, 4, 5, 6]])
    assert f"[[{robax}],[{deg[2]:.4f},9E9" in left
    assert "EGMSetupUC ROB_R" in (tmp_path / "EGM_R.mod").read_text()
    sio = (tmp_path / "SIO_egm.cfg").read_text()
    assert '"UDPUC"' in sio and "10.0.0.5" in sio and "6511" in sio and "6512" in sio


@pytest.mark.parametrize("faults, code, says", [(Faults(), 0, "held the last setpoint"),
                                               (Faults(cut_at=0.3), 3, "safe stop")])
def test_egm_command_against_the_virtual_yumi(cell, traj, csv, tmp_path, faults, code, says):
    for _ in range(3):
        proc, out, err, result = _egm_against_vy(cell, traj, csv, tmp_path, faults)
        if not host_stalled(err, result, faults):
            break
    assert proc.returncode == code, err
    assert says in err
    report = json.loads(out)
    assert report["phase"] == ("done" if code == 0 else "stopped")
    log = (tmp_path / "log" / "egm_log.csv").read_text().splitlines()
    assert log[0].startswith("side,robot_seqno,robot_time_s") and len(log) > 100


def _egm_against_vy(cell, traj, csv, tmp_path, faults):  # type: ignore[no-untyped-def]
    proc = subprocess.Popen([sys.executable, "-m", "lattebot.cli", "egm", "--trajectory", csv, "--port-left", "0",
                             "--port-right", "0", "--quiet", "--hold", "0.1", "--wait", "20", "--log",
                             str(tmp_path / "log")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        ports = [int(p) for p in re.findall(r"port (\d+)", line)]
        assert len(ports) == 2, line
        cell.reset()
        result = VirtualYumi(cell, VirtualYumiConfig(port_left=ports[0], port_right=ports[1], idle_exit=0.25,
                                                     wait_exit=10, duration=traj.duration + 2, faults=faults),
                             traj.q[0]).run()
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    return proc, out, err, result


def test_virtual_yumi_command_against_the_sensor(traj, tmp_path):
    start = str(traj.to_csv(tmp_path / "t.csv"))
    for _ in range(3):
        report, proc = _sensor_against_vy_command(traj, start)
        assert proc.returncode == 0, proc.stderr
        summary = json.loads(proc.stdout)
        held_up = summary["longest_cycle_ms"] > 80 and "no EgmRobot message" in (report["reason"] or "")
        if not held_up:  # the shared host, not the protocol: once more
            break
    assert summary["references_received"] > 0 and summary["references_outside_limits"] == 0
    assert report["phase"] == "done", report["reason"]


def _sensor_against_vy_command(traj, start):  # type: ignore[no-untyped-def]
    server = EgmSensorServer(Streamer(TrajectorySource(traj), StreamConfig(hold_s=0.1)),
                             SensorConfig(port_left=0, port_right=0, wait_timeout=30))
    out: dict = {}
    thread = threading.Thread(target=lambda: out.update(report=server.run()), daemon=True)
    thread.start()
    proc = subprocess.run([sys.executable, "-m", "lattebot.cli", "virtual-yumi", "--port-left",
                           str(server.ports["left"]), "--port-right", str(server.ports["right"]), "--start",
                           start, "--idle-exit", "0.25", "--wait", "30", "--drop", "0.01"],
                          capture_output=True, text=True, timeout=60)
    thread.join(10)
    return out["report"], proc
