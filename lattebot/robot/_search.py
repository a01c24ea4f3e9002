"""Compiled complete arm-angle IK: the (q2, q6) grid of closed-form subproblem chains, candidate
cells, Newton polishing and the assembly of the answer, all in one call per pose.

The geometry is explained in ``ik.py`` and ``docs/ik-design.md``. The chain at one grid point (h, then
q1 by SP4, q3, q4, q5, q7 by SP1, two residuals) is ``_point.py``; the seeds near the wrist singularity
that the grid cannot see come from the ridge search in ``_ridge.py``.

Arrays: ``arm`` is the chain (H, O, flange, SEW points, limits) packed by ``_pack.pack_arm``, ``grid``
the target-independent grid data packed by ``_pack.pack_grid``, ``pose`` one target (``_pack``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _chain
from lattebot.robot import _vec as v3
from lattebot.robot._gridnode import (COL_SIZE, ROW_SIZE, col_data, node, node_consts, pose_frame, row_a, row_data,
                                      row_P)
from lattebot.robot._pack import (arm_er, arm_Fp, arm_FR, arm_H, arm_lower, arm_O, arm_S, arm_upper, arm_W0,
                                  grid_cols, grid_consts, grid_rows, pose_T)
from lattebot.robot._point import point
from lattebot.robot._ridge import RIDGE_Q6, RIDGE_TOL, ridge_seeds
from lattebot.robot._roots import ERR, NULL, Q_WRAP, SIGMA, exact_sigmas, new_roots, polish_into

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
#: Newton runs that end with a residual in [STALL_FROM, STALLED) are run again (_polish_arm).
STALL_FROM = 1e-11
STALLED = 1e-6
PARTNER_STEPS = np.array([-3.0, -2.2, -1.5, -1.0, -0.6, -0.3, -0.1, -0.03, 0.03, 0.1, 0.3, 0.6, 1.0, 1.5, 2.2, 3.0])


@numba.njit(**_JIT)
def grid_residuals(arm, grid, pose, r):  # type: ignore[no-untyped-def]
    """Residuals on the whole (q2, q6) grid for both SP4 branches into r (2, 3, n2, n6):
    r[b, 0] the reach, r[b, 1] the alignment, r[b, 2] 1.0 beyond SP4's fold else 0.0.

    The node is _gridnode.node (the chain in joint-aligned frames). Everything that depends on q2 alone
    is hoisted out of the innermost loop over q6, which runs once per branch over the q6 nodes'
    structure-of-arrays data (grid_cols) so that LLVM vectorises it (both branches in one body, or the
    q6 nodes read row-wise, and it does not: 2.4x slower).
    """
    rows, cols, K = grid_rows(grid), grid_cols(grid), grid_consts(grid)
    kc = node_consts(K)
    z7, o7, n, e, c = pose_frame(arm, K, pose)
    n2, n6 = rows.shape[0], cols.shape[1]
    for i in range(n2):
        P, ev, X13, p3 = row_P(rows, i)
        a = row_a(n, o7, X13)
        for b in range(2):
            for j in range(n6):
                r0, r1, fold = node(kc, z7, o7, e, c, a, P, ev, p3, cols[0, j], (cols[1, j], cols[2, j], cols[3, j]),
                                    (cols[4, j], cols[5, j], cols[6, j]), cols[7, j], cols[9, j], cols[8, j], b)
                r[b, 0, i, j] = r0
                r[b, 1, i, j] = r1
                r[b, 2, i, j] = 1.0 if fold else 0.0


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
    K = grid_consts(grid)
    kc = node_consts(K)
    z7, o7, n, e, c = pose_frame(arm, K, pose)
    n2, n6 = r.shape[2], r.shape[3]
    # grown as needed: room for every cell (430 kB) cost a fresh mmap and its page faults on every call
    seeds = np.empty((64, 7))
    cells = np.empty((64, 3), dtype=np.int64)
    # the sub-grids' nodes, computed once per grid line (a cell's q2 sub-nodes serve its whole row of
    # cells, its q6 sub-nodes its column)
    sub_R2 = np.empty((sub + 1, 9))
    sub_X13 = np.empty((sub + 1, 3))
    sub_rows = np.empty((sub + 1, ROW_SIZE))
    sub_q2 = np.empty(sub + 1)
    row_done = -1
    sub_R6 = np.empty((n6 - 1, sub + 1, 9))
    sub_l = np.empty((n6 - 1, sub + 1, 2))
    sub_cols = np.empty((n6 - 1, sub + 1, COL_SIZE))
    sub_q6 = np.empty((n6 - 1, sub + 1))
    col_done = np.zeros(n6 - 1, dtype=np.bool_)
    cand = np.empty((2, n6 - 1), dtype=np.bool_)
    count = 0
    for i in range(n2 - 1):
        for b in range(2):  # the corner tests of a row of cells, branch-free so that the loop vectorises
            for j in range(n6 - 1):
                folds = r[b, 2, i, j] + r[b, 2, i + 1, j] + r[b, 2, i, j + 1] + r[b, 2, i + 1, j + 1]
                tol = near_fold if 0.0 < folds < 4.0 else near
                ok = True
                for ci in range(2):
                    x0, x1, x2, x3 = r[b, ci, i, j], r[b, ci, i + 1, j], r[b, ci, i, j + 1], r[b, ci, i + 1, j + 1]
                    lo = min(min(x0, x1), min(x2, x3))
                    hi = max(max(x0, x1), max(x2, x3))
                    small = min(min(abs(x0), abs(x1)), min(abs(x2), abs(x3)))
                    ok = ok & ((lo <= 0.0) & (0.0 <= hi) | (small < tol * (hi - lo)))
                cand[b, j] = ok
        for j in range(n6 - 1):
            for b in range(2):
                if not cand[b, j]:
                    continue
                # the sub-grid's nodes, then its best non-fold point
                q2a, q2b, q6a, q6b = G2[i, 0], G2[i + 1, 0], G6[j, 0], G6[j + 1, 0]
                if row_done != i:
                    row_done = i
                    for s in range(sub + 1):
                        sub_q2[s] = q2a + (q2b - q2a) * s / sub
                        if abs(sub_q2[s]) >= 1e-4:  # axes 1 and 3 collinear at 0: no meeting point
                            R2, X13 = row_data(H, O, K, sub_q2[s], sub_rows[s])
                            sub_R2[s] = R2
                            sub_X13[s] = X13
                if not col_done[j]:
                    col_done[j] = True
                    for s in range(sub + 1):
                        sub_q6[j, s] = q6a + (q6b - q6a) * s / sub
                        if abs(sub_q6[j, s]) >= 1e-4:
                            R6, l7, l5 = col_data(H, O, K, sub_q6[j, s], sub_cols[j, s])
                            sub_R6[j, s] = R6
                            sub_l[j, s, 0], sub_l[j, s, 1] = l7, l5
                best = 1e300
                bi, bj = -1, -1
                for si in range(sub + 1):
                    if abs(sub_q2[si]) < 1e-4:
                        continue
                    P, ev, X13, p3 = row_P(sub_rows, si)
                    a = row_a(n, o7, X13)
                    for sj in range(sub + 1):
                        if abs(sub_q6[j, sj]) < 1e-4:
                            continue
                        w = sub_cols[j, sj]
                        r0, r1, fold = node(kc, z7, o7, e, c, a, P, ev, p3, w[0], (w[1], w[2], w[3]), (w[4], w[5], w[6]),
                                            w[7], w[9], w[8], b)
                        score = abs(r0) * 100.0 + abs(r1)
                        if not fold and score < best:
                            best = score
                            bi, bj = si, sj
                if count == seeds.shape[0]:
                    seeds = np.concatenate((seeds, np.empty_like(seeds)))
                    cells = np.concatenate((cells, np.empty_like(cells)))
                q = seeds[count]
                if bi >= 0:
                    point(arm, pose, v3.mat_row(sub_R2, bi), v3.row(sub_X13, bi), v3.mat_row(sub_R6[j], bj),
                          sub_l[j, bj, 0], sub_l[j, bj, 1], b, q)
                    q[1], q[5] = sub_q2[bi], sub_q6[j, bj]
                else:
                    point(arm, pose, v3.mat_row(G2[:, 1:10], i), v3.row(G2[:, 10:13], i), v3.mat_row(G6[:, 1:10], j),
                          G6[j, 10], G6[j, 11], b, q)
                    q[1], q[5] = q2a, q6a
                cells[count, 0], cells[count, 1], cells[count, 2] = i, j, b
                count += 1
    return seeds[:count].copy(), cells[:count].copy()


@numba.njit(**_JIT, inline="always")
def _wrap(x):  # type: ignore[no-untyped-def]
    return (x + math.pi) % (2.0 * math.pi) - math.pi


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
def _escaped_corners(arm, grid, pose, r, cells, q, err, tol):  # type: ignore[no-untyped-def]
    """Newton seeds at the corners of the candidate cells whose sub-grid seed converged to a root more
    than a cell width outside the cell: Newton went to another root, and the cell's own may be missed.
    Near a singularity (a corner with |q2| or |q6| below FLIP_NEAR) all four corners, best first;
    elsewhere the best corner only (the smallest 100 |reach| + |alignment|), which found every root
    that the other three found in our samples at a quarter of the cost."""
    G2, G6 = grid[0], grid[1]
    out = np.empty((4 * cells.shape[0], 7))
    scores = np.empty(4)
    # escaped cells side by side share corners: each corner seeds once (the same seed again would end
    # where it ended before: at the root it found, or not converged)
    seen = np.zeros((G2.shape[0], G6.shape[0], 2), dtype=np.bool_)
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
            if seen[i + di, j + dj, b]:
                continue
            seen[i + di, j + dj, b] = True
            point(arm, pose, v3.mat_row(G2[:, 1:10], i + di), v3.row(G2[:, 10:13], i + di),
                  v3.mat_row(G6[:, 1:10], j + dj), G6[j + dj, 10], G6[j + dj, 11], b, out[m])
            out[m, 1], out[m, 5] = G2[i + di, 0], G6[j + dj, 0]
            m += 1
    return out[:m].copy()


@numba.njit(**_JIT)
def _flip_seeds(roots, count):  # type: ignore[no-untyped-def]
    """Newton seeds at the flipped partners of roots near the wrist (|q6| < FLIP_NEAR) or shoulder
    (|q2| < FLIP_NEAR) singularity: (q5 +- pi, -q6, q7 +- pi), resp. (q1 +- pi, -q2, q3 +- pi).

    For a spherical wrist that flip is an exact second solution; YuMi's axes 5 and 7 (1 and 3) do not
    intersect, so it is only close, and closest where q6 (q2) is near 0. There the grid, parametrised by
    q6 (q2), cannot see the partner: the meeting point X57 (X13) runs off as 1/q6 and the residuals of
    the partner's cell are a narrow spike between its corners.
    """
    n = 0
    for k in range(count):
        n += (abs(roots[k, Q_WRAP + 5]) < FLIP_NEAR) + (abs(roots[k, Q_WRAP + 1]) < FLIP_NEAR)
    seeds = np.empty((4 * n, 7))
    m = 0
    for k in range(count):
        for mid, a, b in ((5, 4, 6), (1, 0, 2)):
            if abs(roots[k, Q_WRAP + mid]) < FLIP_NEAR:
                for sa in (-1.0, 1.0):
                    for sb in (-1.0, 1.0):
                        seeds[m] = roots[k, Q_WRAP:Q_WRAP + 7]
                        seeds[m, mid] = -roots[k, Q_WRAP + mid]
                        seeds[m, a] += sa * math.pi
                        seeds[m, b] += sb * math.pi
                        m += 1
    return seeds


@numba.njit(**_JIT)
def solve(arm, grid, pose, r, near, near_fold, sub, newton_iters, partner_sigma, tol, sigmas=True):  # type: ignore[no-untyped-def]
    """Every solution within the limits of one prepared pose: (q (k, 7), residual (k,), sigma_min (k,)).

    The grid (r: scratch (2, 3, n2, n6)), the candidate cells' seeds and the ridge seeds near the wrist
    singularity, Newton from each (into a set of distinct roots, _roots.polish_into); the flips of roots
    near a singularity; near-singular roots get a search for a close partner along the augmented null
    direction; then the turns of the long-range joints and the limits. With ``sigmas`` False the
    returned sigma of a root is only a lower bound where that bound is at least partner_sigma (the
    roots are the same either way).
    """
    grid_residuals(arm, grid, pose, r)
    seeds, cells = grid_seeds(arm, grid, pose, r, near, near_fold, sub)
    K = seeds.shape[0]
    seeds = np.vstack((seeds, ridge_seeds(arm, grid, pose, r, RIDGE_Q6, RIDGE_TOL)))
    if seeds.shape[0] == 0:
        return np.empty((0, 7)), np.empty(0), np.empty(0)
    roots = new_roots(16)
    q, err, roots, count = polish_into(arm, pose, seeds, newton_iters, tol, STALL_FROM, STALLED, partner_sigma, roots, 0)
    more = _escaped_corners(arm, grid, pose, r, cells, q[:K], err[:K], tol)
    if more.shape[0]:
        _, _, roots, count = polish_into(arm, pose, more, newton_iters, tol, STALL_FROM, STALLED, partner_sigma, roots, count)
    flips = _flip_seeds(roots, count)
    if flips.shape[0]:
        _, _, roots, count = polish_into(arm, pose, flips, newton_iters, tol, STALL_FROM, STALLED, partner_sigma, roots, count)
    searched = 0  # roots [0, searched) have had their partner search
    for _ in range(PARTNER_ROUNDS):  # partners found are searched in turn: a walk along the near-continuum
        n_part = 0
        for k in range(searched, count):
            if CONTINUUM_SIGMA <= roots[k, SIGMA] < partner_sigma:
                n_part += 1
        if n_part == 0 or count > MAX_ROOTS:
            break
        steps = PARTNER_STEPS
        part = np.empty((steps.shape[0] * n_part, 7))
        m = 0
        for k in range(searched, count):
            if CONTINUUM_SIGMA <= roots[k, SIGMA] < partner_sigma:
                for s in range(steps.shape[0]):
                    for j in range(7):
                        part[m, j] = roots[k, Q_WRAP + j] + steps[s] * roots[k, NULL + j]
                    m += 1
        searched = count
        _, _, roots, count = polish_into(arm, pose, part, newton_iters, tol, STALL_FROM, STALLED, partner_sigma, roots, count)
    q = roots[:count, Q_WRAP:Q_WRAP + 7].copy()
    keep = _continuum_representatives(arm, q, roots[:count, SIGMA].copy())
    if sigmas:
        exact_sigmas(arm, pose, roots, keep)
    sigma = roots[:count, SIGMA].copy()
    return _select(arm, q[keep].copy(), roots[:count, ERR][keep].copy(), sigma[keep].copy())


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


@numba.njit(cache=True, error_model="numpy", parallel=True)
def solve_batch_parallel(arm, grid, poses, near, near_fold, sub, newton_iters, partner_sigma, tol, cap):  # type: ignore[no-untyped-def]
    """solve_batch() with the poses spread over threads (numba prange): each pose is solved by the same
    serial solve() with its own scratch, so the answers are bit for bit those of one call per pose.
    Up to ``cap`` solutions per pose go through per-pose slots; a pose with more is solved again
    serially. Returns (q (M, 7), residual (M,), sigma (M,), counts (N,))."""
    N = poses.shape[0]
    n2, n6 = grid[0].shape[0], grid[1].shape[0]
    qb = np.empty((N, cap, 7))
    eb = np.empty((N, cap))
    sb = np.empty((N, cap))
    counts = np.empty(N, dtype=np.int64)
    for n in numba.prange(N):
        r = np.empty((2, 3, n2, n6))
        q, e, s = solve(arm, grid, poses[n], r, near, near_fold, sub, newton_iters, partner_sigma, tol)
        c = q.shape[0]
        counts[n] = c
        if c <= cap:
            qb[n, :c] = q
            eb[n, :c] = e
            sb[n, :c] = s
    total = 0
    for n in range(N):
        total += counts[n]
    q_all = np.empty((total, 7))
    e_all = np.empty(total)
    s_all = np.empty(total)
    r = np.empty((2, 3, n2, n6))
    m = 0
    for n in range(N):
        c = counts[n]
        if c <= cap:
            q_all[m:m + c] = qb[n, :c]
            e_all[m:m + c] = eb[n, :c]
            s_all[m:m + c] = sb[n, :c]
        else:
            q, e, s = solve(arm, grid, poses[n], r, near, near_fold, sub, newton_iters, partner_sigma, tol)
            q_all[m:m + c] = q
            e_all[m:m + c] = e
            s_all[m:m + c] = s
        m += c
    return q_all, e_all, s_all, counts
