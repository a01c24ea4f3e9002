"""The one mapping between lattebot's joint vectors and ABB's controller axes.

lattebot orders an arm's joints along the URDF chain: ABB axes 1, 2, 7, 3, 4, 5, 6, in radians.
YuMi's controller (RAPID ``jointtarget``, EGM ``joints`` / ``externalJoints``) holds ABB axes 1-6 in
``robax`` (``rax_1 .. rax_6``) and axis 7 in ``extax.eax_a``, in degrees; ``eax_b .. eax_f`` are unused
and carry ``9E9``. The joint directions and zeros are the same on both sides (no sign flips, no
offsets): the ten RobotStudio flange positions in ``tests/`` are reproduced from these values, and
ABB's own home ``[[0,-130,30,0,40,0],[135,9E9,...]]`` is :data:`lattebot.robot.yumi.HOME` ["left"].

RAPID and EGM code (the exporter, a future EGM client) convert with these functions only.
"""

from __future__ import annotations

import numpy as np

from lattebot.errors import InputError
from lattebot.robot.description import ABB_AXIS_OF_CHAIN

#: The value RAPID gives an unused external axis.
UNUSED_AXIS = 9e9
#: Chain position (0-based) of ABB axes 1..6 (robax rax_1..rax_6), and of axis 7 (extax eax_a).
ROBAX_CHAIN_INDEX = tuple(ABB_AXIS_OF_CHAIN.index(a) for a in range(1, 7))
EAX_A_CHAIN_INDEX = ABB_AXIS_OF_CHAIN.index(7)


def chain_to_abb(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chain-order joint angles (..., 7) rad -> (robax (..., 6), extax (..., 6)) in degrees, the way a
    YuMi jointtarget holds them: robax = axes 1-6, extax = [axis 7, 9E9 x 5]."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (7,):
        raise InputError(f"an arm's joint vector needs 7 values in chain order, got shape {q.shape}")
    deg = np.rad2deg(q)
    robax = deg[..., list(ROBAX_CHAIN_INDEX)]
    extax = np.full(q.shape[:-1] + (6,), UNUSED_AXIS)
    extax[..., 0] = deg[..., EAX_A_CHAIN_INDEX]
    return robax, extax


def abb_to_chain(robax: np.ndarray, extax: np.ndarray) -> np.ndarray:
    """A jointtarget's robax (..., 6) and extax (..., 6) in degrees -> chain-order radians (..., 7)."""
    robax, extax = np.asarray(robax, dtype=float), np.asarray(extax, dtype=float)
    if robax.shape[-1:] != (6,) or extax.shape[-1:] != (6,):
        raise InputError(f"a jointtarget has 6 robot axes and 6 external axes, got {robax.shape}, {extax.shape}")
    q = np.empty(robax.shape[:-1] + (7,))
    q[..., list(ROBAX_CHAIN_INDEX)] = robax
    q[..., EAX_A_CHAIN_INDEX] = extax[..., 0]
    return np.deg2rad(q)


def unused_external_axes_ok(extax: np.ndarray) -> bool:
    """Whether eax_b .. eax_f are all 9E9 (YuMi has no external axes besides axis 7)."""
    return bool(np.all(np.asarray(extax, dtype=float)[..., 1:] == UNUSED_AXIS))
