"""A small two-arm job for the RAPID tests: a synchronised move, one arm alone, a grip and a release."""

from __future__ import annotations

import numpy as np

from lattebot.motion.trajectory import Trajectory
from lattebot.robot import yumi

RATE = 250.0


def job() -> Trajectory:
    """Home -> both arms out together -> the left arm alone down, grips, lifts -> the right arm alone ->
    the left releases."""
    home = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
    out = home + np.deg2rad([10, 15, -10, 10, 5, -10, 20, -10, 15, 10, 10, -5, -10, -20])
    down = out.copy()
    down[:7] += np.deg2rad([5, 5, 0, -5, 0, 5, 0])
    lifted = down.copy()
    lifted[:7] -= np.deg2rad([0, 4, 0, -3, 0, 2, 0])
    right = lifted.copy()
    right[7:] += np.deg2rad([-8, 4, 0, 6, 0, 0, 10])
    # (duration s, goal, grippers): a move when the goal differs, a hold otherwise
    plan = [(0.3, home, (0.02, 0.02)), (1.2, out, (0.02, 0.02)), (0.2, out, (0.02, 0.02)),
            (0.8, down, (0.02, 0.02)), (0.3, down, (0.0, 0.02)), (0.6, lifted, (0.0, 0.02)), (0.2, lifted, (0.0, 0.02)),
            (0.9, right, (0.0, 0.02)), (0.3, right, (0.025, 0.02)), (0.2, right, (0.025, 0.02))]
    ts, qs, gs = [0.0], [home], [np.array([0.02, 0.02])]
    for dur, goal, g in plan:
        n = int(round(dur * RATE))
        q0 = qs[-1]
        for k in range(1, n + 1):
            s = k / n
            p = 10 * s**3 - 15 * s**4 + 6 * s**5
            ts.append(ts[-1] + 1 / RATE)
            qs.append(q0 + p * (goal - q0))
            gs.append(np.array(g, dtype=float))
    t = np.round(np.array(ts), 9)
    q = np.array(qs)
    qd = np.gradient(q, t, axis=0)
    return Trajectory(t, q, qd, np.gradient(qd, t, axis=0), np.array(gs))
