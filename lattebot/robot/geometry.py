"""Small, vectorised rotation helpers shared by the kinematics and the IK subproblems.

All functions broadcast over leading batch dimensions. Angles in radians.
"""

from __future__ import annotations

import math

import numpy as np

from lattebot.errors import InputError, NotRigidError
from lattebot.robot import _rigid


def hat(k: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix of ``k`` (..., 3) -> (..., 3, 3), so that hat(k) @ v == cross(k, v)."""
    k = np.asarray(k, dtype=float)
    z = np.zeros(k.shape[:-1])
    return np.stack(
        [
            np.stack([z, -k[..., 2], k[..., 1]], -1),
            np.stack([k[..., 2], z, -k[..., 0]], -1),
            np.stack([-k[..., 1], k[..., 0], z], -1),
        ],
        -2,
    )


def rot(k: np.ndarray, theta: np.ndarray | float) -> np.ndarray:
    """Rotation about unit axis ``k`` (..., 3) by ``theta`` (...) -> (..., 3, 3), Rodrigues' formula."""
    k = np.asarray(k, dtype=float)
    theta = np.asarray(theta, dtype=float)
    K = hat(k)
    s = np.sin(theta)[..., None, None]
    c = np.cos(theta)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def wrap_to_pi(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (..., 4) in (w, x, y, z) order -> rotation matrix (..., 3, 3). Normalises first."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(q)) or np.any(n < 1e-9):
        raise InputError("quaternion must be finite and non-zero (order w, x, y, z)")
    w, x, y, z = np.moveaxis(q / n, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion (w, x, y, z) with w >= 0."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.empty(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    return q if q[0] >= 0 else -q


def transform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The 4x4 homogeneous transform of rotation R (3, 3) and translation p (3,) m."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


#: A quaternion whose norm is off 1 by more than this is normalised, and the caller is told so.
QUATERNION_NORM_TOL = 1e-6
#: A quaternion whose norm is off 1 by more than this is refused (it is not a rotation typed with
#: rounded digits but a different number).
QUATERNION_NORM_REFUSE = 0.01


def unit_quaternion(q: np.ndarray, what: str = "quaternion") -> tuple[np.ndarray, str | None]:
    """Validate a user's (w, x, y, z) quaternion: finite, norm 1 within :data:`QUATERNION_NORM_TOL`
    (returned as is), or within :data:`QUATERNION_NORM_REFUSE` (returned normalised, with a note to
    show the user); anything else raises :class:`InputError`. Returns (unit quaternion, note)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (4,):
        raise InputError(f"{what} must be 4 numbers (w, x, y, z), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError(f"{what} must be finite numbers (w, x, y, z)")
    norm = math.hypot(*q.tolist())  # no overflow for huge entries, unlike sum of squares
    if not math.isfinite(norm) or abs(norm - 1.0) > QUATERNION_NORM_REFUSE:
        shown = f"{norm:.6g}" if math.isfinite(norm) else "too large to compute"
        raise InputError(f"{what} (w, x, y, z) must have norm 1 (within {QUATERNION_NORM_REFUSE:g}); its norm is "
                         f"{shown}. Divide it by its norm, e.g. 1 0 0 0 for no rotation")
    unit = q / norm
    if not np.all(np.isfinite(unit)):
        raise InputError(f"{what} could not be normalised")
    if abs(norm - 1.0) > QUATERNION_NORM_TOL:
        return unit, f"{what} norm {norm:.9g} normalised to 1: {np.round(unit, 9).tolist()}"
    return unit, None


def check_arm_angle(psi: float, what: str = "arm angle") -> float:
    """An arm angle in [-pi, pi] rad (a finite number); anything else raises :class:`InputError`
    naming the wrapped value that would work."""
    if not math.isfinite(psi):
        raise InputError(f"{what} must be a finite number of radians in [-pi, pi]")
    if abs(psi) > math.pi + 1e-12:
        wrapped = f"; {psi:.6g} rad wraps to {float(wrap_to_pi(psi)):.6g}" if abs(psi) < 1e6 else ""
        raise InputError(f"{what} must be in [-pi, pi] rad, got {psi:.6g}{wrapped}")
    return float(psi)


def pose_matrix(position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """4x4 pose from a position (m) and a (w, x, y, z) quaternion."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(quaternion)
    T[:3, 3] = position
    return T


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector (..., 3) of rotation matrices (..., 3, 3): axis times angle, angle in [0, pi]."""
    R = np.asarray(R, dtype=float)
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = np.sin(angle)
    small = s < 1e-7
    scale = np.where(small, 0.5 + angle**2 / 12.0, angle / (2.0 * np.where(small, 1.0, s)))
    out = v * scale[..., None]
    near_pi = small & (angle > 1.0)
    if np.any(near_pi):
        # Near pi the antisymmetric part vanishes; take the axis from the symmetric part.
        Rn = R[near_pi]
        B = (Rn + np.eye(3)) / 2.0
        idx = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        axis = B[np.arange(len(idx)), :, idx]
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        out[near_pi] = axis * angle[near_pi][..., None]
    return out


def check_rigid(T: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Validate a (4, 4) rigid transform and return it as a float array.

    Raises :class:`NotRigidError` for NaN, a wrong shape, a non-orthonormal rotation or a bad last row.
    """
    if type(T) is np.ndarray and T.dtype == np.float64 and T.shape == (4, 4) and _rigid.rigid(T, tol):
        return T  # the common case in one compiled call; the checks below name what is wrong
    try:
        T = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"pose must be a 4x4 numeric matrix: {exc}") from exc
    if T.shape != (4, 4):
        raise InputError(f"pose must have shape (4, 4), got {T.shape}")
    # Plain floats: this runs for every IK call along dense paths, where NumPy's per-call overhead
    # on a 4x4 dominated.
    rows = T.tolist()
    if not math.isfinite(sum(rows[0]) + sum(rows[1]) + sum(rows[2]) + sum(rows[3])) and not all(
            math.isfinite(x) for row in rows for x in row):
        raise NotRigidError("pose contains NaN or infinity")
    (a, b, c, _), (d, e, f, _), (g, h, i, _), last = rows
    biggest = max(abs(a), abs(b), abs(c), abs(d), abs(e), abs(f), abs(g), abs(h), abs(i))
    if biggest > 2.0:  # not a rotation; and the products below could overflow
        ortho_err, det = biggest, 0.0
    else:
        cols = ((a, d, g), (b, e, h), (c, f, i))
        ortho_err = 0.0
        for p in range(3):
            for q in range(p, 3):
                dot = cols[p][0] * cols[q][0] + cols[p][1] * cols[q][1] + cols[p][2] * cols[q][2]
                ortho_err = max(ortho_err, abs(dot - (1.0 if p == q else 0.0)))
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not ortho_err <= tol or not det > 0:
        raise NotRigidError(
            f"pose rotation is not orthonormal with det +1 (error {ortho_err:.2e}); "
            "pass a proper rotation, e.g. from a unit quaternion"
        )
    if max(abs(last[0]), abs(last[1]), abs(last[2]), abs(last[3] - 1.0)) > tol:
        raise NotRigidError(f"pose last row must be [0, 0, 0, 1], got {last}")
    return T
