"""The self-motion of one pose: every solution at n arm angles over the circle, grouped into branches.

A 7-DOF arm holding a pose still has one degree of freedom; ABB parametrises it with the arm angle psi.
Over psi in [-pi, pi) the in-limit solutions form branches: curves q(psi) that end at a fold of the
arm angle, a joint limit or a singularity. :func:`self_motion` samples them at n evenly spaced arm
angles:

1. seeds: pose-only local solves (damped least squares) from PROBES start configurations spread over
   the joint limits, each polished at its nearest sampled arm angle; with ``full_every``, also the
   complete IK (``ik(T, psi)``, every solution) at every ``full_every``-th arm angle;
2. from every seed, the self-motion curve is walked in one compiled call
   (``_trace.trace``): a Newton step at the next arm angle from the tangent predictor per sample, and
   arc-length continuation through the folds of the arm angle (where a branch turns back, its partner
   branch is picked up) and, with ``through_limits``, outside the joint limits (a curve that leaves the
   limits is picked up where it comes back);
3. the in-limit samples, with the whole-turn variants of the long-range joints, and their branches
   (``_trace.assemble``).

It finds every in-limit sample of each self-motion curve that it reaches from a seed (with
``through_limits``, also the parts of the curve beyond a stretch outside the limits), and is complete
at the arm angles of the complete solves. A curve that no probe lands on and that no complete solve
meets is missed: by default (probes only) 98-99.5 % of the samples that a complete solve at every arm angle
finds, pooled over random poses, in about 1 ms; ``full_every=8`` 99.5-100 %, in about 10 ms
(docs/benchmarks.md, ``bench_ik_self_motion.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lattebot.errors import InputError
from lattebot.robot import _trace

#: Largest joint change (rad) between neighbouring samples of one branch; a larger step is a jump to
#: another branch, and the branch ends there.
MAX_STEP = 0.5
#: Two samples at one arm angle closer than this in every joint (rad) are the same solution.
SAME = 1e-6
#: Pose-only local solves from this many spread start configurations seed the walk, each with at most
#: PROBE_ITERS damped least-squares iterations (12 / 16 / 24 probes: 98.3 / 98.8 / 99.1 % of the samples
#: of a complete solve at every arm angle on the right arm, 95.9 / 96.2 / 96.4 % on the left, 20 poses).
PROBES = 16
PROBE_ITERS = 15
PROBE_SEED = 0
#: The start configurations fill this fraction of each joint's range about its middle (0.8: 1-2 % fewer
#: samples found, the curves near the limits missed).
PROBE_SPREAD = 1.0
#: With through_limits the walk goes on for up to n // 4 samples outside the limits (a whole circle found
#: no more, 4 or 8 lost 1-2 %), the probes' local solves are not clamped to the limits, and a probe that
#: converges within this margin (rad) outside them seeds the walk too.
PROBE_MARGIN = 0.3
#: Walked samples per seed whose shoulder and wrist flips seed the walk too (2 / 8 / 16: 95.3 / 99.3 / 99.3 %
#: of the samples on the left arm, 97.8 / 98.9 / 98.9 % on the right, 20 poses, for 556 / 675 / 767 evaluations
#: of the augmented system per pose on the left; bench_ik_self_motion.py --seed 11 poses).
FLIP_POINTS = 8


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


def probe_starts(arm: Any) -> np.ndarray:
    """PROBES deterministic start configurations spread over the joint limits (uniform from a fixed seed,
    over PROBE_SPREAD of each range about its middle) for the pose-only local solves that seed the walk."""
    u = np.random.default_rng(PROBE_SEED).uniform(size=(PROBES, 7))
    mid = (arm.lower + arm.upper) / 2
    return np.ascontiguousarray(mid + PROBE_SPREAD * (u * (arm.upper - arm.lower) + arm.lower - mid))


def self_motion(arm: Any, T: np.ndarray, n: int = 64, frame: str = "flange", full_every: int | None = None,
                through_limits: bool = True) -> SelfMotion:
    """Sample the self-motion of pose T (4x4, yumi_body, of ``frame``) at n arm angles; see the module.
    ``full_every``: a complete solve at every full_every-th arm angle as well (default: none, only the
    probes)."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise InputError(f"n (arm angles over the circle) must be an integer >= 2, got {n!r}")
    if full_every is not None and (not isinstance(full_every, (int, np.integer)) or not 1 <= full_every <= n):
        raise InputError(f"full_every must be an integer in 1 .. n, got {full_every!r}")
    Tf = np.ascontiguousarray(arm._flange_target(T, frame), dtype=np.float64)
    psis = -np.pi + 2 * np.pi * np.arange(n) / n
    if full_every is None:
        arm._self_motion_check(Tf, float(psis[0]))
    else:
        full_q, full_k = arm._self_motion_seeds(Tf, psis, np.arange(0, n, full_every))
    probe_q, probe_k = _trace.probe(arm._pack, arm._free_pack if through_limits else arm._pack, Tf, psis,
                                    arm._probe_starts, PROBE_ITERS, PROBE_MARGIN if through_limits else 0.0)
    if full_every is None:
        seeds, seed_k = probe_q, probe_k
    else:
        seeds, seed_k = np.concatenate([full_q, probe_q]), np.concatenate([full_k, probe_k])
    stats = np.zeros(8, dtype=np.int64)
    rq, rk, rseg, rseq = _trace.trace(arm._pack, Tf, psis, seeds, seed_k, int(n) // 4 if through_limits else 0,
                                      MAX_STEP, 4 * int(n), FLIP_POINTS, stats)
    q, k, branch = _trace.assemble(arm._pack, rq, rk, rseg, rseq, int(n))
    return SelfMotion(psis, q, k, branch)
