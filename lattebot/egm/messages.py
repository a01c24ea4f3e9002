"""EGM messages as plain value types, encoded with the protobuf classes of ``abb-robot-client``.

``EgmRobot`` (controller -> sensor, one per arm per 4 ms cycle) becomes :class:`RobotState`;
:class:`Reference` becomes ``EgmSensor`` (sensor -> controller). Joints are 7 per arm in lattebot's
chain order and radians here; on the wire they are ABB axes 1-6 in ``joints`` and axis 7 in
``externalJoints[0]``, in degrees (:mod:`lattebot.egm.axes`). The wrench is ``measuredForce.force``:
Fx, Fy, Fz (N), Tx, Ty, Tz (N m) in the flange frame (ABB tool0).

The schema is ABB's ``egm.proto`` (RobotWare 6) as compiled into ``abb_robot_client._egm_protobuf``;
lattebot does not carry a copy of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from abb_robot_client._egm_protobuf import egm_pb2
from google.protobuf.message import DecodeError

from lattebot.egm.axes import abb_deg_to_chain, chain_to_abb_deg
from lattebot.errors import LattebotError

MOTORS_ON = egm_pb2.EgmMotorState.MOTORS_ON
MOTORS_OFF = egm_pb2.EgmMotorState.MOTORS_OFF
MCI_RUNNING = egm_pb2.EgmMCIState.MCI_RUNNING
MCI_STOPPED = egm_pb2.EgmMCIState.MCI_STOPPED
RAPID_RUNNING = egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
RAPID_STOPPED = egm_pb2.EgmRapidCtrlExecState.RAPID_STOPPED


class MalformedMessage(LattebotError):
    """Bytes that are not a complete, sane EGM message for a 7-axis YuMi arm."""


@dataclass(frozen=True)
class RobotState:
    """One ``EgmRobot``: header sequence number and time (ms), the controller's clock (s), measured
    and planned joints (7,) rad in chain order, motor / EGM (MCI) / RAPID state, and the measured
    wrench (6,) N, N m in the flange frame (None when absent)."""

    seqno: int
    tm_ms: int
    clock: float
    q: np.ndarray
    q_planned: np.ndarray | None
    motors_on: bool
    egm_running: bool
    rapid_running: bool
    wrench: np.ndarray | None = None


@dataclass(frozen=True)
class Reference:
    """One ``EgmSensor``: sequence number, sensor time (ms), joint reference (7,) rad and optional
    speed reference (7,) rad/s, chain order."""

    seqno: int
    tm_ms: int
    q: np.ndarray
    qd: np.ndarray | None = None


def _joints7(joints, external, what: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    if len(joints.joints) != 6 or len(external.joints) < 1:
        raise MalformedMessage(f"{what}: expected 6 joints and 1 external joint (axis 7), got "
                               f"{len(joints.joints)} and {len(external.joints)}")
    deg = np.array([*joints.joints, external.joints[0]], dtype=float)
    if not np.all(np.isfinite(deg)):
        raise MalformedMessage(f"{what}: joint values are not finite")
    return abb_deg_to_chain(deg)


def decode_robot(buf: bytes) -> RobotState:
    """Parse an ``EgmRobot``; raises :class:`MalformedMessage` on anything incomplete or insane."""
    msg = egm_pb2.EgmRobot()
    try:
        msg.ParseFromString(buf)
    except (DecodeError, ValueError) as exc:
        raise MalformedMessage(f"not an EgmRobot message ({len(buf)} bytes): {exc}") from None
    if not msg.HasField("header") or not msg.HasField("feedBack"):
        raise MalformedMessage("EgmRobot without header or feedback")
    fb = msg.feedBack
    if not fb.HasField("time"):
        raise MalformedMessage("EgmRobot feedback without the controller's clock (feedBack.time)")
    q = _joints7(fb.joints, fb.externalJoints, "feedback")
    planned = None
    if msg.HasField("planned") and len(msg.planned.joints.joints):
        planned = _joints7(msg.planned.joints, msg.planned.externalJoints, "planned")
    wrench = None
    if msg.HasField("measuredForce") and len(msg.measuredForce.force) >= 6:
        wrench = np.array(msg.measuredForce.force[:6], dtype=float)
    return RobotState(
        seqno=int(msg.header.seqno), tm_ms=int(msg.header.tm),
        clock=fb.time.sec + 1e-6 * fb.time.usec,
        q=q, q_planned=planned,
        motors_on=msg.HasField("motorState") and msg.motorState.state == MOTORS_ON,
        egm_running=msg.HasField("mciState") and msg.mciState.state == MCI_RUNNING,
        rapid_running=msg.HasField("rapidExecState") and msg.rapidExecState.state == RAPID_RUNNING,
        wrench=wrench)


def _set_joints(joints, external, q_chain: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    deg = chain_to_abb_deg(q_chain)
    joints.joints.extend(float(v) for v in deg[:6])
    external.joints.append(float(deg[6]))


def encode_robot(state: RobotState) -> bytes:
    """Serialise a :class:`RobotState` as the controller does (the virtual YuMi's side)."""
    msg = egm_pb2.EgmRobot()
    msg.header.seqno = state.seqno
    msg.header.tm = state.tm_ms
    msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
    sec = int(state.clock)
    usec = int(round((state.clock - sec) * 1e6))
    if usec >= 1_000_000:
        sec, usec = sec + 1, usec - 1_000_000
    _set_joints(msg.feedBack.joints, msg.feedBack.externalJoints, state.q)
    msg.feedBack.time.sec, msg.feedBack.time.usec = sec, usec
    if state.q_planned is not None:
        _set_joints(msg.planned.joints, msg.planned.externalJoints, state.q_planned)
        msg.planned.time.sec, msg.planned.time.usec = sec, usec
    msg.motorState.state = MOTORS_ON if state.motors_on else MOTORS_OFF
    msg.mciState.state = MCI_RUNNING if state.egm_running else MCI_STOPPED
    msg.rapidExecState.state = RAPID_RUNNING if state.rapid_running else RAPID_STOPPED
    if state.wrench is not None:
        # fcActive: ABB force control is not running; the values are the wrist sensor's reading.
        msg.measuredForce.fcActive = False
        msg.measuredForce.force.extend(float(v) for v in state.wrench)
    return msg.SerializeToString()


def encode_reference(ref: Reference) -> bytes:
    """Serialise a joint :class:`Reference` as an ``EgmSensor`` (MSGTYPE_CORRECTION)."""
    msg = egm_pb2.EgmSensor()
    msg.header.seqno = ref.seqno
    msg.header.tm = ref.tm_ms
    msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_CORRECTION
    _set_joints(msg.planned.joints, msg.planned.externalJoints, ref.q)
    if ref.qd is not None:
        _set_joints(msg.speedRef.joints, msg.speedRef.externalJoints, ref.qd)
    return msg.SerializeToString()


def decode_reference(buf: bytes) -> Reference:
    """Parse an ``EgmSensor`` joint reference (the virtual YuMi's side)."""
    msg = egm_pb2.EgmSensor()
    try:
        msg.ParseFromString(buf)
    except (DecodeError, ValueError) as exc:
        raise MalformedMessage(f"not an EgmSensor message ({len(buf)} bytes): {exc}") from None
    if not msg.HasField("planned"):
        raise MalformedMessage("EgmSensor without a planned joint reference")
    q = _joints7(msg.planned.joints, msg.planned.externalJoints, "reference")
    qd = None
    if msg.HasField("speedRef") and len(msg.speedRef.joints.joints):
        qd = _joints7(msg.speedRef.joints, msg.speedRef.externalJoints, "speed reference")
    return Reference(int(msg.header.seqno), int(msg.header.tm), q, qd)
