"""A compiled workcell: the MuJoCo model and data of :mod:`lattebot.sim.scene`'s MJCF, the name -> index
maps lattebot uses, the vessels' liquids as mass, and the raw sensors (joints, fingers, flange F/T).
Table frame (m) for positions; arm vectors 14 long (left arm in chain order, then right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lattebot.errors import InputError
from lattebot.robot.description import load_description
from lattebot.sim._mjcf import _yaw_quat
from lattebot.sim.scene import (_S, COFFEE_DENSITY, FULL_PITCHER_KG, MILK_DENSITY, PLACEABLE_X, PLACEABLE_Y, READY_NAMES, SIDES,
                                TABLE_TOP_Z, CupGeometry, Placement, SceneConfig, _compile, build_mjcf,
                                cup_capacity_ml)
from lattebot.task.cell import Wrench


def liquid_mass_properties(r_bottom: float, r_top: float, depth: float, level: float,
                           mass: float) -> tuple[float, np.ndarray]:
    """Centre-of-mass height (m above the inner bottom) and principal inertia (3,) about it (kg m^2)
    of liquid of ``mass`` (kg) filling a conical frustum (inner radius ``r_bottom`` at the bottom,
    ``r_top`` at ``depth``) up to ``level`` (m): a solid of revolution, integrated exactly."""
    from numpy.polynomial import Polynomial as P

    rho = P([r_bottom, (r_top - r_bottom) / depth])  # radius at height z
    z = P([0.0, 1.0])
    a2, a4 = rho**2, rho**4
    integ = lambda p: float(p.integ()(level))  # noqa: E731 - integral over 0..level
    vol = math.pi * integ(a2)
    dens = mass / vol
    zc = math.pi * integ(a2 * z) / vol
    izz = dens * math.pi / 2 * integ(a4)
    ixx = dens * math.pi * (integ(a4) / 4 + integ(a2 * z * z)) - mass * zc * zc
    return zc, np.array([ixx, ixx, izz])


# ------------------------------------------------------------------------------------------ Workcell

VESSELS = ("cup", "pitcher")


@dataclass
class Workcell:
    """A compiled workcell: the MuJoCo model and data plus the name -> index maps lattebot uses.

    Arm vectors are 14 long: left arm chain order, then right arm (as in :mod:`lattebot.motion`).
    """

    config: SceneConfig
    model: object  # mujoco.MjModel
    data: object  # mujoco.MjData
    arm_qadr: np.ndarray = field(init=False)
    arm_dofadr: np.ndarray = field(init=False)
    arm_actuators: np.ndarray = field(init=False)
    finger_qadr: np.ndarray = field(init=False)  # (2, 2): per gripper (left, right) the two fingers
    finger_dofadr: np.ndarray = field(init=False)
    finger_actuators: np.ndarray = field(init=False)
    robot_bodies: frozenset = field(init=False)
    robot_mask: np.ndarray = field(init=False)  # (nbody,) bool
    finger_mask: np.ndarray = field(init=False)
    prop_mask: np.ndarray = field(init=False)
    pad_geoms: frozenset = field(init=False)
    liquid_ml: dict = field(init=False)
    #: Called with the :class:`~lattebot.sim.run.Servo` after every setpoint period, wherever the
    #: physics is advanced from (a whole-job log, a video, a process such as a pour filling a vessel).
    observers: list = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        import mujoco

        m = self.model
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        aid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
        names = READY_NAMES(self.config.model)
        self.arm_qadr = np.array([m.jnt_qposadr[jid(n)] for n in names])
        self.arm_dofadr = np.array([m.jnt_dofadr[jid(n)] for n in names])
        self.arm_actuators = np.array([aid(f"servo_{n}") for n in names])
        desc = load_description()
        fingers = [[f.name for f in desc.arm(side, self.config.model).fingers] for side in SIDES]
        self.finger_qadr = np.array([[m.jnt_qposadr[jid(n)] for n in pair] for pair in fingers])
        self.finger_dofadr = np.array([[m.jnt_dofadr[jid(n)] for n in pair] for pair in fingers])
        self.finger_actuators = np.array([[aid(f"finger_{n}") for n in pair] for pair in fingers])
        robot_root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "yumi_base_link")
        robot = {b for b in range(m.nbody) if self._is_descendant(b, robot_root)}
        self.robot_bodies = frozenset(robot)
        self.robot_mask = np.zeros(m.nbody, dtype=bool)
        self.robot_mask[list(robot)] = True
        self.finger_mask = np.zeros(m.nbody, dtype=bool)
        for pair in fingers:
            for n in pair:
                self.finger_mask[m.jnt_bodyid[jid(n)]] = True
        self.prop_mask = np.zeros(m.nbody, dtype=bool)
        for v in VESSELS:
            for b in (v, f"{v}_liquid"):
                self.prop_mask[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b)] = True
        self.pad_geoms = frozenset(g for g in range(m.ngeom) if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
                                                                or "").endswith("_pad"))
        self._rng = np.random.default_rng(self.config.ft.seed)
        sadr = lambda n: int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, n)])  # noqa: E731
        self._ft_adr = {side: (sadr(f"ft_force_{_S[side]}"), sadr(f"ft_torque_{_S[side]}")) for side in SIDES}
        self.liquid_ml = {"cup": 0.0, "pitcher": 0.0}
        self.reset()

    def _is_descendant(self, body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = int(self.model.body_parentid[body])
        return body == root

    @classmethod
    def build(cls, config: SceneConfig | None = None) -> "Workcell":
        """Generate the MJCF from the robot description and compile it (about 2 s with fine meshes)."""
        import mujoco

        config = config or SceneConfig()
        model = _compile(build_mjcf(config))
        return cls(config, model, mujoco.MjData(model))

    # -- state
    def reset(self) -> None:
        """The ready keyframe: arms at the ready pose, grippers open, props at their placements,
        the pitcher filled (385 g in all unless configured) and the cup at its configured content."""
        import mujoco

        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        milk = self.config.pitcher_milk_ml
        if milk is None:
            empty = self.vessel_mass("pitcher", with_liquid=False)
            milk = max(0.0, (FULL_PITCHER_KG - empty) / MILK_DENSITY * 1e6)
        self.set_liquid("pitcher", milk, MILK_DENSITY)
        self.set_liquid("cup", self.config.cup_liquid_ml, COFFEE_DENSITY)
        mujoco.mj_forward(self.model, self.data)

    def arm_q(self) -> np.ndarray:
        """Measured joint angles (14,) rad."""
        return self.data.qpos[self.arm_qadr].copy()

    def arm_qd(self) -> np.ndarray:
        return self.data.qvel[self.arm_dofadr].copy()

    def set_arm_q(self, q14: np.ndarray) -> None:
        """Teleport the arms to q (14,) at rest and aim the servos there (no physics step)."""
        import mujoco

        q14 = np.asarray(q14, dtype=float)
        if q14.shape != (14,) or not np.all(np.isfinite(q14)):
            raise InputError(f"arm configuration must be 14 finite angles, got shape {q14.shape}")
        self.data.qpos[self.arm_qadr] = q14
        self.data.qvel[self.arm_dofadr] = 0.0
        self.data.ctrl[self.arm_actuators] = q14
        mujoco.mj_forward(self.model, self.data)

    def gripper_opening(self) -> np.ndarray:
        """Measured finger openings (2,) m (left, right gripper; mean of the two fingers)."""
        return self.data.qpos[self.finger_qadr].mean(axis=1)

    # -- liquids as mass
    def _vessel(self, vessel: str):  # type: ignore[no-untyped-def]
        if vessel not in VESSELS:
            raise InputError(f"vessel must be 'cup' or 'pitcher', got {vessel!r}")
        return self.config.cup_geometry if vessel == "cup" else self.config.pitcher_geometry

    def vessel_mass(self, vessel: str, with_liquid: bool = True) -> float:
        """Mass of a vessel (kg), its liquid included unless ``with_liquid`` is False."""
        import mujoco

        self._vessel(vessel)
        b = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, vessel)
        lb = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"{vessel}_liquid")
        shell = float(self.model.body_mass[b])
        return shell + float(self.model.body_mass[lb]) if with_liquid else shell

    def set_liquid(self, vessel: str, volume_ml: float, density: float = MILK_DENSITY) -> None:
        """Set a vessel's content (ml, kg/m^3): the liquid body's mass, centre of mass and inertia (a
        solid filling the vessel from its bottom: the cup's frustum up to :meth:`Cup.level_at`, the
        pitcher's cylinder; the mass is what an F/T sensor feels, the fluid's sloshing is not
        modelled) and the visible surface (the cup: a disc at the level, the level's radius)."""
        import mujoco

        g = self._vessel(vessel)
        cap = cup_capacity_ml(g)
        if not (np.isfinite(volume_ml) and -1e-9 <= volume_ml <= cap + 1e-9):
            raise InputError(f"{vessel} content must be 0..{cap:.0f} ml, got {volume_ml}")
        if not (np.isfinite(density) and 500 <= density <= 2000):
            raise InputError(f"liquid density must be 500..2000 kg/m^3, got {density}")
        m = self.model
        lb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{vessel}_liquid")
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{vessel}_liquid_surface")
        v = max(volume_ml, 0.0) * 1e-6
        mass = max(density * v, 1e-6)
        if isinstance(g, CupGeometry):
            cup = g.latte_cup()
            h = float(cup.level_at(max(volume_ml, 0.0)))
            hh = max(h, 1e-3)
            zc, inertia = liquid_mass_properties(g.inner_bottom_radius, g.inner_rim_radius, g.depth, hh, mass)
            m.geom_size[gid, 0] = float(cup.radius_at(h)) * 0.995
            m.geom_size[gid, 1] = 0.0005
            m.geom_pos[gid, 2] = max(h - 0.0005, 0.0005)
        else:
            r = g.inner_radius
            hh = max(v / (math.pi * r * r), 1e-3)
            zc, inertia = liquid_mass_properties(r, r, g.height - g.bottom, hh, mass)
            m.geom_size[gid, 1] = hh / 2
            m.geom_pos[gid, 2] = hh / 2
        m.body_mass[lb] = mass
        m.body_ipos[lb] = [0.0, 0.0, zc]
        m.body_inertia[lb] = inertia
        m.geom_rgba[gid, 3] = 1.0 if v > 1e-7 else 0.0
        self.liquid_ml[vessel] = float(max(volume_ml, 0.0))
        # mj_setConst uses the data as scratch at qpos0: keep the state around it.
        d = self.data
        saved = (d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.ctrl.copy(), d.qacc_warmstart.copy())
        mujoco.mj_setConst(m, d)
        d.time = saved[0]
        d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:], d.qacc_warmstart[:] = saved[1:]
        mujoco.mj_forward(m, d)

    # -- sensors
    def ft(self, side: str, noisy: bool = True) -> Wrench:
        """The flange F/T sensor of one arm in the flange frame (ABB tool0): the load that the gripper
        and everything it holds put on the flange, force (N) and torque about the flange origin (N m).
        At rest that is their weight, pointing down. Bias and white noise from :class:`FTConfig` are
        added unless ``noisy`` is False."""
        if side not in SIDES:
            raise InputError(f"arm side must be 'left' or 'right', got {side!r}")
        s = _S[side]
        d = self.data
        fa, ta = self._ft_adr[side]
        # MuJoCo's force/torque sensors give the wrench from the parent (link_7) on the site's body,
        # in the site frame; the load on the flange is its negative.
        f = -d.sensordata[fa:fa + 3].copy()
        t = -d.sensordata[ta:ta + 3].copy()
        if noisy:
            c = self.config.ft
            f += np.asarray(c.force_bias) + self._rng.normal(0.0, c.force_noise, 3)
            t += np.asarray(c.torque_bias) + self._rng.normal(0.0, c.torque_noise, 3)
        return Wrench(f, t, f"flange_{s}")

    def flange_rotation(self, side: str) -> np.ndarray:
        """Rotation (3, 3) of the flange frame in the world frame."""
        import mujoco

        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"ft_{_S[side]}")
        return self.data.site_xmat[sid].reshape(3, 3).copy()

    def ft_world(self, side: str, noisy: bool = True) -> Wrench:
        """The F/T reading rotated into the world frame (torque about the flange origin)."""
        w = self.ft(side, noisy)
        R = self.flange_rotation(side)
        return Wrench(R @ w.force, R @ w.torque, "world")

    def body_position(self, name: str) -> np.ndarray:
        """A body's origin in the table frame (m)."""
        import mujoco

        b = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise InputError(f"no body named {name!r} in the workcell")
        return self.data.xpos[b] - np.array([0.0, 0.0, TABLE_TOP_Z])

    def site_position(self, name: str) -> np.ndarray:
        """A site's position in the table frame (m)."""
        import mujoco

        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise InputError(f"no site named {name!r} in the workcell")
        return self.data.site_xpos[sid] - np.array([0.0, 0.0, TABLE_TOP_Z])

    def place(self, body: str, placement: Placement) -> None:
        """Move a free prop (cup or pitcher) to a placement on the table, at rest."""
        import mujoco

        if body not in VESSELS:
            raise InputError(f"only the cup and the pitcher can be placed, got {body!r}")
        p = placement
        if not (PLACEABLE_X[0] <= p.x <= PLACEABLE_X[1] and PLACEABLE_Y[0] <= p.y <= PLACEABLE_Y[1]):
            raise InputError(f"placement ({p.x:.3f}, {p.y:.3f}) m is off the placeable table area")
        j = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"{body}_free")
        qa, da = self.model.jnt_qposadr[j], self.model.jnt_dofadr[j]
        self.data.qpos[qa:qa + 7] = [p.x, p.y, TABLE_TOP_Z, *_yaw_quat(p.yaw)]
        self.data.qvel[da:da + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)
