"""Batched complete IK on threads: bit for bit one call per pose, whichever kernel serves the batch."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from lattebot.robot import _pack, _search, ik, yumi


@pytest.mark.parametrize("count", [3, ik.PARALLEL_FROM, 40])
def test_batched_ik_is_bit_identical_to_single_calls(side: str, count: int) -> None:
    arm = yumi.arm(side)
    q = random_q(arm, np.random.default_rng([14, count]), count)
    T, psi = arm.fk(q), arm.sew_angle(q)
    batch = arm.ik_solutions_batch(T, psi)
    assert len(batch) == count
    for Ti, pi, b in zip(T, psi, batch):
        one = arm.ik_solutions(Ti, pi)
        assert np.array_equal(b.q, one.q)
        assert np.array_equal(b.residual, one.residual)
        assert np.array_equal(b.sigma_min, one.sigma_min)
        assert np.array_equal(b.near_singular, one.near_singular)


def test_parallel_kernel_overflowing_its_slots_gives_the_serial_answer() -> None:
    """Poses with more solutions than the per-pose slots are solved again serially: same answer."""
    arm = yumi.arm("right")
    q = random_q(arm, np.random.default_rng(15), 12)
    T, psi = arm.fk(q), arm.sew_angle(q)
    poses = np.empty((len(T), _pack.POSE_SIZE))
    _pack.prepare_poses(arm._pack, np.ascontiguousarray(T), psi, poses)
    args = (ik.NEAR_MISS, ik.NEAR_FOLD, ik.SUBGRID, ik.NEWTON_ITERS, ik.PARTNER_SIGMA, ik.ACCEPT_TOL)
    serial = _search.solve_batch(arm._pack, arm._grid_pack, poses, *args)
    counts = serial[3]
    assert counts.max() > 2  # so that cap = 2 overflows on some poses and not on others
    for cap in (2, 64):
        par = _search.solve_batch_parallel(arm._pack, arm._grid_pack, poses, *args, cap)
        for a, b in zip(serial, par):
            assert np.array_equal(a, b)
