"""The complete IK's grid node (``_point._node``) rewritten in joint-aligned frames, for the grid and
its sub-grids, where nearly all of one solve's closed-form chains are evaluated.

The same chain and the same two residuals as ``_point._node`` (equal to rounding; the tests hold them
to 1e-10), with three changes that only change the arithmetic:

- Vectors before q1 are taken in a basis B whose z axis is H1, after q2 in a basis C whose z axis is
  H3, so the rotations by q1 and q3 are plane rotations (6 flops instead of about 25), and
  ``C rot(H2, q2)^T B^T`` is one matrix per q2 node (``P``).
- The elbow axis h is not normalised: SP4 for q1 and SP1 for q3 are homogeneous in it, only its sign
  (toward e_CE) matters. With X57 = o7 + lam7 z7 it is ``a + lam7 c`` for a per q2 node and c per pose.
- Whatever depends on one grid line alone (the q4 SP1 vectors of the q6 nodes, the rotation of H5
  about H4 split into three fixed vectors) is precomputed.

Grid arrays (``pack_frames``): ``rows`` (n2, 18): P (9), e = C (R2^T (O1 - O0) + O2 - O1) (3), X13 - O0
in B (3), axis 3 (R2 H3) in B (3); ``cols`` (10, n6) by column: lam7, u_perp (3) and H4 x u (3) in C,
rad_u, d6, 1 / rad_u; ``consts`` (33,): B (9), C (9), H4 in C (3), the three H5 parts (9), O3 - O2 in C (3).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _vec as v3
from lattebot.robot._pack import arm_H, arm_O, pose_e_ce, pose_n_sew, pose_o7, pose_R07, shoulder_node, wrist_node

_JIT = dict(cache=True, error_model="numpy")
ROW_SIZE = 18
COL_SIZE = 10
CONST_SIZE = 33


@numba.njit(**_JIT)
def _basis(k):  # type: ignore[no-untyped-def]
    """A right-handed orthonormal basis (rows b1, b2, k) as a row-major 9-tuple: B v has z along k."""
    a = (1.0, 0.0, 0.0) if abs(k[0]) < 0.9 else (0.0, 1.0, 0.0)
    b1 = v3.unit(v3.cross(a, k))
    b2 = v3.cross(k, b1)
    return (b1[0], b1[1], b1[2], b2[0], b2[1], b2[2], k[0], k[1], k[2])


@numba.njit(**_JIT)
def _consts(H, O):  # type: ignore[no-untyped-def]
    out = np.empty(CONST_SIZE)
    B, C = _basis(v3.row(H, 0)), _basis(v3.row(H, 2))
    H4, H5 = v3.mv(C, v3.row(H, 3)), v3.mv(C, v3.row(H, 4))
    a5 = v3.scale(v3.dot(H4, H5), H4)
    out[0:9] = B
    out[9:18] = C
    out[18:21] = H4
    out[21:24] = a5
    out[24:27] = v3.sub(H5, a5)
    out[27:30] = v3.cross(H4, H5)
    out[30:33] = v3.mv(C, v3.sub(v3.row(O, 3), v3.row(O, 2)))
    return out


@numba.njit(**_JIT)
def row_data(H, O, K, q2, out):  # type: ignore[no-untyped-def]
    """The q2 node's row (ROW_SIZE,) into out; returns rot(H2, q2) and X13 (as _pack.shoulder_node)."""
    B, C = v3.mat(K[0:9].reshape(3, 3)), v3.mat(K[9:18].reshape(3, 3))
    R2, X13 = shoulder_node(H, O, q2)
    out[0:9] = v3.mm(v3.mm(C, v3.tr(R2)), v3.tr(B))
    out[9:12] = v3.mv(C, v3.add(v3.mtv(R2, v3.sub(v3.row(O, 1), v3.row(O, 0))), v3.sub(v3.row(O, 2), v3.row(O, 1))))
    out[12:15] = v3.mv(B, v3.sub(X13, v3.row(O, 0)))
    out[15:18] = v3.mv(B, v3.mv(R2, v3.row(H, 2)))
    return R2, X13


@numba.njit(**_JIT)
def col_data(H, O, K, q6, out):  # type: ignore[no-untyped-def]
    """The q6 node's column (COL_SIZE,) into out; returns rot(H6, q6), lam7, lam5 (as _pack.wrist_node)."""
    C = v3.mat(K[9:18].reshape(3, 3))
    H4 = (K[18], K[19], K[20])
    R6, lam7, lam5 = wrist_node(H, O, q6)
    u = v3.mv(C, v3.axpy(lam5, v3.row(H, 4), v3.sub(v3.row(O, 4), v3.row(O, 3))))
    u_ax = v3.dot(u, H4)
    out[0] = lam7
    out[1:4] = v3.axpy(-u_ax, H4, u)
    out[4:7] = v3.cross(H4, u)
    out[7] = math.sqrt(max(0.0, v3.dot(u, u) - u_ax * u_ax))
    out[8] = v3.dot(v3.row(H, 4), v3.mv(R6, v3.row(H, 6)))
    out[9] = 1.0 / out[7]
    return R6, lam7, lam5


@numba.njit(**_JIT)
def pack_frames(arm, q2, q6):  # type: ignore[no-untyped-def]
    """(rows (n2, ROW_SIZE), cols (COL_SIZE, n6), consts (CONST_SIZE,)) of the grid over q2 and q6."""
    H, O = arm_H(arm), arm_O(arm)
    K = _consts(H, O)
    rows = np.empty((q2.shape[0], ROW_SIZE))
    for i in range(q2.shape[0]):
        row_data(H, O, K, q2[i], rows[i])
    cols = np.empty((COL_SIZE, q6.shape[0]))
    col = np.empty(COL_SIZE)
    for j in range(q6.shape[0]):
        col_data(H, O, K, q6[j], col)
        cols[:, j] = col
    return rows, cols, K


@numba.njit(**_JIT, inline="always")
def pose_frame(arm, K, pose):  # type: ignore[no-untyped-def]
    """The target in basis B: (z7, o7 - O0, n_sew, e_ce, n_sew x z7)."""
    B = (K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8])
    H, O = arm_H(arm), arm_O(arm)
    z7 = v3.mv(B, v3.mv(pose_R07(pose), v3.row(H, 6)))
    o7 = v3.mv(B, v3.sub(pose_o7(pose), v3.row(O, 0)))
    n = v3.mv(B, pose_n_sew(pose))
    e = v3.mv(B, pose_e_ce(pose))
    return z7, o7, n, e, v3.cross(n, z7)


@numba.njit(**_JIT, inline="always")
def node_consts(K):  # type: ignore[no-untyped-def]
    """The node's arm constants as a tuple (read once, outside the loops: the grid loop vectorises only
    when nothing in it is re-read from memory): H4 in C, the three H5 parts, O3 - O2 in C."""
    return (K[18], K[19], K[20], K[21], K[22], K[23], K[24], K[25], K[26], K[27], K[28], K[29], K[30], K[31],
            K[32])


@numba.njit(**_JIT, inline="always")
def row_P(rows, i):  # type: ignore[no-untyped-def]
    """Row i's P (9-tuple), e (3), X13 - O0 (3) and axis 3 (3), all but e in basis B, P and e as above."""
    return ((rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3], rows[i, 4], rows[i, 5], rows[i, 6], rows[i, 7],
             rows[i, 8]), (rows[i, 9], rows[i, 10], rows[i, 11]), (rows[i, 12], rows[i, 13], rows[i, 14]),
            (rows[i, 15], rows[i, 16], rows[i, 17]))


@numba.njit(**_JIT, inline="always")
def row_a(n, o7, X13):  # type: ignore[no-untyped-def]
    """The q2 node's part of the unnormalised elbow axis, n_sew x (o7 - X13) (basis B)."""
    return v3.cross(n, v3.sub(o7, X13))


@numba.njit(**_JIT, inline="always")
def node(kc, z7, o7, e, c, a, P, ev, p3, lam7, up, wq, rad_u, inv_rad_u, d6, branch):  # type: ignore[no-untyped-def]
    """(reach, alignment, beyond SP4's fold) at one node and SP4 branch (0 or 1), as _point._node.

    kc from node_consts; z7, o7, e (e_CE), c (n_SEW x z7) from pose_frame; a from row_a; P, ev (e), p3
    (axis 3) the q2 node's row; lam7, up, wq, rad_u, 1 / rad_u, d6 the q6 node's column."""
    # the elbow axis h, unnormalised, on e_CE's side
    hx, hy, hz = a[0] + lam7 * c[0], a[1] + lam7 * c[1], a[2] + lam7 * c[2]
    sg = math.copysign(1.0, hx * e[0] + hy * e[1] + hz * e[2])
    hx, hy, hz = sg * hx, sg * hy, sg * hz
    # q1 by SP4 about z: h . rot(z, q1) p3 = 0
    a_cos = hx * p3[0] + hy * p3[1]
    a_sin = hy * p3[0] - hx * p3[1]
    na = math.sqrt(a_cos * a_cos + a_sin * a_sin)
    inv = 1.0 / na if na > 0 else 0.0
    ratio = -hz * p3[2] * inv
    fold = abs(ratio) > 1.0
    ratio = min(1.0, max(-1.0, ratio))
    cb, sb = (a_cos * inv, a_sin * inv) if na > 0 else (1.0, 0.0)
    sp = math.sqrt(1.0 - ratio * ratio)
    if branch == 0:
        c1, s1 = cb * ratio - sb * sp, sb * ratio + cb * sp
    else:
        c1, s1 = cb * ratio + sb * sp, sb * ratio - cb * sp
    # q3 by SP1 about z (basis C): rot(z, q3) H4 = P rot(z, -q1) h
    tx, ty = c1 * hx + s1 * hy, c1 * hy - s1 * hx
    t0 = P[0] * tx + P[1] * ty + P[2] * hz
    t1 = P[3] * tx + P[4] * ty + P[5] * hz
    H4x, H4y = kc[0], kc[1]
    x3 = H4x * t0 + H4y * t1
    y3 = H4x * t1 - H4y * t0
    n3 = 1.0 / math.sqrt(x3 * x3 + y3 * y3)
    c3, s3 = x3 * n3, y3 * n3
    # v = X57 - o4 in frame 3 (basis C): rot(z, -q3) (P rot(z, -q1) (X57 - O0) - e) - (O3 - O2)
    gx, gy, gz = o7[0] + lam7 * z7[0], o7[1] + lam7 * z7[1], o7[2] + lam7 * z7[2]
    gx, gy = c1 * gx + s1 * gy, c1 * gy - s1 * gx
    G0 = P[0] * gx + P[1] * gy + P[2] * gz - ev[0]
    G1 = P[3] * gx + P[4] * gy + P[5] * gz - ev[1]
    G2 = P[6] * gx + P[7] * gy + P[8] * gz - ev[2]
    vx = c3 * G0 + s3 * G1 - kc[12]
    vy = c3 * G1 - s3 * G0 - kc[13]
    vz = G2 - kc[14]
    # q4 by SP1 about H4: rot(H4, q4) u = v. (x4, y4) are v's components across H4 along u_perp and
    # H4 x u, both of length rad_u, so v's radius about H4 is |(x4, y4)| / rad_u: no sqrt of a
    # difference (better conditioned too)
    x4 = up[0] * vx + up[1] * vy + up[2] * vz
    y4 = wq[0] * vx + wq[1] * vy + wq[2] * vz
    s4 = math.sqrt(x4 * x4 + y4 * y4)
    rad_v = s4 * inv_rad_u
    n4 = 1.0 / s4
    # alignment: (rot(H4, q4) H5) . (R03^T z7) - d6, with rot(H4, q4) H5 = a5 + c4 b5 + s4 (H4 x H5)
    zx, zy = c1 * z7[0] + s1 * z7[1], c1 * z7[1] - s1 * z7[0]
    Z0 = P[0] * zx + P[1] * zy + P[2] * z7[2]
    Z1 = P[3] * zx + P[4] * zy + P[5] * z7[2]
    Z2 = P[6] * zx + P[7] * zy + P[8] * z7[2]
    zx, zy, zz = c3 * Z0 + s3 * Z1, c3 * Z1 - s3 * Z0, Z2
    d_a = kc[3] * zx + kc[4] * zy + kc[5] * zz
    d_b = kc[6] * zx + kc[7] * zy + kc[8] * zz
    d_x = kc[9] * zx + kc[10] * zy + kc[11] * zz
    return rad_v - rad_u, d_a + (x4 * d_b + y4 * d_x) * n4 - d6, fold
