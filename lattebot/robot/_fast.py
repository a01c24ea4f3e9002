"""Compiled batch FK (``fk_batch``, vectorised over configurations) and the plain-array view of an arm
(``ArmData``). The scalar kernels share one product-of-exponentials chain in ``_chain.py``; the
complete IK is in ``_search.py``, the local IK in ``_local.py``. This module imports nothing of
lattebot's own beyond them, so that ``kinematics.py`` can use it without an import cycle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from lattebot.robot import _chain


@dataclass(frozen=True)
class ArmData:
    """Plain arrays the kernels need: axes H (7,3), origins O (7,3), flange zero pose, limits."""

    H: np.ndarray
    O: np.ndarray
    flange_R: np.ndarray
    flange_p: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_arm(cls, arm: Any) -> "ArmData":
        """From an :class:`~lattebot.robot.kinematics.Arm` (any object with its H, O, frames, lower, upper)."""
        F = arm.frames["flange"].zero_pose
        return cls(
            np.ascontiguousarray(arm.H), np.ascontiguousarray(arm.O), np.ascontiguousarray(F[:3, :3]),
            np.ascontiguousarray(F[:3, 3]), np.ascontiguousarray(arm.lower), np.ascontiguousarray(arm.upper),
        )


def fk_jacobian(data: ArmData, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flange (R, p) and Jacobian at one configuration, via the compiled kernel."""
    R = np.empty((3, 3))
    p = np.empty(3)
    J = np.empty((6, 7))
    _chain.fk_jac(data.H, data.O, data.flange_R, data.flange_p, np.ascontiguousarray(q, dtype=np.float64), R, p, J)
    return R, p, J


_sincos = _chain.sincos  # the tests' name for it


@numba.njit(cache=True, error_model="numpy", fastmath=True)
def _fk_block(H, O, k, R0, p0, qT, start, stop, out):  # type: ignore[no-untyped-def]
    """Poses of configurations start..stop (see fk_batch): joint-major over structure-of-arrays state,
    so the inner loop over configurations is straight-line arithmetic that LLVM vectorises."""
    N = stop - start
    R = np.empty((9, N))
    p = np.empty((3, N))
    for n in range(N):
        R[0, n] = 1.0
        R[1, n] = 0.0
        R[2, n] = 0.0
        R[3, n] = 0.0
        R[4, n] = 1.0
        R[5, n] = 0.0
        R[6, n] = 0.0
        R[7, n] = 0.0
        R[8, n] = 1.0
        p[0, n] = O[0, 0]
        p[1, n] = O[0, 1]
        p[2, n] = O[0, 2]
    for i in range(k):
        x, y, z = H[i, 0], H[i, 1], H[i, 2]
        if i < k - 1:
            dx, dy, dz = O[i + 1, 0] - O[i, 0], O[i + 1, 1] - O[i, 1], O[i + 1, 2] - O[i, 2]
        else:
            dx, dy, dz = p0[0] - O[i, 0], p0[1] - O[i, 1], p0[2] - O[i, 2]
        qi = qT[i]
        for n in range(N):
            sn, cn = _chain.sincos(qi[start + n])
            v = 1.0 - cn
            m00 = cn + x * x * v
            m01 = x * y * v - z * sn
            m02 = x * z * v + y * sn
            m10 = y * x * v + z * sn
            m11 = cn + y * y * v
            m12 = y * z * v - x * sn
            m20 = z * x * v - y * sn
            m21 = z * y * v + x * sn
            m22 = cn + z * z * v
            r0, r1, r2 = R[0, n], R[1, n], R[2, n]
            r3, r4, r5 = R[3, n], R[4, n], R[5, n]
            r6, r7, r8 = R[6, n], R[7, n], R[8, n]
            a0 = r0 * m00 + r1 * m10 + r2 * m20
            a1 = r0 * m01 + r1 * m11 + r2 * m21
            a2 = r0 * m02 + r1 * m12 + r2 * m22
            a3 = r3 * m00 + r4 * m10 + r5 * m20
            a4 = r3 * m01 + r4 * m11 + r5 * m21
            a5 = r3 * m02 + r4 * m12 + r5 * m22
            a6 = r6 * m00 + r7 * m10 + r8 * m20
            a7 = r6 * m01 + r7 * m11 + r8 * m21
            a8 = r6 * m02 + r7 * m12 + r8 * m22
            R[0, n], R[1, n], R[2, n] = a0, a1, a2
            R[3, n], R[4, n], R[5, n] = a3, a4, a5
            R[6, n], R[7, n], R[8, n] = a6, a7, a8
            p[0, n] += a0 * dx + a1 * dy + a2 * dz
            p[1, n] += a3 * dx + a4 * dy + a5 * dz
            p[2, n] += a6 * dx + a7 * dy + a8 * dz
    for n in range(N):
        m = start + n
        for a in range(3):
            for b in range(3):
                out[m, a, b] = R[3 * a, n] * R0[0, b] + R[3 * a + 1, n] * R0[1, b] + R[3 * a + 2, n] * R0[2, b]
            out[m, a, 3] = p[a, n]
            out[m, 3, a] = 0.0
        out[m, 3, 3] = 1.0


_BLOCK = 512


@numba.njit(cache=True, error_model="numpy")
def fk_batch(H, O, k, R0, p0, qT, out):  # type: ignore[no-untyped-def]
    """Poses (N, 4, 4) of a frame moved by the first k joints, with zero-config pose (R0, p0), for
    joint angles qT (7, N). Same chain as ``Arm.fk``, compiled for the hot path of workspace maps."""
    N = qT.shape[1]
    for start in range(0, N, _BLOCK):
        _fk_block(H, O, k, R0, p0, qT, start, min(N, start + _BLOCK), out)


