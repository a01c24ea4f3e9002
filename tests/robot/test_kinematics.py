"""Forward kinematics, Jacobian and arm angle against RobotStudio, the seed's DH table and Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import (
    ROBOTSTUDIO_P_MM,
    ROBOTSTUDIO_PSI_Y_DEG,
    ROBOTSTUDIO_PSI_Z_DEG,
    ROBOTSTUDIO_Q_DEG,
    SEED_DH_TABLE,
    random_q,
)
from lattebot.errors import InputError
from lattebot.robot import _fast, yumi
from lattebot.robot.description import default_urdf_path, load_description
from lattebot.robot.geometry import wrap_to_pi
from lattebot.robot.ik import IKArm

RS_Q = np.deg2rad(ROBOTSTUDIO_Q_DEG)


def _fit_rigid(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rotation R and translation t with b ~ R a + t (Kabsch)."""
    ca, cb = a.mean(0), b.mean(0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    D = np.diag([1, 1, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def test_abb_model_reproduces_robotstudio_flange_positions(side: str) -> None:
    p = yumi.arm(side).fk(RS_Q)[:, :3, 3] * 1000
    pairwise = np.linalg.norm(p[:, None] - p[None], axis=-1)
    pairwise_rs = np.linalg.norm(ROBOTSTUDIO_P_MM[:, None] - ROBOTSTUDIO_P_MM[None], axis=-1)
    assert np.abs(pairwise - pairwise_rs).max() < 0.05
    R, t = _fit_rigid(p, ROBOTSTUDIO_P_MM)
    assert np.abs(p @ R.T + t - ROBOTSTUDIO_P_MM).max() < 0.05


def test_urdf_model_misses_robotstudio_by_about_1_3_mm_rms(side: str) -> None:
    p = yumi.arm(side, "urdf").fk(RS_Q)[:, :3, 3] * 1000
    R, t = _fit_rigid(p, ROBOTSTUDIO_P_MM)
    rms = np.sqrt(np.mean(np.sum((p @ R.T + t - ROBOTSTUDIO_P_MM) ** 2, axis=1)))
    assert 1.0 < rms < 1.5


def test_the_two_models_are_1_38_mm_apart_everywhere(arm) -> None:  # type: ignore[no-untyped-def]
    q = random_q(arm, np.random.default_rng(6), 200)
    urdf = yumi.arm(arm.side, "urdf")
    gap = np.linalg.norm(urdf.fk(q)[:, :3, 3] - arm.fk(q)[:, :3, 3], axis=1)
    np.testing.assert_allclose(gap, np.hypot(0.04188 - 0.0405, 0.25156 - 0.2515), atol=1e-12)
    np.testing.assert_allclose(urdf.fk(q)[:, :3, :3], arm.fk(q)[:, :3, :3], atol=1e-14)


def _seed_dh_fk(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for (alpha, d_cm, r_cm, offset), qi in zip(SEED_DH_TABLE, q):
        ca, sa, ct, st_ = np.cos(alpha), np.sin(alpha), np.cos(qi + offset), np.sin(qi + offset)
        d, r = d_cm / 100, r_cm / 100
        T = T @ np.array([[ct, -st_, 0, d], [ca * st_, ca * ct, -sa, -r * sa], [sa * st_, sa * ct, ca, r * ca], [0, 0, 0, 1]])
    return T


def test_seed_dh_table_equals_abb_model() -> None:
    arm = yumi.arm("right")
    rng = np.random.default_rng(0)
    qs = random_q(arm, rng, 50)
    # The DH base frame is some fixed frame on axis 1, and its last frame is the flange.
    base = [_seed_dh_fk(q) @ np.linalg.inv(arm.fk(q)) for q in qs]
    assert np.abs(np.array(base) - base[0]).max() < 1e-9


def _pinocchio_flange(side: str, q: np.ndarray, frame: str) -> np.ndarray:
    model = pin.buildModelFromUrdf(str(default_urdf_path()))
    data = model.createData()
    arm = yumi.arm(side, "urdf")
    qp = pin.neutral(model)
    for name, value in zip(arm.joint_names, q):
        qp[model.joints[model.getJointId(name)].idx_q] = value
    pin.forwardKinematics(model, data, qp)
    fid = model.getFrameId(frame)
    pin.updateFramePlacement(model, data, fid)
    world_to_body = np.eye(4)
    for j in load_description().chain_to_body():
        world_to_body = world_to_body @ j.origin
    return np.linalg.inv(world_to_body) @ data.oMf[fid].homogeneous


@pytest.mark.parametrize("frame", ["gripper_{s}_base", "yumi_link_3_{s}", "yumi_link_5_{s}", "yumi_link_7_{s}"])
def test_urdf_model_matches_pinocchio(side: str, frame: str) -> None:
    arm = yumi.arm(side, "urdf")
    name = frame.format(s=side[0])
    rng = np.random.default_rng(1)
    for q in random_q(arm, rng, 20):
        np.testing.assert_allclose(arm.fk(q, frame=name), _pinocchio_flange(side, q, name), atol=1e-12)


def test_flange_is_gripper_base_and_tcp_is_114_2_mm_along_flange_z(arm) -> None:  # type: ignore[no-untyped-def]
    q = random_q(arm, np.random.default_rng(2))
    T = arm.fk(q)
    np.testing.assert_array_equal(T, arm.fk(q, frame=f"gripper_{arm.side[0]}_base"))
    tcp = arm.fk(q, frame="tcp")
    np.testing.assert_allclose(tcp[:3, 3], T[:3, 3] + 0.1142 * T[:3, 2], atol=1e-15)
    np.testing.assert_allclose(tcp[:3, :3], T[:3, :3], atol=1e-15)


def test_fk_is_batched(arm) -> None:  # type: ignore[no-untyped-def]
    qs = random_q(arm, np.random.default_rng(3), 12).reshape(3, 4, 7)
    T = arm.fk(qs)
    assert T.shape == (3, 4, 4, 4)
    np.testing.assert_allclose(T[2, 1], arm.fk(qs[2, 1]), atol=1e-15)
    assert arm.jacobian(qs).shape == (3, 4, 6, 7)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, 7, elements=st.floats(-3.0, 3.0)))
def test_jacobian_matches_finite_differences(q: np.ndarray) -> None:
    arm = yumi.arm("right")
    J = arm.jacobian(q, frame="tcp")
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        Tp, Tm = arm.fk(q + dq, frame="tcp"), arm.fk(q - dq, frame="tcp")
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * eps) @ arm.fk(q, frame="tcp")[:3, :3].T
        w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:3, i], v, atol=1e-8)
        np.testing.assert_allclose(J[3:, i], w, atol=1e-8)


def test_compiled_kernel_matches_numpy_fk_and_jacobian(arm) -> None:  # type: ignore[no-untyped-def]
    data = _fast.ArmData.from_arm(arm)
    for q in random_q(arm, np.random.default_rng(4), 10):
        R, p, J = _fast.fk_jacobian(data, q)
        T = arm.fk(q)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-14)
        np.testing.assert_allclose(p, T[:3, 3], atol=1e-14)
        np.testing.assert_allclose(J, arm.jacobian(q), atol=1e-14)


@pytest.mark.parametrize("reference, expected", [("z", ROBOTSTUDIO_PSI_Z_DEG), ("y", ROBOTSTUDIO_PSI_Y_DEG)])
def test_arm_angle_matches_robotstudio(side: str, reference: str, expected: np.ndarray) -> None:
    arm = IKArm(load_description().arm(side), reference=reference)
    psi = np.rad2deg(arm.sew_angle(RS_Q))
    assert np.abs(wrap_to_pi(np.deg2rad(psi - expected))).max() < np.deg2rad(0.01)


def test_arm_angle_uses_the_elbow_axis_and_is_invariant_to_joint_7(arm) -> None:  # type: ignore[no-untyped-def]
    q = random_q(arm, np.random.default_rng(5), 20)
    q2 = q.copy()
    q2[:, 6] += 0.7  # the last joint moves neither the wrist point nor the elbow
    np.testing.assert_allclose(arm.sew_angle(q), arm.sew_angle(q2), atol=1e-12)
    q3 = q.copy()
    q3[:, 3] += 0.3  # the elbow joint moves the wrist
    assert np.abs(wrap_to_pi(arm.sew_angle(q) - arm.sew_angle(q3))).max() > 1e-3


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros(6), "shape"),
        (np.full(7, np.nan), "NaN"),
        (np.zeros((2, 5)), "shape"),
        ("abc", "numbers"),
    ],
)
def test_bad_joint_input_is_a_clear_error(bad, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match=message):
        yumi.arm("left").fk(bad)


def test_unknown_frame_lists_the_choices() -> None:
    with pytest.raises(InputError, match="tcp"):
        yumi.arm("left").fk(np.zeros(7), frame="elbow")


def test_compiled_batch_fk_matches_the_link_chain(arm) -> None:  # type: ignore[no-untyped-def]
    q = random_q(arm, np.random.default_rng(7), 1000)
    links = arm.fk_links(q)
    np.testing.assert_allclose(arm.fk(q), links[:, -1], atol=1e-14)
    for k, name in enumerate(arm.joint_names):
        np.testing.assert_allclose(arm.fk(q, frame=arm.description.joints[k].child), links[:, k], atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3))
def test_vectorisable_sincos_is_accurate(x: float) -> None:
    s, c = _fast._sincos(x)
    assert abs(s - np.sin(x)) < 1e-15 * max(1.0, abs(x)) and abs(c - np.cos(x)) < 1e-15 * max(1.0, abs(x))


def test_urdf_jacobian_matches_pinocchio(side: str) -> None:
    model = pin.buildModelFromUrdf(str(default_urdf_path()))
    data = model.createData()
    arm = yumi.arm(side, "urdf")
    fid = model.getFrameId(f"gripper_{side[0]}_base")
    cols = [model.joints[model.getJointId(n)].idx_v for n in arm.joint_names]
    for q in random_q(arm, np.random.default_rng(8), 10):
        qp = pin.neutral(model)
        for name, value in zip(arm.joint_names, q):
            qp[model.joints[model.getJointId(name)].idx_q] = value
        J = pin.computeFrameJacobian(model, data, qp, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        # world and yumi_body differ by a pure translation, so LOCAL_WORLD_ALIGNED columns agree
        np.testing.assert_allclose(arm.jacobian(q), J[:, cols], atol=1e-12)
