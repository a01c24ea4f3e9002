"""Every move of the held pitcher keeps its milk in: a joint path whose wrist swings the pitcher
past the pour model's onset of flow is refused before anything moves, however upright its ends.
(The brew over EGM once poured 120 ml on the table on its way to the cup this way.)"""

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
from lattebot.task.skills import (BrewState, StepFailed, check_milk_stays_in, milk_tilt_bound, pitcher_tilts)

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
    with pytest.raises(StepFailed, match=r"pitcher would tilt \d+ deg on the way, past the 29 deg"):
        check_milk_stays_in(WORLD, _state(262.0), q, "bringing the pitcher to the cup")


def test_a_small_swing_keeps_the_milk_in():
    q = _path(0.3)
    assert 5.0 < pitcher_tilts(WORLD, q[:, 7:]).max() < 25.0
    check_milk_stays_in(WORLD, _state(262.0), q, "a small swing")


def test_without_a_pitcher_or_milk_any_swing_goes():
    check_milk_stays_in(WORLD, _state(None), _path(1.6), "no pitcher in the hand")
    check_milk_stays_in(WORLD, _state(0.5), _path(1.6), "an empty pitcher")  # nothing above its lip


def test_after_the_pour_a_move_may_start_as_tilted_as_the_pour_ended():
    """Backing away from the cup starts at the pour's last tilt, steeper than the stop tilt of the
    milk left: the move may go no steeper than that end (plus a degree)."""
    q = _path(0.0, joint=4, end_turn=1.2)  # from upright to steeply tilted, monotonically
    tilt = pitcher_tilts(WORLD, q[:, 7:])
    assert tilt[-1] > 40.0
    check_milk_stays_in(WORLD, _state(104.0), q[::-1].copy(), "backing away")
    over = q[::-1].copy()
    over[:, 11] += 1.0 * np.sin(np.linspace(0.0, math.pi, len(over)))  # a bump beyond the start's tilt
    assert pitcher_tilts(WORLD, over[:, 7:]).max() > max(tilt[-1] + 1.0, milk_tilt_bound(_state(104.0), (0.0, 0.0)))
    with pytest.raises(StepFailed):
        check_milk_stays_in(WORLD, _state(104.0), over, "backing away, swinging")


@settings(max_examples=40, deadline=None)
@given(st_.floats(5.0, 330.0), st_.floats(5.0, 330.0))
def test_the_more_milk_the_less_tilt_is_allowed(a_ml, b_ml):
    lo, hi = sorted((a_ml, b_ml))
    assert milk_tilt_bound(_state(hi), (0.0, 0.0)) <= milk_tilt_bound(_state(lo), (0.0, 0.0)) + 1e-9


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
