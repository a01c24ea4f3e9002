"""Property tests: generated arguments and input files for every command but brew.

The rule each run keeps: exit 0, 2 or 3; never an exception (a traceback); nothing written outside
its outputs; no half-written file (no temporary file left, every JSON output parses). Runs are
in-process and the example counts small, so the file stays fast.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lattebot.cli import main
from lattebot.motion.trajectory import GRIPPER_COLUMNS, joint_names
from lattebot.robot import yumi

HOME = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
FEW = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: Numbers as a user might type them, hostile ones included.
number = st.one_of(
    st.floats(-10, 10).map(repr),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "9" * 300, "abc", "", "0x10", "1,5", "--"]),
)
#: Path names, odd ones included (relative ones resolve in the run's own empty folder).
path_name = st.one_of(
    st.sampled_from(["", "/", ".", "..", "/proc/self", "/dev/null", "out", "out/", "a/b/c", "file", "file/x",
                     "link", " "]),
    st.text(alphabet="ab./-_ ", min_size=1, max_size=8),
)


def run_in_fresh_folder(argv: list[str], outputs: list[str], setup=None) -> tuple[int, str]:  # type: ignore[no-untyped-def]
    """Run ``argv`` in a new empty folder (with a file ``file`` and a link ``link`` -> ``victim``)
    and check the rule; ``outputs`` are the paths the command may write (folders or files)."""
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "file").write_text("not an output")
        (root / "victim").write_text("keep me")
        (root / "link").symlink_to(root / "victim")
        if setup is not None:
            setup(root)
        before = {p: p.read_bytes() if p.is_file() else None for p in root.rglob("*")}
        cwd = os.getcwd()
        err = io.StringIO()
        os.chdir(root)
        try:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                try:
                    code = main(argv)
                except SystemExit as exc:
                    code = int(exc.code or 0)
        finally:
            os.chdir(cwd)
        assert code in (0, 2, 3), (argv, code, err.getvalue())
        allowed = [Path(os.path.abspath(root / o)) for o in outputs if o.strip()]
        for p in root.rglob("*"):
            if p in before and (before[p] is None or (p.is_file() and p.read_bytes() == before[p])):
                continue
            inside = any(p == a or a in p.parents for a in allowed)
            above = p.is_dir() and any(p in a.parents for a in allowed)  # the folders an output file needs
            assert inside or above, (argv, p)
            if p.is_file():
                assert p in allowed or not p.name.startswith("."), ("temporary file left", argv, p)
                if p.suffix == ".json":
                    json.loads(p.read_text())
        assert (root / "victim").read_text() == "keep me", argv
        return code, err.getvalue()


@FEW
@given(st.lists(number, min_size=7, max_size=7), st.sampled_from(["left", "right"]))
def test_fk_arguments(q, arm):
    run_in_fresh_folder(["fk", "--arm", arm, *q], [])


@FEW
@given(st.lists(number, min_size=7, max_size=7), st.one_of(st.none(), number))
def test_ik_arguments(pose, psi):
    run_in_fresh_folder(["ik", "--pose", *pose, *([] if psi is None else ["--psi", psi])], [])


@settings(max_examples=4, deadline=None)
@given(st.lists(st.one_of(number, st.floats(-0.3, 0.7).map(repr)), min_size=3, max_size=3), st.booleans())
def test_reach_arguments(xyz, upright):
    run_in_fresh_folder(["reach", *xyz, *(["--upright"] if upright else [])], [])


configs = st.one_of(
    st.just("home"),
    st.lists(st.floats(-0.05, 0.05), min_size=14, max_size=14).map(lambda d: " ".join(repr(v) for v in HOME + d)),
    st.lists(number, min_size=0, max_size=15).map(" ".join),
)


@settings(max_examples=10, deadline=None)
@given(configs, st.one_of(st.none(), st.lists(number, min_size=7, max_size=7)), number, path_name)
def test_plan_arguments(to, line, speed, out):
    argv = ["plan", "--to", to, "--speed", speed, "--out", out]
    if line is not None:
        argv += ["--line", *line]
    run_in_fresh_folder(argv, [out])


@settings(max_examples=6, deadline=None)
@given(st.one_of(number, st.integers(-10, 400).map(str)), path_name)
def test_workspace_arguments(samples, out):
    run_in_fresh_folder(["workspace", "--samples", samples, "--out", out], [out])


@settings(max_examples=8, deadline=None)
@given(path_name, st.sampled_from([".xml", ".mjcf", ".txt", ""]))
def test_scene_arguments(name, suffix):
    out = name + suffix
    run_in_fresh_folder(["scene", "--out", out, "--meshes", "coarse"], [out])


path_data = st.text(alphabet="MLHVCSQTAZmlhvcsqtazX0123456789.-e ,", max_size=40)


@settings(max_examples=12, deadline=None)
@given(path_data, st.sampled_from(["", 'transform="scale(2)"', 'transform="scale(abc)"', 'transform="skewX(3)"',
                                   'transform="matrix(1e300 0 0 1 0 0)"']), st.integers(0, 3))
def test_pour_svg_files(d, transform, depth):
    svg = ('<svg xmlns="http://www.w3.org/2000/svg">' + "<g>" * depth + f'<path {transform} d="{d}"/>'
           + "</g>" * depth + "</svg>")
    code, err = run_in_fresh_folder(["pour", "--svg", "in.svg", "--out", "o", "--grid", "32", "--no-video",
                                     "--quiet", "--image-size", "512"], ["o"],
                                    setup=lambda r: (r / "in.svg").write_text(svg))
    assert code in (0, 2)


program_rows = st.lists(st.lists(number, min_size=4, max_size=6).map(",".join), min_size=0, max_size=6)


@settings(max_examples=12, deadline=None)
@given(st.sampled_from(["t,x,y,height,flow", "t,x,y,height,flow,cup_tilt", "t,x,y", ""]), program_rows,
       st.sampled_from(["32", "0", "2048", "33", "-1"]))
def test_pour_program_files(header, rows, grid):
    text = "\n".join([header, *rows]) + "\n"
    run_in_fresh_folder(["pour", "--program", "in.csv", "--out", "o", "--grid", grid, "--no-video", "--quiet",
                         "--image-size", "512"], ["o"], setup=lambda r: (r / "in.csv").write_text(text))


def _trajectory_text(times, deltas) -> str:  # type: ignore[no-untyped-def]
    header = ",".join(["t", *joint_names(), *GRIPPER_COLUMNS])
    rows = [",".join(repr(float(v)) for v in [t, *(HOME + dq), 0.02, 0.02]) for t, dq in zip(times, deltas)]
    return "\n".join([header, *rows]) + "\n"


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(0, 2), min_size=1, max_size=3, unique=True).map(sorted),
       st.lists(st.lists(st.sampled_from([0.0, 0.01, -0.3, 2.0]), min_size=14, max_size=14).map(np.array),
                min_size=3, max_size=3),
       st.sampled_from([[], ["--fps", "0"], ["--report", "r.json"], ["--report", "file/r.json"], ["--report", ""],
                        ["--video", "link"]]))
def test_sim_trajectory_files(times, deltas, extra):
    text = _trajectory_text(times, deltas[: len(times)])
    outs = [extra[1]] if len(extra) == 2 and extra[0] != "--fps" else []
    run_in_fresh_folder(["sim", "--trajectory", "in.csv", "--meshes", "coarse", *extra], outs,
                        setup=lambda r: (r / "in.csv").write_text(text))
