"""Where each arm can reach, with the real kinematics and joint limits.

``sample_workspace`` draws uniform joint configurations inside the limits and keeps the TCP
positions, marking those where the gripper points down (tool z within a tolerance of -z, as when
holding a cup upright from above). ``reach`` answers "can this arm hold a cup at (x, y, z) upright,
and with what margin to its limits?" exactly, with the complete IK over arm angles and yaw.

Frames: positions are the TCP in ``yumi_body``, metres. The table top is z = -0.1 m in it
(:data:`lattebot.robot.frames.TABLE_TOP_IN_BODY`: the YuMi's body stands on the table).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lattebot.errors import InputError, UnreachableError
from lattebot.robot import yumi
from lattebot.robot.frames import TABLE_TOP_IN_BODY
from lattebot.robot.geometry import rot

#: Table top height in yumi_body (m), from the one frames module.
TABLE_Z = TABLE_TOP_IN_BODY
#: How far from straight down the tool axis may be and still count as pointing down (rad).
DOWN_TOLERANCE = np.deg2rad(20.0)


@dataclass(frozen=True)
class WorkspaceSample:
    """TCP positions (N, 3) m of ``side`` for N uniform in-limit configurations, and which of them
    point the gripper down (N,) bool."""

    side: str
    positions: np.ndarray
    pointing_down: np.ndarray


def sample_workspace(side: str, n: int = 1_000_000, seed: int = 0, chunk: int = 200_000,
                     progress: bool = False) -> WorkspaceSample:
    """Sample ``n`` configurations of one arm uniformly inside its joint limits (batched FK)."""
    if n < 1:
        raise InputError(f"number of samples must be positive, got {n}")
    arm = yumi.arm(side)
    rng = np.random.default_rng(seed)
    positions = np.empty((n, 3))
    down = np.empty(n, dtype=bool)
    starts = range(0, n, chunk)
    if progress:
        from tqdm import tqdm

        starts = tqdm(starts, desc=f"{side} arm workspace", unit="chunk")
    cos_tol = np.cos(DOWN_TOLERANCE)
    for start in starts:
        stop = min(n, start + chunk)
        T = arm.fk(rng.uniform(arm.lower, arm.upper, size=(stop - start, 7)), frame="tcp")
        positions[start:stop] = T[:, :3, 3]
        down[start:stop] = -T[:, 2, 2] >= cos_tol
    return WorkspaceSample(side, positions, down)


def sample_pointing_down(side: str, n: int = 1_000_000, seed: int = 0, chunk: int = 100_000) -> np.ndarray:
    """TCP positions (M, 3) of in-limit configurations whose tool z points exactly down.

    Joints 1-4 and 7 are drawn uniformly; ABB axes 4 and 5 (chain 5, 6) are then solved so the tool
    axis is -z (IK-Geo subproblem 2 as SP4 + SP1; joint 7 turns about the tool axis, so it only sets
    the yaw). Both branches are kept and out-of-limit solutions dropped: an exact sample of the
    dexterous set, far denser than filtering uniform samples.
    """
    from lattebot.robot.subproblems import sp1, sp4

    arm = yumi.arm(side)
    rng = np.random.default_rng(seed)
    H = arm.H
    tool_axis = arm.frames["tcp"].zero_pose[:3, 2]  # the flange z at q = 0, in yumi_body
    out = []
    for start in range(0, n, chunk):
        m = min(chunk, n - start)
        q = rng.uniform(arm.lower, arm.upper, size=(m, 7))
        R04 = arm._rotations(q)[:, 3]
        v = np.einsum("nji,j->ni", R04, np.array([0.0, 0.0, -1.0]))
        # rot(H6, q6) tool = rot(H5, -q5) v
        t5, ls = sp4(H[5], v, H[4], float(H[5] @ tool_axis))
        for branch in range(2):
            minus_q5 = t5[:, branch]
            target = np.einsum("nij,nj->ni", rot(H[4], minus_q5), v)
            q6, _ = sp1(np.broadcast_to(tool_axis, target.shape), target, H[5])
            qb = q.copy()
            qb[:, 4] = (-minus_q5 + np.pi) % (2 * np.pi) - np.pi
            qb[:, 5] = q6
            keep = ~ls & arm.within_limits(qb)
            out.append(arm.fk(qb[keep], frame="tcp")[:, :3, 3])
    return np.concatenate(out) if out else np.zeros((0, 3))


@dataclass(frozen=True)
class Reach:
    """Whether ``side`` can put its TCP at a point (pointing down if asked), and how well: the joint
    configuration with the largest margin to the limits (rad), its arm angle and yaw (rad), and the
    smallest singular value of its Jacobian (distance from a singularity)."""

    side: str
    reachable: bool
    margin: float
    q: np.ndarray | None
    psi: float | None
    yaw: float | None
    sigma_min: float | None
    #: With ``clearance``: when no collision-free solution was found but some in-limit ones were,
    #: the pair that blocked the best of them (e.g. "gripper_r / yumi_body"), else None.
    blocked_by: str | None = None


def down_pose(position: np.ndarray, yaw: float) -> np.ndarray:
    """TCP pose at ``position`` with the tool z axis straight down and the fingers turned by ``yaw``."""
    T = np.eye(4)
    T[:3, :3] = rot(np.array([0.0, 0.0, 1.0]), yaw) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = position
    return T


def reach(side: str, position: np.ndarray, upright: bool = True, yaw_steps: int = 12, psi_steps: int = 24,
          clearance: bool = False) -> Reach:
    """Best way for ``side`` to reach ``position`` (3,) m in yumi_body; with ``upright`` the tool
    points down and any yaw is allowed, otherwise any orientation of a coarse set is tried.

    With ``clearance``, only solutions the planner would accept count: the arm clear of the body
    (at contact) and of the table (by the planner's clearance), as :class:`CollisionModel` checks
    them, with the other arm at home."""
    position = np.asarray(position, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise InputError(f"position must be three finite numbers (x, y, z in metres), got {position!r}")
    arm = yumi.arm(side)
    if np.linalg.norm(position - arm.shoulder) > arm.max_reach + 0.12:
        return Reach(side, False, -np.inf, None, None, None, None)
    yaws = np.linspace(-np.pi, np.pi, yaw_steps, endpoint=False)
    targets = [down_pose(position, yaw) for yaw in yaws]
    if not upright:
        for axis in np.eye(3):
            for angle in (np.pi / 2, -np.pi / 2):
                T = np.eye(4)
                T[:3, :3] = rot(axis, angle)
                T[:3, 3] = position
                targets.append(T)
    found = []  # (q, psi, target index) of every in-limit solution
    for k, T in enumerate(targets):
        for psi in np.linspace(-np.pi, np.pi, psi_steps, endpoint=False):
            try:
                Q = arm.ik(T, psi, frame="tcp")
            except UnreachableError:  # the wrist point is out of reach for this yaw
                continue
            found.extend((q, float(psi), k) for q in Q)
    if not found:
        return Reach(side, False, -np.inf, None, None, None, None)
    Q = np.array([f[0] for f in found])
    margins = np.minimum(Q - arm.lower, arm.upper - Q).min(axis=1)
    i = int(np.argmax(margins))
    if clearance:
        # Best margin first, a batch at a time: the clearance check costs far more than the IK.
        order = np.argsort(-margins, kind="stable")
        blocked_by, i = None, -1
        for start in range(0, len(order), 32):
            batch = order[start:start + 32]
            free, worst = _clear_of_body_and_table(side, Q[batch])
            if blocked_by is None:
                blocked_by = worst[0]
            if np.any(free):
                i = int(batch[int(np.argmax(free))])
                break
        if i < 0:
            return Reach(side, False, -np.inf, None, None, None, None, blocked_by)
    q, psi, k = found[i]
    sigma = float(np.linalg.svd(arm.jacobian(q, frame="tcp"), compute_uv=False)[-1])
    yaw = float(yaws[k]) if k < yaw_steps else None
    return Reach(side, True, float(margins[i]), q, psi, yaw, sigma)


def _clear_of_body_and_table(side: str, Q: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Which of the configurations Q (N, 7) of ``side`` the planner's clearance model accepts against
    the body and the table (the other arm at home), and for each the pair closest to failing."""
    from lattebot.motion.collision import CollisionModel
    from lattebot.motion.trajectory import arm_slice

    cm = CollisionModel()
    q14 = np.tile(np.concatenate([yumi.HOME["left"], yumi.HOME["right"]]), (len(Q), 1))
    q14[:, arm_slice(side)] = Q
    own = set(cm.names[side])
    margins, pairs = [], []
    for pair, d in cm.distances(q14).items():
        link, other = pair.split(" / ")
        if link in own and other in ("yumi_body", "table"):
            limit = 0.0 if other == "yumi_body" else cm.clearance
            margins.append(d - limit)
            pairs.append(pair)
    m = np.stack(margins, axis=1)
    return m.min(axis=1) >= 0.0, [pairs[j] for j in m.argmin(axis=1)]


def voxel_table(samples: list[WorkspaceSample], voxel: float = 0.04) -> tuple[np.ndarray, list[str]]:
    """Reachability per voxel (edge ``voxel`` m): rows of voxel centre (x, y, z) and, per arm, the
    number of samples reaching it and of those pointing down. Returns (table, column names)."""
    lo = np.floor(np.min([s.positions.min(axis=0) for s in samples], axis=0) / voxel) * voxel
    keys = [np.floor((s.positions - lo) / voxel).astype(np.int64) for s in samples]
    shape = np.max([k.max(axis=0) for k in keys], axis=0) + 1
    columns = ["x", "y", "z"]
    counts = []
    for s, k in zip(samples, keys):
        flat = np.ravel_multi_index(k.T, shape)
        counts.append(np.bincount(flat, minlength=int(np.prod(shape))))
        counts.append(np.bincount(flat[s.pointing_down], minlength=int(np.prod(shape))))
        columns += [f"{s.side}_reach", f"{s.side}_down"]
    occupied = np.nonzero(np.sum(counts[::2], axis=0))[0]
    centres = (np.stack(np.unravel_index(occupied, shape), axis=1) + 0.5) * voxel + lo
    return np.column_stack([centres] + [c[occupied] for c in counts]), columns
