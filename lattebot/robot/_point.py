"""The complete IK's closed-form chain at one (q2, q6) grid point, as a composition of IK-Geo
subproblems (``subproblems.py``):

    h        the elbow axis, normal to the plane through X13, X57 and the arm-angle half-plane
    q1       SP4   h . rot(H1, q1) axis3 = 0                         (two branches)
    q3       SP1   rot(H3, q3) H4 = R02^T h
    q4       SP1   rot(H4, q4) u = R03^T (X57 - o4)                  residual 1: the radii differ
    q5, q7   SP1   after the wrist alignment                        residual 2: H5 . R47 H7 mismatch

``point`` gives the seeds' joint values (``_search.py``), ``_node`` the ridge search's residuals near the wrist
singularity (``_ridge.py``); the grid and its sub-grids use the same chain in joint-aligned frames (``_gridnode.py``).
"""

from __future__ import annotations

import math

import numba

from lattebot.robot import _vec as v3
from lattebot.robot._pack import arm_H, arm_O, pose_e_ce, pose_n_sew, pose_o7, pose_R07
from lattebot.robot.subproblems import sp1_xy, sp4_cs

_JIT = dict(cache=True, error_model="numpy")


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
