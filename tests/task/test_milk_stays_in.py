"""Every move of the held pitcher keeps its milk in: a joint path along which the pour model would
pour more than a millilitre out (a wrist swinging the pitcher past its onset of flow) is refused
before anything moves, however upright its ends. (The brew poured up to 120 ml on the table on
its way to the cup this way, unseen in-process and seen over EGM.)"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st_

from lattebot.kinematic import KinematicWorld
from lattebot.robot import yumi
from lattebot.robot.frames import table_to_body
from lattebot.robot.geometry import transform
from lattebot.task.pour_plan import rot_z
from lattebot.task.recipe import BrewReport
from lattebot.task.scenario import load_scenario
from lattebot.task.skills import (MOVE_SPILL_ML, BrewState, StepFailed, check_milk_stays_in, milk_poured_on_the_way,
                                  pitcher_tilts)

SCENARIO = load_scenario()
WORLD = KinematicWorld(SCENARIO)


def _upright_right_arm() -> np.ndarray:
    """The right arm holding the pitcher upright 10 cm above its place (rad)."""
    p = SCENARIO.pitcher
    T = transform(rot_z(p.yaw), np.array([p.x, p.y, 0.10])) @ WORLD.grips.pitcher
    arm = yumi.arm("right")
    for psi in np.radians(np.arange(0, 360, 30)):
        sols = [q for q in arm.ik(table_to_body(T), psi, frame="tcp") if arm.within_limits(q)]
        if sols:
            return sols[0]
    raise AssertionError("no upright configuration")


Q_UP = _upright_right_arm()


def _path(swing_rad: float, joint: int = 4, end_turn: float = 0.0) -> np.ndarray:
    """Both arms (N, 14): the left at home, the right swinging one joint out and back (a bump), and
    turning by ``end_turn`` on it by the end."""
    s = np.linspace(0.0, 1.0, 200)
    q = np.tile(np.concatenate([yumi.HOME["left"], Q_UP]), (len(s), 1))
    q[:, 7 + joint] += swing_rad * np.sin(math.pi * s) + end_turn * s
    return q


def _state(milk_ml: float | None) -> BrewState:
    st = BrewState(SCENARIO, BrewReport(), 0.0)
    st.pitcher_milk_ml = milk_ml
    return st


def test_the_pitcher_stands_upright_at_the_path_ends():
    assert pitcher_tilts(WORLD, Q_UP)[0] < 0.01


def test_a_wrist_swing_that_tips_a_full_pitcher_is_refused():
    q = _path(1.6)
    assert pitcher_tilts(WORLD, q[:, 7:]).max() > 45.0  # the swing tips it; both ends are upright
    with pytest.raises(StepFailed, match=r"pitcher would tilt \d+ deg on the way and pour \d+ ml of its 262 ml"):
        check_milk_stays_in(WORLD, _state(262.0), q, "bringing the pitcher to the cup")


def test_a_small_swing_keeps_the_milk_in():
    q = _path(0.3)
    assert 5.0 < pitcher_tilts(WORLD, q[:, 7:]).max() < 25.0
    check_milk_stays_in(WORLD, _state(262.0), q, "a small swing")


def test_without_a_pitcher_or_milk_any_swing_goes():
    check_milk_stays_in(WORLD, _state(None), _path(1.6), "no pitcher in the hand")
    check_milk_stays_in(WORLD, _state(0.5), _path(1.6), "an empty pitcher")  # nothing above its lip


def test_the_same_swing_spills_a_fuller_pitcher_sooner():
    """A swing that a pitcher with 104 ml (after the pour) takes without spilling pours from a full one."""
    q = _path(1.4)
    tilt = pitcher_tilts(WORLD, q[:, 7:])
    assert 45.0 < tilt.max() < 60.0  # past the full pitcher's onset (33 deg), short of 104 ml's (63 deg)
    check_milk_stays_in(WORLD, _state(104.0), q, "backing away")
    with pytest.raises(StepFailed):
        check_milk_stays_in(WORLD, _state(262.0), q, "bringing the pitcher to the cup")


@settings(max_examples=40, deadline=None)
@given(st_.floats(5.0, 330.0), st_.floats(5.0, 330.0), st_.floats(0.0, 88.0))
def test_the_more_milk_the_more_a_tilt_pours(a_ml, b_ml, tilt_deg):
    lo, hi = sorted((a_ml, b_ml))
    tilts = np.full(10, tilt_deg)
    poured_lo, poured_hi = (milk_poured_on_the_way(_state(ml), tilts, 0.02) for ml in (lo, hi))
    assert poured_lo <= poured_hi + 1e-9 and poured_hi <= hi


def test_a_brief_swing_past_the_onset_spills_only_drops():
    """30 ms a few degrees past the onset pours under the tolerance: the move may go."""
    tilts = np.r_[np.full(20, 25.0), np.full(3, 36.0), np.full(20, 25.0)]
    assert 0.0 < milk_poured_on_the_way(_state(260.0), tilts, 0.01) < MOVE_SPILL_ML


def test_a_pour_that_weighs_far_short_of_its_plan_fails_the_brew():
    """Milk lost between the lift and the pour (tipped out on the way, as over EGM before the check
    above) leaves the pour short of its plan: the recipe calls it, instead of serving the latte."""
    from lattebot.kinematic import KinematicCell
    from lattebot.task.brew import RECIPE

    cell = KinematicCell(SCENARIO, WORLD)
    st = BrewState(SCENARIO, BrewReport(), cell.time())
    for name, fn in RECIPE:
        if name == "pour":
            break
        fn(cell, WORLD, st)
    assert st.pitcher_milk_ml == pytest.approx(st.milk_ml)
    cell.liquid["pitcher"] -= 120.0  # on the table, unseen by the recipe's last weighing
    with pytest.raises(StepFailed, match=r"the pour weighed \d+ ml of the \d+ ml planned"):
        dict(RECIPE)["pour"](cell, WORLD, st)
