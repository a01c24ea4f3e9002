"""Forward kinematics, geometric Jacobian and the ABB arm angle of one YuMi arm.

The chain is written in product-of-exponentials form, derived from the URDF at load time: every
joint axis ``H[i]`` and joint origin ``O[i]`` is expressed in ``yumi_body`` at q = 0, so that

    R_0i(q) = rot(H[0], q[0]) @ ... @ rot(H[i], q[i])
    o_{i+1}(q) = O[0] + sum_{j<=i} R_0j(q) @ (O[j+1] - O[j])

This is the IK-Geo convention (Elias & Wen), which the IK subproblems use directly.
All functions are vectorised over a leading batch dimension: q has shape (..., 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lattebot.errors import InputError
from lattebot.robot import _chain, _fast
from lattebot.robot.description import ArmDescription
from lattebot.robot.geometry import rot, wrap_to_pi

#: Default arm-angle reference direction, in the arm's own base frame (z along ABB axis 1 at rest).
DEFAULT_REFERENCE = "z"


@dataclass(frozen=True)
class ChainFrame:
    """A frame rigidly attached after ``moved_by`` joints, with its pose at q = 0 in yumi_body."""

    name: str
    moved_by: int  # number of leading joints that move this frame (0..7)
    zero_pose: np.ndarray  # (4, 4)

    @property
    def rotation(self) -> np.ndarray:
        return np.ascontiguousarray(self.zero_pose[:3, :3])

    @property
    def position(self) -> np.ndarray:
        return np.ascontiguousarray(self.zero_pose[:3, 3])


def closest_point_on_line(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Point on line (p1, d1) closest to line (p2, d2); the foot of their common normal."""
    n = np.cross(d1, d2)
    nn = float(n @ n)
    if nn < 1e-18:
        return np.asarray(p1, dtype=float).copy()
    t = float(np.cross(p2 - p1, d2) @ n) / nn
    return p1 + t * d1


class Arm:
    """Kinematics of one YuMi arm. Units: metres, radians; poses in ``yumi_body``.

    Frames accepted by :meth:`fk` and :meth:`jacobian`: ``"flange"`` (ABB tool0 = URDF
    ``gripper_<s>_base``), ``"tcp"`` (smart-gripper TCP, 114.2 mm along flange z), and each chain
    link by its URDF name (``yumi_link_1_r`` ... ``yumi_link_7_r``, also ``gripper_r_base``).
    """

    def __init__(self, description: ArmDescription, reference: str | np.ndarray = DEFAULT_REFERENCE) -> None:
        self.description = description
        self.side = description.side
        self.model = description.model
        self.joint_names: tuple[str, ...] = description.joint_names
        self.lower: np.ndarray = description.lower
        self.upper: np.ndarray = description.upper
        self.max_velocity: np.ndarray = description.max_velocity

        poses = []
        T = np.eye(4)
        for j in description.joints:
            T = T @ j.origin
            poses.append(T.copy())
        link_poses = np.array(poses)  # (7, 4, 4) joint frames at q = 0
        axes_local = np.array([j.axis for j in description.joints])
        #: (7, 3) joint axes in yumi_body at q = 0
        self.H = np.einsum("nij,nj->ni", link_poses[:, :3, :3], axes_local)
        #: (7, 3) joint origins in yumi_body at q = 0 (each lies on its axis)
        self.O = link_poses[:, :3, 3].copy()
        flange_zero = link_poses[-1] @ description.flange.origin
        tcp = np.eye(4)
        tcp[:3, 3] = description.tcp_offset
        self.frames: dict[str, ChainFrame] = {}
        for k, (j, pose) in enumerate(zip(description.joints, link_poses)):
            self.frames[j.child] = ChainFrame(j.child, k + 1, pose)
        self.frames["flange"] = ChainFrame("flange", 7, flange_zero)
        self.frames[description.flange.child] = self.frames["flange"]
        self.frames["tcp"] = ChainFrame("tcp", 7, flange_zero @ tcp)
        #: Offsets between consecutive joint origins, zero-config base coordinates (7, 3).

        # Arm angle: the arm's own base frame has z along ABB axis 1 and x, y turned by pi from the
        # URDF joint_1 frame, as the seed's DH table (theta_1 = q1 - pi) and RobotStudio have it.
        self.arm_base = link_poses[0] @ np.diag([-1.0, -1.0, 1.0, 1.0])
        # SEW points (Elias & Wen, arXiv 2505.23111; they reproduce RobotStudio's arm angle):
        # the shoulder is the foot on ABB axis 1 of its common normal with axis 2, the wrist the foot
        # on ABB axis 6 of its common normal with axis 5.
        self.shoulder = closest_point_on_line(self.O[0], self.H[0], self.O[1], self.H[1])
        self._wrist_zero = closest_point_on_line(self.O[6], self.H[6], self.O[5], self.H[5])
        self._wrist_in_flange = flange_zero[:3, :3].T @ (self._wrist_zero - flange_zero[:3, 3])
        self._set_reference(reference)

    # ------------------------------------------------------------------ validation
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"joint angles must be numbers: {exc}") from exc
        if q.ndim == 0 or q.shape[-1] != 7:
            raise InputError(f"joint angles must have shape (..., 7) in chain order {self.joint_names}, got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError("joint angles contain NaN or infinity")
        return q

    def _frame(self, frame: str) -> ChainFrame:
        try:
            return self.frames[frame]
        except KeyError:
            raise InputError(f"unknown frame {frame!r}; choose one of {sorted(self.frames)}") from None

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """True where every joint of q (..., 7) lies inside [lower - tol, upper + tol]."""
        q = self._check_q(q)
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)

    # ------------------------------------------------------------------ kinematics
    def _rotations(self, q: np.ndarray) -> np.ndarray:
        """Cumulative rotations R_0i for i = 1..7, shape (..., 7, 3, 3)."""
        Rj = rot(self.H, q)  # (..., 7, 3, 3)
        out = np.empty_like(Rj)
        acc = Rj[..., 0, :, :]
        out[..., 0, :, :] = acc
        for i in range(1, 7):
            acc = acc @ Rj[..., i, :, :]
            out[..., i, :, :] = acc
        return out

    def _origins(self, R: np.ndarray) -> np.ndarray:
        """Joint origins o_1..o_7 at configuration, shape (..., 7, 3), from cumulative rotations."""
        steps = np.einsum("...kij,kj->...ki", R[..., :6, :, :], np.diff(self.O, axis=0))
        return self.O[0] + np.concatenate([np.zeros(steps.shape[:-2] + (1, 3)), np.cumsum(steps, axis=-2)], axis=-2)

    def fk(self, q: np.ndarray, frame: str = "flange") -> np.ndarray:
        """Pose of ``frame`` in yumi_body: q (..., 7) -> (..., 4, 4).

        Runs the compiled batch kernel (``_fast.fk_batch``), which computes the same product of
        exponentials as :meth:`fk_links`; the tests hold the two to 1e-14.
        """
        q = self._check_q(q)
        f = self._frame(frame)
        flat = q.reshape(-1, 7)
        out = np.empty((len(flat), 4, 4))
        _fast.fk_batch(self.H, self.O, f.moved_by, f.rotation, f.position, np.ascontiguousarray(flat.T), out)
        return out.reshape(q.shape[:-1] + (4, 4))

    def _frame_pose(self, f: ChainFrame, R: np.ndarray, o: np.ndarray) -> np.ndarray:
        k = f.moved_by - 1
        Rk = R[..., k, :, :]
        T = np.zeros(R.shape[:-3] + (4, 4))
        T[..., :3, :3] = Rk @ f.zero_pose[:3, :3]
        T[..., :3, 3] = o[..., k, :] + Rk @ (f.zero_pose[:3, 3] - self.O[k])
        T[..., 3, 3] = 1.0
        return T

    def fk_links(self, q: np.ndarray) -> np.ndarray:
        """Poses of the 7 link frames and the flange, q (..., 7) -> (..., 8, 4, 4). For plots."""
        q = self._check_q(q)
        R = self._rotations(q)
        o = self._origins(R)
        names = [j.child for j in self.description.joints] + ["flange"]
        return np.stack([self._frame_pose(self.frames[n], R, o) for n in names], axis=-3)

    def jacobian(self, q: np.ndarray, frame: str = "flange") -> np.ndarray:
        """Geometric Jacobian, q (..., 7) -> (..., 6, 7).

        Rows 0-2 are the linear velocity of the frame origin, rows 3-5 the angular velocity, both in
        yumi_body axes (Pinocchio's LOCAL_WORLD_ALIGNED convention). Compiled batch kernel; the tests
        hold it to finite differences of :meth:`fk` and to Pinocchio.
        """
        q = self._check_q(q)
        f = self._frame(frame)
        flat = np.ascontiguousarray(q.reshape(-1, 7))
        out = np.empty((len(flat), 6, 7))
        _chain.jacobian_batch(self.H, self.O, f.moved_by, f.position, flat, out)
        return out.reshape(q.shape[:-1] + (6, 7))

    # ------------------------------------------------------------------ arm angle
    def _set_reference(self, reference: str | np.ndarray) -> None:
        """Set the arm-angle reference direction: ``"z"``, ``"y"`` or ``"x"`` of the arm base frame,
        or a 3-vector in yumi_body (RobotStudio: Arm-Angle Reference Direction)."""
        if isinstance(reference, str):
            axes = {"x": 0, "y": 1, "z": 2}
            if reference not in axes:
                raise InputError(f"arm-angle reference must be 'x', 'y', 'z' or a 3-vector, got {reference!r}")
            e_r = self.arm_base[:3, axes[reference]]
        else:
            e_r = np.asarray(reference, dtype=float)
            if e_r.shape != (3,) or not np.all(np.isfinite(e_r)) or np.linalg.norm(e_r) < 1e-9:
                raise InputError("arm-angle reference vector must be a finite, non-zero 3-vector")
        self.reference = e_r / np.linalg.norm(e_r)

    def wrist_point(self, T_flange: np.ndarray) -> np.ndarray:
        """The SEW wrist point (on ABB axis 6, the URDF link_7 origin) for flange pose(s) (..., 4, 4)."""
        return T_flange[..., :3, 3] + T_flange[..., :3, :3] @ self._wrist_in_flange

    def sew_angle(self, q: np.ndarray) -> np.ndarray:
        """ABB arm angle (radians, in [-pi, pi)) of configuration(s) q (..., 7).

        Conventional SEW angle (Elias & Wen, arXiv 2505.23111): shoulder S on ABB axis 1, wrist W on
        ABB axis 6, shoulder-elbow direction along the elbow axis, plus pi/2, measured against
        :attr:`reference`.
        """
        q = self._check_q(q)
        R = self._rotations(q)
        o = self._origins(R)
        h = np.einsum("...ij,j->...i", R[..., 3, :, :], self.H[3])
        wrist = o[..., 6, :] + np.einsum("...ij,j->...i", R[..., 6, :, :], self._wrist_zero - self.O[6])
        return self.sew_from_points(wrist, h)

    def sew_from_points(self, wrist: np.ndarray, elbow_dir: np.ndarray) -> np.ndarray:
        """Arm angle from the wrist point and the shoulder-elbow direction (both in yumi_body)."""
        e_sw = wrist - self.shoulder
        e_sw = e_sw / np.linalg.norm(e_sw, axis=-1, keepdims=True)
        c = np.cross(e_sw, self.reference)
        y = -np.einsum("...i,...i->...", np.cross(e_sw, c), elbow_dir)
        x = -np.einsum("...i,...i->...", c, elbow_dir)
        return wrap_to_pi(np.arctan2(y, x))

    def sew_plane(self, wrist: np.ndarray, psi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(e_SW, e_CE, n_SEW) for wrist point (3,) and arm angle psi: the elbow direction must lie in
        the half-plane spanned by e_SW and e_CE, whose normal is n_SEW."""
        e_sw = wrist - self.shoulder
        e_sw = e_sw / np.linalg.norm(e_sw)
        c = np.cross(e_sw, self.reference)
        cn = np.linalg.norm(c)
        if cn < 1e-12:
            raise InputError("the shoulder-wrist line is parallel to the arm-angle reference: arm angle undefined")
        c = c / cn
        d = np.cross(e_sw, c)  # unit, perpendicular to e_sw
        # psi = atan2(-d.h, -c.h): the in-plane direction with that angle is -(cos psi c + sin psi d)
        e_ce = -(np.cos(psi) * c + np.sin(psi) * d)
        n_sew = np.cross(e_sw, e_ce)
        return e_sw, e_ce, n_sew
