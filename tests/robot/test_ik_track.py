"""ik_track: ik_nearest holding the arm angle along a whole path in one compiled call."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from lattebot.errors import LattebotError, UnreachableError
from lattebot.robot import yumi


def _path(arm, seed: int, n: int = 120) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """A smooth in-limit joint path (n, 7) and its arm angles."""
    rng = np.random.default_rng(seed)
    mid = 0.5 * (arm.lower + arm.upper)
    half = 0.3 * (arm.upper - arm.lower)
    a, b = rng.uniform(mid - half, mid + half, (2, 7))
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))
    q = a + s[:, None] * (b - a) * 0.2
    return q, arm.sew_angle(q)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), side=st.sampled_from(["left", "right"]), frame=st.sampled_from(["flange", "tcp"]))
@example(seed=5142, side="left", frame="flange")  # the held-psi path switches branch at sample 86
def test_ik_track_is_ik_nearest_per_sample_bit_for_bit(seed: int, side: str, frame: str) -> None:
    """Bit for bit the per-sample ik_nearest answers; where a path switches branch, the same error at
    the same sample."""
    arm = yumi.arm(side)
    q, psi = _path(arm, seed)
    poses = arm.fk(q, frame=frame)
    try:
        tracked = arm.ik_track(poses, q[0], psi, frame=frame, max_jump=0.5)
        failed_at, error = len(poses), None
    except LattebotError as exc:
        tracked, failed_at, error = None, exc.sample, type(exc)  # type: ignore[attr-defined]
    seed_q = q[0]
    for k in range(failed_at):
        seed_q = arm.ik_nearest(poses[k], seed_q, frame=frame, psi=float(psi[k]), max_jump=0.5)
        if tracked is not None:
            assert np.array_equal(tracked[k], seed_q)
    if error is not None:
        with pytest.raises(error):
            arm.ik_nearest(poses[failed_at], seed_q, frame=frame, psi=float(psi[failed_at]), max_jump=0.5)
        return
    assert np.abs(arm.fk(tracked, frame=frame)[:, :3, 3] - poses[:, :3, 3]).max() < 1e-9


def test_ik_track_names_the_failing_sample() -> None:
    arm = yumi.arm("right")
    q, psi = _path(arm, 3, 40)
    poses = arm.fk(q)
    poses[25, :3, 3] += 2.0  # far out of reach
    with pytest.raises(UnreachableError) as info:
        arm.ik_track(poses, q[0], psi)
    assert info.value.sample == 25


def test_ik_track_rejects_malformed_paths() -> None:
    arm = yumi.arm("left")
    with pytest.raises(LattebotError, match="shape"):
        arm.ik_track(np.eye(4), np.zeros(7), 0.0)
    with pytest.raises(LattebotError, match="arm angles"):
        arm.ik_track(np.tile(np.eye(4), (3, 1, 1)), yumi.HOME["left"], [0.0, 1.0])
    bad = np.tile(np.eye(4), (3, 1, 1))
    bad[1, 0, 0] = np.nan
    with pytest.raises(LattebotError) as info:
        arm.ik_track(bad, yumi.HOME["left"], 0.0)
    assert info.value.sample == 0 or info.value.sample == 1
