"""Cup localisation from the overhead RGB-D render (skipped when no offscreen GL backend exists)."""

import lattebot.sim  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)

import numpy as np
import pytest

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
    r = run.execute(cell, grasp.joint_move(cell.arm_q(), q1, 0.5), on_setpoint=writer)
    writer.close()
    assert r.completed and writer.frames >= 3
    import imageio.v2 as iio2

    with iio2.get_reader(str(tmp_path / "run.mp4")) as rd:
        first = rd.get_data(0)
    assert first.shape == (480, 640, 3)
