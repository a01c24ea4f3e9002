"""Compiled local IK for dense paths (``IKArm.ik_nearest``): the whole call in one kernel.

Input checks that cost microseconds in Python (a finite, rigid target; a finite seed), the frame
offset, the solve, the whole-turn choice nearest the seed, the limit and branch-jump checks all
happen here; the kernel returns a status code, and the Python side only builds the error message.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _chain
from lattebot.robot import _vec as v3
from lattebot.robot._rigid import rigid
from lattebot.robot._pack import arm_er, arm_Fp, arm_FR, arm_H, arm_lower, arm_O, arm_S, arm_upper, arm_W0

_JIT = dict(cache=True, error_model="numpy")

OK, NOT_RIGID, NOT_CONVERGED, JUMP, OUTSIDE_LIMITS, BAD_SEED = 0, 1, 2, 3, 4, 5


@numba.njit(**_JIT)
def _dls(arm, T, q, max_iter, max_step, J, R, p, A, e, y, tol):  # type: ignore[no-untyped-def]
    """Damped least squares on the flange pose from q (changed in place, clamped to the limits), until
    the max abs error is below ``tol``. Returns (max abs error, iterations)."""
    H, O, FR, Fp = arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm)
    lower, upper = arm_lower(arm), arm_upper(arm)
    err = 1e300
    it = 0
    for it in range(max_iter + 1):
        _chain.fk_jac(H, O, FR, Fp, q, R, p, J)
        w = _chain.rot_log(v3.mm(v3.mat(T), v3.tr(v3.mat(R))))
        for i in range(3):
            e[i] = T[i, 3] - p[i]
            e[3 + i] = w[i]
        err = 0.0
        for i in range(6):
            err = max(err, abs(e[i]))
        if err < tol or it == max_iter:
            break
        lam2 = min(1e-2, err * err)
        for a in range(6):
            for b in range(6):
                acc = 0.0
                for k in range(7):
                    acc += J[a, k] * J[b, k]
                A[a, b] = acc + (lam2 if a == b else 0.0)
        if not _chain.solve_n(A, e, y, 6):
            break
        n = 0.0
        for k in range(7):  # dq = J^T y into e (7,)
            acc = 0.0
            for a in range(6):
                acc += J[a, k] * y[a]
            e[k] = acc
            n = max(n, abs(acc))
        f = 1.0 if n <= max_step else max_step / n
        for k in range(7):
            q[k] = min(upper[k], max(lower[k], q[k] + f * e[k]))
    return err, it


@numba.njit(**_JIT)
def _nearest_turn(q, ref, lower, upper):  # type: ignore[no-untyped-def]
    """q with each joint moved by whole turns to lie closest to ref, where the limits allow it."""
    for j in range(7):
        d = q[j] - ref[j]
        s = ref[j] + ((d + math.pi) % (2 * math.pi) - math.pi)
        if lower[j] - 1e-9 <= s <= upper[j] + 1e-9:
            q[j] = s


@numba.njit(**_JIT)
def _inside(q, lower, upper):  # type: ignore[no-untyped-def]
    for j in range(7):
        if not (lower[j] - 1e-9 <= q[j] <= upper[j] + 1e-9):
            return False
    return True


@numba.njit(**_JIT)
def _newton_workspace():  # type: ignore[no-untyped-def]
    """Scratch arrays for _newton_at_arm_angle: A (7, 7), F (7,), dq (7,), joint axes and origins (7, 3)."""
    return np.empty((7, 7)), np.empty(7), np.empty(7), np.empty((7, 3)), np.empty((7, 3))


@numba.njit(**_JIT)
def _newton_at_arm_angle(arm, Tf, psi, q, max_iter, ws):  # type: ignore[no-untyped-def]
    """Newton on the 7x7 augmented system (flange pose Tf and arm angle psi) from q, in place;
    returns the final error. ws: _newton_workspace()."""
    A, F, dq, zs, os = ws
    return _chain.newton(arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm), arm_er(arm),
                         Tf, psi, q, max_iter, True, A, F, dq, zs, os)


@numba.njit(**_JIT)
def nearest(arm, T, Tf, q_seed, psi, hold, max_iter, max_step, max_jump, tol, q):  # type: ignore[no-untyped-def]
    """ik_nearest in one call for target T (4, 4) in the caller's frame and Tf, the same as a flange
    pose: writes the answer into q (7,). Returns (status, error, iterations, joint): status OK,
    NOT_RIGID, BAD_SEED, NOT_CONVERGED, JUMP (joint: the one that jumped) or OUTSIDE_LIMITS (joint: the
    first outside). ``hold``: keep arm angle psi (Newton on the 7x7 augmented system); otherwise damped
    least squares on the pose, and psi, when finite, is the seed's arm angle for a Newton fallback where
    it stalls (the caller passes NaN first and repeats with it on NOT_CONVERGED)."""
    if not rigid(T, 1e-6):
        return NOT_RIGID, 0.0, 0, -1
    for j in range(7):
        if not math.isfinite(q_seed[j]):
            return BAD_SEED, 0.0, 0, j
    lower, upper = arm_lower(arm), arm_upper(arm)
    ws = _newton_workspace()
    for j in range(7):
        q[j] = q_seed[j]
    iters = max_iter
    if hold:
        err = _newton_at_arm_angle(arm, Tf, psi, q, max_iter, ws)
    else:
        J = np.empty((6, 7))
        R = np.empty((3, 3))
        p = np.empty(3)
        e = np.empty(7)
        y = np.empty(6)
        err, iters = _dls(arm, Tf, q, max_iter, max_step, J, R, p, ws[0], e, y, 1e-12)
        if not err < tol and math.isfinite(psi):
            # Near a singularity damped least squares can stall; holding the seed's arm angle gives
            # Newton a well-posed square system instead.
            qn = q_seed.copy()
            errn = _newton_at_arm_angle(arm, Tf, psi, qn, max_iter, ws)
            if errn < tol:
                _nearest_turn(qn, q_seed, lower, upper)
                if _inside(qn, lower, upper):
                    for j in range(7):
                        q[j] = qn[j]
                    err = errn
    if not err < tol:
        return NOT_CONVERGED, err, iters, -1
    if max_jump >= 0.0:
        worst, jw = 0.0, -1
        for j in range(7):
            if abs(q[j] - q_seed[j]) > worst:
                worst, jw = abs(q[j] - q_seed[j]), j
        if worst > max_jump:
            return JUMP, err, iters, jw
    if hold:
        _nearest_turn(q, q_seed, lower, upper)
        for j in range(7):
            if not (lower[j] - 1e-9 <= q[j] <= upper[j] + 1e-9):
                return OUTSIDE_LIMITS, err, iters, j
    return OK, err, iters, -1


@numba.njit(**_JIT)
def track(arm, T, Tf, q_start, psi, max_iter, max_step, max_jump, tol, q_out):  # type: ignore[no-untyped-def]
    """nearest() holding the arm angle along a path: sample k (T[k] in the caller's frame, Tf[k] the
    same as a flange pose, arm angle psi[k]) is seeded by sample k - 1's answer (q_start for k = 0),
    exactly as one ik_nearest call per sample, into q_out (N, 7). Returns how many samples succeeded
    (N, or the index of the first that failed: the caller repeats that one to name the error)."""
    for k in range(T.shape[0]):
        seed = q_start if k == 0 else q_out[k - 1]
        status, _, _, _ = nearest(arm, T[k], Tf[k], seed, psi[k], True, max_iter, max_step, max_jump, tol, q_out[k])
        if status != OK:
            return k
    return T.shape[0]


@numba.njit(**_JIT)
def rigid_batch(T, tol):  # type: ignore[no-untyped-def]
    """rigid() for each of T (N, 4, 4)."""
    out = np.empty(T.shape[0], dtype=np.bool_)
    for n in range(T.shape[0]):
        out[n] = rigid(T[n], tol)
    return out


@numba.njit(**_JIT)
def wrist_reach(arm, q, grad):  # type: ignore[no-untyped-def]
    """Shoulder-wrist distance |W(q) - S| (m) at q (7,), and its gradient into grad (7,) (m/rad):
    d|W - S|/dq_j = e . (z_j x (W - o_j)), e the unit shoulder-wrist direction. For IKArm.max_reach."""
    H, O = arm_H(arm), arm_O(arm)
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    R = _chain.chain(H, O, q, 7, zs, os)
    W = _chain.frame_point(O, R, os, 7, (arm_W0(arm)[0], arm_W0(arm)[1], arm_W0(arm)[2]))
    S = arm_S(arm)
    d = (W[0] - S[0], W[1] - S[1], W[2] - S[2])
    L = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    for j in range(7):
        z = (zs[j, 0], zs[j, 1], zs[j, 2])
        r = (W[0] - os[j, 0], W[1] - os[j, 1], W[2] - os[j, 2])
        v = (z[1] * r[2] - z[2] * r[1], z[2] * r[0] - z[0] * r[2], z[0] * r[1] - z[1] * r[0])
        grad[j] = (d[0] * v[0] + d[1] * v[1] + d[2] * v[2]) / L
    return L
