"""The planning world on MuJoCo's collision engine: :class:`lattebot.task.world.World`.

:class:`MujocoWorld` checks joint paths against the workcell's own meshes (the machine, the table,
the props, the robot itself) in a scratch ``MjData`` of the compiled model: the arms along the
path, the fingers at their measured openings, a held vessel moving with its TCP by its grip, a
vessel on the table where the world believes it stands (:meth:`place`). It never reads the
simulation's state. Table frame (m) for props; joint paths (N, 14) rad.
"""

from __future__ import annotations

import copy

import numpy as np

from lattebot.errors import InputError
from lattebot.latte.vessels import CupGeometry, PitcherGeometry
from lattebot.motion.trajectory import arm_slice
from lattebot.robot import yumi
from lattebot.robot.frames import body_to_table
from lattebot.robot.geometry import transform
from lattebot.sim.scene import VESSELS, Workcell
from lattebot.task.pour_plan import rot_z
from lattebot.task.scenario import Placement
from lattebot.task.world import Clash, Grips

#: Slack (m) a robot body may sink into a prop before it counts (active contacts with the static
#: environment and within the robot count at any depth: the physics pushes back at once).
PROP_SLACK = 0.001
#: Clearance (m) a held vessel keeps from the machine along a path: the path is checked every few
#: samples (a thin graze fell between them: 11 N on the housing) and the vessel sits a few mm off
#: in the hand.
HELD_CLEARANCE = 0.01
#: The workcell's geoms a held vessel may touch: where vessels are set down (the drip tray under the
#: spout too: a safe stop sets the cup down where it waits).
SET_DOWN_SURFACES = ("floor", "table_top", "serving_coaster", "machine_drip_tray")
#: A gripper whose measured opening is at most this (m) holds nothing, even when closed.
EMPTY_GRIP = 0.001
_SIDES = ("left", "right")
_HOLDS = {"left": "cup", "right": "pitcher"}


def placement_pose(p: Placement) -> np.ndarray:
    """A prop standing on the table at a placement (4, 4, table frame)."""
    return transform(rot_z(p.yaw), np.array([p.x, p.y, 0.0]))


def workcell_grips(workcell: Workcell) -> Grips:
    """The grips on the workcell's props, from the handles' sites of its compiled model."""
    import mujoco

    m = workcell.model

    def site_in_body(site: str) -> np.ndarray:
        return m.site_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)].copy()

    return Grips.at(site_in_body("cup_handle"), site_in_body("pitcher_handle"))


class MujocoWorld:
    """The planning scene of one workcell (its compiled model; never its simulation data)."""

    def __init__(self, workcell: Workcell, cup: Placement, pitcher: Placement) -> None:
        import mujoco

        self.w = w = workcell
        # its own copy of the model: the obstacles' contact margins below must not reach the physics
        m = self.model = copy.copy(w.model)
        self.cup_geometry: CupGeometry = w.config.cup_geometry
        self.pitcher_geometry: PitcherGeometry = w.config.pitcher_geometry
        self.grips = workcell_grips(w)
        self._mass = {}
        for v in VESSELS:
            self._mass[v] = float(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, v)])
        self._sites = {}
        self._d = d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        mujoco.mj_kinematics(m, d)
        # The serving spot is the coaster's top (where a served cup's bottom stands), not its body's
        # origin on the table: a set-down aimed 3 mm into the coaster pressed the cup on it with 35 N.
        for name in ("espresso_spout", "serving_spot"):
            self._sites[name] = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)].copy()
        # robot-robot pairs in contact at the ready pose (finger pads on their gripper...) are not clashes
        mujoco.mj_collision(m, d)
        self._resting_pairs = {(int(m.geom_bodyid[d.contact[i].geom1]), int(m.geom_bodyid[d.contact[i].geom2]))
                               for i in range(d.ncon)}
        self._hand_bodies = []
        for i in range(2):
            fingers = {int(m.dof_bodyid[a]) for a in w.finger_dofadr[i]}
            self._hand_bodies.append(fingers | {int(m.body_parentid[b]) for b in fingers})
        self._qadr = {v: int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{v}_free")])
                      for v in VESSELS}
        self.poses = {"cup": placement_pose(cup), "pitcher": placement_pose(pitcher)}
        # What a held vessel must not touch: every static geom but the surfaces a vessel is set down on.
        static = ~(w.robot_mask | w.prop_mask)[m.geom_bodyid]
        self._obstacle_geom = static & ~np.isin([m.geom(g).name for g in range(m.ngeom)], SET_DOWN_SURFACES)
        # contacts with an obstacle are reported from HELD_CLEARANCE away (dist > 0 until they touch)
        m.geom_margin[self._obstacle_geom] = HELD_CLEARANCE
        self._vessel_body = {v: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, v) for v in VESSELS}

    # -- the layout
    def vessel_mass(self, vessel: str) -> float:
        if vessel not in VESSELS:
            raise InputError(f"vessel must be 'cup' or 'pitcher', got {vessel!r}")
        return self._mass[vessel]

    def vessel_com(self, vessel: str, liquid_ml: float, density: float) -> np.ndarray:
        """As the workcell models a vessel's content (:meth:`Workcell.set_liquid`): the liquid a solid
        filling the vessel from its bottom, its mass and centre from the vessel's inner shape."""
        import mujoco

        from lattebot.sim.workcell import liquid_mass_properties

        m = self.model
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, vessel)
        lb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{vessel}_liquid")
        v = max(liquid_ml, 0.0) * 1e-6
        mass = max(density * v, 1e-6)
        if vessel == "cup":
            g = self.cup_geometry
            hh = max(float(g.latte_cup().level_at(max(liquid_ml, 0.0))), 1e-3)
            zc, _ = liquid_mass_properties(g.inner_bottom_radius, g.inner_rim_radius, g.depth, hh, mass)
        else:
            g = self.pitcher_geometry
            r = g.inner_radius
            hh = max(v / (np.pi * r * r), 1e-3)
            zc, _ = liquid_mass_properties(r, r, g.height - g.bottom, hh, mass)
        shell = float(m.body_mass[b])
        return (shell * m.body_ipos[b] + mass * (m.body_pos[lb] + np.array([0.0, 0.0, zc]))) / (shell + mass)

    def site(self, name: str) -> np.ndarray:
        if name not in self._sites:
            raise InputError(f"no workcell site {name!r}; known: {', '.join(sorted(self._sites))}")
        return self._sites[name].copy()

    def place(self, vessel: str, pose: np.ndarray) -> None:
        if vessel not in VESSELS:
            raise InputError(f"vessel must be 'cup' or 'pitcher', got {vessel!r}")
        self.poses[vessel] = np.asarray(pose, dtype=float).copy()

    # -- path clearance
    def path_clear(self, q: np.ndarray, fingers: np.ndarray, held: frozenset[str], stride: int = 5,
                   props: dict[str, np.ndarray] | None = None) -> Clash | None:
        import mujoco

        m, d, w = self.model, self._d, self.w
        q = np.asarray(q, dtype=float)
        idx = list(range(0, len(q), stride)) + [len(q) - 1]
        held_i = {i for i, s in enumerate(_SIDES) if s in held}
        props = dict(props or {})
        # A vessel in a closed gripper moves with it: its pose along q from the TCP and the grip.
        for i, side in enumerate(_SIDES):
            vessel = _HOLDS[side]
            if i in held_i and vessel not in props and fingers[i] > EMPTY_GRIP:
                tcp = body_to_table(yumi.arm(side).fk(q[:, arm_slice(side)], frame="tcp"))
                props[vessel] = tcp @ np.linalg.inv(self.grips.of(vessel))
        fixed = {v: self.poses[v] for v in VESSELS if v not in props}
        moving = {self._vessel_body[v] for v in props}
        for i in range(2):
            d.qpos[w.finger_qadr[i]] = fingers[i]
        quat = np.zeros(4)
        for k in idx:
            d.qpos[w.arm_qadr] = q[k]
            for name in VESSELS:
                pose = props[name][k] if name in props else fixed[name]
                qa = self._qadr[name]
                mujoco.mju_mat2Quat(quat, pose[:3, :3].flatten())
                d.qpos[qa:qa + 3] = pose[:3, 3]
                d.qpos[qa + 3:qa + 7] = quat
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            for i in range(d.ncon):
                c = d.contact[i]
                b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
                r1, r2 = w.robot_mask[b1], w.robot_mask[b2]
                if not (r1 or r2):
                    # a held vessel at the machine: the robot would push it there (10-60 N in a campaign)
                    vessel, obstacle = (b1, c.geom2) if b1 in moving else (b2, c.geom1)
                    if c.dist < HELD_CLEARANCE and vessel in moving and self._obstacle_geom[obstacle]:
                        return Clash(k, m.body(vessel).name, m.body(int(m.geom_bodyid[obstacle])).name)
                    continue
                env = c.exclude == 0 and r1 != r2 and not w.prop_mask[b2 if r1 else b1]
                if c.dist > (0.0 if env or (r1 and r2) else -PROP_SLACK):
                    continue
                if r1 and r2:  # within the robot: a link folding onto its own gripper or arm
                    if (b1, b2) in self._resting_pairs or (b2, b1) in self._resting_pairs:
                        continue
                    return Clash(k, m.body(b1).name, m.body(b2).name)
                robot, other = (b1, b2) if r1 else (b2, b1)
                name = m.body(other).name
                holder = 0 if name.startswith("cup") else 1 if name.startswith("pitcher") else None
                if holder is not None and robot in self._hand_bodies[holder] and (holder in held_i or w.finger_mask[robot]):
                    continue  # a gripper on the prop it holds (or is about to grasp)
                return Clash(k, m.body(robot).name, name)
        return None
