"""The workcell's frames, defined once.

- ``table``: the workcell frame. Its x, y span the table, z = 0 is the table top, z up. Props,
  stations, the camera and the scenario are given in it.
- ``yumi_body``: the robot base frame, where every kinematic pose lives. It is the URDF's
  ``yumi_body`` link, which stands :data:`BODY_ABOVE_TABLE` (0.1 m) above the table top: the
  URDF's world frame (where the robot's body mesh ends) is the table top.

Everything else (the MuJoCo scene, the capsule model's table plane, the workspace figures, the
recipe) takes the table's height from here. Metres.
"""

from __future__ import annotations

import numpy as np

from lattebot.robot.description import load_description


def _body_above_table() -> float:
    T = np.eye(4)
    for j in load_description().chain_to_body():
        T = T @ j.origin
    return float(T[2, 3])


#: Height of yumi_body above the table top (m), from the URDF's chain world -> yumi_body.
BODY_ABOVE_TABLE: float = _body_above_table()
#: z of the table top in yumi_body (m): -0.1.
TABLE_TOP_IN_BODY: float = -BODY_ABOVE_TABLE
#: z of the table top in the table frame (m), by definition.
TABLE_TOP_IN_TABLE: float = 0.0
#: Gravity (m/s^2), along -z of both frames: what weighing by a wrist sensor divides by, and the
#: simulation's gravity.
GRAVITY: float = 9.81


def table_to_body(T_table: np.ndarray) -> np.ndarray:
    """Poses (..., 4, 4) or points (..., 3) in the table frame -> yumi_body (a copy)."""
    T = np.array(T_table, dtype=float, copy=True)
    if T.shape[-2:] == (4, 4):
        T[..., 2, 3] -= BODY_ABOVE_TABLE
    else:
        T[..., 2] -= BODY_ABOVE_TABLE
    return T


def body_to_table(T_body: np.ndarray) -> np.ndarray:
    """Poses (..., 4, 4) or points (..., 3) in yumi_body -> the table frame (a copy)."""
    T = np.array(T_body, dtype=float, copy=True)
    if T.shape[-2:] == (4, 4):
        T[..., 2, 3] += BODY_ABOVE_TABLE
    else:
        T[..., 2] += BODY_ABOVE_TABLE
    return T
