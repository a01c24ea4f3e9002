"""The workcell's props as MJCF: the latte cup, the milk pitcher, the espresso machine and the
serving coaster (table frame, metres; vessels' masses from their wall geometry and density)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from lattebot.latte.vessels import CupGeometry, PitcherGeometry
from lattebot.robot.frames import TABLE_TOP_IN_TABLE as TABLE_TOP_Z
from lattebot.sim._mjcf import _inertial, _quat, _sub, _yaw_quat
from lattebot.task.scenario import ESPRESSO_SPOUT_IN_MACHINE, Placement


def shell(body: ET.Element, prefix: str, r_in: float, wall: float, height: float, bottom: float,
          density: float, rgba: str, n: int = 24) -> None:
    """A cylindrical vessel: n wall segments (boxes tiling the annulus) and a bottom disc."""
    r_mid = r_in + wall / 2
    half_chord = r_mid * math.tan(math.pi / n)
    for i in range(n):
        a = 2 * math.pi * i / n
        # Walls stand on the bottom disc, so only the disc touches the table.
        _sub(body, "geom", name=f"{prefix}_wall_{i}", type="box", class_="prop", density=str(density),
             pos=[r_mid * math.cos(a), r_mid * math.sin(a), (height + bottom) / 2], quat=_yaw_quat(a),
             size=[wall / 2, half_chord, (height - bottom) / 2], rgba=rgba)
    _sub(body, "geom", name=f"{prefix}_bottom", type="cylinder", class_="prop", density=str(density),
         pos=[0, 0, bottom / 2], size=[r_in + wall, bottom / 2], rgba=rgba)

def liquid(body: ET.Element, prefix: str, r_in: float, bottom: float, rgba: str) -> None:
    lb = _sub(body, "body", name=f"{prefix}_liquid", pos=[0, 0, bottom])
    _inertial(lb, 1e-6, np.array([0, 0, 0.0005]), np.eye(3) * 1e-10)
    _sub(lb, "geom", name=f"{prefix}_liquid_surface", type="cylinder", class_="visual",
         pos=[0, 0, 0.0005], size=[r_in * 0.995, 0.0005], rgba=rgba)

def frustum_shell(body: ET.Element, prefix: str, g: CupGeometry, rgba: str, n: int = 24,
                  rings: int = 3) -> None:
    """The cup's conical wall, leaning outward to follow the frustum: ``rings`` rings of ``n`` flat
    boxes along the slant (each as wide as the ring's outer top edge, so the wall has no gaps,
    with its density scaled so the mass is the frustum shell's), and the bottom disc."""
    r0, r1, depth, w, b = g.inner_bottom_radius, g.inner_rim_radius, g.depth, g.wall, g.bottom
    th = g.lean
    seg = math.hypot(r1 - r0, depth) / rings  # slant length of one ring
    c, s = math.cos(th), math.sin(th)
    Ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # box z along the slant, x outward
    for k in range(rings):
        f_mid, f_top = (k + 0.5) / rings, (k + 1) / rings
        r_c = r0 + (r1 - r0) * f_mid + w / 2 * c  # box centre: inner surface + half a wall outward
        z_c = b + depth * f_mid - w / 2 * s
        half_chord = (r0 + (r1 - r0) * f_top + w * c) * math.tan(math.pi / n)
        density = g.density * (math.pi * r_c / n) / half_chord  # box volume -> the annulus segment's
        for i in range(n):
            a = 2 * math.pi * i / n
            Rz = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
            _sub(body, "geom", name=f"{prefix}_wall_{k * n + i}", type="box", class_="prop",
                 density=f"{density:.9g}", pos=[r_c * math.cos(a), r_c * math.sin(a), z_c],
                 quat=_quat(Rz @ Ry), size=[w / 2, half_chord, seg / 2], rgba=rgba)
    # The walls stand on the bottom disc (their lowest edge w sin(lean) below its top), so only
    # the disc touches the table.
    _sub(body, "geom", name=f"{prefix}_bottom", type="cylinder", class_="prop", density=str(g.density),
         pos=[0, 0, b / 2], size=[g.bottom_outer_radius, b / 2], rgba=rgba)

def vessel(world: ET.Element, name: str, p: Placement, qpos0: list[float]) -> ET.Element:
    """A free-floating body standing on the table at placement p; returns it. Appends its free
    joint's initial qpos to qpos0 (document order)."""
    body = _sub(world, "body", name=name, pos=[p.x, p.y, TABLE_TOP_Z], quat=_yaw_quat(p.yaw))
    _sub(body, "freejoint", name=f"{name}_free")
    qpos0 += [p.x, p.y, TABLE_TOP_Z, *_yaw_quat(p.yaw)]
    return body

def cup(world: ET.Element, g: CupGeometry, p: Placement, qpos0: list[float]) -> None:
    """The latte cup (geometry g) with its handle, free on the table at p."""
    white = "0.96 0.95 0.92 1"
    body = vessel(world, "cup", p, qpos0)
    frustum_shell(body, "cup", g, white)
    # Handle: a vertical bar 20 mm beyond the rim on +x, joined to the wall by two arms; its top is
    # 10 mm below the rim so the rim is the highest ring the camera sees.
    # The gripper closes across the handle (along the cup's y): ``handle_width`` thick that way.
    bar_x, top, hw = g.handle_offset, g.handle_top, g.handle_width / 2
    _sub(body, "geom", name="cup_handle_bar", type="box", class_="prop", density=str(g.density),
         pos=[bar_x, 0, g.handle_height], size=[0.004, hw, 0.020], rgba=white)
    for k, z in (("top", top - 0.003), ("low", top - 0.037)):
        r_wall = g.outer_radius_at(z)  # each arm starts 1 mm inside the wall
        _sub(body, "geom", name=f"cup_handle_{k}", type="box", class_="prop", density=str(g.density),
             pos=[(r_wall + bar_x) / 2 - 0.001, 0, z], size=[(bar_x - r_wall) / 2, hw, 0.003], rgba=white)
    _sub(body, "site", name="cup_handle", pos=[bar_x, 0, g.handle_height], size="0.004", group="4")
    _sub(body, "site", name="cup_rim", pos=[0, 0, g.height], size="0.004", group="4")
    liquid(body, "cup", g.inner_rim_radius, g.bottom, "0.45 0.27 0.12 1")

def pitcher(world: ET.Element, g: PitcherGeometry, p: Placement, qpos0: list[float]) -> None:
    """The milk pitcher (geometry g) with its spout and handle, free on the table at p."""
    steel = "0.75 0.77 0.8 1"
    body = vessel(world, "pitcher", p, qpos0)
    shell(body, "pitcher", g.inner_radius, g.wall, g.height, g.bottom, g.density, steel)
    # Spout on +x: two plates leaning outwards that form a V lip above the rim.
    r0 = g.outer_radius
    for k, sgn in (("a", 1), ("b", -1)):
        _sub(body, "geom", name=f"pitcher_spout_{k}", type="box", class_="prop", density=str(g.density),
             pos=[r0 + 0.006, sgn * 0.008, g.height + 0.004], euler=[0, -0.6, sgn * 0.9],
             size=[0.012, 0.0006, 0.008], rgba=steel)
    _sub(body, "site", name="pitcher_spout", pos=[r0 + 0.014, 0, g.height + 0.008], size="0.004", group="4")
    # Handle on -x: a steel strip 14 mm wide, 3 mm thick, 60 mm tall, 40 mm out, two arms. The
    # gripper base hangs 21 mm above the TCP and 35 mm to each side, so the grasp point (site
    # ``pitcher_handle``) is 12 mm above the bar's centre and far enough out to clear the rim.
    bar_x, zc = -g.handle_offset, g.height - 0.040
    _sub(body, "geom", name="pitcher_handle_bar", type="box", class_="prop", density=str(g.density),
         pos=[bar_x, 0, zc], size=[0.0015, 0.007, 0.030], rgba=steel)
    for k, z in (("top", zc + 0.028), ("low", zc - 0.028)):
        _sub(body, "geom", name=f"pitcher_handle_{k}", type="box", class_="prop", density=str(g.density),
             pos=[(bar_x - r0) / 2, 0, z], size=[(-bar_x - r0) / 2, 0.007, 0.0015], rgba=steel)
    _sub(body, "site", name="pitcher_handle", pos=[bar_x, 0, zc + 0.012], size="0.004", group="4")
    liquid(body, "pitcher", g.inner_radius, g.bottom, "0.97 0.96 0.93 1")

def placed(world: ET.Element, name: str, p: Placement) -> ET.Element:
    """A static body on the table top at placement p (quat only when turned)."""
    if p.yaw == 0.0:
        return _sub(world, "body", name=name, pos=[p.x, p.y, TABLE_TOP_Z])
    return _sub(world, "body", name=name, pos=[p.x, p.y, TABLE_TOP_Z], quat=_yaw_quat(p.yaw))

def espresso_machine(world: ET.Element, p: Placement) -> None:
    """A static machine (at placement p), its front facing -x in its own frame: the
    robot at yaw 0. Its footprint is the scenario's ``MACHINE_FOOTPRINT``."""
    body = placed(world, "espresso_machine", p)
    red, dark, metal = "0.6 0.08 0.06 1", "0.12 0.12 0.12 1", "0.7 0.7 0.72 1"
    _sub(body, "geom", name="machine_housing", type="box", class_="env", pos=[0.04, 0, 0.17],
         size="0.09 0.11 0.17", rgba=red)
    _sub(body, "geom", name="machine_head", type="box", class_="env", pos=[-0.09, 0, 0.28],
         size="0.04 0.09 0.05", rgba=red)
    _sub(body, "geom", name="machine_group", type="cylinder", class_="env", pos=[-0.10, 0, 0.215],
         size="0.032 0.015", rgba=metal)
    _sub(body, "geom", name="machine_portafilter", type="cylinder", class_="env", pos=[-0.10, 0, 0.19],
         size="0.03 0.01", rgba=dark)
    _sub(body, "geom", name="machine_spout", type="cylinder", class_="env", pos=[-0.10, 0, 0.172],
         size="0.006 0.008", rgba=metal)
    _sub(body, "geom", name="machine_drip_tray", type="box", class_="env", pos=[-0.10, 0, 0.006],
         size="0.06 0.09 0.006", rgba=dark)
    _sub(body, "site", name="espresso_spout", pos=list(ESPRESSO_SPOUT_IN_MACHINE), size="0.004", group="4")

def serving_spot(world: ET.Element, p: Placement) -> None:
    """The serving coaster at placement p."""
    body = placed(world, "serving_spot", p)
    _sub(body, "geom", name="serving_coaster", type="cylinder", class_="env", pos=[0, 0, 0.0015],
         size="0.055 0.0015", rgba="0.15 0.35 0.2 1")
    _sub(body, "site", name="serving_spot", pos=[0, 0, 0.003], size="0.004", group="4")
