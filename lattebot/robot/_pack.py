"""Packed arrays for the IK kernels: an arm's chain, the target-independent search grid, one target.

Each is one contiguous float array (a tuple of six for the grid), read through small inlined accessors, so
that a kernel call passes three arguments instead of twenty (numba's dispatch cost grows with them).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _vec as v3

_JIT = dict(cache=True, error_model="numpy")


# ------------------------------------------------------------------ grid nodes (target-independent)
@numba.njit(**_JIT)
def shoulder_node(H, O, q2):  # type: ignore[no-untyped-def]
    """rot(H2, q2) as a 9-tuple and X13, where axis 3 (turned by q2) meets axis 1 (q1 moves neither)."""
    R2 = v3.rot_cs(v3.row(H, 1), math.cos(q2), math.sin(q2))
    p3 = v3.add(v3.mv(R2, v3.sub(v3.row(O, 2), v3.row(O, 1))), v3.row(O, 1))
    t = v3.closest(v3.row(O, 0), v3.row(H, 0), p3, v3.mv(R2, v3.row(H, 2)))
    return R2, v3.axpy(t, v3.row(H, 0), v3.row(O, 0))


@numba.njit(**_JIT)
def wrist_node(H, O, q6):  # type: ignore[no-untyped-def]
    """rot(H6, q6) as a 9-tuple and where axes 5 and 7 meet: along axis 7 from O7 (lam7), along axis 5
    from O5 (lam5)."""
    R6 = v3.rot_cs(v3.row(H, 5), math.cos(q6), math.sin(q6))
    p7 = v3.add(v3.mv(R6, v3.sub(v3.row(O, 6), v3.row(O, 5))), v3.row(O, 5))
    d7 = v3.mv(R6, v3.row(H, 6))
    return R6, v3.closest(p7, d7, v3.row(O, 4), v3.row(H, 4)), v3.closest(v3.row(O, 4), v3.row(H, 4), p7, d7)


# arm: H (21), O (21), flange R (9), flange p (3), S (3), W0 (3), e_r (3), lower (7), upper (7)
ARM_SIZE = 77


@numba.njit(**_JIT, inline="always")
def arm_H(a):  # type: ignore[no-untyped-def]
    return a[0:21].reshape(7, 3)


@numba.njit(**_JIT, inline="always")
def arm_O(a):  # type: ignore[no-untyped-def]
    return a[21:42].reshape(7, 3)


@numba.njit(**_JIT, inline="always")
def arm_FR(a):  # type: ignore[no-untyped-def]
    return a[42:51].reshape(3, 3)


@numba.njit(**_JIT, inline="always")
def arm_Fp(a):  # type: ignore[no-untyped-def]
    return a[51:54]


@numba.njit(**_JIT, inline="always")
def arm_S(a):  # type: ignore[no-untyped-def]
    return a[54:57]


@numba.njit(**_JIT, inline="always")
def arm_W0(a):  # type: ignore[no-untyped-def]
    return a[57:60]


@numba.njit(**_JIT, inline="always")
def arm_er(a):  # type: ignore[no-untyped-def]
    return a[60:63]


@numba.njit(**_JIT, inline="always")
def arm_lower(a):  # type: ignore[no-untyped-def]
    return a[63:70]


@numba.njit(**_JIT, inline="always")
def arm_upper(a):  # type: ignore[no-untyped-def]
    return a[70:77]


def pack_arm(H, O, FR, Fp, S, W0, e_r, lower, upper) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The chain data the kernels need, as one contiguous float array (see the arm_* accessors)."""
    out = np.concatenate([np.ravel(x) for x in (H, O, FR, Fp, S, W0, e_r, lower, upper)]).astype(np.float64)
    assert out.shape == (ARM_SIZE,)
    return out


# grid: (n2, 16) rows [q2, R2 (9), X13 (3), axis3 (3)], (n6, 17) rows [q6, R6 (9), lam7, lam5, u (3), rad_u, d6]
# and the same q6 data by column (6, n6): [lam7, u (3), rad_u, d6] (grid_w6); ik.py appends _gridnode.pack_frames'
# three arrays (grid_rows, grid_cols, grid_consts)
@numba.njit(**_JIT, inline="always")
def grid_w6(g):  # type: ignore[no-untyped-def]
    """The q6 nodes' data by column (6, n6): lam7, u (3), rad_u, d6, each contiguous over the nodes."""
    return g[2]


@numba.njit(**_JIT, inline="always")
def grid_rows(g):  # type: ignore[no-untyped-def]
    """The q2 nodes' rows in joint-aligned frames (n2, _gridnode.ROW_SIZE)."""
    return g[3]


@numba.njit(**_JIT, inline="always")
def grid_cols(g):  # type: ignore[no-untyped-def]
    """The q6 nodes' data in joint-aligned frames by column (_gridnode.COL_SIZE, n6)."""
    return g[4]


@numba.njit(**_JIT, inline="always")
def grid_consts(g):  # type: ignore[no-untyped-def]
    """The arm's constants for _gridnode.node (_gridnode.CONST_SIZE,)."""
    return g[5]


@numba.njit(**_JIT)
def pack_grid(arm, q2, q6):  # type: ignore[no-untyped-def]
    """Target-independent data of the search grid over q2 (n2,) and q6 (n6,): see the grid_* accessors."""
    H, O = arm_H(arm), arm_O(arm)
    a = np.empty((q2.shape[0], 16))
    for i in range(q2.shape[0]):
        R2, X13 = shoulder_node(H, O, q2[i])
        a[i, 0] = q2[i]
        a[i, 1:10] = R2
        a[i, 10:13] = X13
        a[i, 13:16] = v3.mv(R2, v3.row(H, 2))
    b = np.empty((q6.shape[0], 17))
    for j in range(q6.shape[0]):
        R6, lam7, lam5 = wrist_node(H, O, q6[j])
        u = v3.axpy(lam5, v3.row(H, 4), v3.sub(v3.row(O, 4), v3.row(O, 3)))
        u_ax = v3.dot(u, v3.row(H, 3))
        b[j, 0] = q6[j]
        b[j, 1:10] = R6
        b[j, 10] = lam7
        b[j, 11] = lam5
        b[j, 12:15] = u
        b[j, 15] = math.sqrt(max(0.0, v3.dot(u, u) - u_ax * u_ax))
        b[j, 16] = v3.dot(v3.row(H, 4), v3.mv(R6, v3.row(H, 6)))
    w = np.empty((6, q6.shape[0]))
    w[0] = b[:, 10]
    for k in range(5):
        w[1 + k] = b[:, 12 + k]
    return a, b, w


# pose: T (16), R07 (9), o7 (3), unused (3), e_ce (3), n_sew (3), psi (1)
@numba.njit(**_JIT, inline="always")
def pose_T(p):  # type: ignore[no-untyped-def]
    return p[0:16].reshape(4, 4)


@numba.njit(**_JIT, inline="always")
def pose_R07(p):  # type: ignore[no-untyped-def]
    return (p[16], p[17], p[18], p[19], p[20], p[21], p[22], p[23], p[24])


@numba.njit(**_JIT, inline="always")
def pose_o7(p):  # type: ignore[no-untyped-def]
    return (p[25], p[26], p[27])


@numba.njit(**_JIT, inline="always")
def pose_e_ce(p):  # type: ignore[no-untyped-def]
    return (p[31], p[32], p[33])


@numba.njit(**_JIT, inline="always")
def pose_n_sew(p):  # type: ignore[no-untyped-def]
    return (p[34], p[35], p[36])


POSE_SIZE = 38


@numba.njit(**_JIT)
def prepare_pose(arm, T, psi, pose):  # type: ignore[no-untyped-def]
    """Fill pose (POSE_SIZE,) for flange target T (4, 4) and arm angle psi. Returns the shoulder-wrist
    distance (m) and False when the shoulder-wrist line is parallel to the arm-angle reference (the
    arm angle is undefined there)."""
    H, O = arm_H(arm), arm_O(arm)
    FR, Fp = arm_FR(arm), arm_Fp(arm)
    for a in range(4):
        for b in range(4):
            pose[4 * a + b] = T[a, b]
    R07 = v3.mm(v3.mat(T), v3.tr(v3.mat(FR)))
    o7 = v3.add(v3.vec(T[:3, 3]), v3.mv(R07, v3.sub(v3.row(O, 6), v3.vec(Fp))))
    W = v3.add(o7, v3.mv(R07, v3.sub(v3.vec(arm_W0(arm)), v3.row(O, 6))))
    dWS = v3.sub(W, v3.vec(arm_S(arm)))
    reach = math.sqrt(v3.dot(dWS, dWS))
    e_sw = v3.scale(1.0 / reach, dWS)
    c = v3.cross(e_sw, v3.vec(arm_er(arm)))
    cn = math.sqrt(v3.dot(c, c))
    if cn < 1e-12:
        return reach, False
    c = v3.scale(1.0 / cn, c)
    d = v3.cross(e_sw, c)
    # psi = atan2(-d.h, -c.h): the in-plane direction with that angle is -(cos psi c + sin psi d)
    e_ce = v3.scale(-1.0, v3.axpy(math.cos(psi), c, v3.scale(math.sin(psi), d)))
    n_sew = v3.cross(e_sw, e_ce)
    pose[16:25] = R07
    pose[25:28] = o7
    pose[28:31] = 0.0
    pose[31:34] = e_ce
    pose[34:37] = n_sew
    pose[37] = psi
    return reach, True


@numba.njit(**_JIT)
def prepare_poses(arm, T, psi, poses):  # type: ignore[no-untyped-def]
    """prepare_pose for each of T (N, 4, 4), psi (N,) into poses (N, POSE_SIZE). Returns (reach (N,),
    defined (N,))."""
    N = T.shape[0]
    reach = np.empty(N)
    defined = np.empty(N, dtype=np.bool_)
    for n in range(N):
        reach[n], defined[n] = prepare_pose(arm, T[n], psi[n], poses[n])
    return reach, defined
