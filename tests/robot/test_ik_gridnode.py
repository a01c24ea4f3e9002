"""The grid node in joint-aligned frames (``_gridnode``) is the closed-form chain of ``_point`` to
rounding, and Newton into the root set (``_roots``) gives the roots one Newton run per seed gives."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lattebot.robot import _pack, _roots, _search, yumi
from lattebot.robot._point import point
from lattebot.robot.geometry import wrap_to_pi


def _prepared(arm, q: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    pose = np.empty(_pack.POSE_SIZE)
    _pack.prepare_pose(arm._pack, arm.fk(q), float(arm.sew_angle(q)), pose)
    return pose


@settings(max_examples=30, deadline=None, derandomize=True)
@given(side=st.sampled_from(["left", "right"]), seed=st.integers(0, 2**32 - 1))
def test_the_grid_is_the_chain_at_every_node(side: str, seed: int) -> None:
    arm = yumi.arm(side)
    rng = np.random.default_rng(seed)
    pose = _prepared(arm, rng.uniform(arm.lower, arm.upper))
    G2, G6 = arm._grid_pack[0], arm._grid_pack[1]
    r = np.empty((2, 3, len(G2), len(G6)))
    _search.grid_residuals(arm._pack, arm._grid_pack, pose, r)
    empty = np.empty(0)
    for _ in range(60):
        i, j, b = rng.integers(len(G2)), rng.integers(len(G6)), rng.integers(2)
        r0, r1, fold = point(arm._pack, pose, G2[i, 1:10], G2[i, 10:13], G6[j, 1:10], G6[j, 10], G6[j, 11], b, empty)
        assert abs(r[b, 0, i, j] - r0) < 1e-10 * max(1.0, abs(r0))
        assert abs(r[b, 1, i, j] - r1) < 1e-10
        # exactly on SP4's fold the two may round to different sides
        assert bool(r[b, 2, i, j]) == bool(fold) or abs(r[b, 0, i, j] - r0) < 1e-10


def test_the_root_set_gives_the_roots_of_plain_newton(side: str) -> None:
    """Seeds that enter a known root's basin take that root: the distinct roots are those of Newton
    run to the end from every seed, in the same order."""
    arm = yumi.arm(side)
    rng = np.random.default_rng(21)
    for _ in range(20):
        pose = _prepared(arm, rng.uniform(arm.lower, arm.upper))
        r = np.empty((2, 3, len(arm._grid_pack[0]), len(arm._grid_pack[1])))
        _search.grid_residuals(arm._pack, arm._grid_pack, pose, r)
        seeds, _ = _search.grid_seeds(arm._pack, arm._grid_pack, pose, r, 0.25, 1.0, 4)
        q, err = _search._polish_arm(arm._pack, pose, seeds, 12)
        plain: list[np.ndarray] = []
        for qk in wrap_to_pi(q[err < 5e-11]):
            if not any(np.abs(wrap_to_pi(qk - p)).max() < 1e-6 for p in plain):
                plain.append(qk)
        _, _, roots, count = _roots.polish_into(arm._pack, pose, seeds, 12, 5e-11, _search.STALL_FROM,
                                                _search.STALLED, 0.03, _roots.new_roots(16), 0)
        got = roots[:count, _roots.Q_WRAP:_roots.Q_WRAP + 7]
        assert count == len(plain)
        if count:
            assert np.abs(wrap_to_pi(got - np.array(plain))).max() < 1e-9
