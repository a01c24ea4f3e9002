"""A held vessel pushed into the espresso machine is a clash of the planning world.

A campaign of random cup places found the held cup pressed into the machine's housing with 10-60 N
while it was carried under the spout: the planning world only looked at contacts of robot bodies,
so a vessel in the gripper could go anywhere. These tests hold the cup in the left gripper at the
waiting pose under the spout, and 4 cm further in, inside the housing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lattebot.motion.ik_select import ik_near
from lattebot.robot.frames import table_to_body
from lattebot.robot.geometry import transform
from lattebot.sim.brew import Brew
from lattebot.task import scenario
from lattebot.task.pour_plan import rot_z
from lattebot.task.skills import PREFERRED_PSI
from lattebot.task.steps import SPOUT_GAP, SPOUT_OFFSET

CLOSED_ON_THE_HANDLE = 0.01  # m per finger: more than an empty grip


@pytest.fixture(scope="module")
def brew() -> Brew:
    return Brew(scenario.load_scenario())


def _holding_the_cup_at(b: Brew, x_further: float) -> np.ndarray:
    """Joints (1, 14) of the ready pose with the left arm holding the cup under the spout, pushed
    ``x_further`` (m) towards the machine; the arm itself clear of everything."""
    world = b.world
    spout, g = world.site("espresso_spout"), world.cup_geometry
    origin = np.array([spout[0] - SPOUT_OFFSET + x_further, spout[1], spout[2] - SPOUT_GAP - g.height])
    T = table_to_body(transform(rot_z(math.pi), origin) @ world.grips.cup)
    ready = b.robot.measured_q()
    open_fingers = b.robot.gripper_opening()

    def with_arm(q_arm: np.ndarray) -> np.ndarray:
        q = ready.copy()
        q[:7] = q_arm
        return q[None, :]

    # the cup still on the table where the world believes it: only the arm is checked here
    q_arm = ik_near("left", T, ready[:7], PREFERRED_PSI["left"],
                    lambda qa: world.path_clear(with_arm(qa), open_fingers, frozenset()) is None)
    assert q_arm is not None, "no clear arm configuration holds the cup there"
    return with_arm(q_arm)


def _fingers_closed(b: Brew) -> np.ndarray:
    fingers = np.array(b.robot.gripper_opening(), dtype=float)
    fingers[0] = CLOSED_ON_THE_HANDLE
    return fingers


def test_the_cup_held_under_the_spout_is_clear(brew: Brew) -> None:
    q = _holding_the_cup_at(brew, 0.0)
    assert brew.world.path_clear(q, _fingers_closed(brew), frozenset({"left"})) is None


def test_the_cup_held_inside_the_machine_housing_is_a_clash_naming_the_cup(brew: Brew) -> None:
    q = _holding_the_cup_at(brew, 0.04)
    clash = brew.world.path_clear(q, _fingers_closed(brew), frozenset({"left"}))
    assert clash is not None and (clash.robot, clash.other) == ("cup", "espresso_machine")
    # the same arm with an empty gripper touches nothing: it is the held cup that clashes
    assert brew.world.path_clear(q, brew.robot.gripper_opening(), frozenset()) is None
