"""Shared fixtures: the two arms in both kinematic models, and reference data from the sources."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

# CI runs the property tests on a fixed example sequence, so a submission's result does not depend
# on luck; developers' runs stay random and keep exploring (failures become @example cases).
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

from lattebot.robot import yumi


@pytest.fixture(params=["left", "right"])
def side(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.fixture
def arm(side: str):  # type: ignore[no-untyped-def]
    return yumi.arm(side)


def random_q(arm, rng: np.random.Generator, n: int | None = None) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Uniform in-limit configurations, chain order."""
    return rng.uniform(arm.lower, arm.upper, size=None if n is None else (n, 7))


# RobotStudio flange positions and arm angles (rpiRobotics/yumi-ik unit_tests/compare_to_robotstudio.m,
# quoted in the project's reference facts): q in chain order (deg), p in mm in RobotStudio's arm base
# frame, arm angle (deg) with the reference direction along that frame's z and y.
ROBOTSTUDIO_Q_DEG = np.array(
    [
        [0, 0, 0, 0, 0, 0, 0],
        [20] * 7,
        [30] * 7,
        [-40] * 7,
        [-80] * 7,
        [104, -31, 1, -18, -55, 117, 69],
        [162, 1, -23, -88, 241, 98, -44],
        [-20, -139, -144, 77, -263, 128, -104],
        [67, -142, 121, 78, -38, 113, -194],
        [-58, -138, -35, 70, -283, 133, 207],
    ],
    dtype=float,
)
ROBOTSTUDIO_P_MM = np.array(
    [
        [341.5, 0, 598],
        [292.46, 234.73, 348.75],
        [165.49, 290.86, 255.37],
        [-219.17, 12.62, 796.12],
        [-126.60, 499.23, 441.88],
        [32.02, 91.43, 763.94],
        [45.84, 32.22, 846.74],
        [-47.12, -136.89, 270.77],
        [-100.23, 3.25, 338.01],
        [-123.66, 141.01, 425.04],
    ]
)
ROBOTSTUDIO_PSI_Z_DEG = np.array([0, 6.86, 14.50, 106.67, 99.01, 19.58, 80.07, 139.68, -146.69, 165.86])
ROBOTSTUDIO_PSI_Y_DEG = np.array([90, 105.54, 99.26, 15.68, -26, -165.56, -131.03, -15.92, 119.74, 50.38])

# The seed paper's DH table for the right arm (modified DH: alpha, d (cm), r (cm), theta offset),
# read in chain order; its third row's "q1" is a typo for the third chain joint.
SEED_DH_TABLE = [
    (0.0, 0.0, 16.6, -np.pi),
    (np.pi / 2, 3.0, 0.0, -np.pi),
    (np.pi / 2, 3.0, 25.15, 0.0),
    (-np.pi / 2, 4.05, 0.0, -np.pi / 2),
    (-np.pi / 2, 4.05, 26.5, np.pi),
    (-np.pi / 2, 2.7, 0.0, -np.pi),
    (-np.pi / 2, 2.7, 3.6, np.pi),
]


@pytest.fixture(scope="session")
def default_brew(tmp_path_factory):  # type: ignore[no-untyped-def]
    """The default scenario brewed once for the whole session (no video; with the RAPID modules):
    (report.json record, output folder). Tests read it, never write into it."""
    import json

    from lattebot.brew_command import brew
    from lattebot.task.scenario import load_scenario

    out = tmp_path_factory.mktemp("default_brew")
    report = brew(load_scenario(None), out, video=False, progress=False)
    assert json.loads((out / "report.json").read_text())["success"] == report["success"]
    return report, out
