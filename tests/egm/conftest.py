"""Shared by the EGM tests: one compiled workcell (coarse meshes) and a 1.5 s two-arm joint move."""

from __future__ import annotations

import numpy as np
import pytest

from lattebot.motion.joint_move import move_to_config
from lattebot.motion.trajectory import Trajectory
from lattebot.sim import scene


@pytest.fixture(scope="session")
def cell() -> scene.Workcell:
    return scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))


@pytest.fixture(scope="session")
def traj() -> Trajectory:
    q0 = scene.ready_qpos14()
    q1 = q0 + np.radians([25, 15, -20, 10, 30, -25, 40, -25, 15, 20, 10, -30, 25, -40])
    return move_to_config(q0, q1, speed=1.0)

