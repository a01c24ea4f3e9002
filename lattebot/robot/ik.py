"""Complete arm-angle inverse kinematics and a fast local IK for one YuMi arm.

``ik(T, psi)`` returns every joint configuration within the limits whose flange pose is T and whose
ABB arm angle is psi. YuMi has no closed-form shoulder or wrist, and the problem is genuinely
two-dimensional (Elias & Wen, arXiv 2505.23111), so we search. The design (docs/ik-design.md):

1. Search over (q2, q6), the middle joints of the two "intersecting pairs". With q2 fixed, ABB axes 1
   and 7 meet at a known point X13 on axis 1; with q6 fixed, ABB axes 4 and 6 meet at a known point
   X57 on axis 6. The elbow axis (ABB axis 3, the arm angle's shoulder-elbow direction) is the normal
   of the plane through both points, which the arm angle also constrains, so it follows in closed form.
2. Then q1 by SP4, q3 by SP1, q4 by SP1, q5 and q7 by SP1. Two scalar residuals remain: the elbow
   reach (|X57 - o4| in the elbow plane) and the wrist alignment.
3. Grid cells where both residuals vanish (sign changes, near misses, SP4's fold) are searched on a
   sub-grid for a seed; Newton's method on the full 7x7 augmented system (pose + arm angle) polishes
   each to < 1e-14.

``ik_nearest(T, q_seed)`` is damped least squares from a seed, compiled with numba, for dense paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lattebot.errors import (ConvergenceError, InputError, JointLimitError, LattebotError, NotRigidError,
                             UnreachableError)
from lattebot.robot import _gridnode, _local, _pack, _search
from lattebot.robot.geometry import check_rigid
from lattebot.robot.kinematics import Arm
from lattebot.robot.self_motion import SelfMotion, probe_starts, self_motion

#: Grid over (q2, q6) for the complete IK. Chosen by the completeness benchmark (docs/ik-design.md).
GRID_Q2 = 40
GRID_Q6 = 46
#: A cell whose residuals come within this fraction of their spread of zero is searched too.
NEAR_MISS = 0.25
#: The same for cells that straddle SP4's fold, where a root can sit in a thin sliver next to it.
NEAR_FOLD = 1.0
#: Each candidate cell is searched on a SUBGRID x SUBGRID sub-grid for the best Newton seed.
SUBGRID = 4
#: Newton iterations per seed; roots whose augmented Jacobian has a smaller singular value than
#: PARTNER_SIGMA get a search for a close partner root.
NEWTON_ITERS = 12
PARTNER_SIGMA = 0.03
#: Every returned solution satisfies |pose error| and |arm-angle error| below this (m, rad).
RESIDUAL_TOL = 1e-10
#: Newton's root test (largest component of the residual): half the bound, so that the rotation
#: error's norm (up to sqrt(3) times its largest component) stays below RESIDUAL_TOL too.
ACCEPT_TOL = RESIDUAL_TOL / 2
#: Batches of at least this many poses are solved on numba's threads (one pose per task).
PARALLEL_FROM = 8
#: Smallest singular value of the augmented Jacobian below which a solution is flagged near-singular.
SINGULAR_SIGMA = 1e-3


@dataclass(frozen=True)
class IKSolutions:
    """All IK solutions of one (T, psi): q (k, 7) radians in chain order, the final residual of each
    (max of position error in m, rotation error in rad and arm-angle error in rad), the smallest
    singular value of the 7x7 augmented Jacobian, and which are near-singular."""

    q: np.ndarray
    residual: np.ndarray
    sigma_min: np.ndarray
    near_singular: np.ndarray

    def __len__(self) -> int:
        return len(self.q)


class IKArm(Arm):
    """An :class:`Arm` with complete arm-angle IK (:meth:`ik`) and local IK (:meth:`ik_nearest`)."""

    def __init__(self, description, reference="z") -> None:  # type: ignore[no-untyped-def]
        super().__init__(description, reference)
        q2 = _grid_nodes(self.lower[1], self.upper[1], GRID_Q2)
        q6 = _grid_nodes(self.lower[5], self.upper[5], GRID_Q6)
        self._flange_zero = self.frames["flange"].zero_pose
        # T_frame = T_flange @ offset, so T_flange = T_frame @ inv(offset): fixed per frame.
        self._frame_to_flange = {name: np.linalg.inv(np.linalg.inv(self._flange_zero) @ f.zero_pose)
                                 for name, f in self.frames.items() if f.moved_by == 7}
        self._flange_offset = {**self._frame_to_flange, "flange": np.eye(4)}
        self._pack = _pack.pack_arm(self.H, self.O, self._flange_zero[:3, :3], self._flange_zero[:3, 3],
                                      self.shoulder, self._wrist_zero, self.reference, self.lower, self.upper)
        # the grid's nodes as _pack keeps them (the ridge search, the seeds' chains) and in the joint-aligned
        # frames of _gridnode (the grid and its sub-grids)
        self._grid_pack = (*_pack.pack_grid(self._pack, q2, q6), *_gridnode.pack_frames(self._pack, q2, q6))
        self._probe_starts = probe_starts(self)  # the self-motion's local-solve seeds
        wide = np.full(7, 10.0)  # and their local solves, unclamped
        self._free_pack = _pack.pack_arm(self.H, self.O, self._flange_zero[:3, :3], self._flange_zero[:3, 3],
                                         self.shoulder, self._wrist_zero, self.reference, -wide, wide)
        self._r = np.empty((2, 3, len(q2), len(q6)))  # grid residuals, scratch
        self._pose = np.empty(_pack.POSE_SIZE)  # one prepared target, scratch
        self._max_reach: float | None = None

    # ------------------------------------------------------------------ public IK
    def _flange_target(self, T: np.ndarray, frame: str) -> np.ndarray:
        T = check_rigid(T)
        if frame == "flange":
            return T
        f = self._frame(frame)
        if f.moved_by != 7:
            raise InputError(f"IK targets must be attached after joint 7 (flange, tcp, link 7); {frame!r} is not")
        return T @ self._frame_to_flange[frame]

    @property
    def max_reach(self) -> float:
        """Largest shoulder-wrist distance (m) inside the joint limits, found once by sampling and refining."""
        if self._max_reach is None:
            rng = np.random.default_rng(0)
            q = rng.uniform(self.lower, self.upper, size=(20000, 7))
            dist = np.linalg.norm(self.wrist_point(self.fk(q)) - self.shoulder, axis=-1)
            best = q[np.argsort(dist)[-8:]]
            from scipy.optimize import minimize

            grad = np.empty(7)

            def neg(x: np.ndarray) -> tuple[float, np.ndarray]:
                return -_local.wrist_reach(self._pack, x, grad), -grad

            bounds = list(zip(self.lower, self.upper))
            self._max_reach = max(-minimize(neg, x0, jac=True, bounds=bounds, method="L-BFGS-B").fun for x0 in best)
        return self._max_reach

    def ik_solutions(self, T: np.ndarray, psi: float, frame: str = "flange") -> IKSolutions:
        """All solutions within joint limits of flange(frame) pose T (4x4, yumi_body) and arm angle psi,
        with their residuals and a near-singularity flag. See :meth:`ik`."""
        q, err, sigma = self._solve(T, psi, frame, True)
        return IKSolutions(q, err, sigma, sigma < SINGULAR_SIGMA)

    def _solve(self, T: np.ndarray, psi: float, frame: str, sigmas: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The complete solve of one pose: (q, residual, sigma); without ``sigmas`` the sigma of a root far
        from singular is only a lower bound (the q are the same: ``_search.solve``)."""
        if type(psi) is not float:
            try:
                psi = float(psi)
            except (TypeError, ValueError) as exc:
                raise InputError(f"arm angle psi must be a number (radians), got {psi!r}") from exc
        if not math.isfinite(psi):
            raise InputError("arm angle psi must be finite (radians)")
        Tf = self._flange_target(T, frame)
        # the pose's parts (R_07, o_7, the arm-angle half-plane) and the search in compiled code
        reach, defined = _pack.prepare_pose(self._pack, Tf, psi, self._pose)
        if reach > self.max_reach + 1e-9:
            out = reach - self.max_reach
            raise UnreachableError(
                f"pose is out of reach of the {self.side} arm by {out * 1000:.1f} mm: the wrist point is "
                f"{reach * 1000:.1f} mm from the shoulder, the arm reaches at most {self.max_reach * 1000:.1f} mm",
                distance=out,
            )
        if not defined:
            raise InputError("the shoulder-wrist line is parallel to the arm-angle reference: arm angle undefined")
        return _search.solve(self._pack, self._grid_pack, self._pose, self._r, NEAR_MISS, NEAR_FOLD, SUBGRID,
                             NEWTON_ITERS, PARTNER_SIGMA, ACCEPT_TOL, sigmas)

    def ik(self, T: np.ndarray, psi: float | np.ndarray, frame: str = "flange") -> np.ndarray | list[np.ndarray]:
        """Every configuration within the joint limits with fk(q, frame) == T and sew_angle(q) == psi.

        T: (4, 4) pose in yumi_body (metres). psi: ABB arm angle (radians). Returns (k, 7) in chain
        order, each polished to residual < 1e-10; (0, 7) when (T, psi) has no solution in the limits.
        Batched: T (N, 4, 4) and psi (N,) give a list of N such arrays, solved in one compiled call.
        Raises :class:`UnreachableError` (with the distance) when T is beyond the arm's reach and
        :class:`InputError` for a malformed T or psi.
        """
        if isinstance(T, np.ndarray) and T.ndim == 3:
            return [s.q for s in self.ik_solutions_batch(T, psi, frame)]
        return self._solve(T, psi, frame, False)[0]  # the answer's sigma_min is not needed

    def ik_solutions_batch(self, T: np.ndarray, psi: np.ndarray, frame: str = "flange") -> list[IKSolutions]:
        """:meth:`ik_solutions` for N poses T (N, 4, 4) and arm angles psi (N,) (or one psi for all)."""
        try:
            T = np.asarray(T, dtype=np.float64)
            psi = np.broadcast_to(np.asarray(psi, dtype=np.float64), T.shape[:1]).copy()
        except (TypeError, ValueError) as exc:
            raise InputError(f"poses must be an (N, 4, 4) array and psi N arm angles (radians): {exc}") from exc
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise InputError(f"poses must have shape (N, 4, 4), got {T.shape}")
        if not np.all(np.isfinite(psi)):
            raise InputError("arm angle psi must be finite (radians)")
        bad = np.nonzero(~_local.rigid_batch(np.ascontiguousarray(T), 1e-6))[0]
        if len(bad):
            try:
                check_rigid(T[bad[0]])
            except InputError as exc:
                raise type(exc)(f"pose {bad[0]}: {exc}") from None
        Tf = np.ascontiguousarray(T @ self._flange_offset[frame] if frame in self._flange_offset
                                  else np.array([self._flange_target(t, frame) for t in T]))
        poses = np.empty((len(T), _pack.POSE_SIZE))
        reach, defined = _pack.prepare_poses(self._pack, Tf, psi, poses)
        far = np.nonzero(reach > self.max_reach + 1e-9)[0]
        if len(far):
            out = float(reach[far[0]] - self.max_reach)
            raise UnreachableError(f"pose {far[0]} (and {len(far) - 1} more) is out of reach of the {self.side} arm "
                                   f"by {out * 1000:.1f} mm", distance=out)
        if not np.all(defined):
            raise InputError(f"pose {int(np.argmin(defined))}: the shoulder-wrist line is parallel to the arm-angle "
                             "reference: arm angle undefined")
        if len(poses) >= PARALLEL_FROM:  # threads over poses: the same answers, bit for bit
            q, err, sigma, counts = _search.solve_batch_parallel(self._pack, self._grid_pack, poses, NEAR_MISS, NEAR_FOLD,
                                                                 SUBGRID, NEWTON_ITERS, PARTNER_SIGMA, ACCEPT_TOL, 32)
        else:
            q, err, sigma, counts = _search.solve_batch(self._pack, self._grid_pack, poses, NEAR_MISS, NEAR_FOLD,
                                                        SUBGRID, NEWTON_ITERS, PARTNER_SIGMA, ACCEPT_TOL)
        ends = np.cumsum(counts)
        return [IKSolutions(q[e - c:e], err[e - c:e], sigma[e - c:e], sigma[e - c:e] < SINGULAR_SIGMA)
                for c, e in zip(counts, ends)]

    def ik_self_motion(self, T: np.ndarray, n: int = 64, frame: str = "flange", full_every: int | None = None,
                       through_limits: bool = True) -> SelfMotion:
        """The self-motion of pose T (4x4, yumi_body): solutions at n arm angles over the whole circle,
        each tagged with its arm angle and branch, continuous along each branch. See
        :func:`lattebot.robot.self_motion.self_motion` (``full_every``: a complete solve at every
        full_every-th arm angle, continuation in between)."""
        return self_motion(self, T, n, frame, full_every, through_limits)

    def _self_motion_check(self, Tf: np.ndarray, psi: float) -> None:
        """Raise where flange pose Tf is out of reach or its arm angle undefined (for ik_self_motion)."""
        reach, defined = _pack.prepare_pose(self._pack, Tf, psi, self._pose)
        if reach > self.max_reach + 1e-9:
            out = reach - self.max_reach
            raise UnreachableError(f"pose is out of reach of the {self.side} arm by {out * 1000:.1f} mm", distance=out)
        if not defined:
            raise InputError("the shoulder-wrist line is parallel to the arm-angle reference: arm angle undefined")

    def _self_motion_seeds(self, Tf: np.ndarray, psis: np.ndarray, full: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Check flange pose Tf and solve it completely at the arm angles psis[full], for the self-motion
        walk: (q (K, 7), arm-angle index (K,))."""
        self._self_motion_check(Tf, float(psis[0]))
        poses = np.empty((len(full), _pack.POSE_SIZE))
        _pack.prepare_poses(self._pack, np.ascontiguousarray(Tf[None].repeat(len(full), 0)), psis[full], poses)
        q, _, _, counts = _search.solve_batch(self._pack, self._grid_pack, poses, NEAR_MISS, NEAR_FOLD, SUBGRID,
                                              NEWTON_ITERS, PARTNER_SIGMA, ACCEPT_TOL)
        return np.ascontiguousarray(q), np.repeat(full, counts).astype(np.int64)

    # ------------------------------------------------------------------ local IK
    def ik_track(self, poses: np.ndarray, q_start: np.ndarray, psi: np.ndarray, frame: str = "flange",
                 max_iter: int = 60, max_step: float = 0.6, max_jump: float | None = None) -> np.ndarray:
        """:meth:`ik_nearest` holding the arm angle along a path, in one compiled call: sample k of
        ``poses`` (N, 4, 4, yumi_body) with arm angle ``psi[k]`` (rad) is seeded by sample k - 1's
        answer (``q_start`` for the first). The answers are those of N such ik_nearest calls, bit for
        bit. Returns (N, 7) radians; raises the error ik_nearest raises at the first sample that fails,
        with the attribute ``sample`` (its index) set on it."""
        try:
            poses = np.ascontiguousarray(poses, dtype=np.float64)
            if poses.ndim != 3 or poses.shape[1:] != (4, 4):
                raise InputError(f"a path must be poses of shape (N, 4, 4), got {poses.shape}")
            psi = np.ascontiguousarray(np.broadcast_to(np.asarray(psi, dtype=np.float64), poses.shape[:1]))
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"a path must be poses (N, 4, 4) and N arm angles (radians): {exc}") from exc
        q_start = np.ascontiguousarray(self._check_q(q_start), dtype=np.float64)
        if q_start.shape != (7,):
            raise InputError(f"q_start must have shape (7,), got {q_start.shape}")
        offset = self._flange_offset.get(frame)
        if offset is None:
            self._flange_target(np.eye(4), frame)  # raises the InputError that names the frame
        Tf = poses if frame == "flange" else poses @ offset
        q = np.empty((len(poses), 7))
        jump = -1.0 if max_jump is None else float(max_jump)
        done = _local.track(self._pack, poses, Tf, q_start, psi, max_iter, max_step, jump, RESIDUAL_TOL, q)
        if done == len(poses):
            return q
        seed = q_start if done == 0 else q[done - 1]
        try:  # the same call again, through ik_nearest, for its error message
            self.ik_nearest(poses[done], seed, frame, psi=psi[done], max_iter=max_iter, max_step=max_step,
                            max_jump=max_jump)
        except LattebotError as exc:
            exc.sample = done  # type: ignore[attr-defined]
            raise
        raise ConvergenceError(f"path sample {done}: ik_nearest succeeded where the path kernel failed")

    def ik_nearest(self, T: np.ndarray, q_seed: np.ndarray, frame: str = "flange", psi: float | None = None,
                   max_iter: int = 60, max_step: float = 0.6, max_jump: float | None = None) -> np.ndarray:
        """The configuration closest to ``q_seed`` reaching pose T (4x4, yumi_body) within the joint limits.

        Without ``psi`` any arm angle will do: damped least squares on the pose from the seed, with the
        analytic Jacobian and the joint limits enforced (the arm may drift along its self-motion over
        a long path). With ``psi`` (rad) the arm angle is held too: Newton on the 7x7 augmented system,
        which keeps a path on one continuous branch. Converges to residual < 1e-10 (m and rad).
        For path tracking the seed is the previous sample's solution; with ``max_jump`` (rad) a
        solution that moves any joint further than that from the seed is a branch switch and refused.

        Raises :class:`ConvergenceError` when the seed is too far from any solution,
        :class:`JointLimitError` when the held-psi solution lies outside the limits, and
        :class:`UnreachableError` when T is beyond reach.
        """
        if not (type(q_seed) is np.ndarray and q_seed.dtype == np.float64 and q_seed.shape == (7,)):
            q_seed = np.asarray(self._check_q(q_seed), dtype=np.float64)
            if q_seed.shape != (7,):
                raise InputError(f"q_seed must have shape (7,), got {q_seed.shape}")
        if not (type(T) is np.ndarray and T.dtype == np.float64 and T.shape == (4, 4)):
            T = check_rigid(T)
        offset = self._flange_offset.get(frame)
        if offset is None:
            self._flange_target(np.eye(4), frame)  # raises the InputError that names the frame
        hold = psi is not None
        if hold:
            try:
                psi = float(psi)
            except (TypeError, ValueError) as exc:
                raise InputError(f"arm angle psi must be a number (radians), got {psi!r}") from exc
            if not math.isfinite(psi):
                raise InputError("arm angle psi must be finite (radians)")
        Tf = T if frame == "flange" else T @ offset
        q = np.empty(7)
        jump = -1.0 if max_jump is None else float(max_jump)
        status, err, iters, joint = _local.nearest(self._pack, T, Tf, q_seed, psi if hold else math.nan, hold,
                                                   max_iter, max_step, jump, RESIDUAL_TOL, q)
        if status == _local.NOT_CONVERGED and not hold:
            # damped least squares stalled: again, with Newton holding the seed's arm angle as the fallback
            status, err, iters, joint = _local.nearest(self._pack, T, Tf, q_seed, float(self.sew_angle(q_seed)),
                                                       False, max_iter, max_step, jump, RESIDUAL_TOL, q)
        if status == _local.OK:
            return q
        if status == _local.NOT_RIGID:
            check_rigid(T)  # raises the specific NotRigidError
            raise NotRigidError("pose is not a rigid transform")
        if status == _local.BAD_SEED:
            self._check_q(q_seed)  # raises: joint angles contain NaN or infinity
        if status == _local.NOT_CONVERGED:
            Tf = self._flange_target(T, frame)
            reach = float(np.linalg.norm(self.wrist_point(Tf) - self.shoulder))
            if reach > self.max_reach + 1e-9:
                out = reach - self.max_reach
                raise UnreachableError(f"pose is out of reach of the {self.side} arm by {out * 1000:.1f} mm",
                                       distance=out)
            raise ConvergenceError(
                f"ik_nearest did not converge from the seed in {iters} iterations (error {err:.2e}); "
                "the seed is too far from a solution, a singularity or a joint limit is in the way: "
                "use ik(T, psi) for all solutions, or a closer seed"
            )
        if status == _local.JUMP:
            raise ConvergenceError(
                f"the nearest solution found moves {self.joint_names[joint]} by {abs(q[joint] - q_seed[joint]):.2f} rad "
                f"from the seed (more than max_jump = {max_jump} rad): a branch switch, not path tracking. Near a "
                "singularity hold the arm angle (psi=...) or plan a joint move"
            )
        bad = [f"{n} = {v:.4f} rad (limits {lo:.4f} .. {hi:.4f})"
               for n, v, lo, hi in zip(self.joint_names, q, self.lower, self.upper) if not lo - 1e-9 <= v <= hi + 1e-9]
        raise JointLimitError(f"the solution holding arm angle {psi:.4f} rad is outside the joint limits: "
                              + "; ".join(bad))


def _grid_nodes(lower: float, upper: float, n: int) -> np.ndarray:
    """n search nodes over [lower, upper] (slightly widened), denser near 0.

    At q2 = 0 (q6 = 0) ABB axes 1 and 7 (4 and 6) are collinear: the meeting point X13 (X57) runs
    off to infinity and the residuals wind quickly, so the spacing shrinks geometrically there.
    """
    margin = 1e-3
    uniform = np.linspace(lower - margin, upper + margin, n)
    near_zero = np.array([1e-3, 3e-3, 1e-2, 2.5e-2, 5e-2])
    nodes = np.concatenate([uniform, near_zero, -near_zero])
    nodes = nodes[(nodes >= lower - margin) & (nodes <= upper + margin)]
    nodes = np.unique(nodes)
    # Keep nodes off exact zero, where the meeting point is undefined.
    return nodes[np.abs(nodes) > 5e-4]
