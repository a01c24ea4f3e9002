"""The product-of-exponentials chain, compiled once for every scalar kernel.

With every joint axis ``H[i]`` and origin ``O[i]`` expressed in ``yumi_body`` at q = 0 (see
``kinematics.py``), ``R_0i = rot(H[0], q[0]) ... rot(H[i], q[i])`` and
``o_{i+1} = o_i + R_0i (O[i+1] - O[i])``. :func:`chain` walks it and returns each joint's world axis
and origin; FK (:func:`frame_point`), the geometric Jacobian (:func:`jacobian_into`), the arm angle
(:func:`sew`) and the 7x7 augmented system of the IK (:func:`augmented`) are built on that one walk.
The batched FK kernel ``_fast.fk_batch`` runs the same recursion joint-major over many configurations
so that it vectorises; the tests hold the two to 1e-14.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _vec as v3

_JIT = dict(cache=True, error_model="numpy")


# Cephes minimax coefficients for sin and cos on [-pi/4, pi/4] (Moshier, Cephes Math Library).
_SIN = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
        -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_COS = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
        2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)
# pi/2 split in three parts for Cody-Waite range reduction
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079625129699707031, 7.54978941586159635335e-8, 5.39030252995776476554e-15


@numba.njit(cache=True, error_model="numpy", inline="always")
def sincos(x):  # type: ignore[no-untyped-def]
    """(sin x, cos x) to about 1 ulp for |x| < 1e3, branch-free so loops over it vectorise
    (numpy's and libm's trig calls do not)."""
    k = math.floor(x * 0.63661977236758134308 + 0.5)  # nearest multiple of pi/2
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    sr = r + r * z * (((((_SIN[0] * z + _SIN[1]) * z + _SIN[2]) * z + _SIN[3]) * z + _SIN[4]) * z + _SIN[5])
    cr = 1.0 - 0.5 * z + z * z * (((((_COS[0] * z + _COS[1]) * z + _COS[2]) * z + _COS[3]) * z + _COS[4]) * z + _COS[5])
    quadrant = int(k) & 3
    swap = float(quadrant & 1)  # odd quadrants exchange sin and cos
    sign_s = 1.0 - 2.0 * float((quadrant >> 1) & 1)  # quadrants 2, 3 negate sin
    sign_c = 1.0 - 2.0 * float(((quadrant + 1) >> 1) & 1)  # quadrants 1, 2 negate cos
    return sign_s * (sr + swap * (cr - sr)), sign_c * (cr + swap * (sr - cr))


@numba.njit(**_JIT)
def chain(H, O, q, k, zs, os, branch_free_trig=False):  # type: ignore[no-untyped-def]
    """Walk the first k joints at q: writes each joint's world axis zs[i] and origin os[i] (i < k) and
    returns R_0k as a row-major 9-tuple. ``branch_free_trig``: sin and cos by :func:`sincos` (as the
    batched FK) instead of libm."""
    R = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    p = v3.row(O, 0)
    for i in range(k):
        os[i, 0], os[i, 1], os[i, 2] = p
        hi = v3.row(H, i)
        if branch_free_trig:
            sn, cn = sincos(q[i])
        else:
            sn, cn = math.sin(q[i]), math.cos(q[i])
        R = v3.mm(R, v3.rot_cs(hi, cn, sn))
        zs[i, 0], zs[i, 1], zs[i, 2] = v3.mv(R, hi)
        if i < k - 1:
            p = v3.axpy(1.0, v3.mv(R, v3.sub(v3.row(O, i + 1), v3.row(O, i))), p)
    return R


@numba.njit(**_JIT, inline="always")
def frame_point(O, R, os, k, p0):  # type: ignore[no-untyped-def]
    """World position of a point attached after joint k whose zero-configuration position is p0."""
    return v3.axpy(1.0, v3.mv(R, v3.sub(p0, v3.row(O, k - 1))), v3.row(os, k - 1))


@numba.njit(**_JIT, inline="always")
def jacobian_into(zs, os, k, pe, J):  # type: ignore[no-untyped-def]
    """Geometric Jacobian (rows v, w in yumi_body) of the point pe moved by the first k joints into J (6, 7)."""
    for i in range(7):
        if i < k:
            z = v3.row(zs, i)
            v = v3.cross(z, v3.sub(pe, v3.row(os, i)))
            J[0, i], J[1, i], J[2, i] = v
            J[3, i], J[4, i], J[5, i] = z
        else:
            for r in range(6):
                J[r, i] = 0.0


@numba.njit(**_JIT, inline="always")
def sew(S, e_r, W, h):  # type: ignore[no-untyped-def]
    """ABB arm angle from the shoulder S, wrist W and elbow direction h (see Arm.sew_from_points):
    returns (psi, x, y, e, c, L) with psi = atan2(y, x), the pieces the gradient needs."""
    dWS = v3.sub(W, S)
    L = math.sqrt(v3.dot(dWS, dWS))
    e = (dWS[0] / L, dWS[1] / L, dWS[2] / L)
    c = v3.cross(e, e_r)
    y = -v3.dot(v3.cross(e, c), h)
    x = -v3.dot(c, h)
    return math.atan2(y, x), x, y, e, c, L


@numba.njit(**_JIT)
def rot_log(E):  # type: ignore[no-untyped-def]
    """Rotation vector (3-tuple) of the rotation matrix E (row-major 9-tuple)."""
    cos = min(1.0, max(-1.0, (E[0] + E[4] + E[8] - 1.0) / 2.0))
    angle = math.acos(cos)
    vx, vy, vz = E[7] - E[5], E[2] - E[6], E[3] - E[1]
    s = math.sin(angle)
    if s >= 1e-7:
        f = angle / (2.0 * s)
        return (vx * f, vy * f, vz * f)
    if angle < 1.0:
        f = 0.5 + angle * angle / 12.0
        return (vx * f, vy * f, vz * f)
    # near pi: the axis from the symmetric part
    best = 0
    for i in range(3):
        if E[4 * i] > E[4 * best]:
            best = i
    ax = ((E[best] + (1.0 if best == 0 else 0.0)) / 2.0, (E[3 + best] + (1.0 if best == 1 else 0.0)) / 2.0,
          (E[6 + best] + (1.0 if best == 2 else 0.0)) / 2.0)
    return v3.scale(angle, v3.unit(ax))


@numba.njit(**_JIT)
def augmented(H, O, FR, Fp, S, W0, e_r, T, psi, q, F, A, zs, os, fast_trig=False):  # type: ignore[no-untyped-def]
    """Residual F (7,) = [p - p*, log(R R*^T), psi - psi*] and its Jacobian A (7, 7) at q.

    Rows 0-5 of A are the geometric Jacobian (yumi_body); row 6 is the analytic arm-angle gradient
    through the wrist point W(q) and the elbow direction h(q) (Elias & Wen's SEW Jacobian).
    zs, os (7, 3) are scratch space for the chain walk. ``fast_trig``: the joints' sin and cos by
    :func:`sincos` instead of libm (about a third of an evaluation's time; the complete IK's Newton
    uses it, the local IK keeps libm's bits).
    """
    R = chain(H, O, q, 7, zs, os, fast_trig)
    pf = frame_point(O, R, os, 7, v3.vec(Fp))
    W = frame_point(O, R, os, 7, v3.vec(W0))
    h = v3.row(zs, 3)  # the elbow axis, ABB axis 3
    E = v3.mm(v3.mm(R, v3.mat(FR)), v3.tr(v3.mat(T)))
    w = rot_log(E)
    for i in range(3):
        F[i] = pf[i] - T[i, 3]
        F[3 + i] = w[i]
    er = v3.vec(e_r)
    ps, x, y, e, c, L = sew(v3.vec(S), er, W, h)
    F[6] = (ps - psi + math.pi) % (2 * math.pi) - math.pi
    jacobian_into(zs, os, 7, pf, A)
    ec = v3.cross(e, c)
    den = x * x + y * y
    for j in range(7):
        z = v3.row(zs, j)
        dW = v3.cross(z, v3.sub(W, v3.row(os, j)))
        ed = v3.dot(e, dW)
        de = ((dW[0] - e[0] * ed) / L, (dW[1] - e[1] * ed) / L, (dW[2] - e[2] * ed) / L)
        dh = v3.cross(z, h) if j < 3 else (0.0, 0.0, 0.0)
        dc = v3.cross(de, er)
        dec = v3.add(v3.cross(de, c), v3.cross(e, dc))
        dy = -(v3.dot(dec, h) + v3.dot(ec, dh))
        dx = -(v3.dot(dc, h) + v3.dot(c, dh))
        A[6, j] = (x * dy - y * dx) / den


@numba.njit(**_JIT)
def solve7(A, F, x):  # type: ignore[no-untyped-def]
    """Solve A x = F (7x7) by Gaussian elimination with partial pivoting; False if A is singular.

    Written out because LAPACK's call overhead dominates at this size; A and F are overwritten.
    """
    return solve_n(A, F, x, 7)


@numba.njit(**_JIT)
def solve_n(A, F, x, n):  # type: ignore[no-untyped-def]
    """Solve the leading n x n system A x = F by Gaussian elimination with partial pivoting (A, F overwritten)."""
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[piv, c]):
                piv = r
        if abs(A[piv, c]) < 1e-14:
            return False
        if piv != c:
            for k in range(n):
                A[c, k], A[piv, k] = A[piv, k], A[c, k]
            F[c], F[piv] = F[piv], F[c]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            for k in range(c, n):
                A[r, k] -= f * A[c, k]
            F[r] -= f * F[c]
    for r in range(n - 1, -1, -1):
        acc = F[r]
        for k in range(r + 1, n):
            acc -= A[r, k] * x[k]
        x[r] = acc / A[r, r]
    return True


@numba.njit(**_JIT)
def newton(H, O, FR, Fp, S, W0, e_r, T, psi, q, max_iter, abandon, A, F, dq, zs, os):  # type: ignore[no-untyped-def]
    """Newton on the 7x7 augmented system from q (changed in place); returns the final max |residual|.

    With ``abandon`` a seed still off by more than 1e-3 after a third of the iterations is given up:
    from a good seed Newton converges quadratically, so it is heading elsewhere.
    """
    err = 1e300
    for it in range(max_iter + 1):
        augmented(H, O, FR, Fp, S, W0, e_r, T, psi, q, F, A, zs, os)
        err = 0.0
        for i in range(7):
            err = max(err, abs(F[i]))
        if err < 1e-14 or it == max_iter or not math.isfinite(err) or (abandon and it >= max_iter // 3 and err > 1e-3):
            break
        if not solve7(A, F, dq):
            break
        n = 0.0
        for i in range(7):
            n = max(n, abs(dq[i]))
        f = 1.0 if n <= 0.5 else 0.5 / n
        for i in range(7):
            q[i] -= f * dq[i]
    return err


@numba.njit(**_JIT)
def polish(H, O, FR, Fp, S, W0, e_r, T, psi, seeds, max_iter):  # type: ignore[no-untyped-def]
    """Newton from each seed (K, 7); returns (q (K, 7), max abs residual (K,)). Seeds far off after a
    third of the iterations are abandoned."""
    K = seeds.shape[0]
    q_out = seeds.copy()
    err_out = np.empty(K)
    A = np.empty((7, 7))
    F = np.empty(7)
    dq = np.empty(7)
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    for k in range(K):
        err_out[k] = newton(H, O, FR, Fp, S, W0, e_r, T, psi, q_out[k], max_iter, True, A, F, dq, zs, os)
    return q_out, err_out


@numba.njit(**_JIT)
def augmented_jacobians(H, O, FR, Fp, S, W0, e_r, T, psi, qs):  # type: ignore[no-untyped-def]
    """The 7x7 augmented Jacobian at each of qs (K, 7)."""
    out = np.empty((qs.shape[0], 7, 7))
    F = np.empty(7)
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    for k in range(qs.shape[0]):
        augmented(H, O, FR, Fp, S, W0, e_r, T, psi, qs[k], F, out[k], zs, os)
    return out


@numba.njit(**_JIT)
def fk_jac(H, O, FR, Fp, q, R_out, p_out, J):  # type: ignore[no-untyped-def]
    """Flange rotation, position and geometric Jacobian (rows v, w in yumi_body) at q."""
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    R = chain(H, O, q, 7, zs, os)
    p = frame_point(O, R, os, 7, v3.vec(Fp))
    Rf = v3.mm(R, v3.mat(FR))
    for a in range(3):
        p_out[a] = p[a]
        for b in range(3):
            R_out[a, b] = Rf[3 * a + b]
    jacobian_into(zs, os, 7, p, J)


@numba.njit(**_JIT)
def jacobian_batch(H, O, k, p0, q, out):  # type: ignore[no-untyped-def]
    """Geometric Jacobians (N, 6, 7) of the frame moved by the first k joints whose origin is p0 at
    q = 0: rows (linear velocity of the frame origin, angular velocity) in yumi_body, as Arm.jacobian."""
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    for n in range(q.shape[0]):
        R = chain(H, O, q[n], k, zs, os, True)
        jacobian_into(zs, os, k, frame_point(O, R, os, k, v3.vec(p0)), out[n])


@numba.njit(**_JIT)
def smallest_singular(A, U, V, v_out):  # type: ignore[no-untyped-def]
    """Smallest singular value of the square matrix A (n, n), and its right singular vector into
    v_out (n,), by one-sided (Hestenes) Jacobi: column pairs of U = A V are rotated until all are
    orthogonal. U, V (n, n) are scratch. Written out because LAPACK's call overhead dominates at
    n = 7, and one-sided Jacobi keeps small singular values accurate (no A^T A)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            U[i, j] = A[i, j]
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(60):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(n):
                    alpha += U[i, p] * U[i, p]
                    beta += U[i, q] * U[i, q]
                    gamma += U[i, p] * U[i, q]
                if abs(gamma) <= 1e-15 * math.sqrt(alpha * beta) or gamma == 0.0:
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(n):
                    up, uq = U[i, p], U[i, q]
                    U[i, p], U[i, q] = c * up - s * uq, s * up + c * uq
                    vp, vq = V[i, p], V[i, q]
                    V[i, p], V[i, q] = c * vp - s * vq, s * vp + c * vq
        if not rotated:
            break
    best = 0
    smallest = 1e300
    for j in range(n):
        norm = 0.0
        for i in range(n):
            norm += U[i, j] * U[i, j]
        if norm < smallest:
            smallest, best = norm, j
    for i in range(n):
        v_out[i] = V[i, best]
    return math.sqrt(smallest)
