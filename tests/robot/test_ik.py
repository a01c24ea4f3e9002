"""Complete arm-angle IK: every in-limit configuration is found again from its own pose and arm angle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import random_q
from lattebot.errors import ConvergenceError, InputError, NotRigidError, UnreachableError
from lattebot.robot import yumi
from lattebot.robot.geometry import rotation_log, wrap_to_pi


def in_limit_q(side: str) -> st.SearchStrategy[np.ndarray]:
    arm = yumi.arm(side)
    return st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(arm.lower, arm.upper)]).map(np.array)


def _check_solutions(arm, T: np.ndarray, psi: float, Q: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    assert Q.ndim == 2 and Q.shape[1] == 7
    assert np.all(arm.within_limits(Q))
    Tq = arm.fk(Q)
    assert np.abs(Tq[:, :3, 3] - T[:3, 3]).max() < 1e-10
    assert np.abs(rotation_log(Tq[:, :3, :3] @ T[:3, :3].T)).max() < 1e-10
    assert np.abs(wrap_to_pi(arm.sew_angle(Q) - psi)).max() < 1e-10
    # all distinct
    gap = np.abs(Q[:, None] - Q[None]).max(-1) + np.eye(len(Q))
    assert gap.min() > 1e-6


@pytest.mark.parametrize("side", ["left", "right"])
@settings(max_examples=60, deadline=None, derandomize=True)
@given(data=st.data())
def test_ik_finds_the_configuration_it_came_from(side: str, data: st.DataObject) -> None:
    arm = yumi.arm(side)
    q = data.draw(in_limit_q(side))
    # At q2 = 0 (q6 = 0) ABB axes 1 and 7 (4 and 6) are collinear and the solutions form a continuum:
    # a measure-zero set that uniform sampling never hits but hypothesis loves.
    assume(abs(q[1]) > 1e-3 and abs(q[5]) > 1e-3)
    T, psi = arm.fk(q), float(arm.sew_angle(q))
    Q = arm.ik(T, psi)
    _check_solutions(arm, T, psi, Q)
    assert np.abs(Q - q).max(axis=1).min() < 1e-6


def test_ik_returns_every_turn_of_the_long_range_joints() -> None:
    arm = yumi.arm("right")
    q = np.array([0.3, -1.0, 0.4, -0.8, -1.5, 0.9, 3.0])  # joints 5 and 7 can each add one turn
    Q = arm.ik(arm.fk(q), float(arm.sew_angle(q)))
    shifted = q.copy()
    shifted[4] += 2 * np.pi
    shifted[6] -= 2 * np.pi
    assert np.abs(Q - shifted).max(axis=1).min() < 1e-6


def test_ik_reports_residuals_and_near_singular_solutions() -> None:
    arm = yumi.arm("left")
    q = np.array([0.5, 1e-4, -0.3, -1.0, 0.4, 0.8, 0.1])  # q2 ~ 0: ABB axes 1 and 7 almost collinear
    sols = arm.ik_solutions(arm.fk(q), float(arm.sew_angle(q)))
    assert np.all(sols.residual < 1e-10)
    k = np.argmin(np.abs(sols.q - q).max(axis=1))
    assert np.abs(sols.q[k] - q).max() < 1e-6
    assert sols.near_singular[k] and sols.sigma_min[k] < 1e-3


def test_tcp_targets_are_converted_to_the_flange() -> None:
    arm = yumi.arm("right")
    q = random_q(arm, np.random.default_rng(11))
    Q = arm.ik(arm.fk(q, frame="tcp"), float(arm.sew_angle(q)), frame="tcp")
    assert np.abs(Q - q).max(axis=1).min() < 1e-6


def test_an_arm_angle_without_solution_gives_an_empty_array() -> None:
    arm = yumi.arm("right")
    q = np.array([0.0, -0.3, 0.0, -0.2, 0.0, 0.3, 0.0])  # nearly stretched: few arm angles are reachable
    T = arm.fk(q)
    counts = {float(psi): len(arm.ik(T, psi)) for psi in np.linspace(-np.pi, np.pi, 24, endpoint=False)}
    assert max(counts.values()) > 0
    empty = [psi for psi, n in counts.items() if n == 0]
    assert empty
    Q = arm.ik(T, empty[0])
    assert Q.shape == (0, 7)


def test_out_of_reach_says_by_how_much() -> None:
    arm = yumi.arm("left")
    T = np.eye(4)
    T[:3, 3] = arm.shoulder + np.array([0.0, 0.9, 0.0])
    with pytest.raises(UnreachableError, match="out of reach") as info:
        arm.ik(T, 0.0)
    assert 0.3 < info.value.distance < 0.9


@pytest.mark.parametrize(
    "T, error, message",
    [
        (np.full((4, 4), np.nan), NotRigidError, "NaN"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), NotRigidError, "orthonormal"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), NotRigidError, "det"),
        (np.eye(3), InputError, "shape"),
    ],
)
def test_malformed_poses_are_clear_errors(T: np.ndarray, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        yumi.arm("right").ik(T, 0.0)


@pytest.mark.parametrize("psi", [np.nan, "north", None])
def test_bad_arm_angle_is_a_clear_error(psi) -> None:  # type: ignore[no-untyped-def]
    arm = yumi.arm("right")
    with pytest.raises(InputError, match="psi"):
        arm.ik(arm.fk(np.zeros(7)), psi)


def test_ik_nearest_tracks_a_dense_path(arm) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(12)
    q0 = random_q(arm, rng) * 0.6
    q1 = np.clip(q0 + rng.uniform(-0.4, 0.4, 7), arm.lower, arm.upper)
    path = q0 + np.linspace(0, 1, 200)[:, None] * (q1 - q0)
    T = arm.fk(path)
    q = q0
    for k in range(len(path)):
        q = arm.ik_nearest(T[k], q)
        Tq = arm.fk(q)
        assert np.abs(Tq - T[k]).max() < 1e-10
        assert np.all(arm.within_limits(q))


def test_ik_nearest_from_far_away_fails_clearly() -> None:
    arm = yumi.arm("right")
    q = np.array([0.2, -1.2, 0.3, -0.9, 0.4, 1.0, 0.1])
    T = arm.fk(q)
    T[:3, 3] = arm.shoulder + 0.9 * (T[:3, 3] - arm.shoulder) / np.linalg.norm(T[:3, 3] - arm.shoulder)
    with pytest.raises((ConvergenceError, UnreachableError)):
        arm.ik_nearest(T, q, max_iter=20)
    with pytest.raises(InputError, match="shape"):
        arm.ik_nearest(arm.fk(q), np.zeros(3))


def test_ik_nearest_holding_the_arm_angle_stays_on_the_path(arm) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(13)
    q0 = random_q(arm, rng) * 0.5
    q1 = np.clip(q0 + rng.uniform(-0.5, 0.5, 7), arm.lower, arm.upper)
    path = q0 + np.linspace(0, 1, 300)[:, None] * (q1 - q0)
    T, psi = arm.fk(path), arm.sew_angle(path)
    q = q0
    for k in range(len(path)):
        q = arm.ik_nearest(T[k], q, psi=float(psi[k]))
        # pose and arm angle fix the configuration locally: we retrace the path itself
        assert np.abs(q - path[k]).max() < 1e-8


def test_ik_nearest_never_returns_a_configuration_outside_the_limits(arm) -> None:  # type: ignore[no-untyped-def]
    from lattebot.errors import JointLimitError

    q = arm.upper - 0.05
    T, psi = arm.fk(q), float(arm.sew_angle(q))
    assert np.abs(arm.ik_nearest(T, q - 0.02, psi=psi) - q).max() < 1e-8
    outside = q.copy()
    outside[3] = arm.upper[3] + 0.1  # ABB axis 3 past its limit
    with pytest.raises((JointLimitError, ConvergenceError)):
        arm.ik_nearest(arm.fk(outside), outside - 0.01, psi=float(arm.sew_angle(outside)))


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=16, max_size=16),
       st.floats(allow_nan=True, allow_infinity=True))
def test_any_matrix_and_arm_angle_give_solutions_or_a_lattebot_error(values: list[float], psi: float) -> None:
    from lattebot.errors import LattebotError

    arm = yumi.arm("left")
    try:
        Q = arm.ik(np.array(values).reshape(4, 4), psi)
    except LattebotError:
        return
    assert Q.ndim == 2 and Q.shape[1] == 7


@settings(max_examples=40, deadline=None)
@given(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.5, 1.2)),
       st.tuples(*[st.floats(-1.0, 1.0)] * 4), st.floats(-np.pi, np.pi))
def test_any_rigid_pose_gives_valid_solutions_or_says_out_of_reach(p, quat, psi) -> None:  # type: ignore[no-untyped-def]
    from lattebot.robot.geometry import pose_matrix

    if np.linalg.norm(quat) < 1e-3:
        return
    arm = yumi.arm("right")
    T = pose_matrix(np.array(p), np.array(quat))
    try:
        Q = arm.ik(T, psi)
    except UnreachableError as exc:
        assert exc.distance > 0
        return
    if len(Q):
        _check_solutions(arm, T, psi, Q)
