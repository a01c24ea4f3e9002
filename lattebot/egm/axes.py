"""lattebot chain order (radians) <-> EGM's ABB axes (degrees).

An arm's 7 joints in lattebot are in URDF chain order: ABB axes 1, 2, 7, 3, 4, 5, 6. EGM carries
axes 1-6 in ``joints`` and axis 7 in ``externalJoints[0]``, in degrees.
"""

from __future__ import annotations

import numpy as np

# Position in the chain vector of ABB axes 1..7.
_CHAIN_OF_AXIS = np.array([0, 1, 3, 4, 5, 6, 2])


def chain_to_abb_deg(q_chain_rad: np.ndarray) -> np.ndarray:
    """(..., 7) chain-order radians -> (..., 7) ABB axes 1..7 in degrees."""
    return np.degrees(np.asarray(q_chain_rad, dtype=float)[..., _CHAIN_OF_AXIS])


def abb_deg_to_chain(q_abb_deg: np.ndarray) -> np.ndarray:
    """(..., 7) ABB axes 1..7 in degrees -> (..., 7) chain-order radians."""
    q = np.asarray(q_abb_deg, dtype=float)
    out = np.empty_like(q)
    out[..., _CHAIN_OF_AXIS] = q
    return np.radians(out)
