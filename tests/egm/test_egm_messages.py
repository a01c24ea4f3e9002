"""EGM messages: the wire layout (ABB axes, degrees), round trips, malformed input, and that
abb-robot-client's own EGM client understands the virtual YuMi's messages and we understand its."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from abb_robot_client._egm_protobuf import egm_pb2

from lattebot.egm import messages as m
from lattebot.egm.axes import abb_deg_to_chain, chain_to_abb_deg

# Chain order is ABB axes 1, 2, 7, 3, 4, 5, 6.
Q_CHAIN = np.radians([10.0, -20.0, 70.0, 30.0, 40.0, 50.0, 60.0])


def _state(**kw) -> m.RobotState:  # type: ignore[no-untyped-def]
    base = dict(seqno=7, tm_ms=28, clock=12.345678, q=Q_CHAIN, q_planned=Q_CHAIN + 0.01, motors_on=True,
                egm_running=True, rapid_running=True, wrench=np.arange(6.0))
    base.update(kw)
    return m.RobotState(**base)


def test_wire_layout_is_abb_axes_in_degrees():
    raw = egm_pb2.EgmRobot.FromString(m.encode_robot(_state()))
    assert list(raw.feedBack.joints.joints) == pytest.approx([10, -20, 30, 40, 50, 60])
    assert list(raw.feedBack.externalJoints.joints) == pytest.approx([70])
    assert raw.feedBack.time.sec == 12 and raw.feedBack.time.usec == 345678
    assert raw.motorState.state == egm_pb2.EgmMotorState.MOTORS_ON
    assert raw.mciState.state == egm_pb2.EgmMCIState.MCI_RUNNING
    assert list(raw.measuredForce.force) == [0, 1, 2, 3, 4, 5]


def test_axes_round_trip():
    q = np.random.default_rng(1).uniform(-3, 3, (5, 7))
    assert np.allclose(abb_deg_to_chain(chain_to_abb_deg(q)), q, atol=1e-15)


def test_robot_message_round_trip():
    st = m.decode_robot(m.encode_robot(_state()))
    assert st.seqno == 7 and st.tm_ms == 28 and st.clock == pytest.approx(12.345678, abs=1e-9)
    assert np.allclose(st.q, Q_CHAIN, atol=1e-12) and np.allclose(st.q_planned, Q_CHAIN + 0.01, atol=1e-12)
    assert st.motors_on and st.egm_running and st.rapid_running
    off = m.decode_robot(m.encode_robot(_state(motors_on=False, egm_running=False)))
    assert not off.motors_on and not off.egm_running


def test_reference_round_trip_and_type():
    ref = m.Reference(3, 99, Q_CHAIN, Q_CHAIN * 0.5)
    buf = m.encode_reference(ref)
    raw = egm_pb2.EgmSensor.FromString(buf)
    assert raw.header.mtype == egm_pb2.EgmHeader.MSGTYPE_CORRECTION
    back = m.decode_reference(buf)
    assert back.seqno == 3 and np.allclose(back.q, Q_CHAIN, atol=1e-12) and np.allclose(back.qd, Q_CHAIN * 0.5)


@pytest.mark.parametrize("buf", [b"\x0a\xff\xff\x01", b"\xff" * 10, b""])
def test_malformed_bytes_are_refused(buf):
    with pytest.raises(m.MalformedMessage):
        m.decode_robot(buf)


def test_incomplete_messages_are_refused():
    raw = egm_pb2.EgmRobot.FromString(m.encode_robot(_state()))
    del raw.feedBack.externalJoints.joints[:]  # no axis 7
    with pytest.raises(m.MalformedMessage, match="external"):
        m.decode_robot(raw.SerializeToString())
    raw = egm_pb2.EgmRobot.FromString(m.encode_robot(_state()))
    raw.feedBack.joints.joints[2] = float("nan")
    with pytest.raises(m.MalformedMessage, match="finite"):
        m.decode_robot(raw.SerializeToString())
    raw = egm_pb2.EgmRobot.FromString(m.encode_robot(_state()))
    raw.feedBack.ClearField("time")
    with pytest.raises(m.MalformedMessage, match="clock"):
        m.decode_robot(raw.SerializeToString())


def test_abb_robot_client_egm_interoperates():
    from abb_robot_client.egm import EGM

    client = EGM(port=0)  # the library's sensor-side client
    try:
        port = client.socket.getsockname()[1]
        robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        robot.bind(("127.0.0.1", 0))
        robot.settimeout(2.0)
        robot.sendto(m.encode_robot(_state()), ("127.0.0.1", port))
        ok, state = client.receive_from_robot(timeout=2.0)
        assert ok and state.motors_on and state.rapid_running
        assert np.allclose(state.joint_angles, [10, -20, 30, 40, 50, 60])
        assert np.allclose(state.external_axes, [70])
        deg = chain_to_abb_deg(Q_CHAIN + 0.1)
        assert client.send_to_robot(deg[:6], external_joints=deg[6:])
        ref = m.decode_reference(robot.recvfrom(65536)[0])
        assert np.allclose(ref.q, Q_CHAIN + 0.1, atol=1e-12)
        robot.close()
    finally:
        client.close()


def test_the_egm_package_does_not_load_mujoco():
    import subprocess
    import sys

    code = ("import sys, lattebot.egm.command, lattebot.egm.sensor, lattebot.egm.streamer, lattebot.egm.rapid; "
            "assert 'mujoco' not in sys.modules, 'mujoco loaded'")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).returncode == 0
