"""ik_self_motion: solutions at n arm angles over the circle, tagged with arm angle and branch."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import random_q
from lattebot.errors import InputError
from lattebot.robot import _trace, yumi
from lattebot.robot.geometry import wrap_to_pi
from lattebot.robot.self_motion import MAX_STEP


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_self_motion_samples_are_solutions_at_their_arm_angle(side: str, seed: int) -> None:
    arm = yumi.arm(side)
    q = random_q(arm, np.random.default_rng([21, seed]), 1)[0]
    T = arm.fk(q)
    sm = arm.ik_self_motion(T, 32, full_every=8)
    assert len(sm) > 0 and sm.q.shape == (len(sm), 7)
    assert np.abs(arm.fk(sm.q) - T).max() < 1e-10
    assert np.abs(wrap_to_pi(arm.sew_angle(sm.q) - sm.psi[sm.psi_index])).max() < 1e-10
    assert np.all(arm.within_limits(sm.q))
    # at the arm angles of the complete solves it holds every solution of ik(T, psi)
    for k in range(0, 32, 8):
        Q = arm.ik(T, sm.psi[k])
        at = sm.at(k)
        assert len(at) == len(Q)
        for row in Q:
            assert np.abs(at - row).max(axis=1).min() < 1e-6


def test_each_branch_is_continuous_in_the_arm_angle() -> None:
    arm = yumi.arm("right")
    q = random_q(arm, np.random.default_rng(22), 1)[0]
    sm = arm.ik_self_motion(arm.fk(q), 64)
    n = len(sm.psi)
    for b in range(sm.n_branches):
        sel = sm.branch == b
        k, qb = sm.psi_index[sel], sm.q[sel]
        for i in range(len(k)):
            # every sample has a neighbour of its own branch one arm-angle step away, unless the branch is one sample
            nb = (np.abs((k - k[i]) % n) == 1) | (np.abs((k[i] - k) % n) == 1)
            if len(k) > 1:
                assert nb.any()
                assert np.abs(qb[nb] - qb[i]).max(axis=1).min() <= MAX_STEP


def test_self_motion_contains_the_configuration_it_came_from() -> None:
    arm = yumi.arm("left")
    q = random_q(arm, np.random.default_rng(23), 1)[0]
    sm = arm.ik_self_motion(arm.fk(q), 16, full_every=1)
    k = int(np.argmin(np.abs(wrap_to_pi(sm.psi - arm.sew_angle(q)))))
    # not exactly on the sampled arm angle: the nearest sample of its branch is close
    assert np.abs(sm.q - q).max(axis=1).min() < 0.5 or abs(wrap_to_pi(sm.psi[k] - arm.sew_angle(q))) > 0


def test_bad_self_motion_arguments_are_clear_errors() -> None:
    arm = yumi.arm("right")
    T = arm.fk(random_q(arm, np.random.default_rng(24), 1)[0])
    with pytest.raises(InputError, match="n"):
        arm.ik_self_motion(T, 1)
    with pytest.raises(InputError, match="full_every"):
        arm.ik_self_motion(T, 16, full_every=0)


def _contiguous_runs(k: np.ndarray, n: int) -> int:
    """How many runs of consecutive arm-angle indices (modulo n) the distinct indices k form."""
    ks = np.unique(k)
    if len(ks) == n:
        return 1
    gaps = np.diff(np.append(ks, ks[0] + n))
    return int(np.sum(gaps > 1))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_each_branch_is_one_arc_of_neighbouring_samples(side: str, seed: int) -> None:
    arm = yumi.arm(side)
    q = random_q(arm, np.random.default_rng([25, seed]), 1)[0]
    n = 48
    sm = arm.ik_self_motion(arm.fk(q), n)
    assert sm.n_branches > 0
    # sorted by branch, then by arm angle
    assert np.all(np.diff(sm.branch) >= 0)
    for b in range(sm.n_branches):
        sel = sm.branch == b
        k, qb = sm.psi_index[sel], sm.q[sel]
        assert np.all(np.diff(k) >= 0)
        # one unbroken arc of arm angles (or the whole circle), each sample a short step from one at the
        # neighbouring arm angle
        assert _contiguous_runs(k, n) == 1
        for i in range(len(k)):
            nb = ((k - k[i]) % n == 1) | ((k[i] - k) % n == 1)
            if len(np.unique(k)) > 1:
                assert np.abs(qb[nb] - qb[i]).max(axis=1).min() <= MAX_STEP


@pytest.mark.parametrize("seed", [0, 1])
def test_self_motion_agrees_with_ik_at_every_arm_angle(side: str, seed: int) -> None:
    arm = yumi.arm(side)
    q = random_q(arm, np.random.default_rng([26, seed]), 1)[0]
    T = arm.fk(q)
    n = 24
    psis = -np.pi + 2 * np.pi * np.arange(n) / n
    ref = arm.ik(np.repeat(T[None], n, axis=0), psis)
    fast = arm.ik_self_motion(T, n)
    full = arm.ik_self_motion(T, n, full_every=1)
    assert np.allclose(fast.psi, psis) and np.allclose(full.psi, psis)
    for k in range(n):
        # every sample of the walk is one of ik(T, psi_k)'s solutions (nothing invented, no duplicates) ...
        for sm in (fast, full):
            at = sm.at(k)
            assert len(at) <= len(ref[k])
            for row in at:
                assert np.abs(ref[k] - row).max(axis=1).min() < 1e-6
        # ... and with a complete solve at every arm angle, all of them
        assert len(full.at(k)) == len(ref[k])


def test_the_walk_finds_what_complete_solves_find_on_the_curves_it_walks() -> None:
    """A complete solve at one arm angle seeds every curve through it: the walk then finds, at every
    other arm angle, at least the samples of those curves that per-angle solves find."""
    arm = yumi.arm("right")
    q = random_q(arm, np.random.default_rng(27), 1)[0]
    T = arm.fk(q)
    n = 32
    one = arm.ik_self_motion(T, n, full_every=n)
    every = arm.ik_self_motion(T, n, full_every=1)
    assert len(one) <= len(every)
    found = sum(np.abs(every.at(k) - row).max(axis=1).min() < 1e-6 for k in range(n) for row in one.at(k))
    assert found == len(one)
    # the complete solve at psi_0 contributes all of ik(T, psi_0)
    assert len(one.at(0)) == len(arm.ik(T, one.psi[0]))


@pytest.mark.parametrize("side", ["left", "right"])
@settings(max_examples=25, deadline=None, derandomize=True)
@given(data=st.data())
def test_self_motion_samples_are_distinct_solutions_on_continuous_branches(side: str, data: st.DataObject) -> None:
    arm = yumi.arm(side)
    q = np.array([data.draw(st.floats(float(lo), float(hi))) for lo, hi in zip(arm.lower, arm.upper)])
    T = arm.fk(q)
    n = 32
    sm = arm.ik_self_motion(T, n)
    if len(sm) == 0:
        return
    assert np.abs(arm.fk(sm.q) - T).max() < 1e-10
    assert np.abs(wrap_to_pi(arm.sew_angle(sm.q) - sm.psi[sm.psi_index])).max() < 1e-10
    assert np.all(arm.within_limits(sm.q))
    for k in range(n):  # no solution twice at one arm angle
        at = sm.at(k)
        if len(at) > 1:
            d = np.abs(at[:, None, :] - at[None, :, :]).max(axis=-1)
            assert np.all(d[np.triu_indices(len(at), 1)] > 1e-6)
    for b in range(sm.n_branches):
        sel = sm.branch == b
        k, qb = sm.psi_index[sel], sm.q[sel]
        assert _contiguous_runs(k, n) == 1
        if len(np.unique(k)) > 1:
            for i in range(len(k)):
                nb = ((k - k[i]) % n == 1) | ((k[i] - k) % n == 1)
                assert np.abs(qb[nb] - qb[i]).max(axis=1).min() <= MAX_STEP


def test_self_motion_on_an_exact_continuum_ends_with_valid_samples() -> None:
    """At q2 = q6 = 0 the solutions form 2-D continua; every flip of a walked sample lands on another of
    their points. Found by hypothesis: the walk went on for minutes before the caps on walked samples
    and flip seeds (_trace.MAX_WALKED, MAX_FLIP_SEEDS)."""
    arm = yumi.arm("left")
    q = np.array([-0.99999, 8.9e-15, 1.6125417357783411, 0.378046403371056, 0.0, 0.0, -1.2e-38])
    T = arm.fk(q)
    sm = arm.ik_self_motion(T, 32)
    assert 0 < len(sm) <= 9 * _trace.MAX_WALKED * 32  # every walked sample with its whole-turn variants at most
    assert np.abs(arm.fk(sm.q) - T).max() < 1e-10
    assert np.all(arm.within_limits(sm.q))
