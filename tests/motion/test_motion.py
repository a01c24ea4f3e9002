"""Motion: jerk-limited joint moves, straight-line Cartesian moves, timed paths, the checker."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lattebot.errors import InputError, JointLimitError
from lattebot.motion.cartesian import follow_path, move_to_pose
from lattebot.motion.check import check
from lattebot.motion.joint_move import PlanningError, move_through, move_to_config
from lattebot.motion.limits import CartesianLimits, default_limits
from lattebot.motion.trajectory import Trajectory, arm_slice, joint_names
from lattebot.robot import yumi

LIMITS = default_limits()
HOME = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])


def configs() -> st.SearchStrategy[np.ndarray]:
    return st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(LIMITS.lower, LIMITS.upper)]).map(np.array)


@settings(max_examples=40, deadline=None)
@given(configs(), configs(), st.floats(0.05, 1.0), st.booleans())
def test_joint_moves_respect_every_limit(q0: np.ndarray, q1: np.ndarray, speed: float, sync: bool) -> None:
    traj = move_to_config(q0, q1, speed=speed, synchronize=sync)
    assert check(traj) == []
    np.testing.assert_allclose(traj.q[0], q0, atol=1e-12)
    np.testing.assert_allclose(traj.q[-1], q1, atol=1e-12)
    assert np.abs(traj.qd[[0, -1]]).max() < 1e-9
    assert np.allclose(np.diff(traj.t), 1 / 250, atol=1e-9) or len(traj.t) <= 2 or np.diff(traj.t)[:-1].std() < 1e-9


def test_speed_override_stretches_time_exactly() -> None:
    q1 = HOME + 0.4
    full = move_to_config(HOME, np.clip(q1, LIMITS.lower, LIMITS.upper))
    half = move_to_config(HOME, np.clip(q1, LIMITS.lower, LIMITS.upper), speed=0.5)
    assert half.duration == pytest.approx(2 * full.duration, rel=1e-6)


def test_independent_arms_finish_on_their_own_time() -> None:
    q1 = HOME.copy()
    q1[0] += 1.5  # the left arm moves far, the right arm a little
    q1[7] += 0.1
    sync = move_to_config(HOME, q1)
    free = move_to_config(HOME, q1, synchronize=False)
    assert free.duration == pytest.approx(sync.duration, rel=1e-3)
    right_speed = np.abs(free.qd[:, 7])
    moving = np.nonzero(right_speed > 1e-9)[0]
    assert free.t[moving[-1]] < 0.6 * free.duration  # the right arm arrived early and holds
    assert check(free) == []


def test_via_points_are_stops() -> None:
    a, b = HOME.copy(), HOME.copy()
    a[0] += 0.6
    b[0] -= 0.6
    traj = move_through(np.stack([HOME, a, b]))
    k = np.argmin(np.abs(traj.q[:, 0] - a[0]) + np.where(traj.t > traj.duration * 0.8, 9, 0))
    assert np.abs(traj.qd[k]).max() < 1e-6
    assert check(traj) == []


@pytest.mark.parametrize(
    "bad, error, message",
    [
        (np.full(14, np.nan), InputError, "NaN"),
        (np.zeros(13), InputError, "14"),
        (np.where(np.arange(14) == 3, 3.0, 0.0), JointLimitError, "yumi_joint_3_l"),
    ],
)
def test_bad_goals_are_clear_errors(bad: np.ndarray, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        move_to_config(HOME, bad)


@pytest.mark.parametrize("speed", [0.0, 1.5, float("nan"), "fast"])
def test_speed_override_is_validated(speed) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="speed override"):
        move_to_config(HOME, HOME, speed=speed)


def test_trajectory_csv_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    traj = move_to_config(HOME, np.clip(HOME + 0.3, LIMITS.lower, LIMITS.upper))
    path = traj.to_csv(tmp_path / "t.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header == ["t", *joint_names(), "gripper_l", "gripper_r"]
    back = Trajectory.from_csv(path)
    np.testing.assert_allclose(back.q, traj.q, atol=1e-15)
    np.testing.assert_allclose(back.qd[5:-5], traj.qd[5:-5], atol=2e-3)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=200))
def test_malformed_trajectory_files_are_clear_errors(tmp_path_factory, text: str) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path_factory.mktemp("csv") / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError):
        Trajectory.from_csv(path)


def _cup_start(side: str = "right") -> np.ndarray:
    arm = yumi.arm(side)
    T = np.eye(4)
    T[:3, :3] = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    T[:3, 3] = [0.40, -0.20 if side == "right" else 0.20, 0.20]
    Q = arm.ik_solutions(T, np.deg2rad(90 if side == "right" else -90), frame="tcp").q
    return Q[np.argmax(np.minimum(Q - arm.lower, arm.upper - Q).min(1))]


def _line_deviation(traj: Trajectory, side: str, p0: np.ndarray, p1: np.ndarray) -> float:
    arm = yumi.arm(side)
    q = traj.q[:, arm_slice(side)]
    q = np.vstack([q, 0.5 * (q[1:] + q[:-1])])  # the samples and the midpoints between them
    d = arm.fk(q, frame="tcp")[:, :3, 3] - p0
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    return float(np.linalg.norm(d - (d @ u)[:, None] * u, axis=1).max())


@settings(max_examples=12, deadline=None)
@given(st.tuples(st.floats(-0.15, 0.15), st.floats(-0.15, 0.15), st.floats(-0.1, 0.15)))
@example((-0.125, 0.125, 0.125))  # a line that grazes the body: must be refused with the time and pair
def test_cartesian_lines_are_straight_and_within_limits(delta: tuple[float, float, float]) -> None:
    q0 = _cup_start()
    arm = yumi.arm("right")
    T0 = arm.fk(q0, frame="tcp")
    T1 = T0.copy()
    T1[:3, 3] += np.array(delta)
    if np.linalg.norm(delta) < 1e-3:
        return
    try:
        traj = move_to_pose("right", q0, T1)
    except PlanningError as exc:  # an impossible or colliding line must fail cleanly and say where
        assert "fails at s =" in str(exc) or "no arm angle" in str(exc) or ("not safe" in str(exc) and "t = " in str(exc))
        return
    assert check(traj) == []
    assert _line_deviation(traj, "right", T0[:3, 3], T1[:3, 3]) < 1e-4
    np.testing.assert_allclose(arm.fk(traj.q[-1, 7:], frame="tcp"), T1, atol=1e-9)


def test_too_fast_a_line_is_slowed_down_not_violated() -> None:
    q0 = _cup_start()
    T1 = yumi.arm("right").fk(q0, frame="tcp")
    T1[:3, 3] += [0.0, 0.2, 0.1]
    fast = CartesianLimits(linear_velocity=5.0, linear_acceleration=50.0, linear_jerk=5000.0)
    traj = move_to_pose("right", q0, T1, limits=fast)
    assert check(traj) == []
    worst = max((np.abs(traj.qd) / LIMITS.velocity).max(), (np.abs(traj.qdd) / LIMITS.acceleration).max(),
                (np.abs(traj.jerk()) / LIMITS.jerk).max())
    assert worst > 0.9  # it goes as fast as the joints allow


def test_unreachable_line_says_where_it_fails() -> None:
    q0 = _cup_start()
    T1 = yumi.arm("right").fk(q0, frame="tcp")
    T1[:3, 3] += [0.6, 0.0, 0.0]
    with pytest.raises(PlanningError, match="s = "):
        move_to_pose("right", q0, T1)


def test_following_a_timed_pour_path() -> None:
    q0 = _cup_start("left")
    arm = yumi.arm("left")
    T0 = arm.fk(q0, frame="tcp")
    t = np.linspace(0, 4, 1001)
    poses = np.tile(T0, (len(t), 1, 1))
    window = np.sin(np.pi * t / 4) ** 2  # starts and ends at rest
    poses[:, 0, 3] += 0.02 * np.sin(2 * np.pi * 0.5 * t) * window  # a slow side-to-side wiggle
    poses[:, 1, 3] += 0.04 * (t / 4 - np.sin(2 * np.pi * t / 4) / (2 * np.pi))
    traj, scale = follow_path("left", q0, t, poses)
    assert scale == 1.0
    assert check(traj) == []
    np.testing.assert_allclose(arm.fk(traj.q[:, :7], frame="tcp")[:, :3, 3], poses[:, :3, 3], atol=1e-9)
    quick, scale = follow_path("left", q0, t / 40, poses)  # 40x too fast: slowed down
    assert scale < 1.0 and check(quick) == []
