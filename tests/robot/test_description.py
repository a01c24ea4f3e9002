"""The robot description comes from the rtb-data URDF in site-packages, in ABB's chain order."""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.robot import yumi
from lattebot.robot.description import default_urdf_path, load_description


def test_urdf_is_read_from_site_packages() -> None:
    path = default_urdf_path()
    assert "site-packages" in str(path) and path.name == "yumi.urdf"
    assert path.is_file()


def test_chain_order_and_names(side: str) -> None:
    s = side[0]
    arm = yumi.arm(side)
    assert arm.joint_names == tuple(f"yumi_joint_{a}_{s}" for a in (1, 2, 7, 3, 4, 5, 6))


def test_limits_match_abb_specification(arm) -> None:  # type: ignore[no-untyped-def]
    # ABB product specification 3HAC052982-001, chain order (deg and deg/s).
    lower = [-168.5, -143.5, -168.5, -123.5, -290, -88, -229]
    upper = [168.5, 43.5, 168.5, 80, 290, 138, 229]
    speed = [180, 180, 180, 180, 400, 400, 400]
    np.testing.assert_allclose(np.rad2deg(arm.lower), lower, atol=0.01)
    np.testing.assert_allclose(np.rad2deg(arm.upper), upper, atol=0.01)
    np.testing.assert_allclose(np.rad2deg(arm.max_velocity), speed, atol=0.01)


def test_gripper_and_base_chain(side: str) -> None:
    desc = load_description()
    arm = desc.arm(side)
    assert arm.flange.child == f"gripper_{side[0]}_base"
    assert all(f.type == "prismatic" and f.upper == pytest.approx(0.025) for f in arm.fingers)
    assert arm.fingers[1].mimic == arm.fingers[0].name
    chain = desc.chain_to_body()
    assert [j.child for j in chain] == ["yumi_base_link", "yumi_body"]
    assert chain[0].origin[2, 3] == pytest.approx(0.1)


def test_abb_model_changes_exactly_two_dimensions(side: str) -> None:
    desc = load_description()
    abb, urdf = desc.arm(side, "abb"), desc.arm(side, "urdf")
    changed = [(i, a.name) for i, (a, u) in enumerate(zip(abb.joints, urdf.joints)) if not np.array_equal(a.origin, u.origin)]
    assert [i for i, _ in changed] == [3]
    diff = abb.joints[3].origin - urdf.joints[3].origin
    assert np.count_nonzero(np.abs(diff) > 1e-12) == 2


def test_bad_side_and_model_are_clear_errors() -> None:
    with pytest.raises(InputError, match="left' or 'right"):
        load_description().arm("middle")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="'abb' or 'urdf'"):
        load_description().arm("left", "dh")  # type: ignore[arg-type]
