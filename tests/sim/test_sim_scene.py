"""The generated workcell: robot from the description, props' mass properties, liquids, errors."""

import lattebot.sim  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)

import math

import mujoco
import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.robot import yumi
from lattebot.robot.description import load_description
from lattebot.sim import scene


@pytest.fixture(scope="module")
def cell():
    return scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))


def test_joints_limits_and_masses_come_from_the_urdf(cell):
    m = cell.model
    desc = load_description()
    for side in ("left", "right"):
        for j in desc.arm(side).joints:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
            assert jid >= 0
            assert np.allclose(m.jnt_range[jid], [j.lower, j.upper])
            b = m.jnt_bodyid[jid]
            assert m.body_mass[b] == pytest.approx(desc.links[j.child].inertial.mass)
    # The whole tool weighs ABB's tooldata load.
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "gripper_r_base")
    assert m.body_subtreemass[base] == pytest.approx(0.215)


@pytest.mark.parametrize("model", ["abb", "urdf"])
def test_sim_flange_matches_the_kinematics(model):
    cell = scene.Workcell.build(scene.SceneConfig(model=model, visual_meshes="coarse"))
    rng = np.random.default_rng(3)
    arms = [yumi.arm(s, model) for s in ("left", "right")]
    lo = np.concatenate([a.lower for a in arms])
    hi = np.concatenate([a.upper for a in arms])
    for _ in range(5):
        q = rng.uniform(lo, hi)
        cell.set_arm_q(q)
        for i, (s, a) in enumerate(zip("lr", arms)):
            T = a.fk(q[7 * i: 7 * i + 7], frame="tcp")
            sid = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_SITE, f"tcp_{s}")
            p = cell.data.site_xpos[sid] - [0, 0, 0.1]  # world -> yumi_body
            assert np.allclose(p, T[:3, 3], atol=1e-9)
            assert np.allclose(cell.data.site_xmat[sid].reshape(3, 3), T[:3, :3], atol=1e-9)


def test_abb_and_urdf_scenes_differ_by_the_abb_dimensions():
    a = scene.build_mjcf(scene.SceneConfig(model="abb", visual_meshes="coarse"))
    u = scene.build_mjcf(scene.SceneConfig(model="urdf", visual_meshes="coarse"))
    assert a != u
    assert "rtbdata" in a and "link_4.stl" in a  # meshes referenced in site-packages, not copied


def test_cup_is_the_latte_models_frustum(cell):
    from lattebot.latte.pitcher import Cup

    g = scene.CupGeometry()
    c = Cup()
    assert (g.inner_bottom_radius, g.inner_rim_radius, g.depth) == (c.bottom_radius, c.rim_radius, c.depth)
    assert scene.cup_capacity_ml(g) == pytest.approx(c.brim_ml) and scene.cup_capacity_ml(g) >= 240
    m, d = cell.model, cell.data
    cell.reset()
    # The wall leans outward: wall boxes near the rim sit further out than those near the bottom, and
    # every wall box's inner face lies on the frustum's inner surface.
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup")
    k = (g.inner_rim_radius - g.inner_bottom_radius) / g.depth
    for i in range(m.ngeom):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or ""
        if not name.startswith("cup_wall_"):
            continue
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[i])
        R = R.reshape(3, 3)
        inner = m.geom_pos[i] - R[:, 0] * m.geom_size[i][0]  # centre of the inner face
        for end in (-1, 1):  # both ends of the inner face's centre line
            p = inner + end * R[:, 2] * m.geom_size[i][2]
            assert np.hypot(p[0], p[1]) == pytest.approx(g.inner_bottom_radius + k * (p[2] - g.bottom), abs=1e-4)
    assert m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "cup_bottom")][0] == pytest.approx(
        g.bottom_outer_radius)
    # The handle: its grasp site on +x at handle_offset, its top 10 mm below the rim, arms reaching the wall.
    assert np.allclose(m.site_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cup_handle")],
                       [g.handle_offset, 0, g.handle_height])
    bar = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "cup_handle_bar")
    assert m.geom_pos[bar][2] + m.geom_size[bar][2] == pytest.approx(g.height - 0.010)
    assert m.geom_size[bar][1] * 2 == pytest.approx(g.handle_width)
    for arm in ("cup_handle_top", "cup_handle_low"):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, arm)
        inner_end = m.geom_pos[j][0] - m.geom_size[j][0]
        assert inner_end == pytest.approx(g.outer_radius_at(m.geom_pos[j][2]) - 0.001)
    assert g.handle_offset - g.rim_outer_radius == pytest.approx(0.020)  # the gripper clears the rim


def test_cup_mass_and_inertia_match_a_porcelain_frustum(cell):
    g = scene.CupGeometry()
    m = cell.model
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup")
    # Analytic: a thin conical shell (mid-wall surface) + the bottom disc + the handle boxes.
    th = g.lean
    ra = g.inner_bottom_radius + g.wall / 2 * math.cos(th)
    rb = g.inner_rim_radius + g.wall / 2 * math.cos(th)
    slant = math.hypot(g.inner_rim_radius - g.inner_bottom_radius, g.depth)
    m_wall = g.density * math.pi * (ra + rb) * slant * g.wall
    m_bottom = g.density * math.pi * g.bottom_outer_radius**2 * g.bottom
    handle = sum(m.geom_size[i].prod() * 8 * g.density for i in range(m.ngeom)
                 if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "").startswith("cup_handle"))
    assert m.body_mass[b] == pytest.approx(m_wall + m_bottom + handle, rel=0.01)
    # Axial inertia of the shell and disc about the cup axis (the handle adds a known share).
    i_axis = m_wall * (ra**2 + rb**2) / 2 + m_bottom * g.bottom_outer_radius**2 / 2
    I = np.zeros(9)
    quat = m.body_iquat[b]
    mujoco.mju_quat2Mat(I, quat)
    Rb = I.reshape(3, 3)
    Ibody = Rb @ np.diag(m.body_inertia[b]) @ Rb.T
    com = m.body_ipos[b]
    Izz_axis = Ibody[2, 2] + m.body_mass[b] * (com[0] ** 2 + com[1] ** 2)
    assert i_axis < Izz_axis < i_axis * 1.6  # the handle sits 7 cm out
    assert 0.18 <= m.body_mass[b] <= 0.20  # a porcelain latte cup


def test_cup_liquid_follows_the_frustum(cell):
    from lattebot.latte.pitcher import Cup

    c = Cup()
    m = cell.model
    lb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup_liquid")
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "cup_liquid_surface")
    for ml in (35.0, 120.0, 235.0):
        cell.set_liquid("cup", ml, 1000.0)
        h = float(c.level_at(ml))
        assert m.body_mass[lb] == pytest.approx(ml * 1e-3)
        # Surface disc at the level, with the level's radius.
        assert m.geom_pos[gid][2] + m.geom_size[gid][1] == pytest.approx(h, abs=1e-9)
        assert m.geom_size[gid][0] == pytest.approx(c.radius_at(h), rel=0.01)
        # Centre of mass: the frustum's centroid, numerically (a stack of discs).
        z = np.linspace(0, h, 20001)
        a = np.pi * c.radius_at(z) ** 2
        assert m.body_ipos[lb][2] == pytest.approx(np.trapezoid(a * z, z) / np.trapezoid(a, z), rel=1e-4)
        assert m.body_ipos[lb][2] > h / 2  # wider at the top: above half the level
        I = m.body_inertia[lb]
        r2 = np.trapezoid(a * c.radius_at(z) ** 2 / 2, z) / np.trapezoid(a, z)
        assert I[2] == pytest.approx(m.body_mass[lb] * r2, rel=1e-4)
        assert I[0] == pytest.approx(I[1]) and I[0] > 0
    cell.reset()


def test_pitcher_starts_at_385_g_and_liquid_moves_the_mass(cell):
    cell.reset()
    assert cell.vessel_mass("pitcher") == pytest.approx(0.385, abs=1e-6)
    empty = cell.vessel_mass("pitcher", with_liquid=False)
    cell.set_liquid("pitcher", 100.0)
    assert cell.vessel_mass("pitcher") == pytest.approx(empty + 0.103, abs=1e-6)
    q = cell.arm_q()
    cell.set_liquid("cup", 200.0, 1000.0)
    assert np.allclose(cell.arm_q(), q)  # changing a mass does not disturb the state
    assert cell.vessel_mass("cup") == pytest.approx(cell.vessel_mass("cup", False) + 0.2, abs=1e-6)
    cell.reset()


def test_props_rest_on_the_table_and_nothing_touches_at_ready(cell):
    cell.reset()
    assert cell.data.ncon == 0 or all(
        not cell.robot_mask[cell.model.geom_bodyid[c.geom1]] and not cell.robot_mask[cell.model.geom_bodyid[c.geom2]]
        for c in cell.data.contact)
    for _ in range(500):
        mujoco.mj_step(cell.model, cell.data)
    for name, p in (("cup", cell.config.cup), ("pitcher", cell.config.pitcher)):
        pos = cell.body_position(name)
        assert np.allclose(pos[:2], [p.x, p.y], atol=5e-4)
        assert abs(pos[2]) < 1e-3
    cell.reset()


def test_bad_input_is_a_lattebot_error(cell):
    with pytest.raises(InputError):
        scene.SceneConfig(cup=scene.Placement(2.0, 0.0))
    with pytest.raises(InputError):
        scene.SceneConfig(grip_force=50.0)
    with pytest.raises(InputError):
        scene.SceneConfig(model="kuka")
    with pytest.raises(InputError):
        cell.set_liquid("cup", 900.0)
    with pytest.raises(InputError):
        cell.set_liquid("teapot", 10.0)
    with pytest.raises(InputError):
        cell.ft("middle")


def test_written_scene_loads_in_mujoco(tmp_path):
    xml = scene.build_mjcf(scene.SceneConfig(visual_meshes="coarse"))
    path = tmp_path / "scene.xml"
    path.write_text(xml)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nkey == 1 and m.nu == 18 and m.nsensor == 4


def test_machine_and_serving_spot_follow_the_config_and_the_footprint_covers_the_machine():
    from lattebot.task.scenario import MACHINE_FOOTPRINT

    c = scene.SceneConfig(visual_meshes="coarse", machine=scene.Placement(0.55, -0.30, math.pi / 2),
                          serving=scene.Placement(0.45, 0.05))
    cell = scene.Workcell.build(c)
    m, d = cell.model, cell.data
    assert np.allclose(cell.body_position("espresso_machine"), [0.55, -0.30, 0.0])
    assert np.allclose(cell.body_position("serving_spot"), [0.45, 0.05, 0.0])
    assert np.allclose(cell.site_position("serving_spot"), [0.45, 0.05, 0.003])
    # Turned a quarter turn left, the machine's front (-x in its frame) faces -y: spout at y - 0.10.
    assert np.allclose(cell.site_position("espresso_spout"), [0.55, -0.40, 0.164], atol=1e-9)
    # Every machine geom lies inside a footprint box (machine frame, xy).
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "espresso_machine")
    for g in np.flatnonzero(m.geom_bodyid == b):
        x, y = m.geom_pos[g][:2]
        hx, hy = m.geom_size[g][:2] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX else [m.geom_size[g][0]] * 2
        assert any(x0 <= x - hx and x + hx <= x1 and y0 <= y - hy and y + hy <= y1
                   for x0, x1, y0, y1 in MACHINE_FOOTPRINT), mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
    with pytest.raises(InputError, match="espresso machine"):
        scene.SceneConfig(machine=scene.Placement(0.9, 0.0))
    with pytest.raises(InputError, match="serving spot"):
        scene.SceneConfig(serving=scene.Placement(0.5, float("nan")))


def test_cup_and_pitcher_never_collide(cell):
    m = cell.model
    cup = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup")
    pitcher = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pitcher")
    pairs = {(int(m.exclude_signature[i]) >> 16, int(m.exclude_signature[i]) & 0xFFFF) for i in range(m.nexclude)}
    assert (min(cup, pitcher), max(cup, pitcher)) in pairs
    # Put the pitcher's body into the cup: no contact between them.
    cell.reset()
    c = cell.config.cup
    cell.place("pitcher", scene.Placement(c.x + 0.03, c.y))
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pitcher_free")
    cell.data.qpos[m.jnt_qposadr[j] + 2] = 0.03
    mujoco.mj_forward(m, cell.data)
    bodies = {frozenset((int(m.geom_bodyid[k.geom1]), int(m.geom_bodyid[k.geom2]))) for k in cell.data.contact}
    assert frozenset((cup, pitcher)) not in bodies
    cell.reset()
