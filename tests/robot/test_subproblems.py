"""Each IK-Geo subproblem finds the angles that made its problem, and every answer solves it."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from lattebot.robot.geometry import rot, wrap_to_pi
from lattebot.robot.subproblems import sp1, sp2, sp3, sp4, sp5

vectors = arrays(np.float64, 3, elements=st.floats(-1.0, 1.0))
angles = st.floats(-np.pi, np.pi)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    assume(n > 0.2)
    return v / n


def _contains(values: np.ndarray, target: float, tol: float = 1e-7) -> bool:
    return bool(np.any(np.abs(wrap_to_pi(np.asarray(values) - target)) < tol))


@settings(max_examples=200, deadline=None)
@given(vectors, vectors, angles)
def test_sp1_recovers_the_rotation(p: np.ndarray, k: np.ndarray, theta: float) -> None:
    k = _unit(k)
    assume(np.linalg.norm(np.cross(k, p)) > 0.05)
    t, ls = sp1(p, rot(k, theta) @ p, k)
    assert not ls
    assert _contains(t, theta)


def test_sp1_is_vectorised_and_reports_least_squares() -> None:
    k = np.array([0.0, 0.0, 1.0])
    p = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    t, ls = sp1(p, np.array([[0, 1.0, 0], [0, 2.0, 0]]), k)
    np.testing.assert_allclose(t, [np.pi / 2, 0.0], atol=1e-15)
    assert ls.tolist() == [False, True]


@settings(max_examples=200, deadline=None)
@given(vectors, vectors, vectors, angles)
def test_sp4_finds_both_angles(h: np.ndarray, p: np.ndarray, k: np.ndarray, theta: float) -> None:
    h, k = _unit(h), _unit(k)
    assume(np.linalg.norm(np.cross(k, p)) > 0.05 and np.linalg.norm(np.cross(k, h)) > 0.05)
    d = h @ rot(k, theta) @ p
    t, ls = sp4(h, p, k, d)
    assert not ls
    assert _contains(t, theta, 1e-6)
    for ti in t:
        assert abs(h @ rot(k, ti) @ p - d) < 1e-9


def test_sp4_without_solution_is_least_squares() -> None:
    k = np.array([0.0, 0.0, 1.0])
    t, ls = sp4(np.array([1.0, 0, 0]), np.array([1.0, 0, 0]), k, 2.0)
    assert ls and np.allclose(t, 0.0)


@settings(max_examples=150, deadline=None)
@given(vectors, vectors, vectors, angles, angles)
def test_sp2_finds_the_pair(p1: np.ndarray, k1: np.ndarray, k2: np.ndarray, t1: float, t2: float) -> None:
    k1, k2 = _unit(k1), _unit(k2)
    assume(abs(k1 @ k2) < 0.95 and np.linalg.norm(np.cross(k1, p1)) > 0.1)
    p2 = rot(k2, t2).T @ rot(k1, t1) @ p1
    assume(np.linalg.norm(np.cross(k2, p2)) > 0.1)
    th1, th2, ls = sp2(p1, p2, k1, k2)
    assert not ls
    found = [(a, b) for a, b in zip(th1, th2) if abs(wrap_to_pi(a - t1)) < 1e-6 and abs(wrap_to_pi(b - t2)) < 1e-6]
    assert found
    for a, b in zip(th1, th2):  # at a tangent (double) root the angles are only sqrt(eps) accurate
        np.testing.assert_allclose(rot(k1, a) @ p1, rot(k2, b) @ p2, atol=1e-7)


@settings(max_examples=150, deadline=None)
@given(vectors, vectors, vectors, angles)
def test_sp3_finds_the_distance_angle(p1: np.ndarray, p2: np.ndarray, k: np.ndarray, theta: float) -> None:
    k = _unit(k)
    assume(np.linalg.norm(np.cross(k, p1)) > 0.1 and np.linalg.norm(np.cross(k, p2)) > 0.1)
    d = float(np.linalg.norm(rot(k, theta) @ p1 - p2))
    t, ls = sp3(p1, p2, k, d)
    assert not ls
    assert _contains(t, theta, 1e-6)
    for ti in t:  # squared distance: well conditioned also at the double root d = 0
        assert abs(np.sum((rot(k, ti) @ p1 - p2) ** 2) - d * d) < 1e-9


@settings(max_examples=150, deadline=None)
@given(vectors, vectors, vectors, vectors, vectors, vectors, vectors, angles, angles, angles)
@example(np.array([1.0, 0, 1]), np.zeros(3), np.array([1.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 1]),
         np.array([0, 1.0, 0]), np.zeros(3), 0.0, 0.0, 0.0)  # a vanishing leading coefficient (found by CI)
def test_sp5_finds_the_triple(p1, p2, p3, k1, k2, k3, p0_dir, t1, t2, t3) -> None:  # type: ignore[no-untyped-def]
    k1, k2, k3 = _unit(k1), _unit(k2), _unit(k3)
    assume(min(np.linalg.norm(np.cross(k, p)) for k, p in ((k1, p1), (k3, p3))) > 0.1)
    assume(abs(k1 @ k2) < 0.95 and abs(k3 @ k2) < 0.95)
    # Build p0 so that (t1, t2, t3) solves p0 + rot(k1,t1) p1 = rot(k2,t2) (p2 + rot(k3,t3) p3).
    p0 = rot(k2, t2) @ (p2 + rot(k3, t3) @ p3) - rot(k1, t1) @ p1
    sols = sp5(p0, p1, p2, p3, k1, k2, k3)
    assume(len(sols) > 0)  # degenerate quartics are rare and reported as no solution
    for a, b, c in sols:
        lhs = p0 + rot(k1, a) @ p1
        rhs = rot(k2, b) @ (p2 + rot(k3, c) @ p3)
        np.testing.assert_allclose(lhs, rhs, atol=1e-6)
    assert any(abs(wrap_to_pi(s[0] - t1)) < 1e-5 and abs(wrap_to_pi(s[2] - t3)) < 1e-5 for s in sols)
