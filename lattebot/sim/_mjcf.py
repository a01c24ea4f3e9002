"""Small MJCF-writing helpers shared by the scene and its props (numbers as 9 significant digits)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np


def _fmt(v) -> str:  # type: ignore[no-untyped-def]
    a = np.atleast_1d(np.asarray(v, dtype=float))
    return " ".join(f"{x:.9g}" for x in a)


def _quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> MuJoCo quaternion (w, x, y, z)."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:  # type: ignore[no-untyped-def]
    el = ET.SubElement(parent, tag)
    for k, v in attrs.items():
        el.set(k.rstrip("_"), v if isinstance(v, str) else _fmt(v))
    return el


def _inertial(body: ET.Element, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    I = inertia
    _sub(body, "inertial", pos=com, mass=mass,
         fullinertia=[I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
