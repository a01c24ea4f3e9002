"""The canonical geometric subproblems of IK-Geo (Elias & Wen, arXiv 2211.05737).

Each subproblem is one small function. ``k`` are unit rotation axes, angles are in radians, and
``rot(k, theta)`` is the right-handed rotation about ``k``. SP1 and SP4 are vectorised over a leading
batch dimension because the YuMi IK evaluates them on a whole search grid at once.

- SP1: theta with rot(k, theta) p1 = p2.
- SP2: (theta1, theta2) with rot(k1, theta1) p1 = rot(k2, theta2) p2.
- SP3: theta with |rot(k, theta) p1 - p2| = d.
- SP4: theta with h . rot(k, theta) p = d.
- SP5: (theta1, theta2, theta3) with p0 + rot(k1, theta1) p1 = rot(k2, theta2) (p2 + rot(k3, theta3) p3).

Where no exact solution exists, SP1-SP4 return the least-squares one and say so (``is_ls``).

``sp1_xy`` and ``sp4_cs`` are the same two subproblems compiled for scalar 3-tuples: the complete IK's
kernels (``_search.py``) are written as a composition of them, and the tests hold them to the
vectorised versions.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lattebot.robot import _vec as v3
from lattebot.robot.geometry import rot


@numba.njit(cache=True, error_model="numpy", inline="always")
def sp1_xy(p1, p2, k):  # type: ignore[no-untyped-def]
    """SP1 on 3-tuples: (x, y) with theta = atan2(y, x) rotating p1 onto p2 about unit k.

    x = p1_perp . p2 and y = (k x p1) . p2, unnormalised: a caller that only needs cos and sin
    divides by hypot(x, y) and never calls a trig function.
    """
    return v3.dot(p1, p2) - v3.dot(k, p1) * v3.dot(k, p2), v3.dot(v3.cross(k, p1), p2)


@numba.njit(cache=True, error_model="numpy", inline="always")
def sp4_cs(h, p, k, d):  # type: ignore[no-untyped-def]
    """SP4 on 3-tuples: h . rot(k, theta) p = d. Returns (c_a, s_a, c_b, s_b, is_ls), the cos and
    sin of both angles; without exact solution (is_ls) both are the least-squares angle."""
    kp = v3.dot(k, p)
    a_cos = v3.dot(h, p) - kp * v3.dot(h, k)
    a_sin = v3.dot(v3.cross(k, p), h)
    na = math.sqrt(a_cos * a_cos + a_sin * a_sin)
    ratio = (d - v3.dot(h, k) * kp) / na if na > 0 else 0.0
    is_ls = abs(ratio) > 1.0
    ratio = min(1.0, max(-1.0, ratio))
    cb, sb = (a_cos / na, a_sin / na) if na > 0 else (1.0, 0.0)
    sp = math.sqrt(1.0 - ratio * ratio)
    return cb * ratio - sb * sp, sb * ratio + cb * sp, cb * ratio + sb * sp, sb * ratio - cb * sp, is_ls


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def sp1(p1: np.ndarray, p2: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SP1: angle theta (...) rotating p1 onto p2 about k. Returns (theta, is_ls).

    Exact when p1 and p2 have equal length and equal projection on k; otherwise theta minimises
    |rot(k, theta) p1 - p2|.
    """
    p1, p2, k = np.asarray(p1, float), np.asarray(p2, float), np.asarray(k, float)
    kxp = np.cross(k, p1)
    x = np.stack([_dot(p1 - _dot(p1, k)[..., None] * k, p2), _dot(kxp, p2)], -1)
    theta = np.arctan2(x[..., 1], x[..., 0])
    is_ls = (np.abs(np.linalg.norm(p1, axis=-1) - np.linalg.norm(p2, axis=-1)) > 1e-8) | (
        np.abs(_dot(k, p1) - _dot(k, p2)) > 1e-8
    )
    return theta, is_ls


def sp4(h: np.ndarray, p: np.ndarray, k: np.ndarray, d: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """SP4: the two angles theta with h . rot(k, theta) p = d, shape (..., 2). Returns (theta, is_ls).

    h . rot(k, theta) p = A . [cos, sin] + c with A = (h.p_perp, h.(k x p)) and c = (h.k)(k.p).
    When |d - c| > |A| there is no solution: both entries hold the least-squares angle.
    """
    h, p, k = np.asarray(h, float), np.asarray(p, float), np.asarray(k, float)
    kxp = np.cross(k, p)
    a_cos = _dot(h, p - _dot(p, k)[..., None] * k)
    a_sin = _dot(h, kxp)
    c = _dot(h, k) * _dot(k, p)
    rhs = np.asarray(d, float) - c
    norm_a = np.hypot(a_cos, a_sin)
    base = np.arctan2(a_sin, a_cos)
    ratio = rhs / np.where(norm_a > 0, norm_a, 1.0)
    is_ls = np.abs(ratio) > 1.0 + 1e-9  # tangent cases round to just above 1
    spread = np.arccos(np.clip(ratio, -1.0, 1.0))
    theta = np.stack([base + spread, base - spread], -1)
    return theta, is_ls


def sp2(p1: np.ndarray, p2: np.ndarray, k1: np.ndarray, k2: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """SP2: up to two pairs (theta1, theta2) with rot(k1, theta1) p1 = rot(k2, theta2) p2.

    Both sides must meet on the intersection of two cones; found with SP4 on each axis.
    Returns (theta1 (n,), theta2 (n,), is_ls).
    """
    p1, p2, k1, k2 = (np.asarray(v, float) for v in (p1, p2, k1, k2))
    # rot(k1,t1) p1 . k2 must equal p2 . k2, and rot(k2,t2) p2 . k1 must equal p1 . k1.
    t1, ls1 = sp4(k2, p1, k1, _dot(k2, p2))
    t2, ls2 = sp4(k1, p2, k2, _dot(k1, p1))
    # Pair each theta1 with the theta2 that makes both sides coincide.
    pairs = []
    for a in np.unique(np.round(t1, 14)):
        left = rot(k1, a) @ p1
        best = min(t2, key=lambda b: np.linalg.norm(left - rot(k2, b) @ p2))
        pairs.append((a, best))
    th1 = np.array([pr[0] for pr in pairs])
    th2 = np.array([pr[1] for pr in pairs])
    return th1, th2, bool(ls1 or ls2)


def sp3(p1: np.ndarray, p2: np.ndarray, k: np.ndarray, d: float) -> tuple[np.ndarray, bool]:
    """SP3: up to two angles theta with |rot(k, theta) p1 - p2| = d. Returns (theta (n,), is_ls).

    |rot p1 - p2|^2 = |p1|^2 + |p2|^2 - 2 p2 . rot(k, theta) p1, so it is SP4 with h = p2.
    """
    p1, p2, k = (np.asarray(v, float) for v in (p1, p2, k))
    target = (p1 @ p1 + p2 @ p2 - d * d) / 2.0
    theta, ls = sp4(p2, p1, k, target)
    return np.unique(np.round(theta, 14)), bool(ls)


def sp5(
    p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray
) -> np.ndarray:
    """SP5: every (theta1, theta2, theta3) with p0 + rot(k1,t1) p1 = rot(k2,t2) (p2 + rot(k3,t3) p3).

    Rotation about k2 keeps the component along k2 and the length, so with
    a(t1) = p0 + rot(k1,t1) p1 and b(t3) = p2 + rot(k3,t3) p3 we need
    [k2.a, |a|^2] = [k2.b, |b|^2]. Both sides are affine in (cos, sin) of their angle: two ellipses
    in the plane, whose intersection is a quartic in tan(t1/2). Then t2 follows from SP1.
    Returns an (n, 3) array, n <= 4.
    """
    p0, p1, p2, p3, k1, k2, k3 = (np.asarray(v, float) for v in (p0, p1, p2, p3, k1, k2, k3))

    def affine(base: np.ndarray, p: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # f(t) = M @ [cos t, sin t] + c for f = [k2 . (base + rot p), |base + rot p|^2]
        p_par = (k @ p) * k
        p_perp = p - p_par
        kxp = np.cross(k, p)
        M = np.array([[k2 @ p_perp, k2 @ kxp], [2 * base @ p_perp, 2 * base @ kxp]])
        c = np.array([k2 @ (base + p_par), base @ base + p @ p + 2 * base @ p_par])
        return M, c

    M1, c1 = affine(p0, p1, k1)
    M3, c3 = affine(p2, p3, k3)
    swapped = abs(np.linalg.det(M3)) < abs(np.linalg.det(M1))
    if swapped:  # solve for the better-conditioned side first
        M1, c1, M3, c3 = M3, c3, M1, c1
    if abs(np.linalg.det(M3)) < 1e-14:
        return np.zeros((0, 3))
    # [cos t3, sin t3] = N @ [cos t1, sin t1] + m, and it must be a unit vector.
    N = np.linalg.solve(M3, M1)
    m = np.linalg.solve(M3, c1 - c3)
    # With x = tan(t1/2): cos = (1-x^2)/(1+x^2), sin = 2x/(1+x^2). Multiply through by (1+x^2)^2.
    # v(x) (1+x^2) = N @ [1-x^2, 2x] + m (1+x^2) = V2 x^2 + V1 x + V0 (per component)
    V2 = -N[:, 0] + m
    V1 = 2 * N[:, 1]
    V0 = N[:, 0] + m
    poly = np.zeros(5)
    for comp in range(2):
        poly += np.convolve([V2[comp], V1[comp], V0[comp]], [V2[comp], V1[comp], V0[comp]])  # keeps degree 4
    poly -= np.convolve([1.0, 0.0, 1.0], [1.0, 0.0, 1.0])
    roots = np.roots(poly) if np.any(np.abs(poly) > 1e-300) else np.array([])
    candidates = [float(r.real) for r in roots if abs(r.imag) < 1e-6 * max(1.0, abs(r))]
    t1_list = [2 * np.arctan(x) for x in candidates]
    if abs(poly[0]) < 1e-12 * np.abs(poly).max():  # t1 = pi is a root of the un-reduced quartic
        t1_list.append(np.pi)
    out = []
    for t1 in t1_list:
        x = np.array([np.cos(t1), np.sin(t1)])
        y = N @ x + m
        y = y / np.linalg.norm(y)
        t3 = float(np.arctan2(y[1], y[0]))
        ta, tb = (t3, t1) if swapped else (t1, t3)
        a = p0 + rot(k1, ta) @ p1
        b = p2 + rot(k3, tb) @ p3
        t2, _ = sp1(b, a, k2)
        sol = np.array([ta, float(t2), tb])
        if np.linalg.norm(a - rot(k2, sol[1]) @ b) < 1e-6 * max(1.0, np.linalg.norm(a)):
            out.append(sol)
    return np.array(out).reshape(-1, 3)
