"""Shared by the EGM tests, imported by name (pytest puts this folder on sys.path; a conftest.py
here would shadow tests/conftest.py for the modules that import from it): one compiled workcell
(coarse meshes, built once per session however many modules ask) and a 1.5 s two-arm joint move."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from lattebot.motion.joint_move import move_to_config
from lattebot.motion.trajectory import Trajectory
from lattebot.sim import scene


@functools.lru_cache(maxsize=1)
def _cell() -> scene.Workcell:
    return scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))


@pytest.fixture()
def cell() -> scene.Workcell:
    c = _cell()
    c.reset()
    return c


@functools.lru_cache(maxsize=1)
def _traj() -> Trajectory:
    q0 = scene.ready_qpos14()
    q1 = q0 + np.radians([25, 15, -20, 10, 30, -25, 40, -25, 15, 20, 10, -30, 25, -40])
    return move_to_config(q0, q1, speed=1.0)


@pytest.fixture(scope="session")
def traj() -> Trajectory:
    return _traj()


def host_stalled(reason: str | None, result, faults) -> bool:  # type: ignore[no-untyped-def]
    """A lost-link stop that the fault plan did not cause, while the virtual YuMi's own process was
    held up for most of the link timeout: the shared machine, not the protocol under test."""
    return (bool(reason) and "no EgmRobot message" in reason and faults.cut_at is None
            and result.longest_cycle_s > 0.08)
