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
from lattebot.sim import scene_props as props
from lattebot.sim._mjcf import _inertial, _quat, _sub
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
        props.cup(world, c.cup_geometry, c.cup, self.qpos0)
        props.pitcher(world, c.pitcher_geometry, c.pitcher, self.qpos0)
        # The pour model's pitcher has no protruding beak: at its design height (spout lip 8 mm above
        # the rim) the pitcher's body would dip into the cup. Their clearance is the pour model's
        # business, so the two never collide here.
        self.excludes.append(("cup", "pitcher"))
        props.espresso_machine(world, c.machine)
        props.serving_spot(world, c.serving)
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
