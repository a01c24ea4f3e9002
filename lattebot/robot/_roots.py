"""Newton from the complete IK's seeds into a growing set of distinct roots.

Most seeds of one pose lead to a root that an earlier seed has found already (about six candidate
cells per root: the cells about a root, the near-miss cells beside it, SP4's two branches meeting at
the fold). Newton from such a seed would end at that root to rounding, and the de-duplication would
then drop it. So before each Newton evaluation the iterate is compared with the roots found so far:
inside a known root's Newton basin (``BASIN_FRAC`` times its smallest singular value, at most
``BASIN_MAX`` rad in every joint) it takes that root and stops. The answer is the one the full run
would give: the de-duplication keeps the first of equal roots, which is the known one.

The set is one array ``roots`` (cap, ROOT_SIZE), rows [raw q (7), q wrapped to [-pi, pi) (7), residual,
sigma, null vector (7), exact], and a count. sigma_min of the augmented Jacobian at the root (Newton's
last evaluation there) costs a one-sided Jacobi SVD (about 7 us, as long as the rest of a root's Newton
run); most roots only need to be known to lie above the partner search's threshold, and
``1 / |A^-1|_F``, a lower bound within a factor sqrt(7) of sigma_min, shows that from one LU
factorisation. So sigma holds sigma_min and the null vector (``exact`` = 1) where that bound is below
``exact_below``, else the bound (``exact`` = 0, the null vector unset); ``exact_sigmas`` completes the
set for the answer's sigma_min where the caller wants it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _chain
from lattebot.robot._pack import arm_er, arm_Fp, arm_FR, arm_H, arm_O, arm_S, arm_W0, pose_T

_JIT = dict(cache=True, error_model="numpy")

#: An iterate within BASIN_FRAC * sigma_min (and BASIN_MAX) rad of a known root, in every joint, is in
#: its Newton basin: the radius of Kantorovich's ball is about 2 sigma_min / (3 L), L the Lipschitz
#: constant of the augmented Jacobian (metres and radians; L ~ 1 for YuMi's 0.3 m links).
BASIN_FRAC = 0.05
BASIN_MAX = 0.01
#: Roots with sigma_min below this get no basin (their Newton basin is too small to trust).
BASIN_SIGMA = 1e-3
ROOT_SIZE = 24
Q_RAW, Q_WRAP, ERR, SIGMA, NULL, EXACT = 0, 7, 14, 15, 16, 23


@numba.njit(**_JIT, inline="always")
def _wrap(x):  # type: ignore[no-untyped-def]
    return (x + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(**_JIT)
def new_roots(cap):  # type: ignore[no-untyped-def]
    """An empty root set with room for cap roots."""
    return np.empty((max(cap, 8), ROOT_SIZE))


@numba.njit(**_JIT)
def _known(roots, count, q):  # type: ignore[no-untyped-def]
    """Index of the known root in whose basin q lies, or -1."""
    for k in range(count):
        s = roots[k, SIGMA]
        if not s >= BASIN_SIGMA:
            continue
        rad = min(BASIN_FRAC * s, BASIN_MAX)
        inside = True
        for j in range(7):
            d = q[j] - roots[k, Q_WRAP + j]
            if abs(d) > 3.0:  # only then can a whole turn be in it (fmod is slow)
                d = _wrap(d)
            if abs(d) >= rad:
                inside = False
                break
        if inside:
            return k
    return -1


@numba.njit(**_JIT)
def _same(roots, count, qw, tol):  # type: ignore[no-untyped-def]
    """Index of a known root equal to the wrapped qw (every joint within tol, modulo 2 pi), or -1
    (the tolerance of the old de-duplication)."""
    for k in range(count):
        same = True
        for j in range(7):
            d = abs(qw[j] - roots[k, Q_WRAP + j])
            if min(d, 2 * math.pi - d) > tol:
                same = False
                break
        if same:
            return k
    return -1


@numba.njit(**_JIT)
def sigma_lower(A, M, x):  # type: ignore[no-untyped-def]
    """1 / |A^-1|_F for A (7, 7), a lower bound of its smallest singular value within a factor sqrt(7);
    0 where elimination with partial pivoting meets a pivot below 1e-14. M (7, 7), x (7,) scratch."""
    n = 7
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j]
    piv = np.empty(n, dtype=np.int64)
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if abs(M[p, c]) < 1e-14:
            return 0.0
        piv[c] = p
        if p != c:
            for k in range(n):
                M[c, k], M[p, k] = M[p, k], M[c, k]
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            M[r, c] = f
            for k in range(c + 1, n):
                M[r, k] -= f * M[c, k]
    total = 0.0
    for e in range(n):  # column e of A^-1: solve L U x = P e_e
        for i in range(n):
            x[i] = 1.0 if i == e else 0.0
        for c in range(n):
            p = piv[c]
            if p != c:
                x[c], x[p] = x[p], x[c]
        for r in range(n):
            acc = x[r]
            for k in range(r):
                acc -= M[r, k] * x[k]
            x[r] = acc
        for r in range(n - 1, -1, -1):
            acc = x[r]
            for k in range(r + 1, n):
                acc -= M[r, k] * x[k]
            x[r] = acc / M[r, r]
            total += x[r] * x[r]
    return 1.0 / math.sqrt(total)


@numba.njit(**_JIT)
def exact_sigmas(arm, pose, roots, idx):  # type: ignore[no-untyped-def]
    """sigma_min and the null vector of the roots idx whose sigma is only the lower bound."""
    H, O, FR, Fp, S, W0, e_r = arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm), arm_er(arm)
    A = np.empty((7, 7))
    F = np.empty(7)
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    U = np.empty((7, 7))
    V = np.empty((7, 7))
    for k in idx:
        if roots[k, EXACT] == 0.0:
            _chain.augmented(H, O, FR, Fp, S, W0, e_r, pose_T(pose), pose[37], roots[k, Q_RAW:Q_RAW + 7], F, A, zs, os,
                              True)
            roots[k, SIGMA] = _chain.smallest_singular(A, U, V, roots[k, NULL:NULL + 7])
            roots[k, EXACT] = 1.0


@numba.njit(**_JIT)
def _newton(H, O, FR, Fp, S, W0, e_r, T, psi, q, max_iter, roots, count, A, F, dq, zs, os):  # type: ignore[no-untyped-def]
    """_chain.newton (abandoning) from q, in place, stopping where q enters a known root's basin.
    Returns (max |residual|, index of the known root reached or -1, whether A holds the augmented
    Jacobian at q: not where the elimination failed on it)."""
    err = 1e300
    for it in range(max_iter + 1):
        hit = _known(roots, count, q)
        if hit >= 0:
            return roots[hit, ERR], hit, False
        _chain.augmented(H, O, FR, Fp, S, W0, e_r, T, psi, q, F, A, zs, os, True)
        err = 0.0
        for i in range(7):
            err = max(err, abs(F[i]))
        if err < 1e-14 or it == max_iter or not math.isfinite(err) or (it >= max_iter // 3 and err > 1e-3):
            break
        if not _chain.solve7(A, F, dq):
            return err, -1, False
        n = 0.0
        for i in range(7):
            n = max(n, abs(dq[i]))
        f = 1.0 if n <= 0.5 else 0.5 / n
        for i in range(7):
            q[i] -= f * dq[i]
    return err, -1, True


@numba.njit(**_JIT)
def polish_into(arm, pose, seeds, max_iter, tol, stall_from, stalled, exact_below, roots, count):  # type: ignore[no-untyped-def]
    """Newton from each seed (K, 7) in order, adding the distinct roots (residual below tol) to the set.

    A run that ends with a residual in [stall_from, stalled) is run again from where it stopped (next to
    a root with sigma_min below about 1e-6 Newton converges only linearly). Returns (q (K, 7), residual
    (K,), roots, count): where each seed's Newton ended (a known root's q where it entered its basin).
    """
    H, O, FR, Fp, S, W0, e_r = arm_H(arm), arm_O(arm), arm_FR(arm), arm_Fp(arm), arm_S(arm), arm_W0(arm), arm_er(arm)
    T, psi = pose_T(pose), pose[37]
    K = seeds.shape[0]
    q_out = seeds.copy()
    err_out = np.empty(K)
    A = np.empty((7, 7))
    F = np.empty(7)
    dq = np.empty(7)
    zs = np.empty((7, 3))
    os = np.empty((7, 3))
    U = np.empty((7, 7))
    V = np.empty((7, 7))
    q2 = np.empty(7)
    qw = np.empty(7)
    for k in range(K):
        q = q_out[k]
        err, hit, fresh = _newton(H, O, FR, Fp, S, W0, e_r, T, psi, q, max_iter, roots, count, A, F, dq, zs, os)
        if hit < 0 and stall_from <= err < stalled:
            q2[:] = q
            err2, hit2, fresh = _newton(H, O, FR, Fp, S, W0, e_r, T, psi, q2, max_iter, roots, count, A, F, dq, zs,
                                        os)
            if err2 < err:
                q[:] = q2
                err, hit = err2, hit2
            else:
                fresh = False
        if hit >= 0:
            q[:] = roots[hit, Q_RAW:Q_RAW + 7]
        err_out[k] = err
        if hit >= 0 or not err < tol:
            continue
        for j in range(7):
            qw[j] = _wrap(q[j])
        if _same(roots, count, qw, 1e-6) >= 0:
            continue
        if count == roots.shape[0]:
            bigger = np.empty((2 * count, ROOT_SIZE))
            bigger[:count] = roots
            roots = bigger
        roots[count, Q_RAW:Q_RAW + 7] = q
        roots[count, Q_WRAP:Q_WRAP + 7] = qw
        roots[count, ERR] = err
        if not fresh:  # A is the augmented Jacobian at q where Newton stopped right after evaluating it
            _chain.augmented(H, O, FR, Fp, S, W0, e_r, T, psi, q, F, A, zs, os, True)
        lower = sigma_lower(A, U, dq)
        if lower < exact_below:
            roots[count, SIGMA] = _chain.smallest_singular(A, U, V, roots[count, NULL:NULL + 7])
            roots[count, EXACT] = 1.0
        else:
            roots[count, SIGMA] = lower
            roots[count, EXACT] = 0.0
        count += 1
    return q_out, err_out, roots, count
