"""Seeds for the complete IK near the wrist singularity (q6 ~ 0): the vertex and the flanks of the
wrist-alignment residual's ridge, which the (q2, q6) grid of ``_search.py`` cannot see.

Why the roots there sit at that ridge and how it is searched: ``ridge_seeds`` and docs/ik-design.md
("Ridge seeds near the wrist singularity", "Issue 17, third round").
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _vec as v3
from lattebot.robot._pack import (arm_H, arm_O, grid_w6, pose_e_ce, pose_n_sew, pose_o7, pose_R07, shoulder_node,
                                  wrist_node)
from lattebot.robot._point import _node as _node_inlined, point

_JIT = dict(cache=True, error_model="numpy")

#: Ridge seeds (ridge_seeds): the alignment residual's ridge is searched on the grid row nearest
#: q6 = RIDGE_ROW (rad) by RIDGE_ITERS golden-section steps per interval (0.17 rad -> 2e-4 rad); roots
#: with |q6| up to RIDGE_Q6 (rad) are seeded where the reach residual at the vertex is below RIDGE_TOL (m).
RIDGE_ROW = 0.01
RIDGE_ITERS = 14
RIDGE_Q6 = 0.2
RIDGE_TOL = 1e-2
#: Refinements of a vertex root's (q2, q6) (_ridge_q6).
RIDGE_ROUNDS = 2

# The ridge search runs a few dozen nodes per pose: a called (not inlined) node keeps its speed and
# cuts the first solve's compile by about a minute (each inlined copy of the node compiles anew).
_node = numba.njit(**_JIT)(_node_inlined.py_func)


@numba.njit(**_JIT)
def _ridge_align(H, O, z7, o7, n_sew, e_ce, W, j, b, x):  # type: ignore[no-untyped-def]
    """The alignment residual at (q2 = x, grid row j) on SP4 branch b; -inf beyond SP4's fold."""
    R2, X13 = shoulder_node(H, O, x)
    r0, r1, fold = _node(H, O, z7, o7, n_sew, e_ce, R2, X13, v3.mv(R2, v3.row(H, 2)), W[0, j],
                         (W[1, j], W[2, j], W[3, j]), W[4, j], W[5, j], b)
    return -math.inf if fold else r1


@numba.njit(**_JIT)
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
