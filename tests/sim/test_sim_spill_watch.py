"""Milk leaves a tipped pitcher whenever it tips, not only in a pour: outside the pour stream the
workcell's spill watch pours it onto the table by the pour model, so a move that tips the pitcher
shows up as spilled milk in the report instead of going unseen."""

import math

import mujoco
import numpy as np
import pytest

from lattebot.sim import scene
from lattebot.sim.milk_transfer import PourPlant, SpillWatch


def _tipped(tilt_deg: float):
    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse", pitcher_milk_ml=260.0))
    j = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_JOINT, "pitcher_free")
    qa = cell.model.jnt_qposadr[j]
    h = math.radians(tilt_deg) / 2  # a turn about the table's x axis
    cell.data.qpos[qa + 2] += 0.05
    cell.data.qpos[qa + 3:qa + 7] = [math.cos(h), math.sin(h), 0.0, 0.0]
    mujoco.mj_forward(cell.model, cell.data)
    plant = PourPlant(cell, (np.eye(4), np.eye(4)), 250.0)
    return cell, plant, SpillWatch(cell, plant, 250.0)


def test_a_pitcher_tipped_past_its_onset_spills_and_gets_lighter():
    cell, _, watch = _tipped(70.0)
    for _ in range(25):
        watch(None)
    assert watch.first is not None and watch.first[1] == pytest.approx(70.0, abs=0.5)
    assert 5.0 < watch.spilled_ml < 260.0  # 0.1 s at a steep tilt: a good part of it
    assert cell.liquid_ml["pitcher"] == pytest.approx(260.0 - watch.spilled_ml)


@pytest.mark.parametrize("tilt_deg", [0.0, 15.0, 30.0])
def test_a_pitcher_below_its_onset_keeps_its_milk(tilt_deg):
    cell, _, watch = _tipped(tilt_deg)  # 260 ml start flowing at about 33 deg
    for _ in range(25):
        watch(None)
    assert watch.spilled_ml == 0.0 and watch.first is None and cell.liquid_ml["pitcher"] == 260.0


def test_during_a_pour_the_pour_plant_moves_the_milk_not_the_watch():
    cell, plant, watch = _tipped(70.0)
    plant.pouring = True
    watch(None)
    assert watch.spilled_ml == 0.0


def _tilt_to(cell, tilt_deg: float) -> None:
    j = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_JOINT, "pitcher_free")
    qa = cell.model.jnt_qposadr[j]
    h = math.radians(tilt_deg) / 2
    cell.data.qpos[qa + 3:qa + 7] = [math.cos(h), math.sin(h), 0.0, 0.0]
    mujoco.mj_forward(cell.model, cell.data)


def test_the_virtual_yumis_world_pours_a_second_tip_too():
    """The virtual YuMi records one pour per job (the latte's input), but milk a later tip pours
    still leaves the pitcher and counts in its totals."""
    from lattebot.sim.virtual_devices import WorldPour

    cell, _, _ = _tipped(70.0)
    world = WorldPour(cell, (np.eye(4), np.eye(4)), math.pi)
    t = 0.0
    for tilt, seconds in ((70.0, 0.1), (0.0, 2.5), (70.0, 0.1)):
        _tilt_to(cell, tilt)
        for _ in range(int(seconds * 250)):
            world.cycle(t)
            t += 0.004
    ex = world.executed()
    assert world.finished and ex["after_pour_ml"] > 5.0
    assert len(ex["t"]) == 25  # the record is the first tip only
    assert ex["poured_ml"] == pytest.approx(float(np.sum(ex["flow"])) * 0.004 + ex["after_pour_ml"])
    assert ex["spilled_ml"] + (ex["cup_ml"] - world.cup.espresso_ml) == pytest.approx(ex["poured_ml"], rel=1e-6)
