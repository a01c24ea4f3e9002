"""The compiled IK kernels: shared subproblems, one chain, batched and local IK (issue 17)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import random_q
from lattebot.errors import ConvergenceError, InputError, NotRigidError, UnreachableError
from lattebot.robot import yumi
from lattebot.robot.geometry import rot, wrap_to_pi
from lattebot.robot.subproblems import sp1, sp1_xy, sp4, sp4_cs

unit = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array).filter(lambda v: np.linalg.norm(v) > 0.2).map(
    lambda v: v / np.linalg.norm(v))
vec = st.tuples(*[st.floats(-2, 2)] * 3).map(np.array)
angle = st.floats(-np.pi, np.pi)


@settings(max_examples=100, deadline=None)
@given(p=vec, k=unit, theta=angle)
def test_compiled_sp1_is_the_vectorised_sp1(p: np.ndarray, k: np.ndarray, theta: float) -> None:
    p2 = rot(k, theta) @ p
    x, y = sp1_xy(tuple(p), tuple(p2), tuple(k))
    ref, _ = sp1(p, p2, k)
    if np.hypot(x, y) > 1e-4:  # p (nearly) along k: every angle (nearly) solves it
        assert abs(wrap_to_pi(np.arctan2(y, x) - ref)) < 1e-9


@settings(max_examples=100, deadline=None)
@given(h=unit, p=vec, k=unit, theta=angle)
def test_compiled_sp4_gives_both_angles_of_the_vectorised_sp4(h, p, k, theta) -> None:  # type: ignore[no-untyped-def]
    # h or p along k: every angle solves it, a degenerate case both versions resolve differently
    assume(np.linalg.norm(np.cross(k, h)) * np.linalg.norm(np.cross(k, p)) > 1e-3)
    d = float(h @ rot(k, theta) @ p)
    ca, sa, cb, sb, is_ls = sp4_cs(tuple(h), tuple(p), tuple(k), d)
    ref, ref_ls = sp4(h, p, k, d)
    assert bool(is_ls) == bool(ref_ls) or abs(abs(np.cos(ref[0] - ref[1])) - 1) < 1e-6
    for c, s, r in ((ca, sa, ref[0]), (cb, sb, ref[1])):
        assert abs(c * c + s * s - 1) < 1e-12
        assert abs(wrap_to_pi(np.arctan2(s, c) - r)) < 1e-6


def test_arm_angle_kernel_matches_the_link_chain(arm) -> None:  # type: ignore[no-untyped-def]
    q = random_q(arm, np.random.default_rng(11), 50)
    links = arm.fk_links(q)  # numpy chain: link frames
    h = np.einsum("nij,j->ni", links[:, 3, :3, :3], arm.description.joints[3].axis)
    wrist = arm.wrist_point(links[:, 7])
    np.testing.assert_allclose(arm.sew_angle(q), arm.sew_from_points(wrist, h), atol=1e-12)
    assert np.ndim(arm.sew_angle(q[0])) == 0


def test_batched_ik_equals_one_call_per_pose(side: str) -> None:
    arm = yumi.arm(side)
    q = random_q(arm, np.random.default_rng(12), 25)
    T, psi = arm.fk(q), arm.sew_angle(q)
    batch = arm.ik(T, psi)
    assert len(batch) == len(q)
    for Ti, pi, Qb in zip(T, psi, batch):
        Q1 = arm.ik(Ti, pi)
        assert Q1.shape == Qb.shape
        np.testing.assert_allclose(Qb, Q1, atol=1e-12)


def test_batched_ik_names_the_bad_pose() -> None:
    arm = yumi.arm("right")
    q = random_q(arm, np.random.default_rng(13), 3)
    T = arm.fk(q)
    T[1, 0, 0] = np.nan
    with pytest.raises(NotRigidError, match="pose 1"):
        arm.ik(T, arm.sew_angle(q))
    T = arm.fk(q)
    T[2, :3, 3] += 5.0
    with pytest.raises(UnreachableError, match="pose 2"):
        arm.ik(T, arm.sew_angle(q))


@pytest.mark.parametrize("kind", ["q2", "q6", "limit"])
def test_ik_finds_configurations_at_the_edges(side: str, kind: str) -> None:
    """Within 0.01 rad of the shoulder (q2 = 0) and wrist (q6 = 0) singularities and of the limits."""
    arm = yumi.arm(side)
    rng = np.random.default_rng(14)
    q = random_q(arm, rng, 40)
    if kind == "q2":
        q[:, 1] = rng.uniform(-0.01, 0.01, len(q))
    elif kind == "q6":
        q[:, 5] = rng.uniform(-0.01, 0.01, len(q))
    else:
        j = rng.integers(0, 7, len(q))
        q[np.arange(len(q)), j] = np.where(rng.random(len(q)) < 0.5, arm.lower[j] + 0.005, arm.upper[j] - 0.005)
    found = [bool((np.abs(wrap_to_pi(Q - qi)).max(axis=1) < 1e-6).any()) for Q, qi in
             zip(arm.ik(arm.fk(q), arm.sew_angle(q)), q)]
    assert all(found), q[~np.array(found)]


def test_ik_nearest_checks_its_input_in_the_kernel() -> None:
    arm = yumi.arm("right")
    q = random_q(arm, np.random.default_rng(15), 1)[0]
    T = arm.fk(q)
    bad = T.copy()
    bad[0, 0] = np.nan
    with pytest.raises(NotRigidError, match="NaN"):
        arm.ik_nearest(bad, q)
    bad = T.copy()
    bad[:3, :3] *= 1.01
    with pytest.raises(NotRigidError, match="orthonormal"):
        arm.ik_nearest(bad, q)
    seed = q.copy()
    seed[3] = np.inf
    with pytest.raises(InputError, match="NaN or infinity"):
        arm.ik_nearest(T, seed)
    with pytest.raises(InputError, match="unknown frame"):
        arm.ik_nearest(T, q, frame="nowhere")
    with pytest.raises(InputError, match="finite"):
        arm.ik_nearest(T, q, psi=float("nan"))
    # an answer further from the seed than max_jump is refused as a branch switch
    with pytest.raises(ConvergenceError, match="branch switch"):
        arm.ik_nearest(T, q + 0.05, max_jump=1e-3)


def test_ik_nearest_accepts_lists_and_tcp_targets() -> None:
    arm = yumi.arm("left")
    q = random_q(arm, np.random.default_rng(16), 1)[0]
    T = arm.fk(q, frame="tcp")
    out = arm.ik_nearest(T.tolist(), list(q + 1e-3), frame="tcp")
    assert np.abs(arm.fk(out, frame="tcp") - T).max() < 1e-10
    held = arm.ik_nearest(T, q + 1e-3, frame="tcp", psi=float(arm.sew_angle(q)))
    np.testing.assert_allclose(held, q, atol=1e-8)


@pytest.mark.parametrize("joint", [1, 5])
def test_an_exactly_singular_pose_gives_flagged_representatives_of_its_continuum(joint: int) -> None:
    """At q2 = 0 (q6 = 0) axes 1 and 3 (5 and 7) are collinear: a continuum of solutions. ik returns
    a few valid representatives of it, flagged near-singular, not an endless list of samples."""
    arm = yumi.arm("right")
    rng = np.random.default_rng(17)
    for _ in range(3):
        q = rng.uniform(arm.lower * 0.8, arm.upper * 0.8)
        q[joint] = 0.0
        T, psi = arm.fk(q), float(arm.sew_angle(q))
        sols = arm.ik_solutions(T, psi)
        assert len(sols) < 40
        on = np.abs(sols.q[:, joint]) < 1e-6
        assert np.all(sols.near_singular[on])
        if len(sols):
            assert np.abs(arm.fk(sols.q)[:, :3, 3] - T[:3, 3]).max() < 1e-10
            assert np.abs(wrap_to_pi(arm.sew_angle(sols.q) - psi)).max() < 1e-10


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), log_sigma=st.floats(-13, 1))
def test_jacobi_smallest_singular_value_is_lapacks(seed: int, log_sigma: float) -> None:
    """One-sided Jacobi agrees with LAPACK to rounding, also for nearly singular matrices, and its
    vector is a unit right singular vector (|A v| = sigma)."""
    from lattebot.robot import _chain

    rng = np.random.default_rng(seed)
    u, s, vt = np.linalg.svd(rng.normal(size=(7, 7)))
    s[6] = min(10.0**log_sigma, s[5])
    A = (u * s) @ vt
    v = np.empty(7)
    sigma = _chain.smallest_singular(A, np.empty((7, 7)), np.empty((7, 7)), v)
    assert abs(sigma - np.linalg.svd(A, compute_uv=False)[6]) < 1e-14 * np.linalg.norm(A, 2)
    assert abs(np.linalg.norm(v) - 1.0) < 1e-12
    assert abs(np.linalg.norm(A @ v) - sigma) < 1e-14 * np.linalg.norm(A, 2)
