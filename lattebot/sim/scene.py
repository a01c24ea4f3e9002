"""The workcell MJCF, generated from the robot description (never a hand-written robot copy).

Frames (metres, radians)
------------------------
- ``world``: the URDF world. ``yumi_base_link`` sits at z = 0.1 and ``yumi_body`` coincides with it,
  so a pose in ``yumi_body`` (what the kinematics use) is the world pose shifted down by 0.1 m.
- ``table``: origin on the table top directly below the ``yumi_body`` origin, axes as ``world``
  (x forward, away from the robot; y to the robot's left; z up). The robot stands on the table.
  Prop placements and perception results are in this frame.

What is generated
-----------------
- Both arms from :func:`lattebot.robot.description.load_description` (kinematic model ``"abb"`` by
  default, the one the planner uses), URDF link masses and inertias, URDF joint limits and efforts,
  the rtb-data STL meshes referenced by absolute path (coarse meshes for collision).
- Per arm joint a position servo with gains from the joint-space inertia at the ready pose
  (about 20 Hz bandwidth, critically damped); :mod:`lattebot.sim.run` adds inverse-dynamics
  feedforward through the same actuator, so the actuator force is the joint torque, clamped at the
  URDF effort.
- Smart grippers: ABB tooldata load (0.215 kg, its centre of gravity), two coupled prismatic fingers
  0-25 mm, each force-limited at ``grip_force`` (20 N), friction pads.
- A 6-axis force/torque sensor on a site at each flange (ABB tool0 = URDF ``gripper_<s>_base``).
  Noise and bias are applied on read-out (:class:`FTConfig`), MuJoCo does not add sensor noise.
- Table, a 240 ml porcelain latte cup with handle (the latte model's frustum), a 350 ml steel milk
  pitcher with spout and handle (both free bodies whose mass and inertia MuJoCo derives from their
  wall geometry and material density),
  an espresso machine with a spout, a serving spot; an overhead RGB-D camera and a front camera.
- Liquids as mass: the cup and the pitcher each carry a liquid body whose mass, centre of mass and
  inertia follow the content (:meth:`Workcell.set_liquid`).
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from lattebot.errors import InputError
from lattebot.latte.vessels import (COFFEE_DENSITY, MILK_DENSITY, PORCELAIN_DENSITY, STEEL_DENSITY,  # noqa: F401
                                    CupGeometry, PitcherGeometry)
from lattebot.robot import yumi
from lattebot.robot.frames import GRAVITY, TABLE_TOP_IN_TABLE  # noqa: F401  (GRAVITY re-exported)
from lattebot.robot.description import (
    SMART_GRIPPER_COG,
    SMART_GRIPPER_MASS,
    Joint,
    Model,
    load_description,
)
from lattebot.task.scenario import (  # noqa: F401  (the camera's placement is re-exported)
    ESPRESSO_SPOUT_IN_MACHINE,
    MACHINE_DEFAULT,
    OVERHEAD_CAMERA_HEIGHT,
    OVERHEAD_CAMERA_X,
    OVERHEAD_FOVY_DEG,
    PLACEABLE_X,
    PLACEABLE_Y,
    SERVING_DEFAULT,
    TABLE_HALF_Y,
    TABLE_X,
    Placement,
)

SIDES = ("left", "right")
#: The full milk pitcher's mass (kg), latte.md's 385 g: the default fill, and the scale of the F/T-bias fault.
FULL_PITCHER_KG = 0.385
_S = {"left": "l", "right": "r"}

#: Height of the table top in the world frame (m): the robot's base plate rests on it.
TABLE_TOP_Z = TABLE_TOP_IN_TABLE  # the world frame is the table frame; yumi_body is 0.1 m above (frames)
#: Table thickness (m); its extent in the table frame (TABLE_X, TABLE_HALF_Y) is the scenario's.
TABLE_THICKNESS = 0.04
# Region of the table top where props may be placed (table frame, m): the scenario's, one copy.

#: The ready pose (rad, chain order): YuMi's home pose from the robot layer, grippers tucked in.
READY_RIGHT = yumi.HOME["right"]
READY_LEFT = yumi.HOME["left"]


@dataclass(frozen=True)
class FTConfig:
    """Force/torque sensor read-out: white noise standard deviations (N, N m) and constant biases
    (N, N m, in the sensor frame), per sensor; ``seed`` makes the noise reproducible."""

    force_noise: float = 0.05
    torque_noise: float = 0.002
    force_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0


@dataclass(frozen=True)
class SceneConfig:
    """Everything that shapes the generated workcell. Placements are in the table frame."""

    model: Model = "abb"
    timestep: float = 0.001
    visual_meshes: Literal["fine", "coarse"] = "fine"
    cup: Placement = Placement(0.40, 0.12, 0.0)
    pitcher: Placement = Placement(0.38, -0.20, 0.0)  # handle towards the robot (-x)
    #: The espresso machine: at yaw 0 its front (group head, spout, drip tray) faces the robot (-x);
    #: yaw turns the whole machine about its origin.
    machine: Placement = Placement(*MACHINE_DEFAULT)
    #: The serving coaster (its yaw does not matter).
    serving: Placement = Placement(*SERVING_DEFAULT)
    cup_geometry: CupGeometry = CupGeometry()
    pitcher_geometry: PitcherGeometry = PitcherGeometry()
    #: Milk in the pitcher at start (ml); None fills it so the pitcher weighs FULL_PITCHER_KG.
    pitcher_milk_ml: float | None = None
    cup_liquid_ml: float = 0.0
    grip_force: float = 20.0
    servo_bandwidth_hz: float = 20.0
    ft: FTConfig = FTConfig()
    shadows: bool = True
    camera_width: int = 640
    camera_height: int = 480

    def __post_init__(self) -> None:
        if self.model not in ("abb", "urdf"):
            raise InputError(f"kinematic model must be 'abb' or 'urdf', got {self.model!r}")
        if not (1e-4 <= self.timestep <= 0.001):
            raise InputError(f"physics timestep must be between 0.1 ms and 1 ms, got {self.timestep} s")
        if self.visual_meshes not in ("fine", "coarse"):
            raise InputError(f"visual_meshes must be 'fine' or 'coarse', got {self.visual_meshes!r}")
        if not 0 < self.grip_force <= 20.0:
            raise InputError(f"grip force must be in (0, 20] N (smart gripper limit), got {self.grip_force}")
        for name in ("cup", "pitcher"):
            p = getattr(self, name)
            if not all(np.isfinite([p.x, p.y, p.yaw])):
                raise InputError(f"{name} placement must be finite numbers")
            if not (PLACEABLE_X[0] <= p.x <= PLACEABLE_X[1] and PLACEABLE_Y[0] <= p.y <= PLACEABLE_Y[1]):
                raise InputError(
                    f"{name} placement ({p.x:.3f}, {p.y:.3f}) m is off the placeable table area "
                    f"x {PLACEABLE_X}, y {PLACEABLE_Y}")
        for name, what in (("machine", "espresso machine"), ("serving", "serving spot")):
            p = getattr(self, name)
            if not all(np.isfinite([p.x, p.y, p.yaw])):
                raise InputError(f"{what} placement must be finite numbers")
            if not (TABLE_X[0] <= p.x <= TABLE_X[1] and abs(p.y) <= TABLE_HALF_Y):
                raise InputError(f"{what} placement ({p.x:.3f}, {p.y:.3f}) m is off the table "
                                 f"x {TABLE_X}, y within +-{TABLE_HALF_Y}")
        if not 0 <= self.cup_liquid_ml <= cup_capacity_ml(self.cup_geometry):
            raise InputError(f"cup liquid must be 0..{cup_capacity_ml(self.cup_geometry):.0f} ml")
        if self.camera_width < 64 or self.camera_height < 48:
            raise InputError("camera resolution too small (at least 64x48)")


def cup_capacity_ml(g: CupGeometry | PitcherGeometry) -> float:
    """Volume to the brim (ml): the cup's frustum, the pitcher's cylinder."""
    if isinstance(g, CupGeometry):
        return float(g.latte_cup().brim_ml)
    return math.pi * g.inner_radius**2 * (g.height - g.bottom) * 1e6


# --------------------------------------------------------------------------------------------- MJCF

def _fmt(v) -> str:  # type: ignore[no-untyped-def]
    a = np.atleast_1d(np.asarray(v, dtype=float))
    return " ".join(f"{x:.9g}" for x in a)


def _quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> MuJoCo quaternion (w, x, y, z)."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:  # type: ignore[no-untyped-def]
    el = ET.SubElement(parent, tag)
    for k, v in attrs.items():
        el.set(k.rstrip("_"), v if isinstance(v, str) else _fmt(v))
    return el


def _inertial(body: ET.Element, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    I = inertia
    _sub(body, "inertial", pos=com, mass=mass,
         fullinertia=[I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


class _Builder:
    """Builds the MJCF tree; keeps track of mesh assets so each STL is referenced once."""

    def __init__(self, config: SceneConfig, gains: dict[str, tuple[float, float]] | None) -> None:
        self.c = config
        self.gains = gains
        self.desc = load_description()
        self.root = ET.Element("mujoco", model="lattebot_cafe")
        self.meshes: dict[str, str] = {}
        self.qpos0: list[float] = []  # initial qpos in document (= MuJoCo) order, for the keyframe

    # -- assets
    def mesh(self, path) -> str:  # type: ignore[no-untyped-def]
        key = str(path)
        if key not in self.meshes:
            name = "mesh_" + "_".join(path.parts[-3:]).replace(".stl", "").replace("meshes_", "")
            self.meshes[key] = name
            _sub(self.asset, "mesh", name=name, file=key)
        return self.meshes[key]

    def link_geoms(self, body: ET.Element, link_name: str, rgba: str) -> None:
        link = self.desc.links[link_name]
        vis = link.visual_mesh if self.c.visual_meshes == "fine" else link.collision_mesh
        if vis is not None:
            _sub(body, "geom", name=f"{link_name}_visual", type="mesh", mesh=self.mesh(vis),
                 class_="visual", rgba=rgba)
        if link.collision_mesh is not None:
            _sub(body, "geom", name=f"{link_name}_collision", type="mesh",
                 mesh=self.mesh(link.collision_mesh), class_="robot_collision")

    def body_from_joint(self, parent: ET.Element, joint: Joint) -> ET.Element:
        T = joint.origin
        return _sub(parent, "body", name=joint.child, pos=T[:3, 3], quat=_quat(T[:3, :3]))

    def link_inertial(self, body: ET.Element, link_name: str) -> None:
        inertial = self.desc.links[link_name].inertial
        if inertial is not None and inertial.mass > 0:
            _inertial(body, inertial.mass, inertial.com, inertial.inertia)

    # -- the whole scene
    def build(self) -> ET.Element:
        c = self.c
        root = self.root
        _sub(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="auto")
        opt = _sub(root, "option", timestep=c.timestep, integrator="implicitfast", cone="elliptic",
                   impratio="10", noslip_iterations="4", gravity=[0, 0, -GRAVITY])
        _sub(opt, "flag", multiccd="enable")
        vis = _sub(root, "visual")
        _sub(vis, "global", offwidth=str(max(1280, c.camera_width)), offheight=str(max(960, c.camera_height)))
        _sub(vis, "quality", shadowsize="4096" if c.shadows else "0")
        _sub(vis, "map", znear="0.01", zfar="20")
        _sub(vis, "headlight", ambient="0.35 0.35 0.35", diffuse="0.4 0.4 0.4")
        self.defaults()
        self.asset = _sub(root, "asset")
        _sub(self.asset, "texture", name="floor_tex", type="2d", builtin="checker", width="256", height="256",
             rgb1="0.32 0.3 0.28", rgb2="0.26 0.24 0.22")
        _sub(self.asset, "material", name="floor_mat", texture="floor_tex", texrepeat="6 6")
        _sub(self.asset, "material", name="table_mat", rgba="0.55 0.38 0.24 1")
        world = _sub(root, "worldbody")
        _sub(world, "geom", name="floor", type="plane", size="4 4 0.1", pos=[0, 0, TABLE_TOP_Z - 0.75],
             material="floor_mat", class_="env")
        _sub(world, "light", name="overhead_light", pos=[0.4, 0, TABLE_TOP_Z + 2.0], dir="0 0 -1",
             directional="true", castshadow="true" if c.shadows else "false", diffuse="0.6 0.6 0.6")
        self.table(world)
        self.robot(world)
        self.cup(world)
        self.pitcher(world)
        # The pour model's pitcher has no protruding beak: at its design height (spout lip 8 mm above
        # the rim) the pitcher's body would dip into the cup. Their clearance is the pour model's
        # business, so the two never collide here.
        self.excludes.append(("cup", "pitcher"))
        self.espresso_machine(world)
        self.serving_spot(world)
        self.cameras(world)
        self.actuators_and_sensors()
        return root

    def defaults(self) -> None:
        d = _sub(self.root, "default")
        v = _sub(d, "default", class_="visual")
        _sub(v, "geom", contype="0", conaffinity="0", group="1", density="0")
        rc = _sub(d, "default", class_="robot_collision")
        # Robot geoms collide with the environment (bit 1) and the other arm (bit 2, see exclusions).
        _sub(rc, "geom", contype="1", conaffinity="1", group="3", density="0", rgba="0.9 0.3 0.3 0.3")
        env = _sub(d, "default", class_="env")
        _sub(env, "geom", contype="1", conaffinity="1", group="0", friction="0.8 0.005 0.0001")
        pad = _sub(d, "default", class_="pad")
        _sub(pad, "geom", type="box", contype="1", conaffinity="1", group="3", density="0", condim="4",
             friction="1.2 0.01 0.001", solref="0.004 1", rgba="0.2 0.2 0.2 1")
        prop = _sub(d, "default", class_="prop")
        _sub(prop, "geom", contype="1", conaffinity="1", group="0", condim="4", friction="0.9 0.005 0.0005",
             solref="0.004 1")

    def table(self, world: ET.Element) -> None:
        x0, x1 = TABLE_X
        body = _sub(world, "body", name="table", pos=[0, 0, TABLE_TOP_Z])
        _sub(body, "site", name="table_frame", pos=[0, 0, 0], size="0.01", group="4")
        _sub(body, "geom", name="table_top", type="box", class_="env", material="table_mat",
             pos=[(x0 + x1) / 2, 0, -TABLE_THICKNESS / 2], size=[(x1 - x0) / 2, TABLE_HALF_Y, TABLE_THICKNESS / 2])
        for i, (lx, ly) in enumerate([(x0 + 0.05, -TABLE_HALF_Y + 0.05), (x0 + 0.05, TABLE_HALF_Y - 0.05),
                                      (x1 - 0.05, -TABLE_HALF_Y + 0.05), (x1 - 0.05, TABLE_HALF_Y - 0.05)]):
            _sub(body, "geom", name=f"table_leg_{i}", type="box", class_="env", material="table_mat",
                 pos=[lx, ly, -0.39], size="0.03 0.03 0.35")

    def robot(self, world: ET.Element) -> None:
        chain = self.desc.chain_to_body()
        parent = world
        for j in chain:  # world -> yumi_base_link -> yumi_body (fixed joints)
            parent = self.body_from_joint(parent, j)
            self.link_inertial(parent, j.child)
        body = parent
        self.link_geoms(body, "yumi_body", "0.82 0.82 0.82 1")
        for side in SIDES:
            self.arm(body, side)
        excl = []
        for side in SIDES:
            arm = self.desc.arm(side, self.c.model)
            links = ["yumi_body", *arm.link_names, arm.flange.child]
            # Hull overlaps between links two apart in the chain are kinematically impossible
            # collisions of the mesh hulls; YuMi's joint limits keep those links apart.
            for a, b in zip(links, links[2:]):
                excl.append((a, b))
            excl.append(tuple(f.child for f in arm.fingers))  # the jaws meet when closed
            # The torso mesh is concave; MuJoCo collides its convex hull, which swallows the space
            # where YuMi tucks its forearms (the ready pose). Distal links ignore the torso.
            for b in [*arm.link_names[2:], arm.flange.child, *(f.child for f in arm.fingers)]:
                excl.append(("yumi_body", b))
        self.excludes = excl

    def arm(self, body: ET.Element, side: str) -> None:
        arm = self.desc.arm(side, self.c.model)
        parent = body
        for j in arm.joints:
            parent = self.body_from_joint(parent, j)
            self.link_inertial(parent, j.child)
            _sub(parent, "joint", name=j.name, type="hinge", axis=j.axis, range=[j.lower, j.upper],
                 actuatorfrcrange=[-j.effort, j.effort])
            self.qpos0.append(float(dict(zip(READY_NAMES(self.c.model), ready_qpos14()))[j.name]))
            self.link_geoms(parent, j.child, "0.55 0.55 0.58 1")
        self.gripper(parent, side, arm.flange, arm.fingers)

    def gripper(self, link7: ET.Element, side: str, flange: Joint, fingers: tuple[Joint, ...]) -> None:
        s = _S[side]
        base = self.body_from_joint(link7, flange)
        # ABB tooldata: the whole tool weighs SMART_GRIPPER_MASS with its CoG in tool0 = this frame.
        finger_mass = sum(self.desc.links[f.child].inertial.mass for f in fingers)  # type: ignore[union-attr]
        finger_com = np.mean([f.origin[:3, 3] for f in fingers], axis=0)
        m_base = SMART_GRIPPER_MASS - finger_mass
        com_base = (SMART_GRIPPER_MASS * np.array(SMART_GRIPPER_COG) - finger_mass * finger_com) / m_base
        # A box-like housing about 70 x 83 x 95 mm (the base mesh's extent) for its inertia.
        dims = np.array([0.070, 0.083, 0.095])
        I = np.diag(m_base / 12 * (dims[[1, 0, 0]] ** 2 + dims[[2, 2, 1]] ** 2))
        _inertial(base, m_base, com_base, I)
        _sub(base, "site", name=f"ft_{s}", pos=[0, 0, 0], size="0.012", rgba="1 0.6 0 1", group="4")
        _sub(base, "site", name=f"tcp_{s}", pos=[0, 0, 0.1142], size="0.005", rgba="0 1 0 1", group="4")
        self.link_geoms(base, flange.child, "0.25 0.25 0.27 1")
        for f in fingers:
            fb = self.body_from_joint(base, f)
            self.link_inertial(fb, f.child)
            _sub(fb, "joint", name=f.name, type="slide", axis=f.axis, range=[f.lower, f.upper],
                 armature="0.2", damping="2")
            self.qpos0.append(GRIPPER_OPEN)
            link = self.desc.links[f.child]
            vis = link.visual_mesh if self.c.visual_meshes == "fine" else link.collision_mesh
            _sub(fb, "geom", name=f"{f.child}_visual", type="mesh", mesh=self.mesh(vis), class_="visual",
                 rgba="0.15 0.15 0.15 1")
            # Finger pad: the inner gripping face of the finger (finger frame: closing is +x,
            # the jaws face each other across x). Pad centre 4 mm inside, 20 mm below the TCP height.
            # Finger frame (coarse mesh): the jaw face is the plane x = 0 facing +x, the jaw spans
            # y -4.5..16.7 mm and z 0..52 mm; the TCP height is z = 30.5 mm, the pad's centre.
            _sub(fb, "geom", name=f"{f.child}_pad", class_="pad", pos=[-0.0015, 0.0061, 0.0300],
                 size=[0.0015, 0.0095, 0.0200])
            _sub(fb, "geom", name=f"{f.child}_body", type="box", contype="1", conaffinity="1", group="3",
                 density="0", pos=[-0.0070, 0.0061, 0.0260], size=[0.0040, 0.0100, 0.0260],
                 rgba="0.3 0.3 0.3 0.3")

    # -- props
    def shell(self, body: ET.Element, prefix: str, r_in: float, wall: float, height: float, bottom: float,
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

    def liquid(self, body: ET.Element, prefix: str, r_in: float, bottom: float, rgba: str) -> None:
        lb = _sub(body, "body", name=f"{prefix}_liquid", pos=[0, 0, bottom])
        _inertial(lb, 1e-6, np.array([0, 0, 0.0005]), np.eye(3) * 1e-10)
        _sub(lb, "geom", name=f"{prefix}_liquid_surface", type="cylinder", class_="visual",
             pos=[0, 0, 0.0005], size=[r_in * 0.995, 0.0005], rgba=rgba)

    def frustum_shell(self, body: ET.Element, prefix: str, g: CupGeometry, rgba: str, n: int = 24,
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

    def vessel(self, world: ET.Element, name: str, p: Placement) -> ET.Element:
        """A free-floating body standing on the table at placement p; returns it."""
        body = _sub(world, "body", name=name, pos=[p.x, p.y, TABLE_TOP_Z], quat=_yaw_quat(p.yaw))
        _sub(body, "freejoint", name=f"{name}_free")
        self.qpos0 += [p.x, p.y, TABLE_TOP_Z, *_yaw_quat(p.yaw)]
        return body

    def cup(self, world: ET.Element) -> None:
        g = self.c.cup_geometry
        white = "0.96 0.95 0.92 1"
        body = self.vessel(world, "cup", self.c.cup)
        self.frustum_shell(body, "cup", g, white)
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
        self.liquid(body, "cup", g.inner_rim_radius, g.bottom, "0.45 0.27 0.12 1")

    def pitcher(self, world: ET.Element) -> None:
        g = self.c.pitcher_geometry
        steel = "0.75 0.77 0.8 1"
        body = self.vessel(world, "pitcher", self.c.pitcher)
        self.shell(body, "pitcher", g.inner_radius, g.wall, g.height, g.bottom, g.density, steel)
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
        self.liquid(body, "pitcher", g.inner_radius, g.bottom, "0.97 0.96 0.93 1")

    def placed(self, world: ET.Element, name: str, p: Placement) -> ET.Element:
        """A static body on the table top at placement p (quat only when turned)."""
        if p.yaw == 0.0:
            return _sub(world, "body", name=name, pos=[p.x, p.y, TABLE_TOP_Z])
        return _sub(world, "body", name=name, pos=[p.x, p.y, TABLE_TOP_Z], quat=_yaw_quat(p.yaw))

    def espresso_machine(self, world: ET.Element) -> None:
        """A static machine (at ``SceneConfig.machine``), its front facing -x in its own frame: the
        robot at yaw 0. Its footprint is the scenario's ``MACHINE_FOOTPRINT``."""
        body = self.placed(world, "espresso_machine", self.c.machine)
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

    def serving_spot(self, world: ET.Element) -> None:
        """The serving coaster at ``SceneConfig.serving``."""
        body = self.placed(world, "serving_spot", self.c.serving)
        _sub(body, "geom", name="serving_coaster", type="cylinder", class_="env", pos=[0, 0, 0.0015],
             size="0.055 0.0015", rgba="0.15 0.35 0.2 1")
        _sub(body, "site", name="serving_spot", pos=[0, 0, 0.003], size="0.004", group="4")

    def cameras(self, world: ET.Element) -> None:
        cx, h = OVERHEAD_CAMERA_X, OVERHEAD_CAMERA_HEIGHT
        # Image right = world -y, image up = world +x: the camera looks straight down.
        _sub(world, "camera", name="overhead", pos=[cx, 0, TABLE_TOP_Z + h], xyaxes="0 -1 0 1 0 0",
             fovy=str(OVERHEAD_FOVY_DEG))
        _sub(world, "camera", name="front", mode="targetbody", target="yumi_body",
             pos=[1.45, -0.55, TABLE_TOP_Z + 0.75], fovy="45")

    def actuators_and_sensors(self) -> None:
        act = _sub(self.root, "actuator")
        for side in SIDES:
            arm = self.desc.arm(side, self.c.model)
            for j in arm.joints:
                kp, kv = self.gains[j.name] if self.gains else (100.0, 10.0)
                # ctrl carries the feedforward too (see run.py), so it is not clamped to the range.
                _sub(act, "position", name=f"servo_{j.name}", joint=j.name, kp=kp, kv=kv,
                     ctrllimited="false", forcerange=[-j.effort, j.effort])
        for side in SIDES:
            arm = self.desc.arm(side, self.c.model)
            for f in arm.fingers:
                # Target below 0 closes with the full (clamped) force on an object.
                _sub(act, "position", name=f"finger_{f.name}", joint=f.name, kp=GRIPPER_KP, kv="40",
                     ctrlrange=[-0.02, f.upper], forcerange=[-self.c.grip_force, self.c.grip_force])
        eq = _sub(self.root, "equality")
        for side in SIDES:
            f1, f2 = self.desc.arm(side, self.c.model).fingers
            _sub(eq, "joint", name=f"mimic_{f2.name}", joint1=f2.name, joint2=f1.name, polycoef="0 1 0 0 0",
                 solref="0.005 1")
        contact = _sub(self.root, "contact")
        for a, b in self.excludes:
            _sub(contact, "exclude", body1=a, body2=b)
        kf = _sub(self.root, "keyframe")
        nu = 14 + 4
        ctrl = [*ready_qpos14(), *([GRIPPER_OPEN] * 4)]
        _sub(kf, "key", name="ready", qpos=self.qpos0, ctrl=ctrl[:nu])
        sens = _sub(self.root, "sensor")
        for side in SIDES:
            s = _S[side]
            _sub(sens, "force", name=f"ft_force_{s}", site=f"ft_{s}")
            _sub(sens, "torque", name=f"ft_torque_{s}", site=f"ft_{s}")


#: Finger opening of an open gripper (m, each finger).
GRIPPER_OPEN = 0.02


@functools.lru_cache(maxsize=2)
def READY_NAMES(model: Model) -> tuple[str, ...]:  # noqa: N802 - a constant computed once
    """The 14 arm joint names in the order of :func:`ready_qpos14`."""
    desc = load_description()
    return desc.arm("left", model).joint_names + desc.arm("right", model).joint_names


#: Finger position gain (N/m); with the 20 N clamp the force saturates 10 mm from the target.
GRIPPER_KP = 2000.0


def _compile(xml: str):  # type: ignore[no-untyped-def]
    import mujoco

    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:  # pragma: no cover - a generator bug, not user input
        raise InputError(f"the generated MJCF does not compile: {exc}") from exc


def ready_qpos14() -> np.ndarray:
    """The ready pose of both arms (14,), left chain order then right (rad)."""
    return np.concatenate([READY_LEFT, READY_RIGHT])


@functools.lru_cache(maxsize=8)
def _servo_gains(model: Model, bandwidth_hz: float) -> dict[str, tuple[float, float]]:
    """kp (N m/rad), kv (N m s/rad) per arm joint: critically damped at ``bandwidth_hz`` for the
    largest diagonal joint-space inertia seen over the ready pose and a stretched-out pose."""
    import mujoco

    c = SceneConfig(model=model, visual_meshes="coarse")
    b = _Builder(c, None)
    m = _compile(ET.tostring(b.build(), encoding="unicode"))
    d = mujoco.MjData(m)
    names = [j.name for side in SIDES for j in load_description().arm(side, model).joints]
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names]
    qadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names]
    diag = np.zeros(len(names))
    M = np.zeros((m.nv, m.nv))
    for q14 in (ready_qpos14(), np.zeros(14)):
        d.qpos[qadr] = q14
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        diag = np.maximum(diag, np.diag(M)[dofs])
    w = 2 * math.pi * bandwidth_hz
    return {n: (float(I * w * w), float(2 * I * w)) for n, I in zip(names, diag)}


def build_mjcf(config: SceneConfig | None = None) -> str:
    """The workcell as an MJCF string (meshes referenced by absolute path into rtb-data)."""
    config = config or SceneConfig()
    gains = _servo_gains(config.model, config.servo_bandwidth_hz)
    root = _Builder(config, gains).build()
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def __getattr__(name: str):  # type: ignore[no-untyped-def]
    """``Workcell`` and ``VESSELS`` live in :mod:`lattebot.sim.workcell`; they are importable from here."""
    if name in ("Workcell", "VESSELS", "liquid_mass_properties"):
        from lattebot.sim import workcell

        return getattr(workcell, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
