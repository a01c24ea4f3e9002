"""The SmartGrippers over Robot Web Services: abb-robot-client's RWS client (digest auth, RAPID
variables) against the virtual YuMi's RWS, the fingers moving in the MuJoCo workcell."""

from __future__ import annotations

import socket
import threading

import pytest
from egm_helpers import cell  # noqa: F401 (fixture)
from abb_robot_client.rws import ABBException

from lattebot.egm.rws_gripper import RwsGripper
from lattebot.errors import InputError
from lattebot.sim.virtual_rws import RapidVariables, RwsServer
from lattebot.sim.virtual_yumi import VirtualYumi, VirtualYumiConfig


@pytest.fixture()
def rws(cell):  # type: ignore[no-untyped-def]
    cell.reset()
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # where the EGM messages go, unread
    sink.bind(("127.0.0.1", 0))
    port = sink.getsockname()[1]
    variables = RapidVariables()
    server = RwsServer(variables)
    stop = threading.Event()
    vy = VirtualYumi(cell, VirtualYumiConfig(port_left=port, port_right=port, idle_exit=1e9), variables=variables)
    thread = threading.Thread(target=vy.run, args=(stop,), daemon=True)
    thread.start()
    yield server, cell
    stop.set()
    thread.join(5)
    server.close()
    sink.close()


def test_move_and_grip_through_rws(rws):
    server, cell = rws
    left, right = RwsGripper(server.url, "left"), RwsGripper(server.url, "right")
    start = right.position_mm()
    assert left.move_to(12.0) == pytest.approx(12.0, abs=0.3)
    assert 2e3 * cell.gripper_opening()[0] == pytest.approx(12.0, abs=0.3)
    assert right.position_mm() == pytest.approx(start, abs=0.1)  # the other arm's gripper did not move
    assert left.grip_in(10.0) < 1.0  # nothing between the fingers: they close
    assert left.move_to(30.0) == pytest.approx(30.0, abs=0.3)


def test_rws_refuses_what_a_controller_would(rws):
    server, _ = rws
    with pytest.raises(Exception, match="401"):
        RwsGripper(server.url, "left", password="wrong").position_mm()
    g = RwsGripper(server.url, "left")
    with pytest.raises(ABBException):
        g.rws.get_rapid_variable_num("EGM_L/no_such_variable", "T_ROB_L")
    with pytest.raises(ABBException, match="written by the controller"):
        g.rws.set_rapid_variable_num("EGM_L/lb_grip_pos", 3.0, "T_ROB_L")
    with pytest.raises(InputError):
        g.move_to(60.0)
    with pytest.raises(InputError):
        g.grip_in(25.0)
