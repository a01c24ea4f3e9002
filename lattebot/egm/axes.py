"""EGM's joint layout on top of the one axis mapping (:mod:`lattebot.robot.abb_axes`).

EGM carries an arm's ABB axes 1-6 in ``joints`` and axis 7 in ``externalJoints[0]``, in degrees:
here a (..., 7) vector of axes 1..7. lattebot's chain order is ABB axes 1, 2, 7, 3, 4, 5, 6 in
radians.
"""

from __future__ import annotations

import numpy as np

from lattebot.robot.abb_axes import UNUSED_AXIS, abb_to_chain, chain_to_abb


def chain_to_abb_deg(q_chain_rad: np.ndarray) -> np.ndarray:
    """(..., 7) chain-order radians -> (..., 7) ABB axes 1..7 in degrees."""
    robax, extax = chain_to_abb(q_chain_rad)
    return np.concatenate([robax, extax[..., :1]], axis=-1)


def abb_deg_to_chain(q_abb_deg: np.ndarray) -> np.ndarray:
    """(..., 7) ABB axes 1..7 in degrees -> (..., 7) chain-order radians."""
    q = np.asarray(q_abb_deg, dtype=float)
    extax = np.full(q.shape[:-1] + (6,), UNUSED_AXIS)
    extax[..., 0] = q[..., 6]
    return abb_to_chain(q[..., :6], extax)
