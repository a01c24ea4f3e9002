"""The shipped fault scenarios in the MuJoCo workcell, through the recipe's first steps: a biased
F/T sensor is calibrated out and the cup still weighs right; a slippery cup is still grasped, lifted
and weighed (or regrasped), never served by luck."""

import pytest

from lattebot.sim.brew import Brew
from lattebot.task import scenario
from lattebot.task.brew import RECIPE, run_step
from lattebot.task.skills import BrewState

SCENARIOS = scenario.default_scenario_path().parent


def _through(name: str, upto: str):
    sc = scenario.load_scenario(SCENARIOS / name)
    b = Brew(sc)
    st = BrewState(sc, b.report, b.robot.time())
    b.state = st
    for step, fn in RECIPE:
        run_step(b.robot, b.world, st, step, fn)
        if step == upto:
            break
    return b, st


def test_a_biased_sensor_is_calibrated_out_and_the_cup_weighs_right():
    b, st = _through("fault_ft_bias.toml", "grasp cup")
    bias = 0.05 * (0.215 + 0.385) * 9.81  # the scenario's 5 % of the full load, along each sensor's z
    for side in ("left", "right"):
        assert st.ft_bias[side][2] == pytest.approx(bias, abs=0.03)
    assert sum(e.kind == "fault detected" and "F/T sensor" in e.detail for e in st.report.events) == 2
    grasped = st.results["grasp cup"]
    assert grasped.mass_kg == pytest.approx(grasped.expected_kg, rel=0.03)
    assert b.cell.body_position("cup")[2] > 0.05  # really up in the gripper


def test_a_slippery_cup_is_grasped_lifted_and_weighed():
    b, st = _through("fault_slippery.toml", "grasp cup")
    grasped = st.results["grasp cup"]
    assert abs(grasped.mass_kg - grasped.expected_kg) <= 0.06 * grasped.expected_kg
    assert b.cell.body_position("cup")[2] > 0.05
    # every failed attempt is reported with its reason
    assert all("failed" in e.detail for e in st.report.events if e.kind == "regrasp" and "attempt" in e.detail)


def test_the_mujoco_cell_and_world_are_a_cell_and_a_world_and_the_world_holds_beliefs():
    import numpy as np

    from lattebot.task.cell import Cell
    from lattebot.task.world import World

    sc = scenario.load_scenario()
    b = Brew(sc)
    assert isinstance(b.robot, Cell) and isinstance(b.world, World)
    # The planner checks paths against where it believes the cup is, not where the simulation has it.
    q = b.robot.measured_q()[None, :]
    assert b.world.path_clear(q, b.robot.gripper_opening(), frozenset()) is None
    T = np.eye(4)
    T[:3, 3] = b.world.site("serving_spot")
    b.world.place("cup", T)
    assert np.allclose(b.world.poses["cup"], T) and b.cell.body_position("cup")[0] == pytest.approx(sc.cup.x)
