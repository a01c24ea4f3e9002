"""The robot cell the recipe talks to: what a YuMi workcell offers, and nothing more.

:class:`Cell` is a :class:`typing.Protocol`. :class:`lattebot.sim.cell.MujocoCell` implements it on
the MuJoCo workcell (the product); :class:`lattebot.kinematic.cell.KinematicCell` implements it with
perfect tracking and the pour model as the plant (the fast tests). A real YuMi over EGM/RWS is the
next implementation. There is no ground truth here: where a vessel is, how much milk was poured,
whether the cup stands upright must be sensed (joints, wrist F/T, gripper, camera) by the recipe.

Frames and units: joint vectors are 14 long (left arm in URDF chain order, then right), rad, rad/s,
rad/s^2; poses are in ``yumi_body`` unless a name says ``table``; wrenches are in each flange's
sensor frame (ABB tool0), N and N m about the flange origin; openings are metres per finger;
times are seconds of the cell's clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from lattebot.motion.trajectory import Trajectory

#: The smart gripper's finger speed (m/s).
FINGER_SPEED = 0.025
#: Widest opening of a smart-gripper finger (m).
MAX_OPENING = 0.025
#: A gripper command at or below this opening (m) means "grip": squeeze with the grip force.
GRIP_COMMAND = 0.0005


@dataclass(frozen=True)
class Wrench:
    """A force (N) and torque (N m about the flange origin) in the frame ``frame``."""

    force: np.ndarray
    torque: np.ndarray
    frame: str


@dataclass(frozen=True)
class MotionResult:
    """How an executed trajectory ended: ``completed``, else ``reason`` (a monitor's stop, an
    unexpected contact, an unstable controller); ``tracking_max`` the largest joint error (rad)."""

    completed: bool
    reason: str | None
    tracking_max: float
    stable: bool = True


@dataclass(frozen=True)
class GripResult:
    """How a gripper close ended: ``"force"`` (holding something, squeezing with the force),
    ``"position"`` (closed to the stop: nothing between the fingers) or ``"stopped"`` (the monitor
    stopped the fingers where they were, ``reason`` says why); ``opening`` (m per finger) and
    ``force`` (N, the finger force) at the end; ``duration`` (s)."""

    outcome: str
    opening: float
    force: float
    duration: float
    reason: str | None = None


@dataclass(frozen=True)
class RGBD:
    """One overhead camera frame: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) m along the optical axis;
    intrinsics: vertical field of view ``fovy_deg`` (square pixels, principal point at the centre);
    extrinsics: ``position`` (3,) and ``rotation`` (3, 3) of the camera in the table frame (camera
    x right, y up, looking along -z, as MuJoCo and OpenGL)."""

    rgb: np.ndarray
    depth: np.ndarray
    fovy_deg: float
    position: np.ndarray
    rotation: np.ndarray


#: A per-setpoint monitor: called with the cell and its time after every setpoint; a string it
#: returns stops the motion (the reason).
Monitor = Callable[["Cell", float], "str | None"]


@runtime_checkable
class EspressoMachine(Protocol):
    """The espresso machine as a device."""

    def pull_shot(self, ml: float) -> None:
        """Start dispensing a shot of ``ml`` millilitres from the spout (returns at once)."""

    def shot_done(self) -> bool:
        """Whether the shot that was asked for has been dispensed."""


@runtime_checkable
class Stream(Protocol):
    """Setpoints one at a time at the cell's rate, for closed-loop motions (the pour, a touch-down)."""

    def send(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, fingers: np.ndarray | None = None) -> str | None:
        """Move to the next setpoint (14 each) over one period; ``fingers`` (2,) finger targets (m,
        below 0 squeezes), None keeps them. Returns why the cell stopped the arms (its collision
        supervision), else None."""

    def end_context(self) -> None:
        """The streamed motion named by the stream's context is over (the setpoints that follow,
        such as a stop, are not part of it)."""


@runtime_checkable
class Cell(Protocol):
    """A YuMi workcell: two 7-axis arms on one servo clock, two smart grippers, two wrist F/T sensors,
    an overhead RGB-D camera and an espresso machine."""

    #: Setpoint (servo) rate (Hz); every motion advances the clock in periods of 1/rate.
    rate: float
    #: Standard deviation of one F/T force reading (N), from the sensor's specification.
    ft_force_noise: float
    #: The longest transient of the wrist readings (readings, 0: none) that is not a force on the
    #: tool, which the force guards ride through (:class:`lattebot.task.grasping.ForceGuard`).
    ft_transient_readings: int
    #: The grippers' largest grip force (N).
    max_grip_force: float
    espresso: EspressoMachine

    def time(self) -> float:
        """The cell's clock (s)."""

    def link_loss(self, window_s: float = 1.0) -> float:
        """The share (0..1) of the robot's control cycles in the last ``window_s`` (s) whose state never
        reached the recipe: lost on the network, or late. 0.0 where nothing stands between them."""

    def measured_q(self) -> np.ndarray:
        """Measured joint positions (14,) rad."""

    def flange_pose(self, side: str) -> np.ndarray:
        """The controller's measured flange (tool0) pose (4, 4), yumi_body."""

    def wrench(self, side: str) -> Wrench:
        """The raw wrist F/T reading of one arm, in its sensor (flange) frame: a fresh sample."""

    def execute(self, traj: Trajectory, monitor: Monitor | None = None, settle: float = 0.0) -> MotionResult:
        """Execute a planned trajectory that starts at the measured joints (within 1 mrad); after
        every setpoint ``monitor`` may stop it. Then hold still ``settle`` s. Never raises on a stop."""

    def hold(self, duration: float, each: Callable[[], bool | None] | None = None) -> None:
        """Hold the measured pose for ``duration`` s; ``each()`` after every period may return True
        to end early."""

    def stream(self, context: object | None = None) -> Stream:
        """Start streaming setpoints from the measured pose at rest. ``context`` names what the
        stream does (the pour's plan): the cell's own observers may read it, the recipe reads nothing
        back from it."""

    def gripper_opening(self) -> np.ndarray:
        """Measured finger openings (2,) m (left, right)."""

    def gripper_force(self, side: str) -> float:
        """Measured finger force (N, positive squeezes)."""

    def gripper_command(self) -> np.ndarray:
        """What each gripper was last told (2,) m: an opening, 0 while it squeezes."""

    def open_gripper(self, side: str, opening: float) -> None:
        """Open one gripper to ``opening`` (m per finger) and wait until it is there (at most 1 s)."""

    def close_gripper(self, side: str, force: float, speed: float = FINGER_SPEED, timeout: float = 2.0,
                      monitor: Callable[[], str | None] | None = None) -> GripResult:
        """Close one gripper at ``speed`` until the fingers push with ``force`` (then keep squeezing
        with it) or reach the stop; ``monitor()`` after every period may stop the fingers where they
        are. Raises :class:`lattebot.errors.LattebotError` if nothing ends it within ``timeout``."""

    def overhead_rgbd(self) -> RGBD:
        """One frame of the overhead RGB-D camera."""


def arm_index(side: str) -> int:
    """0 for the left arm, 1 for the right; InputError otherwise."""
    from lattebot.errors import InputError

    if side not in ("left", "right"):
        raise InputError(f"arm side must be 'left' or 'right', got {side!r}")
    return 0 if side == "left" else 1
