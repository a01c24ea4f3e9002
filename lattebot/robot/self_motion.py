"""The self-motion of one pose: every solution at n arm angles over the circle, grouped into branches.

A 7-DOF arm holding a pose still has one degree of freedom; ABB parametrises it with the arm angle psi.
Over psi in [-pi, pi) the in-limit solutions form branches: curves q(psi) that end at a fold of the
arm angle, a joint limit or a singularity. :func:`self_motion` samples them at n evenly spaced arm
angles:

1. the complete IK (``ik(T, psi)``, every solution) at every ``full_every``-th arm angle, in one
   batched compiled call;
2. from every solution found there, continuation to the neighbouring arm angles in both directions
   (Newton on the augmented system from the previous sample) until the next complete solve or the end
   of the branch;
3. samples reached twice are merged, and continuation links define the branches.

It is complete at the arm angles of the complete solves; in between it follows every branch that
passes through one of them. A branch that is born and dies strictly between two complete solves
(a short arc between a fold and a limit) is missed: pass ``full_every=1`` for a complete solve at
every arm angle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lattebot.errors import InputError
from lattebot.robot import _local

#: Largest joint change (rad) between neighbouring samples of one branch; a larger step is a jump to
#: another branch, and the branch ends there.
MAX_STEP = 0.5
#: Two samples at one arm angle closer than this in every joint (rad) are the same solution.
SAME = 1e-6


@dataclass(frozen=True)
class SelfMotion:
    """Samples of the self-motion of one flange pose.

    psi (n,): the sampled arm angles (rad, from -pi). q (M, 7): the solutions (chain order, rad),
    sorted by branch and then by arm angle; psi_index (M,): index into psi of each; branch (M,): the
    branch of each, 0 .. n_branches - 1. Neighbouring samples of one branch are continuations of each
    other (no joint moves more than MAX_STEP between them).
    """

    psi: np.ndarray
    q: np.ndarray
    psi_index: np.ndarray
    branch: np.ndarray

    @property
    def n_branches(self) -> int:
        return int(self.branch.max()) + 1 if len(self.branch) else 0

    def at(self, k: int) -> np.ndarray:
        """Every solution at arm angle psi[k], (m, 7)."""
        return self.q[self.psi_index == k]

    def __len__(self) -> int:
        return len(self.q)


def self_motion(arm: Any, T: np.ndarray, n: int = 64, frame: str = "flange", full_every: int = 8) -> SelfMotion:
    """Sample the self-motion of pose T (4x4, yumi_body, of ``frame``) at n arm angles; see the module."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise InputError(f"n (arm angles over the circle) must be an integer >= 2, got {n!r}")
    if not isinstance(full_every, (int, np.integer)) or not 1 <= full_every <= n:
        raise InputError(f"full_every must be an integer in 1 .. n, got {full_every!r}")
    Tf = arm._flange_target(T, frame)
    psis = -np.pi + 2 * np.pi * np.arange(n) / n
    full = np.arange(0, n, full_every)
    solved = arm.ik_solutions_batch(np.repeat(Tf[None], len(full), axis=0), psis[full])
    nodes: list[np.ndarray] = []
    node_k: list[int] = []
    at_k: dict[int, list[int]] = {}
    parent: list[int] = []

    def add(k: int, q: np.ndarray) -> int:
        for i in at_k.get(k, ()):
            if np.abs(nodes[i] - q).max() < SAME:
                return i
        nodes.append(q.copy())
        node_k.append(k)
        parent.append(len(parent))
        at_k.setdefault(k, []).append(len(nodes) - 1)
        return len(nodes) - 1

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    starts = [(int(f), add(int(f), q)) for f, s in zip(full, solved) for q in s.q]
    gaps = np.diff(np.append(full, full[0] + n))  # arm-angle steps to the next complete solve
    gap_after = dict(zip(full.tolist(), gaps.tolist()))
    gap_before = dict(zip(full.tolist(), np.roll(gaps, 1).tolist()))
    Tc = np.ascontiguousarray(Tf)
    for f, a in starts:
        for step, count in ((1, gap_after[f]), (-1, gap_before[f])):
            out = np.empty((count, 7))
            m = _local.track_arm_angle(arm._pack, Tc, psis, nodes[a], f, step, count, MAX_STEP, 5e-11, out)
            prev = a
            for s in range(m):
                b = add((f + (s + 1) * step) % n, out[s])
                parent[find(b)] = find(prev)
                prev = b
    roots = np.array([find(i) for i in range(len(nodes))], dtype=np.int64)
    _, branch = np.unique(roots, return_inverse=True)
    q = np.array(nodes).reshape(-1, 7)
    k = np.array(node_k, dtype=np.int64)
    order = np.lexsort((k, branch))
    return SelfMotion(psis, q[order], k[order], branch[order].astype(np.int64))
