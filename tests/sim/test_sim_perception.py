"""Cup localisation from the overhead RGB-D render (skipped when no offscreen GL backend exists)."""

import lattebot.sim  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)

import numpy as np
import pytest

from lattebot.motion.joint_move import move_to_config
from lattebot.sim import perception, render, scene

ok, why = render.rendering_available()
pytestmark = pytest.mark.skipif(not ok, reason=why)


@pytest.fixture(scope="module")
def cell():
    return scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))


def test_cup_placed_in_advance_is_found_within_5_mm(cell):
    cell.reset()
    det = perception.locate_cup_in_cell(cell)
    truth = cell.body_position("cup")
    assert np.hypot(*(det.position[:2] - truth[:2])) < 0.005
    assert det.radius == pytest.approx(cell.config.cup_geometry.rim_outer_radius, abs=0.003)


def test_cup_placed_at_random_is_found_within_5_mm(cell):
    rng = np.random.default_rng(7)
    cell.reset()
    errs = []
    with render.Camera(cell, "overhead", 640, 480) as cam:
        for _ in range(8):
            cell.place("cup", perception.random_cup_placement(rng, cell))
            det = perception.locate_cup_in_cell(cell, cam)
            errs.append(np.hypot(*(det.position[:2] - cell.body_position("cup")[:2])))
    assert max(errs) < 0.005, errs


def test_no_cup_in_view_is_an_error(cell):
    cell.reset()
    cell.place("cup", scene.Placement(0.60, -0.38))
    cell.data.qpos[cell.model.jnt_qposadr[cell.model.joint("cup_free").id] + 2] = -5.0  # under the floor
    import mujoco

    mujoco.mj_forward(cell.model, cell.data)
    with pytest.raises(perception.NotFoundError):
        perception.locate_cup_in_cell(cell)
    cell.reset()


def test_still_and_video_are_written(cell, tmp_path):
    import imageio.v3 as iio

    from lattebot.sim import grasp, run

    cell.reset()
    png = render.still(cell, tmp_path / "still.png", "front", 640, 480)
    assert iio.imread(png).shape == (480, 640, 3)
    q1 = scene.ready_qpos14()
    q1[7] += 0.5
    writer = render.VideoWriter(cell, tmp_path / "run.mp4", ("front",), 640, 480, fps=10)
    r = run.execute(cell, move_to_config(cell.arm_q(), q1, speed=0.5, gripper=np.array([0.02, 0.02])), on_setpoint=writer)
    writer.close()
    assert r.completed and writer.frames >= 3
    import imageio.v2 as iio2

    with iio2.get_reader(str(tmp_path / "run.mp4")) as rd:
        first = rd.get_data(0)
    assert first.shape == (480, 640, 3)


def _hold_cup_at(cell, T):
    import mujoco

    adr = cell.model.jnt_qposadr[cell.model.joint("cup_free").id]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, T[:3, :3].flatten())
    cell.data.qpos[adr:adr + 3] = T[:3, 3]
    cell.data.qpos[adr + 3:adr + 7] = quat
    mujoco.mj_forward(cell.model, cell.data)


# the last: slid 6 mm down in the fingers as well (measured 5 mm in a brew, where a 4 mm band around
# the grip's rim height saw no rim at all and the pour went on the plan)
@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (-0.006, 0.0, 0.0), (0.003, -0.004, 0.0), (0.002, 0.0, -0.006)])
def test_a_held_tilted_cup_is_found_where_it_sits_against_its_expected_pose(cell, offset):
    from lattebot.robot.geometry import rot, transform

    cell.reset()
    # held out for a pour: 15 cm above the table, tilted 12 deg, handle towards the robot
    expected = transform(rot(np.array([1.0, 0.0, 0.0]), np.deg2rad(12.0)) @ rot(np.array([0.0, 0.0, 1.0]), np.pi),
                         np.array([0.40, 0.05, 0.09]))
    _hold_cup_at(cell, expected @ transform(np.eye(3), np.array(offset)))
    det = perception.locate_held_cup(cell, expected)
    assert np.hypot(*(det.offset - np.array(offset[:2]))) < 0.0015
    assert abs(det.rim_height_error - offset[2]) < 0.0015
    cell.reset()


# turned in the fingers about the expected frame's x or y through the cup's bottom, as well as slid
# (a brew's cup: 0.5-0.8 deg, which put the milk's surface centre 0.5-0.7 mm further off than the rim's)
@pytest.mark.parametrize("turn", [((0.0, 1.0, 0.0), 0.8), ((1.0, 0.0, 0.0), -1.0), ((1.0, 1.0, 0.0), 1.5)])
def test_a_held_cup_turned_in_the_fingers_shows_its_lean_in_the_rims_slope(cell, turn):
    from lattebot.robot.geometry import rot, transform

    cell.reset()
    expected = transform(rot(np.array([1.0, 0.0, 0.0]), np.deg2rad(12.0)) @ rot(np.array([0.0, 0.0, 1.0]), np.pi),
                         np.array([0.40, 0.05, 0.09]))
    axis, deg = turn
    R = rot(np.array(axis) / np.linalg.norm(axis), np.deg2rad(deg))
    offset = np.array([-0.004, 0.001, -0.0015])
    _hold_cup_at(cell, expected @ transform(R, offset))
    det = perception.locate_held_cup(cell, expected)
    g = cell.config.cup_geometry
    # the rim's plane is normal to the cup's axis: slope = -(axis x, axis y) / axis z
    assert np.allclose(det.slope, -R[:2, 2] / R[2, 2], atol=0.003)
    # the milk's surface centre 13 mm above the cup's bottom (the shot), where the pour frame starts
    level = 0.013
    surface, rim = offset + R[:, 2] * level, offset + R[:, 2] * g.height
    # the lean's share: from the rim's centre down the axis to the surface's (0.7-1.4 mm here)
    lean = det.axis_offset(g.height - level) - det.offset
    assert np.hypot(*(lean - (surface - rim)[:2])) < 0.00015
    assert np.hypot(*(surface - rim)[:2]) > 0.0007
    # with the camera's own error on the rim's centre (0.1-0.4 mm here)
    assert np.hypot(*(det.axis_offset(g.height - level) - surface[:2])) < 0.0006
    cell.reset()


def test_a_held_cup_out_of_view_is_an_error(cell):
    from lattebot.robot.geometry import transform

    cell.reset()
    with pytest.raises(perception.NotFoundError):
        perception.locate_held_cup(cell, transform(np.eye(3), np.array([0.40, -0.30, 0.20])))
