"""A stream over a lossy link (issue 13: dropped packets are ridden through): a cycle whose row the
cell never gets (one arm's message lost) may be the one that sent a stream's last setpoint; the
sensor's later rows name that setpoint again, so the cell sees it sent and the stream ends, rather
than waiting a second and calling the link broken (what stopped brews over EGM with 3-10 % drops
in their pour)."""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.egm.cell import EgmCell, EgmCellConfig
from lattebot.egm.link import LinkConfig
from lattebot.egm.virtual import VirtualYumiProcess


@pytest.fixture(scope="module")
def lossy_cell():
    vy = VirtualYumiProcess(scenario=None, extra=["--drop", "0.1", "--seed", "3"])
    cell = EgmCell(EgmCellConfig(link=LinkConfig(port_left=0, port_right=0, wait_timeout=120.0, pause_limit=1.0)), vy.start)
    yield cell
    cell.close()
    summary = vy.stop()
    vy.cleanup()
    assert summary["dropped_out"] > 0 and summary["dropped_in"] > 0


def test_short_streams_end_over_a_link_losing_a_tenth_of_its_packets(lossy_cell):
    base = lossy_cell.measured_q()
    for i in range(20):  # each stream's last row is lost about one time in five
        stream = lossy_cell.stream()
        for k in range(10):  # 10 mrad on the left arm's first axis, there and back
            qk = base.copy()
            qk[0] += 0.01 * (k / 9 if i % 2 == 0 else 1 - k / 9)
            assert stream.send(qk, np.zeros(14), np.zeros(14)) is None
        stream.end_context()
        lossy_cell.hold(0.02)  # the stream is sent out, then the arm holds
    lossy_cell.hold(0.2)
    assert abs(lossy_cell.measured_q()[0] - base[0]) < 2e-3


def test_the_cell_measures_the_cycles_the_lossy_link_drops(lossy_cell):
    """10 % of each arm's messages lost: a cycle's row needs both, so about 19 % of the cycles."""
    lossy_cell.hold(1.0)
    assert 0.08 < lossy_cell.link_loss(1.0) < 0.35
