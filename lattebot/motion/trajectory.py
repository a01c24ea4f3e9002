"""The two-arm trajectory value type and its CSV format.

A :class:`Trajectory` holds time samples of all 14 arm joints (left arm in chain order, then the
right arm) with velocities and accelerations, plus the two gripper openings. Units: seconds,
radians, rad/s, rad/s^2; gripper openings are the finger joint positions in metres (0 = closed,
0.025 = fully open, each finger).

CSV: header ``t``, the 14 URDF joint names (``yumi_joint_1_l`` ... ``yumi_joint_6_r``), then
``gripper_l, gripper_r``; one row per sample. Velocities and accelerations are not stored; they are
recovered on load by differentiating a smooth interpolant, so keep the sample rate high (250 Hz, ABB's
EGM rate, is the default).
"""

from __future__ import annotations

import csv
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from lattebot.errors import InputError, read_user_text
from lattebot.robot.description import load_description

#: ABB's EGM rate, the default sample rate (Hz).
DEFAULT_RATE = 250.0
SIDES = ("left", "right")


@functools.lru_cache(maxsize=1)
def joint_names() -> tuple[str, ...]:
    """The 14 arm joint names: left arm chain order, then right arm chain order (from the URDF)."""
    desc = load_description()
    return desc.arm("left").joint_names + desc.arm("right").joint_names


GRIPPER_COLUMNS = ("gripper_l", "gripper_r")
#: Caps on a trajectory CSV (docs/limits.md): file size (bytes), rows, and the time it spans (s).
MAX_CSV_BYTES = 64 * 1024 * 1024
MAX_ROWS = 1_000_000
MAX_DURATION = 3600.0


def arm_slice(side: str) -> slice:
    """Columns of one arm in the 14-joint vectors."""
    if side not in SIDES:
        raise InputError(f"arm side must be 'left' or 'right', got {side!r}")
    return slice(0, 7) if side == "left" else slice(7, 14)


@dataclass(frozen=True)
class Trajectory:
    """Samples of both arms: t (N,) s, q/qd/qdd (N, 14) rad, rad/s, rad/s^2, gripper (N, 2) m."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t)
        for name, arr, width in (("q", self.q, 14), ("qd", self.qd, 14), ("qdd", self.qdd, 14),
                                 ("gripper", self.gripper, 2)):
            if arr.shape != (n, width):
                raise InputError(f"trajectory {name} must have shape ({n}, {width}), got {arr.shape}")
        if n == 0:
            raise InputError("a trajectory needs at least one sample")
        if not all(np.all(np.isfinite(a)) for a in (self.t, self.q, self.qd, self.qdd, self.gripper)):
            raise InputError("trajectory contains NaN or infinity")
        if n > 1 and np.any(np.diff(self.t) <= 0):
            raise InputError("trajectory times must increase strictly")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def arm(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) of one arm, each (N, 7)."""
        s = arm_slice(side)
        return self.q[:, s], self.qd[:, s], self.qdd[:, s]

    def jerk(self) -> np.ndarray:
        """Joint jerk (N, 14) rad/s^3 by differentiating the accelerations."""
        if len(self.t) < 2:
            return np.zeros_like(self.qdd)
        return np.gradient(self.qdd, self.t, axis=0)

    def sample(self, rate: float = DEFAULT_RATE) -> "Trajectory":
        """Resample at ``rate`` Hz over the same span (both ends kept), by cubic Hermite interpolation
        of positions with the stored velocities; accelerations interpolate linearly."""
        if not rate > 0 or not np.isfinite(rate):
            raise InputError(f"sample rate must be a positive number of Hz, got {rate!r}")
        if len(self.t) == 1:
            return self
        n = max(2, int(np.floor(self.duration * rate + 1e-9)) + 1)
        t = self.t[0] + np.arange(n) / rate
        if t[-1] < self.t[-1] - 1e-12:
            t = np.append(t, self.t[-1])
        return self.at(t)

    def at(self, t: np.ndarray) -> "Trajectory":
        """The trajectory evaluated at times t (clipped to its span)."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        t0, t1 = self.t[idx], self.t[idx + 1]
        h = (t1 - t0)[:, None]
        s = ((t - t0) / (t1 - t0))[:, None]
        q0, q1, v0, v1 = self.q[idx], self.q[idx + 1], self.qd[idx], self.qd[idx + 1]
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        qd = (d00 * q0 + d01 * q1) / h + d10 * v0 + d11 * v1
        qdd = (1 - s) * self.qdd[idx] + s * self.qdd[idx + 1]
        grip = (1 - s) * self.gripper[idx] + s * self.gripper[idx + 1]
        return Trajectory(t, q, qd, qdd, grip)

    def to_csv(self, path: str | Path) -> Path:
        """Write the CSV described in the module docstring, atomically (never half-written)."""
        from lattebot.outputs import atomic_path

        path = Path(path)
        header = ["t", *joint_names(), *GRIPPER_COLUMNS]
        data = np.column_stack([self.t, self.q, self.gripper])
        with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in data:
                w.writerow([repr(float(v)) for v in row])
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> "Trajectory":
        """Read a trajectory CSV; velocities and accelerations come from a C2 spline of the positions
        (four rows or more; with fewer, the arms stop at every sample). Caps: :data:`MAX_CSV_BYTES`,
        :data:`MAX_ROWS`, :data:`MAX_DURATION`."""
        if str(path).strip() == "":
            raise InputError("the file name is empty; give the path of a file")
        path = Path(path)
        text = read_user_text(path, "trajectory", "a trajectory CSV file", max_bytes=MAX_CSV_BYTES)
        try:
            rows = list(csv.reader(text.splitlines()))
        except csv.Error as exc:
            raise InputError(f"{path}: not valid CSV ({exc})") from None
        expected = ["t", *joint_names(), *GRIPPER_COLUMNS]
        if not rows or [c.strip() for c in rows[0]] != expected:
            got = rows[0] if rows else []
            raise InputError(f"{path}: header must be {','.join(expected)}; got {','.join(got)[:200]}")
        body = [(lineno, r) for lineno, r in enumerate(rows[1:], start=2) if any(c.strip() for c in r)]
        if not body:
            raise InputError(f"{path}: no sample rows after the header; give at least one row of {len(expected)} numbers")
        if len(body) > MAX_ROWS:
            raise InputError(f"{path}: {len(body)} rows, more than the cap of {MAX_ROWS:,} rows (docs/limits.md)")
        data = np.empty((len(body), len(expected)))
        for k, (lineno, r) in enumerate(body):
            if len(r) != len(expected):
                raise InputError(f"{path} line {lineno}: {len(r)} values, but the header has {len(expected)} columns")
            try:
                data[k] = [float(v) for v in r]
            except ValueError:
                bad = next(v for v in r if not _is_number(v))
                raise InputError(f"{path} line {lineno}: {_shown(bad)} is not a number") from None
            if not np.all(np.isfinite(data[k])):
                raise InputError(f"{path} line {lineno}: contains NaN or infinity")
        t, q, grip = data[:, 0], data[:, 1:15], data[:, 15:17]
        if len(t) > 1 and np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
            raise InputError(f"{path} line {body[k][0]}: times must increase strictly (t = {t[k]:.9g} s after "
                             f"{t[k - 1]:.9g} s)")
        if t[-1] - t[0] > MAX_DURATION:
            raise InputError(f"{path}: spans {t[-1] - t[0]:.6g} s, more than the cap of {MAX_DURATION:g} s "
                             "(docs/limits.md); split it into shorter trajectories")
        if len(t) < 4:
            zeros = np.zeros_like(q)
            return cls(t, q, zeros, zeros, grip)
        spline = CubicSpline(t, q, axis=0, bc_type="clamped")
        return cls(t, q, spline(t, 1), spline(t, 2), grip)


def _is_number(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


def _shown(v: str, limit: int = 40) -> str:
    r = repr(v.strip())
    return r if len(r) <= limit else r[: limit - 4] + "...'"


def hold(q: np.ndarray, duration: float, gripper: np.ndarray | None = None, rate: float = DEFAULT_RATE) -> Trajectory:
    """Stand still at q (14,) for ``duration`` seconds."""
    q = np.asarray(q, dtype=float)
    n = max(2, int(round(duration * rate)) + 1)
    t = np.linspace(0.0, duration, n)
    grip = np.zeros(2) if gripper is None else np.asarray(gripper, dtype=float)
    return Trajectory(t, np.tile(q, (n, 1)), np.zeros((n, 14)), np.zeros((n, 14)), np.tile(grip, (n, 1)))
