"""Milk moving from a pitcher into a cup, one sample at a time: the plant of a pour on any backend.

The pitcher pours by the pour model (:class:`lattebot.latte.pitcher.Pitcher`) at its real tilt; the
stream lands where the stream model says, in the cup's surface or outside it (spilled). Poses in
the table frame (m); the pour frame is the cup's surface centre turned by the station's yaw; angles
in degrees, volumes in ml, flows in ml/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lattebot.latte.pitcher import stream_impact


@dataclass(frozen=True)
class PourSample:
    """One sample of the executed pour: the lip in the cup's pour frame (``x``, ``y``) and its
    ``height`` above the milk surface (m); the ``flow`` leaving the pitcher (ml/s); the cup's tilt
    and how far each vessel has turned in its gripper (deg)."""

    x: float
    y: float
    height: float
    flow: float
    cup_tilt: float
    cup_in_hand: float
    pitcher_in_hand: float


def transfer_step(pitcher, cup, Rp: np.ndarray, pp: np.ndarray, Rc: np.ndarray, pc: np.ndarray,  # type: ignore[no-untyped-def]
                  R_tcp: list, grips: tuple, milk_ml: float, cup_ml: float, lip: np.ndarray, level0: float,
                  frame: np.ndarray, dt: float) -> tuple[PourSample, float, bool]:
    """One sample of milk moving between two vessels posed by (rotation, position) in the table frame:
    the pitcher's flow at its real tilt by the pour model, the stream's landing inside the cup's
    surface or not. Returns the sample, the volume moved (ml) and whether it went into the cup.
    ``R_tcp``: both TCPs' rotations, ``grips`` the vessels' grips (to tell how far each turned in
    its gripper); ``lip`` the pitcher's lip (its frame), ``level0`` the cup's level the pour frame
    is anchored at (m), ``frame`` the pour frame's rotation."""
    tilt_true = math.degrees(math.acos(float(np.clip(Rp[2, 2], -1, 1))))
    flow = pitcher.flow(tilt_true, milk_ml) if milk_ml > 0 else 0.0
    vol = min(flow * dt, milk_ml)
    lip_w = pp + Rp @ lip
    origin = pc + Rc @ np.array([0.0, 0.0, level0])
    level = float(cup.level_at(cup_ml))
    surface_z = origin[2] + level - level0
    local = frame.T @ (lip_w - origin)
    x, y, h = float(local[0]), float(local[1]), float(lip_w[2] - surface_z)
    cup_tilt = math.degrees(math.acos(float(np.clip(Rc[2, 2], -1, 1))))
    # How far each vessel has turned in its gripper (deg): the grips are friction grips.
    in_hand = []
    for R_t, grip, R_v in ((R_tcp[0], grips[0], Rc), (R_tcp[1], grips[1], Rp)):
        R_rel = (R_t @ grip[:3, :3].T).T @ R_v
        in_hand.append(math.degrees(math.acos(float(np.clip((np.trace(R_rel) - 1) / 2, -1, 1)))))
    into_cup = False
    if vol > 0:
        imp = stream_impact(np.array([x]), np.array([y]), np.array([max(h, 0.0)]), np.array([flow]),
                            np.zeros(1), np.zeros(1), np.array([pitcher.exit_speed(flow)]))
        r = float(cup.radius_at(level))
        into_cup = imp.x[0] ** 2 + (imp.y[0] * math.cos(math.radians(cup_tilt))) ** 2 <= r * r
    return PourSample(x, y, h, flow, cup_tilt, in_hand[0], in_hand[1]), vol, into_cup
