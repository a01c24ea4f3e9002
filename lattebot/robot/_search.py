"""Compiled complete arm-angle IK: the (q2, q6) grid of closed-form subproblem chains, candidate
cells, Newton polishing and the assembly of the answer, all in one call per pose.

The geometry is explained in ``ik.py`` and ``docs/ik-design.md``. Per grid point the IK is a short
composition of the IK-Geo subproblems of ``subproblems.py``:

    h        the elbow axis, normal to the plane through X13, X57 and the arm-angle half-plane
    q1       SP4   h . rot(H1, q1) axis3 = 0                         (two branches)
    q3       SP1   rot(H3, q3) H4 = R02^T h
    q4       SP1   rot(H4, q4) u = R03^T (X57 - o4)                  residual 1: the radii differ
    q5, q7   SP1   after the wrist alignment                        residual 2: H5 . R47 H7 mismatch

Arrays: ``arm`` is the chain (H, O, flange, SEW points, limits) packed by ``_pack.pack_arm``, ``grid``
the target-independent grid data packed by ``_pack.pack_grid``, ``pose`` one target (``_pack``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _chain
from lattebot.robot import _vec as v3
from lattebot.robot._pack import (arm_er, arm_Fp, arm_FR, arm_H, arm_lower, arm_O, arm_S, arm_upper, arm_W0,
                                  grid_axis3, grid_R2, grid_w6, grid_X13, pose_e_ce,
                                  pose_n_sew, pose_o7, pose_R07, pose_T, shoulder_node, wrist_node)
from lattebot.robot.subproblems import sp1_xy, sp4_cs

_JIT = dict(cache=True, error_model="numpy")

#: Newton restarts for a close partner of a near-singular root, along its augmented null direction
#: (rad). Near q6 = 0 (q2 = 0) two axes are almost collinear, the roots lie along a near-continuum in
#: (q5, q7) ((q1, q3)), and a partner can sit more than a radian away along it.
PARTNER_ROUNDS = 3
#: The partner search stops once a pose has this many distinct roots (a continuum has infinitely many).
MAX_ROOTS = 64
#: Below this smallest singular value a root is on a continuum (exactly singular): no partner search,
#: one representative per continuum.
CONTINUUM_SIGMA = 1e-7
#: Roots with |q6| or |q2| below this (rad) get a Newton start at their wrist (shoulder) flip.
FLIP_NEAR = 0.1
#: Ridge seeds (ridge_seeds): the alignment residual's ridge is searched on the grid row nearest
#: q6 = RIDGE_ROW (rad) by RIDGE_ITERS golden-section steps per interval (0.17 rad -> 3e-5 rad); roots
#: with |q6| up to RIDGE_Q6 (rad) are seeded where the reach residual at the vertex is below RIDGE_TOL (m).
RIDGE_ROW = 0.01
RIDGE_ITERS = 14
RIDGE_Q6 = 0.2
RIDGE_TOL = 1e-2
#: Refinements of a vertex root's (q2, q6) (_ridge_q6).
RIDGE_ROUNDS = 2
#: Newton runs that end with a residual in [STALL_FROM, STALLED) are run again (_polish_arm).
STALL_FROM = 1e-11
STALLED = 1e-6
PARTNER_STEPS = np.array([-3.0, -2.2, -1.5, -1.0, -0.6, -0.3, -0.1, -0.03, 0.03, 0.1, 0.3, 0.6, 1.0, 1.5, 2.2, 3.0])


# ------------------------------------------------------------------ one grid point
@numba.njit(**_JIT, inline="always")
def _elbow_axis(n_sew, e_ce, X13, X57):  # type: ignore[no-untyped-def]
    """The elbow axis h: normal to the plane through X13 and X57 that holds n_SEW, on e_CE's side."""
    hdir = v3.cross(n_sew, v3.sub(X57, X13))
    return v3.scale(math.copysign(1.0, v3.dot(hdir, e_ce)) / math.sqrt(v3.dot(hdir, hdir)), hdir)


@numba.njit(**_JIT, inline="always")
def _after_q1(H, O, R2, c1, s1, h, g0, z7, u, rad_u, d6):  # type: ignore[no-untyped-def]
    """The chain after q1 (cos c1, sin s1): q3 by SP1, q4 by SP1, the two residuals.

    g0 = X57 - o1 (the joint-1 origin), z7 the world axis 7; u, rad_u: the wrist meeting point seen from
    joint 4 and its radius about H4; d6 = H5 . rot(H6, q6) H7. Returns (reach, alignment, x3, y3, x4, y4)
    with q3 = atan2(y3, x3), q4 = atan2(y4, x4).
    """
    H1, H3, H4, H5 = v3.row(H, 0), v3.row(H, 2), v3.row(H, 3), v3.row(H, 4)
    t4 = v3.mtv(R2, v3.rot_v(H1, c1, -s1, h))  # R02^T h
    x3, y3 = sp1_xy(H4, t4, H3)
    n3 = 1.0 / math.sqrt(x3 * x3 + y3 * y3)
    c3, s3 = x3 * n3, y3 * n3
    # w = X57 - o4, with o4 = o1 + R01 (D10 + R2 (D21 + R23 D32)); v = R03^T w
    D = v3.axpy(1.0, v3.mv(R2, v3.axpy(1.0, v3.rot_v(H3, c3, s3, v3.sub(v3.row(O, 3), v3.row(O, 2))),
                                       v3.sub(v3.row(O, 2), v3.row(O, 1)))), v3.sub(v3.row(O, 1), v3.row(O, 0)))
    w = v3.sub(g0, v3.rot_v(H1, c1, s1, D))
    v = v3.rot_v(H3, c3, -s3, v3.mtv(R2, v3.rot_v(H1, c1, -s1, w)))
    v_ax = v3.dot(v, H4)
    rad_v = math.sqrt(max(0.0, v3.dot(v, v) - v_ax * v_ax))
    x4, y4 = sp1_xy(u, v, H4)
    n4 = 1.0 / math.sqrt(x4 * x4 + y4 * y4)
    c4, s4 = x4 * n4, y4 * n4
    # alignment: H5 . R47 H7 = (rot(H4, q4) H5) . (R03^T z7) must equal H5 . rot(H6, q6) H7
    z7_3 = v3.rot_v(H3, c3, -s3, v3.mtv(R2, v3.rot_v(H1, c1, -s1, z7)))
    return rad_v - rad_u, v3.dot(v3.rot_v(H4, c4, s4, H5), z7_3) - d6, x3, y3, x4, y4


@numba.njit(**_JIT, inline="always")
def _node(H, O, z7, o7, n_sew, e_ce, R2, X13, axis3, lam7, u, rad_u, d6, branch):  # type: ignore[no-untyped-def]
    """The two residuals at one grid node and SP4 branch, and whether it lies beyond SP4's fold:
    (reach, alignment, fold). The q2 node is given as rot(H2, q2), X13 and axis 3 (R2 H3); the q6
    node as lam7 (X57 along axis 7), u, rad_u and d6 (see _after_q1); z7, o7, n_sew, e_ce from the pose."""
    X57 = v3.axpy(lam7, z7, o7)
    h = _elbow_axis(n_sew, e_ce, X13, X57)
    ca, sa, cb, sb, fold = sp4_cs(h, axis3, v3.row(H, 0), 0.0)
    c1 = ca if branch == 0 else cb
    s1 = sa if branch == 0 else sb
    res = _after_q1(H, O, R2, c1, s1, h, v3.sub(X57, v3.row(O, 0)), z7, u, rad_u, d6)
    return res[0], res[1], fold


@numba.njit(**_JIT)
def grid_residuals(arm, grid, pose, r):  # type: ignore[no-untyped-def]
    """Residuals on the whole (q2, q6) grid for both SP4 branches into r (2, 3, n2, n6):
    r[b, 0] the reach, r[b, 1] the alignment, r[b, 2] 1.0 beyond SP4's fold else 0.0.

    Everything that depends on q2 alone is hoisted out of the innermost loop over q6, which runs once
    per branch over the q6 nodes' structure-of-arrays data (grid_w6) so that LLVM vectorises it
    (both branches in one body, or the q6 nodes read row-wise, and it does not: 2.4x slower).
    """
    H, O = arm_H(arm), arm_O(arm)
    R2g, X13g, A3g, W = grid_R2(grid), grid_X13(grid), grid_axis3(grid), grid_w6(grid)
    z7 = v3.mv(pose_R07(pose), v3.row(H, 6))
    o7, e_ce, n_sew = pose_o7(pose), pose_e_ce(pose), pose_n_sew(pose)
    n2, n6 = R2g.shape[0], W.shape[1]
    for i in range(n2):
        R2 = v3.mat_row(R2g, i)
        X13 = v3.row(X13g, i)
        axis3 = v3.row(A3g, i)
        for b in range(2):
            for j in range(n6):
                r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, R2, X13, axis3, W[0, j], (W[1, j], W[2, j], W[3, j]),
                                     W[4, j], W[5, j], b)
                r[b, 0, i, j] = r0
                r[b, 1, i, j] = r1
                r[b, 2, i, j] = 1.0 if fold else 0.0


@numba.njit(**_JIT)
def point(arm, pose, R2, X13, R6, lam7, lam5, branch, q_out):  # type: ignore[no-untyped-def]
    """The chain at one (q2, q6) node (given as rot(H2, q2), X13, rot(H6, q6), lam7, lam5) and SP4 branch.

    Returns (reach, alignment, beyond SP4's fold); with a non-empty q_out also writes q1, q3, q4, q5, q7
    into it (q2 and q6 are the caller's).
    """
    H, O = arm_H(arm), arm_O(arm)
    H1, H5, H7 = v3.row(H, 0), v3.row(H, 4), v3.row(H, 6)
    z7, o7 = v3.mv(pose_R07(pose), H7), pose_o7(pose)
    X57 = v3.axpy(lam7, z7, o7)
    h = _elbow_axis(pose_n_sew(pose), pose_e_ce(pose), X13, X57)
    ca, sa, cb, sb, fold = sp4_cs(h, v3.mv(R2, v3.row(H, 2)), H1, 0.0)
    c1, s1 = (ca, sa) if branch == 0 else (cb, sb)
    u = v3.axpy(lam5, H5, v3.sub(v3.row(O, 4), v3.row(O, 3)))
    u_ax = v3.dot(u, v3.row(H, 3))
    rad_u = math.sqrt(max(0.0, v3.dot(u, u) - u_ax * u_ax))
    R6h7 = v3.mv(R6, H7)
    r0, r1, x3, y3, x4, y4 = _after_q1(H, O, R2, c1, s1, h, v3.sub(X57, v3.row(O, 0)), z7, u, rad_u,
                                       v3.dot(H5, R6h7))
    if q_out.shape[0] > 0:
        n3 = 1.0 / math.sqrt(x3 * x3 + y3 * y3)
        c3, s3 = x3 * n3, y3 * n3
        n4 = 1.0 / math.sqrt(x4 * x4 + y4 * y4)
        c4, s4 = x4 * n4, y4 * n4
        R07 = pose_R07(pose)
        R03 = v3.mm(v3.mm(v3.rot_cs(H1, c1, s1), R2), v3.rot_cs(v3.row(H, 2), c3, s3))
        R47 = v3.mtm(v3.mm(R03, v3.rot_cs(v3.row(H, 3), c4, s4)), R07)
        q_out[0] = math.atan2(s1, c1)
        q_out[2] = math.atan2(y3, x3)
        q_out[3] = math.atan2(y4, x4)
        x5, y5 = sp1_xy(R6h7, v3.mv(R47, H7), H5)  # q5 by SP1
        q_out[4] = math.atan2(y5, x5)
        x7, y7 = sp1_xy(v3.mtv(R6, H5), v3.mtv(R47, H5), H7)  # q7 by SP1
        q_out[6] = -math.atan2(y7, x7)
    return r0, r1, fold


@numba.njit(**_JIT)
def grid_seeds(arm, grid, pose, r, near, near_fold, sub):  # type: ignore[no-untyped-def]
    """Seeds from grid cells where both residuals vanish somewhere in the cell.

    A cell is a candidate when, for each residual, its four corners take both signs, or when the
    smallest corner magnitude is below ``near`` times the corner spread: a dip that may hide two close
    roots. Cells that straddle SP4's fold use the looser ``near_fold``: there the residuals behave like
    a square root of the distance to the fold, and a root can hide in the sliver next to it.
    Each candidate is searched on a (sub+1) x (sub+1) sub-grid; the best point there seeds Newton.
    Returns seeds (K, 7), one per candidate cell, and the cells (K, 3): grid indices (i, j) of the
    cell's lower corner and the SP4 branch.
    """
    H, O = arm_H(arm), arm_O(arm)
    G2, G6 = grid[0], grid[1]
    n2, n6 = r.shape[2], r.shape[3]
    cap = (n2 - 1) * (n6 - 1) * 2
    seeds = np.empty((cap, 7))
    cells = np.empty((cap, 3), dtype=np.int64)
    sub_R2 = np.empty((sub + 1, 9))
    sub_X13 = np.empty((sub + 1, 3))
    sub_A3 = np.empty((sub + 1, 3))
    sub_R6 = np.empty((sub + 1, 9))
    sub_l = np.empty((sub + 1, 2))
    sub_w = np.empty((sub + 1, 5))  # u (3), rad_u, d6 of each sub-grid q6 node
    z7 = v3.mv(pose_R07(pose), v3.row(H, 6))
    o7, e_ce, n_sew = pose_o7(pose), pose_e_ce(pose), pose_n_sew(pose)
    sub_q2 = np.empty(sub + 1)
    sub_q6 = np.empty(sub + 1)
    count = 0
    for i in range(n2 - 1):
        for j in range(n6 - 1):
            for b in range(2):
                folds = r[b, 2, i, j] + r[b, 2, i + 1, j] + r[b, 2, i, j + 1] + r[b, 2, i + 1, j + 1]
                tol = near_fold if 0.0 < folds < 4.0 else near
                ok = True
                for c in range(2):
                    lo = 1e300
                    hi = -1e300
                    small = 1e300
                    for di in range(2):
                        for dj in range(2):
                            x = r[b, c, i + di, j + dj]
                            lo = min(lo, x)
                            hi = max(hi, x)
                            small = min(small, abs(x))
                    if not (lo <= 0.0 <= hi or small < tol * (hi - lo)):
                        ok = False
                        break
                if not ok:
                    continue
                # the sub-grid's nodes, then its best non-fold point
                q2a, q2b, q6a, q6b = G2[i, 0], G2[i + 1, 0], G6[j, 0], G6[j + 1, 0]
                for s in range(sub + 1):
                    sub_q2[s] = q2a + (q2b - q2a) * s / sub
                    sub_q6[s] = q6a + (q6b - q6a) * s / sub
                    if abs(sub_q2[s]) >= 1e-4:  # axes 1 and 3 collinear at 0: no meeting point
                        R2, X13 = shoulder_node(H, O, sub_q2[s])
                        sub_R2[s] = R2
                        sub_X13[s] = X13
                        sub_A3[s] = v3.mv(R2, v3.row(H, 2))
                    if abs(sub_q6[s]) >= 1e-4:
                        R6, l7, l5 = wrist_node(H, O, sub_q6[s])
                        sub_R6[s] = R6
                        sub_l[s, 0], sub_l[s, 1] = l7, l5
                        u = v3.axpy(l5, v3.row(H, 4), v3.sub(v3.row(O, 4), v3.row(O, 3)))
                        u_ax = v3.dot(u, v3.row(H, 3))
                        sub_w[s, 0], sub_w[s, 1], sub_w[s, 2] = u
                        sub_w[s, 3] = math.sqrt(max(0.0, v3.dot(u, u) - u_ax * u_ax))
                        sub_w[s, 4] = v3.dot(v3.row(H, 4), v3.mv(R6, v3.row(H, 6)))
                best = 1e300
                bi, bj = -1, -1
                for si in range(sub + 1):
                    if abs(sub_q2[si]) < 1e-4:
                        continue
                    for sj in range(sub + 1):
                        if abs(sub_q6[sj]) < 1e-4:
                            continue
                        r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, v3.mat_row(sub_R2, si), v3.row(sub_X13, si),
                                             v3.row(sub_A3, si), sub_l[sj, 0], (sub_w[sj, 0], sub_w[sj, 1], sub_w[sj, 2]),
                                             sub_w[sj, 3], sub_w[sj, 4], b)
                        score = abs(r0) * 100.0 + abs(r1)
                        if not fold and score < best:
                            best = score
                            bi, bj = si, sj
                q = seeds[count]
                if bi >= 0:
                    point(arm, pose, v3.mat_row(sub_R2, bi), v3.row(sub_X13, bi), v3.mat_row(sub_R6, bj),
                          sub_l[bj, 0], sub_l[bj, 1], b, q)
                    q[1], q[5] = sub_q2[bi], sub_q6[bj]
                else:
                    point(arm, pose, v3.mat_row(G2[:, 1:10], i), v3.row(G2[:, 10:13], i), v3.mat_row(G6[:, 1:10], j),
                          G6[j, 10], G6[j, 11], b, q)
                    q[1], q[5] = q2a, q6a
                cells[count, 0], cells[count, 1], cells[count, 2] = i, j, b
                count += 1
    return seeds[:count].copy(), cells[:count].copy()


@numba.njit(**_JIT, inline="always")
def _ridge_align(H, O, z7, o7, n_sew, e_ce, W, j, b, x):  # type: ignore[no-untyped-def]
    """The alignment residual at (q2 = x, grid row j) on SP4 branch b; -inf beyond SP4's fold."""
    R2, X13 = shoulder_node(H, O, x)
    r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, R2, X13, v3.mv(R2, v3.row(H, 2)), W[0, j],
                         (W[1, j], W[2, j], W[3, j]), W[4, j], W[5, j], b)
    return -math.inf if fold else r1


@numba.njit(**_JIT, inline="always")
def _ridge_reach(H, O, z7, o7, n_sew, e_ce, W, j, b, x):  # type: ignore[no-untyped-def]
    """The reach residual at (q2 = x, grid row j) on SP4 branch b; NaN beyond SP4's fold."""
    R2, X13 = shoulder_node(H, O, x)
    r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, R2, X13, v3.mv(R2, v3.row(H, 2)), W[0, j],
                         (W[1, j], W[2, j], W[3, j]), W[4, j], W[5, j], b)
    return math.nan if fold else r0


@numba.njit(**_JIT)
def _ridge_vertex(H, O, z7, o7, n_sew, e_ce, W, j, b, lo, hi, iters):  # type: ignore[no-untyped-def]
    """The maximum of the alignment residual over q2 in [lo, hi] on grid row j, by golden section."""
    g = 0.6180339887498949
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc = _ridge_align(H, O, z7, o7, n_sew, e_ce, W, j, b, c)
    fd = _ridge_align(H, O, z7, o7, n_sew, e_ce, W, j, b, d)
    for _ in range(iters):
        if fc > fd:
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = _ridge_align(H, O, z7, o7, n_sew, e_ce, W, j, b, c)
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = _ridge_align(H, O, z7, o7, n_sew, e_ce, W, j, b, d)
    return c if fc > fd else d


@numba.njit(**_JIT)
def _ridge_q6(arm, pose, b, x, q6, A, R, phi, rounds):  # type: ignore[no-untyped-def]
    """Refine a root at the ridge's vertex: (q2*, q6) -> (q2*', q6'). At the current q6 the vertex of
    the parabola through three points about x (1e-3, then 2e-4 rad apart) gives q2* and the ridge's
    height h; then d6(q6') = d6(q6) + h, d6(q6) = A + R cos(q6 - phi), on q6's side of phi. The
    vertex's angle alpha_min moves a little with q6, so the first estimate from the grid row can be off
    by a few milliradians, enough to leave Newton's basin at a root with sigma_min ~ 1e-6.
    Returns (q2*', q6'), q6' NaN where the ridge no longer reaches zero."""
    H, O = arm_H(arm), arm_O(arm)
    empty = np.empty(0)
    side = 1.0 if q6 >= phi else -1.0
    for _ in range(rounds):
        R6, l7, l5 = wrist_node(H, O, q6)
        h = 0.0
        for d in (1e-3, 2e-4):
            R2, X13 = shoulder_node(H, O, x - d)
            _, ya, fa = point(arm, pose, R2, X13, R6, l7, l5, b, empty)
            R2, X13 = shoulder_node(H, O, x)
            _, yb, fb = point(arm, pose, R2, X13, R6, l7, l5, b, empty)
            R2, X13 = shoulder_node(H, O, x + d)
            _, yc, fc = point(arm, pose, R2, X13, R6, l7, l5, b, empty)
            curv = ya - 2.0 * yb + yc
            if fa or fb or fc or not curv < 0.0:  # beside SP4's fold, or no maximum: as it was
                return x, q6
            step = min(max(0.5 * d * (ya - yc) / curv, -2.0 * d), 2.0 * d)
            x += step
            h = yb - 0.125 * (ya - yc) * (ya - yc) / curv
        cosine = (A + R * math.cos(q6 - phi) + h - A) / R
        if not -1.0 <= cosine <= 1.0:
            return x, math.nan
        q6 = phi + side * math.acos(cosine)
    return x, q6


@numba.njit(**_JIT)
def ridge_seeds(arm, grid, pose, r, q6_max, tol):  # type: ignore[no-untyped-def]
    """Seeds at the vertex of the wrist-alignment residual's ridge near the wrist singularity.

    Near q6 = 0 axes 5 and 7 are almost collinear, and the alignment residual compares the cosine of
    the angle alpha(q2) between the elbow-side axis 5 and the target's axis 7 with cos(q6)
    (d6 = H5 . rot(H6, q6) H7). Along q2, alpha has a sharp minimum: a ridge of the residual, a few
    milliradians wide, which the grid's nodes (0.08 rad apart) straddle, so neither a corner test nor a
    parabola through three nodes locates it. The roots near q6 = 0 sit at that vertex, with
    cos(q6) = cos(alpha_min): the vertex is where the near-continuum of (q5, q7) touches the pose.

    So on one grid row (RIDGE_ROW) each interval of q2 that may hold the maximum (the two cells about a
    node above its neighbours, a cell across an edge of SP4's fold) is searched by golden section
    for the vertex q2*; alpha_min barely depends on q6, so the root's q6 follows from
    d6(q6) = d6(row) + residual(q2*), both signs, if |q6| <= q6_max. The chain at (q2*, q6) seeds
    Newton when its reach residual is below ``tol`` (m). Returns seeds (K, 7).
    """
    H, O = arm_H(arm), arm_O(arm)
    G2, G6 = grid[0], grid[1]
    W = grid_w6(grid)
    n2, n6 = r.shape[2], r.shape[3]
    z7 = v3.mv(pose_R07(pose), v3.row(H, 6))
    o7, e_ce, n_sew = pose_o7(pose), pose_e_ce(pose), pose_n_sew(pose)
    j = 0
    for k in range(n6):
        if abs(G6[k, 0] - RIDGE_ROW) < abs(G6[j, 0] - RIDGE_ROW):
            j = k
    # d6(q6) = A + B cos q6 + D sin q6 (Rodrigues), = R cos(q6 - phi)
    H5, H6, H7 = v3.row(H, 4), v3.row(H, 5), v3.row(H, 6)
    A = v3.dot(H5, H6) * v3.dot(H6, H7)
    B = v3.dot(H5, H7) - A
    D = v3.dot(H5, v3.cross(H6, H7))
    R, phi = math.hypot(B, D), math.atan2(D, B)
    out = np.empty((24 * n2, 7))
    count = 0
    for b in range(2):
        for i in range(n2):
            for edge in (True, False):
                # the interval of q2 to search, if any: across an edge of SP4's fold (nodes i, i + 1), or
                # about a node above its neighbours (fold nodes and the row's ends count as below)
                fi = r[b, 2, i, j] > 0.5
                if edge:
                    if i + 1 == n2 or fi == (r[b, 2, i + 1, j] > 0.5):
                        continue
                    lo, hi = G2[i, 0], G2[i + 1, 0]
                else:
                    y = r[b, 1, i, j]
                    if fi or not (i == 0 or r[b, 2, i - 1, j] > 0.5 or r[b, 1, i - 1, j] <= y) or not (
                            i == n2 - 1 or r[b, 2, i + 1, j] > 0.5 or r[b, 1, i + 1, j] <= y):
                        continue
                    lo, hi = G2[max(i - 1, 0), 0], G2[min(i + 1, n2 - 1), 0]
                x = _ridge_vertex(H, O, z7, o7, n_sew, e_ce, W, j, b, lo, hi, RIDGE_ITERS)
                if abs(x) < 1e-4:
                    continue
                R2, X13 = shoulder_node(H, O, x)
                r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, R2, X13, v3.mv(R2, v3.row(H, 2)), W[0, j],
                                     (W[1, j], W[2, j], W[3, j]), W[4, j], W[5, j], b)
                if fold or abs(r0) > tol:
                    continue
                # the vertex (roots where the near-continuum touches the pose), then where the reach
                # residual vanishes on the ridge's flank (secant steps along the row)
                for flank in (False, True):
                    if flank:
                        x_v = x
                        for _ in range(2):
                            r0b = _ridge_reach(H, O, z7, o7, n_sew, e_ce, W, j, b, x + 1e-5)
                            if not (math.isfinite(r0b) and r0b != r0):
                                break
                            x -= r0 * 1e-5 / (r0b - r0)
                            r0 = _ridge_reach(H, O, z7, o7, n_sew, e_ce, W, j, b, x)
                        if not (math.isfinite(r0) and 1e-4 < abs(x - x_v) < 0.05 and abs(x) >= 1e-4):
                            break
                        R2, X13 = shoulder_node(H, O, x)
                        r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, R2, X13, v3.mv(R2, v3.row(H, 2)), W[0, j],
                                             (W[1, j], W[2, j], W[3, j]), W[4, j], W[5, j], b)
                        if fold:
                            break
                    cosine = (W[5, j] + r1 - A) / R
                    if not -1.0 <= cosine <= 1.0:
                        continue
                    half = math.acos(cosine)
                    for q6_row in (phi - half, phi + half):
                        # the estimate from the row, and (at the vertex) its refinement
                        for refine in (False, True):
                            x_s, q6 = x, q6_row
                            if refine:
                                if flank:
                                    break
                                x_s, q6 = _ridge_q6(arm, pose, b, x, q6_row, A, R, phi, RIDGE_ROUNDS)
                                if abs(q6 - q6_row) < 1e-5:
                                    break
                            if not abs(q6) <= q6_max or abs(q6) < 1e-4 or abs(x_s) < 1e-4:
                                continue
                            R2, X13 = shoulder_node(H, O, x_s)
                            R6, l7, l5 = wrist_node(H, O, q6)
                            q = out[count]
                            r0q, r1q, fold = point(arm, pose, R2, X13, R6, l7, l5, b, q)
                            if not fold and abs(r0q) < tol:
                                q[1], q[5] = x_s, q6
                                count += 1
    return out[:count].copy()


@numba.njit(**_JIT, inline="always")
def _wrap(x):  # type: ignore[no-untyped-def]
    return (x + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(**_JIT)
def first_of_duplicates(q, tol):  # type: ignore[no-untyped-def]
    """Indices of the rows of q (n, 7), angles wrapped to [-pi, pi), that repeat no earlier kept row
    (difference below tol in every joint, modulo 2 pi)."""
    n = q.shape[0]
    keep = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):
        duplicate = False
        for k in range(count):
            row = keep[k]
            same = True
            for j in range(7):
                d = abs(q[i, j] - q[row, j])
                if min(d, 2 * math.pi - d) > tol:
                    same = False
                    break
            if same:
                duplicate = True
                break
        if not duplicate:
            keep[count] = i
            count += 1
    return keep[:count].copy()


@numba.njit(**_JIT)
def _polish_arm(arm, pose, seeds, max_iter):  # type: ignore[no-untyped-def]
    """Newton from each seed; a run that ends between the root test and STALLED gets max_iter more.

    Next to a root with sigma_min below about 1e-6 Newton converges only linearly and can end at a
    residual of 1e-9 a few 1e-5 rad from the root; a second run from there converges (two such roots
    were missed in 20,000-configuration runs)."""
    q, err = _chain.polish(arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm), arm_er(arm),
                           pose_T(pose), pose[37], seeds, max_iter)
    stalled = np.nonzero((err >= STALL_FROM) & (err < STALLED))[0]
    if stalled.shape[0]:
        q2, err2 = _chain.polish(arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm),
                                 arm_er(arm), pose_T(pose), pose[37], q[stalled], max_iter)
        for n in range(stalled.shape[0]):
            if err2[n] < err[stalled[n]]:
                q[stalled[n]] = q2[n]
                err[stalled[n]] = err2[n]
    return q, err


@numba.njit(**_JIT)
def _converged_distinct(q, err, tol):  # type: ignore[no-untyped-def]
    """The rows with err < tol, wrapped to [-pi, pi), without duplicates (1e-6 per joint)."""
    ok = np.nonzero(err < tol)[0]
    qw = np.empty((ok.shape[0], 7))
    for n in range(ok.shape[0]):
        for j in range(7):
            qw[n, j] = _wrap(q[ok[n], j])
    first = first_of_duplicates(qw, 1e-6)
    return qw[first].copy(), err[ok][first].copy()


@numba.njit(**_JIT)
def _sigmas(arm, pose, q):  # type: ignore[no-untyped-def]
    """Smallest singular value of the augmented Jacobian at each row of q, and its right singular vector."""
    J = _chain.augmented_jacobians(arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm),
                                   arm_er(arm), pose_T(pose), pose[37], q)
    sigma = np.empty(q.shape[0])
    null = np.empty((q.shape[0], 7))
    U = np.empty((7, 7))
    V = np.empty((7, 7))
    for k in range(q.shape[0]):
        sigma[k] = _chain.smallest_singular(J[k], U, V, null[k])
    return sigma, null


@numba.njit(**_JIT)
def _row_less(a, b):  # type: ignore[no-untyped-def]
    for j in range(7):
        if a[j] != b[j]:
            return a[j] < b[j]
    return False


@numba.njit(**_JIT)
def _select(arm, q, err, sigma):  # type: ignore[no-untyped-def]
    """Distinct roots in, with the +-2 pi turns of the joints whose range exceeds a turn; those inside
    the limits out, sorted lexicographically by joint."""
    lower, upper = arm_lower(arm), arm_upper(arm)
    long = np.nonzero(upper - lower > 2 * math.pi - 1e-9)[0]
    variants = 3 ** long.shape[0]
    out_q = np.empty((q.shape[0] * variants, 7))
    out_e = np.empty(q.shape[0] * variants)
    out_s = np.empty(q.shape[0] * variants)
    m = 0
    for k in range(q.shape[0]):
        for v in range(variants):
            code = v
            inside = True
            for j in range(7):
                out_q[m, j] = q[k, j]
            for t in range(long.shape[0]):
                out_q[m, long[t]] += 2 * math.pi * ((code % 3) - 1)
                code //= 3
            for j in range(7):
                if not (lower[j] - 1e-9 <= out_q[m, j] <= upper[j] + 1e-9):
                    inside = False
            if inside:
                out_e[m] = err[k]
                out_s[m] = sigma[k]
                m += 1
    order = np.arange(m)
    for a in range(1, m):  # insertion sort: a few rows
        x = order[a]
        b = a - 1
        while b >= 0 and _row_less(out_q[x], out_q[order[b]]):
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = x
    return out_q[order].copy(), out_e[order].copy(), out_s[order].copy()


@numba.njit(**_JIT)
def _with_flips(arm, pose, q, err, newton_iters, tol):  # type: ignore[no-untyped-def]
    """Add the flipped partners of roots near the wrist (|q6| < FLIP_NEAR) or shoulder (|q2| < FLIP_NEAR)
    singularity: Newton from (q5 +- pi, -q6, q7 +- pi), resp. (q1 +- pi, -q2, q3 +- pi).

    For a spherical wrist that flip is an exact second solution; YuMi's axes 5 and 7 (1 and 3) do not
    intersect, so it is only close, and closest where q6 (q2) is near 0. There the grid, parametrised by
    q6 (q2), cannot see the partner: the meeting point X57 (X13) runs off as 1/q6 and the residuals of
    the partner's cell are a narrow spike between its corners.
    """
    n = 0
    for k in range(q.shape[0]):
        n += (abs(q[k, 5]) < FLIP_NEAR) + (abs(q[k, 1]) < FLIP_NEAR)
    if n == 0:
        return q, err
    seeds = np.empty((4 * n, 7))
    m = 0
    for k in range(q.shape[0]):
        for mid, a, b in ((5, 4, 6), (1, 0, 2)):
            if abs(q[k, mid]) < FLIP_NEAR:
                for sa in (-1.0, 1.0):
                    for sb in (-1.0, 1.0):
                        seeds[m] = q[k]
                        seeds[m, mid] = -q[k, mid]
                        seeds[m, a] += sa * math.pi
                        seeds[m, b] += sb * math.pi
                        m += 1
    q2, err2 = _polish_arm(arm, pose, seeds, newton_iters)
    return _converged_distinct(np.vstack((q, q2)), np.concatenate((err, err2)), tol)


@numba.njit(**_JIT)
def _escaped_corners(arm, grid, pose, r, cells, q, err, tol):  # type: ignore[no-untyped-def]
    """Newton seeds at the corners of the candidate cells whose sub-grid seed converged to a root more
    than a cell width outside the cell: Newton went to another root, and the cell's own may be missed.
    Near a singularity (a corner with |q2| or |q6| below FLIP_NEAR) all four corners, best first;
    elsewhere the best corner only (the smallest 100 |reach| + |alignment|), which found every root
    that the other three found in our samples at a quarter of the cost."""
    G2, G6 = grid[0], grid[1]
    out = np.empty((4 * cells.shape[0], 7))
    scores = np.empty(4)
    m = 0
    for k in range(cells.shape[0]):
        i, j, b = cells[k, 0], cells[k, 1], cells[k, 2]
        q2a, q2b, q6a, q6b = G2[i, 0], G2[i + 1, 0], G6[j, 0], G6[j + 1, 0]
        w2, w6 = q2b - q2a, q6b - q6a
        if not (err[k] < tol and (q[k, 1] < q2a - w2 or q[k, 1] > q2b + w2 or q[k, 5] < q6a - w6 or q[k, 5] > q6b + w6)):
            continue
        near = min(abs(q2a), abs(q2b)) < FLIP_NEAR or min(abs(q6a), abs(q6b)) < FLIP_NEAR
        for c in range(4):
            scores[c] = abs(r[b, 0, i + c // 2, j + c % 2]) * 100.0 + abs(r[b, 1, i + c // 2, j + c % 2])
        order = np.argsort(scores)
        for rank in range(4 if near else 1):
            di, dj = order[rank] // 2, order[rank] % 2
            point(arm, pose, v3.mat_row(G2[:, 1:10], i + di), v3.row(G2[:, 10:13], i + di),
                  v3.mat_row(G6[:, 1:10], j + dj), G6[j + dj, 10], G6[j + dj, 11], b, out[m])
            out[m, 1], out[m, 5] = G2[i + di, 0], G6[j + dj, 0]
            m += 1
    return out[:m].copy()


@numba.njit(**_JIT)
def solve(arm, grid, pose, r, near, near_fold, sub, newton_iters, partner_sigma, tol):  # type: ignore[no-untyped-def]
    """Every solution within the limits of one prepared pose: (q (k, 7), residual (k,), sigma_min (k,)).

    The grid (r: scratch (2, 3, n2, n6)), the candidate cells' seeds and the ridge seeds near the wrist
    singularity, Newton from each; the flips of roots near a singularity; near-singular roots get a
    search for a close partner along the augmented null direction; then the turns of the long-range
    joints and the limits.
    """
    grid_residuals(arm, grid, pose, r)
    seeds, cells = grid_seeds(arm, grid, pose, r, near, near_fold, sub)
    K = seeds.shape[0]
    seeds = np.vstack((seeds, ridge_seeds(arm, grid, pose, r, RIDGE_Q6, RIDGE_TOL)))
    if seeds.shape[0] == 0:
        return np.empty((0, 7)), np.empty(0), np.empty(0)
    q, err = _polish_arm(arm, pose, seeds, newton_iters)
    more = _escaped_corners(arm, grid, pose, r, cells, q[:K], err[:K], tol)
    if more.shape[0]:
        q2, err2 = _polish_arm(arm, pose, more, newton_iters)
        q = np.vstack((q, q2))
        err = np.concatenate((err, err2))
    q, err = _converged_distinct(q, err, tol)
    q, err = _with_flips(arm, pose, q, err, newton_iters, tol)
    sigma, null = _sigmas(arm, pose, q)
    searched = 0  # roots [0, searched) have had their partner search
    for _ in range(PARTNER_ROUNDS):  # partners found are searched in turn: a walk along the near-continuum
        n_part = 0
        for k in range(searched, q.shape[0]):
            if CONTINUUM_SIGMA <= sigma[k] < partner_sigma:
                n_part += 1
        if n_part == 0 or q.shape[0] > MAX_ROOTS:
            break
        steps = PARTNER_STEPS
        part = np.empty((steps.shape[0] * n_part, 7))
        m = 0
        for k in range(searched, q.shape[0]):
            if CONTINUUM_SIGMA <= sigma[k] < partner_sigma:
                for s in range(steps.shape[0]):
                    part[m] = q[k] + steps[s] * null[k]
                    m += 1
        searched = q.shape[0]
        q2, err2 = _polish_arm(arm, pose, part, newton_iters)
        q, err = _converged_distinct(np.vstack((q, q2)), np.concatenate((err, err2)), tol)
        sigma, null = _sigmas(arm, pose, q)
    keep = _continuum_representatives(arm, q, sigma)
    return _select(arm, q[keep].copy(), err[keep].copy(), sigma[keep].copy())


@numba.njit(**_JIT)
def _continuum_representatives(arm, q, sigma):  # type: ignore[no-untyped-def]
    """Indices of the roots to keep: one representative per continuum.

    At exactly q6 = 0 (q2 = 0) axes 5 and 7 (1 and 3) are collinear and only q5 + s q7 (q1 + s q3) is
    fixed, s = +-1 as the two axes point the same way or not: the solutions form a continuum, of which
    Newton finds arbitrary samples. Roots with a singular augmented Jacobian (sigma < CONTINUUM_SIGMA)
    that lie there and agree in every other joint and in that sum are one continuum; the first is kept
    (flagged near-singular by its sigma).
    """
    H = arm_H(arm)
    n = q.shape[0]
    keep = np.ones(n, dtype=np.bool_)
    for mid, a, b in ((5, 4, 6), (1, 0, 2)):
        sgn = 1.0 if v3.dot(v3.row(H, a), v3.row(H, b)) > 0 else -1.0
        for i in range(n):
            if not keep[i] or sigma[i] >= CONTINUUM_SIGMA or abs(q[i, mid]) > 1e-7:
                continue
            for k in range(i + 1, n):
                if not keep[k] or sigma[k] >= CONTINUUM_SIGMA or abs(q[k, mid]) > 1e-7:
                    continue
                same = abs(_wrap((q[i, a] + sgn * q[i, b]) - (q[k, a] + sgn * q[k, b]))) < 1e-6
                for j in range(7):
                    if j != a and j != b and abs(_wrap(q[i, j] - q[k, j])) > 1e-6:
                        same = False
                if same:
                    keep[k] = False
    return np.nonzero(keep)[0]


@numba.njit(**_JIT)
def solve_batch(arm, grid, poses, near, near_fold, sub, newton_iters, partner_sigma, tol):  # type: ignore[no-untyped-def]
    """solve() for each prepared pose (N, POSE_SIZE): (q (M, 7), residual (M,), sigma (M,), counts (N,))."""
    N = poses.shape[0]
    r = np.empty((2, 3, grid[0].shape[0], grid[1].shape[0]))
    qs = []
    es = []
    ss = []
    counts = np.empty(N, dtype=np.int64)
    total = 0
    for n in range(N):
        q, e, s = solve(arm, grid, poses[n], r, near, near_fold, sub, newton_iters, partner_sigma, tol)
        qs.append(q)
        es.append(e)
        ss.append(s)
        counts[n] = q.shape[0]
        total += q.shape[0]
    q_all = np.empty((total, 7))
    e_all = np.empty(total)
    s_all = np.empty(total)
    m = 0
    for n in range(N):
        k = counts[n]
        q_all[m:m + k] = qs[n]
        e_all[m:m + k] = es[n]
        s_all[m:m + k] = ss[n]
        m += k
    return q_all, e_all, s_all, counts
