"""The planning world the recipe queries: where things are believed to be and whether a path is clear.

:class:`World` is a protocol. :class:`lattebot.sim.world.MujocoWorld` answers ``path_clear`` with
MuJoCo's collision engine against the workcell's meshes (a scratch copy of the model's state, never
the simulation's); :class:`lattebot.kinematic.world.KinematicWorld` against the robot's capsules,
the table and simple solids for the machine and the props. The world holds *beliefs* (the cup where
the camera saw it, a vessel where the robot set it down), not the simulator's truth.

Poses: ``table`` frame (m) for props and stations; joint paths (N, 14) rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from lattebot.latte.vessels import CupGeometry, PitcherGeometry
from lattebot.motion.collision import Capsule
from lattebot.robot.geometry import transform
from lattebot.task.pour_plan import rot_x

#: Tool pointing down, fingers closing along the prop's y axis (rotation in the prop's frame).
DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: Tool pointing along the prop's +x (horizontal), fingers closing along its y, tool y up.
BEHIND = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Lean of the cup grip about the closing axis (rad), and dip of the pitcher grip below horizontal.
CUP_GRIP_LEAN = math.radians(30.0)
PITCHER_GRIP_DIP = math.radians(40.0)
#: The cup grip's TCP stands this far above the handle bar's centre (m).
CUP_GRIP_ABOVE_BAR = 0.015

#: The pitcher's handle grasp point below its rim (m), and the handle bar's distance beyond the wall.
PITCHER_GRASP_BELOW_RIM = 0.028


def cup_handle_point(g: CupGeometry) -> np.ndarray:
    """The cup's handle grasp point in its frame (m): the bar's centre."""
    return np.array([g.handle_offset, 0.0, g.handle_height])


def pitcher_handle_point(g: PitcherGeometry) -> np.ndarray:
    """The pitcher's handle grasp point in its frame (m)."""
    return np.array([-g.handle_offset, 0.0, g.height - PITCHER_GRASP_BELOW_RIM])


@dataclass(frozen=True)
class Clash:
    """A robot body would touch something along a path: at sample ``sample`` of the path, ``robot``
    (a robot body, or a vessel it holds) and ``other`` (a robot body, a prop, the machine, the table)."""

    sample: int
    robot: str
    other: str

    def __str__(self) -> str:
        return f"{self.robot} would touch {self.other} at sample {self.sample}"


@dataclass(frozen=True)
class Grips:
    """Where each gripper holds its prop: the TCP pose in the prop's body frame (4, 4)."""

    cup: np.ndarray
    pitcher: np.ndarray

    @classmethod
    def at(cls, cup_handle: np.ndarray, pitcher_handle: np.ndarray) -> "Grips":
        """From the handles' grasp points (prop frames, m). The cup: the fingers reach over the
        handle's bar from above, the TCP CUP_GRIP_ABOVE_BAR above its centre, the tool leaning
        CUP_GRIP_LEAN towards the cup so the wrist stands outside it. The pitcher: from behind the
        handle, the tool pointing at the pitcher PITCHER_GRIP_DIP below horizontal; tilting it to
        pour turns the wrist about the grip instead of swinging it over the cup."""
        cup = np.asarray(cup_handle, dtype=float) + [0.0, 0.0, CUP_GRIP_ABOVE_BAR]
        return cls(transform(DOWN @ rot_x(CUP_GRIP_LEAN), cup),
                   transform(BEHIND @ rot_x(PITCHER_GRIP_DIP), np.asarray(pitcher_handle, dtype=float)))

    def of(self, vessel: str) -> np.ndarray:
        return self.cup if vessel == "cup" else self.pitcher


def held_capsule(grip: np.ndarray, radius: float, height: float) -> Capsule:
    """The held vessel as a capsule in the TCP frame: its axis from ``radius`` above the bottom (so
    the capsule ends at the bottom's plane) to the rim."""
    inv = np.linalg.inv(grip)
    a = inv[:3, :3] @ np.array([0.0, 0.0, min(radius, height)]) + inv[:3, 3]
    b = inv[:3, :3] @ np.array([0.0, 0.0, height]) + inv[:3, 3]
    return Capsule(a, b, radius)


@runtime_checkable
class World(Protocol):
    """The planning scene: the workcell's fixed layout and specifications, the believed poses of the
    vessels, and path clearance."""

    grips: Grips
    cup_geometry: CupGeometry
    pitcher_geometry: PitcherGeometry

    def vessel_mass(self, vessel: str) -> float:
        """A vessel's specified mass, empty (kg)."""

    def vessel_com(self, vessel: str, liquid_ml: float, density: float) -> np.ndarray:
        """The centre of mass (3,) of a vessel holding ``liquid_ml`` of liquid of ``density`` kg/m^3
        (its body frame, m): what its specification says, for the weighing of a pour."""

    def site(self, name: str) -> np.ndarray:
        """A fixed point of the workcell (table frame, m): ``espresso_spout``, ``serving_spot``."""

    def place(self, vessel: str, pose: np.ndarray) -> None:
        """Believe ``vessel`` stands at ``pose`` (4, 4, table frame) while no gripper holds it."""

    def path_clear(self, q: np.ndarray, fingers: np.ndarray, held: frozenset[str], stride: int = 5,
                   props: dict[str, np.ndarray] | None = None) -> Clash | None:
        """The first clash along the joint path ``q`` (N, 14), checked every ``stride`` samples and
        at the last; None if clear. ``fingers`` (2,) the measured openings (m); ``held``: the sides
        whose gripper holds its vessel (it moves with the TCP by its grip); ``props``: the vessels'
        poses along q (N, 4, 4, table frame) where the caller knows them better."""
