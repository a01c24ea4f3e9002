"""Scalar 3-vector and 3x3 helpers on tuples for the compiled kernels: no heap allocation.

Vectors are 3-tuples, matrices row-major 9-tuples. Everything is inlined by numba, so a kernel
written with them compiles to straight-line arithmetic.
"""

from __future__ import annotations

import math

import numba

_JIT = dict(cache=True, error_model="numpy", inline="always")


@numba.njit(**_JIT)
def row(a, i):  # type: ignore[no-untyped-def]
    """Row i of an (n, 3) array as a 3-tuple."""
    return (a[i, 0], a[i, 1], a[i, 2])


@numba.njit(**_JIT)
def vec(a):  # type: ignore[no-untyped-def]
    """A (3,) array as a 3-tuple."""
    return (a[0], a[1], a[2])


@numba.njit(**_JIT)
def sub(a, b):  # type: ignore[no-untyped-def]
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@numba.njit(**_JIT)
def add(a, b):  # type: ignore[no-untyped-def]
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@numba.njit(**_JIT)
def scale(s, a):  # type: ignore[no-untyped-def]
    return (s * a[0], s * a[1], s * a[2])


@numba.njit(**_JIT)
def axpy(s, a, b):  # type: ignore[no-untyped-def]
    """s a + b"""
    return (s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2])


@numba.njit(**_JIT)
def dot(a, b):  # type: ignore[no-untyped-def]
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(**_JIT)
def cross(a, b):  # type: ignore[no-untyped-def]
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@numba.njit(**_JIT)
def unit(a):  # type: ignore[no-untyped-def]
    n = 1.0 / math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] * n, a[1] * n, a[2] * n)


@numba.njit(**_JIT)
def mat(A):  # type: ignore[no-untyped-def]
    """A (3, 3) array as a row-major 9-tuple."""
    return (A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2])


@numba.njit(**_JIT)
def mat_row(a, i):  # type: ignore[no-untyped-def]
    """Row i of an (n, 9) array (row-major 3x3 matrices) as a 9-tuple."""
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], a[i, 6], a[i, 7], a[i, 8])


@numba.njit(**_JIT)
def mv(A, x):  # type: ignore[no-untyped-def]
    """A @ x"""
    return (A[0] * x[0] + A[1] * x[1] + A[2] * x[2], A[3] * x[0] + A[4] * x[1] + A[5] * x[2],
            A[6] * x[0] + A[7] * x[1] + A[8] * x[2])


@numba.njit(**_JIT)
def mtv(A, x):  # type: ignore[no-untyped-def]
    """A.T @ x"""
    return (A[0] * x[0] + A[3] * x[1] + A[6] * x[2], A[1] * x[0] + A[4] * x[1] + A[7] * x[2],
            A[2] * x[0] + A[5] * x[1] + A[8] * x[2])


@numba.njit(**_JIT)
def tr(A):  # type: ignore[no-untyped-def]
    return (A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8])


@numba.njit(**_JIT)
def mm(A, B):  # type: ignore[no-untyped-def]
    """A @ B"""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@numba.njit(**_JIT)
def mtm(A, B):  # type: ignore[no-untyped-def]
    """A.T @ B"""
    return mm(tr(A), B)


@numba.njit(**_JIT)
def rot_cs(k, c, s):  # type: ignore[no-untyped-def]
    """Rotation about unit k with cos c and sin s of the angle, as a row-major 9-tuple."""
    v = 1.0 - c
    x, y, z = k
    return (c + x * x * v, x * y * v - z * s, x * z * v + y * s,
            y * x * v + z * s, c + y * y * v, y * z * v - x * s,
            z * x * v - y * s, z * y * v + x * s, c + z * z * v)


@numba.njit(**_JIT)
def rot_v(k, c, s, v):  # type: ignore[no-untyped-def]
    """rot(k, theta) @ v for cos c and sin s of theta (Rodrigues on a vector)."""
    kv = dot(k, v) * (1.0 - c)
    kx = cross(k, v)
    return (v[0] * c + kx[0] * s + k[0] * kv, v[1] * c + kx[1] * s + k[1] * kv, v[2] * c + kx[2] * s + k[2] * kv)


@numba.njit(**_JIT)
def closest(p1, d1, p2, d2):  # type: ignore[no-untyped-def]
    """Parameter t of the point p1 + t d1 closest to the line (p2, d2)."""
    n = cross(d1, d2)
    return dot(cross(sub(p2, p1), d2), n) / dot(n, n)
