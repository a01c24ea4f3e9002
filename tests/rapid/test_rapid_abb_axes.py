"""The one joint mapping to YuMi's controller, checked against RobotStudio."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import ROBOTSTUDIO_P_MM, ROBOTSTUDIO_Q_DEG
from lattebot.robot import yumi
from lattebot.robot.abb_axes import UNUSED_AXIS, abb_to_chain, chain_to_abb, unused_external_axes_ok


def _fit_rms(p: np.ndarray, ref: np.ndarray) -> float:
    ca, cb = p.mean(0), ref.mean(0)
    U, _, Vt = np.linalg.svd((p - ca).T @ (ref - cb))
    D = np.diag([1, 1, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return float(np.sqrt(np.mean(np.sum((p - ca) @ R.T + cb - ref, axis=1) ** 2)))


def _robotstudio_jointtargets() -> tuple[np.ndarray, np.ndarray]:
    """The ten RobotStudio configurations as a YuMi jointtarget holds them: axes 1-6, then axis 7."""
    q = ROBOTSTUDIO_Q_DEG  # chain order: axes 1, 2, 7, 3, 4, 5, 6
    robax = q[:, [0, 1, 3, 4, 5, 6]]
    extax = np.full((len(q), 6), UNUSED_AXIS)
    extax[:, 0] = q[:, 2]
    return robax, extax


def test_chain_order_to_jointtarget_puts_axis_7_in_eax_a():
    robax, extax = chain_to_abb(np.deg2rad([1, 2, 7, 3, 4, 5, 6]))
    assert np.allclose(robax, [1, 2, 3, 4, 5, 6]) and extax[0] == pytest.approx(7)
    assert unused_external_axes_ok(extax) and np.all(extax[1:] == UNUSED_AXIS)


@pytest.mark.parametrize("side", ["left", "right"])
def test_robotstudio_jointtargets_reproduce_robotstudio_flange_positions(side):
    robax, extax = _robotstudio_jointtargets()
    q = abb_to_chain(robax, extax)
    p = yumi.arm(side).fk(q, frame="flange")[:, :3, 3] * 1e3
    assert _fit_rms(p, ROBOTSTUDIO_P_MM) < 0.02  # mm; the data are rounded to 0.01 mm


def test_no_other_axis_order_or_sign_reproduces_robotstudio():
    """The test can fail: a wrong mapping (axis 7 elsewhere, a sign flipped) misses by millimetres.
    ABB axis 6, the last in the chain, turns the flange about its own axis: its sign cannot show in
    flange positions, so only axes 1-5 and 7 are flipped here."""
    robax, extax = _robotstudio_jointtargets()
    jt = np.hstack([robax, extax[:, :1]])  # ABB axes 1..7
    arm = yumi.arm("left")
    worst_wrong = np.inf
    for perm in itertools.permutations(range(7)):
        if perm == (0, 1, 6, 2, 3, 4, 5):
            continue
        if perm[0] != 0:  # enough to show: the orders that keep axis 1 first
            continue
        q = np.deg2rad(jt[:, list(perm)])
        worst_wrong = min(worst_wrong, _fit_rms(arm.fk(q, frame="flange")[:, :3, 3] * 1e3, ROBOTSTUDIO_P_MM))
    for j in range(6):
        q = abb_to_chain(robax, extax)
        q[:, j] *= -1
        worst_wrong = min(worst_wrong, _fit_rms(arm.fk(q, frame="flange")[:, :3, 3] * 1e3, ROBOTSTUDIO_P_MM))
    assert worst_wrong > 1.0


def test_home_is_abbs_own_home_jointtarget():
    for side, eax in (("left", 135.0), ("right", -135.0)):
        robax, extax = chain_to_abb(yumi.HOME[side])
        assert np.allclose(robax, [0, -130, 30, 0, 40, 0]) and extax[0] == pytest.approx(eax)


def test_round_trip_of_the_mapping_is_exact():
    q = np.random.default_rng(0).uniform(-3, 3, size=(100, 7))
    assert np.allclose(abb_to_chain(*chain_to_abb(q)), q, atol=1e-12)
