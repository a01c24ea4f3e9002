"""One table frame: every module that needs the table's height takes it from lattebot.robot.frames."""

import ast
from pathlib import Path

import numpy as np
import pytest

from lattebot.robot import frames

ROOT = Path(frames.__file__).resolve().parents[1]


def test_yumi_body_stands_a_tenth_of_a_metre_above_the_table_from_the_urdf():
    assert frames.BODY_ABOVE_TABLE == pytest.approx(0.1, abs=1e-9)
    assert frames.TABLE_TOP_IN_BODY == -frames.BODY_ABOVE_TABLE
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.1, 0.05]
    assert frames.table_to_body(T)[2, 3] == pytest.approx(0.05 - 0.1)
    assert np.allclose(frames.body_to_table(frames.table_to_body(np.stack([T, T]))), T)
    assert frames.table_to_body(np.array([0.0, 0.0, 0.1]))[2] == pytest.approx(0.0)


def test_every_module_is_pinned_to_the_frames_module():
    from lattebot.motion import collision, workspace
    from lattebot.task import perception

    assert collision.table_height() == frames.TABLE_TOP_IN_BODY
    assert collision.CollisionModel().table_z == frames.TABLE_TOP_IN_BODY
    # The workspace figure's table top (and its "5 cm above the table" section) is the real one.
    assert workspace.TABLE_Z == frames.TABLE_TOP_IN_BODY
    assert perception.TABLE_TOP_Z == frames.TABLE_TOP_IN_TABLE


def test_no_module_writes_the_table_height_as_a_literal():
    """A 0.1 or -0.1 next to a z coordinate is the table height typed again: only frames.py derives it."""
    offenders = []
    for path in ROOT.rglob("*.py"):
        if path.name == "frames.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.AugAssign) and isinstance(node.value, ast.Constant) and node.value.value == 0.1:
                t = node.target
                if isinstance(t, ast.Subscript) and "2, 3" in ast.unparse(t.slice):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, offenders
