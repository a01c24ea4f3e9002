"""Compiled rigidity check of a 4x4 pose, with no dependency on the rest of lattebot, so that
``geometry.check_rigid`` (called for every sample of every Cartesian path) and the IK kernels share it."""

from __future__ import annotations

import math

import numba

_JIT = dict(cache=True, error_model="numpy")


@numba.njit(**_JIT)
def rigid(T, tol):  # type: ignore[no-untyped-def]
    """True when T (4, 4) is finite, its rotation orthonormal with det +1 (to tol) and its last row [0 0 0 1]."""
    for a in range(4):
        for b in range(4):
            if not math.isfinite(T[a, b]):
                return False
    for a in range(3):
        for b in range(3):
            if abs(T[a, b]) > 2.0:
                return False
    for p in range(3):
        for q in range(p, 3):
            d = T[0, p] * T[0, q] + T[1, p] * T[1, q] + T[2, p] * T[2, q]
            if abs(d - (1.0 if p == q else 0.0)) > tol:
                return False
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    if not det > 0:
        return False
    return max(abs(T[3, 0]), abs(T[3, 1]), abs(T[3, 2]), abs(T[3, 3] - 1.0)) <= tol
