"""Complete IK near the wrist singularity (q6 ~ 0): roots on the alignment residual's ridge.

Near q6 = 0 the wrist alignment residual only reaches zero in a sliver about a ridge line in q2,
narrower than a grid cell, which the corner tests cannot see; ridge seeding finds those roots.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lattebot.robot import _pack, _search, yumi
from lattebot.robot.geometry import wrap_to_pi

#: Right-arm configurations within 0.01 rad of q6 = 0 that the grid's corner tests alone missed
#: (drawn by benchmarks/bench_ik.py's edge sampler).
MISSED_BY_THE_GRID = [
    [0.9123224357671993, -0.7704286157197391, 1.0957597676223725, -1.280541028889509, 2.0961390732041183,
     0.00895835227556468, 1.774321282433145],
    [-1.5355292162037535, 0.6017918972824932, -2.537039728751269, -1.4275610916535544, 1.6397203547691213,
     0.003150437877839198, -1.7694069060275162],
    [-0.5265137845330536, 0.3216890267249797, -0.6423465702328524, -1.0780137825165335, 2.7000273768178005,
     0.005913705891212472, 3.0167761868250187],
    [-1.4751762922538179, -1.9660577469429823, -0.8807156621659162, -1.1328430002001315, -1.4722190045932333,
     0.009600158879324147, 2.018583379824067],
]


def _found(arm, q: np.ndarray) -> bool:  # type: ignore[no-untyped-def]
    Q = arm.ik(arm.fk(q), float(arm.sew_angle(q)))
    return len(Q) > 0 and bool((np.abs(wrap_to_pi(Q - q)).max(axis=1) < 1e-6).any())


@pytest.mark.parametrize("q", MISSED_BY_THE_GRID)
def test_roots_on_the_wrist_ridge_are_found(q: list[float]) -> None:
    assert _found(yumi.arm("right"), np.array(q))


@pytest.mark.parametrize("q", MISSED_BY_THE_GRID)
def test_the_ridge_seeds_lie_close_to_the_missed_root(q: list[float]) -> None:
    """The ridge seeds themselves (not the rest of the search) reach the configuration."""
    arm = yumi.arm("right")
    q = np.array(q)
    pose = np.empty((1, _pack.POSE_SIZE))
    _pack.prepare_poses(arm._pack, np.ascontiguousarray(arm.fk(q)[None]), np.array([arm.sew_angle(q)]), pose)
    _search.grid_residuals(arm._pack, arm._grid_pack, pose[0], arm._r)
    seeds = _search.ridge_seeds(arm._pack, arm._grid_pack, pose[0], arm._r, _search.RIDGE_Q6, _search.RIDGE_TOL)
    assert len(seeds) > 0
    polished, err = _search._polish_arm(arm._pack, pose[0], seeds, 12)
    hit = (np.abs(wrap_to_pi(polished - q)).max(axis=1) < 1e-6) & (err < 1e-10)
    assert hit.any()


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.data())
def test_ridge_seeds_are_only_taken_near_the_wrist_singularity(data: st.DataObject) -> None:
    """Every ridge seed has 1e-4 <= |q6| <= RIDGE_Q6 and q2 between the grid's q2 nodes."""
    arm = yumi.arm(data.draw(st.sampled_from(["left", "right"])))
    q = np.array(data.draw(st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(arm.lower, arm.upper)])))
    q[5] = data.draw(st.floats(-0.05, 0.05))
    pose = np.empty((1, _pack.POSE_SIZE))
    _pack.prepare_poses(arm._pack, np.ascontiguousarray(arm.fk(q)[None]), np.array([arm.sew_angle(q)]), pose)
    _search.grid_residuals(arm._pack, arm._grid_pack, pose[0], arm._r)
    seeds = _search.ridge_seeds(arm._pack, arm._grid_pack, pose[0], arm._r, _search.RIDGE_Q6, _search.RIDGE_TOL)
    q2_nodes = arm._grid_pack[0][:, 0]
    assert np.all((np.abs(seeds[:, 5]) <= _search.RIDGE_Q6) & (np.abs(seeds[:, 5]) >= 1e-4))
    assert np.all((seeds[:, 1] >= q2_nodes[0]) & (seeds[:, 1] <= q2_nodes[-1]))
