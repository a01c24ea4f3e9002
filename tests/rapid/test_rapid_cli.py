"""``lattebot rapid`` on bad input: one line, exit 2, no module written."""

from __future__ import annotations

import os

import pytest

from lattebot.cli import main
from lattebot.motion.trajectory import Trajectory
from rapid_job import job


def _run(capsys, *args):  # type: ignore[no-untyped-def]
    code = main(["rapid", *map(str, args)])
    err = capsys.readouterr().err.strip()
    return code, err


def test_the_small_job_exports_both_modules(tmp_path, capsys):
    job().to_csv(tmp_path / "trajectory.csv")
    code = main(["rapid", "--trajectory", str(tmp_path / "trajectory.csv"), "--out", str(tmp_path / "rapid")])
    assert code == 0
    assert sorted(p.name for p in (tmp_path / "rapid").iterdir()) == ["T_ROB_L.mod", "T_ROB_R.mod"]


def test_a_wrong_header_is_one_line_exit_2_and_no_module(tmp_path, capsys):
    bad = tmp_path / "t.csv"
    bad.write_text("time,a,b\n0,1,2\n")
    code, err = _run(capsys, "--trajectory", bad, "--out", tmp_path / "rapid")
    assert code == 2 and len(err.splitlines()) == 1 and "header" in err
    assert not (tmp_path / "rapid").exists()


def test_a_trajectory_past_a_joint_limit_is_refused_and_nothing_written(tmp_path, capsys):
    tr = job()
    q = tr.q.copy()
    q[200:260, 0] = 3.0  # yumi_joint_1_l past +168.5 deg
    Trajectory(tr.t, q, tr.qd, tr.qdd, tr.gripper).to_csv(tmp_path / "t.csv")
    out = tmp_path / "rapid"
    out.mkdir()
    (out / "T_ROB_L.mod").write_text("previous\n")
    code, err = _run(capsys, "--trajectory", tmp_path / "t.csv", "--out", out)
    assert code == 2 and len(err.splitlines()) == 1 and "yumi_joint_1_l" in err and "limit" in err
    assert (out / "T_ROB_L.mod").read_text() == "previous\n" and not (out / "T_ROB_R.mod").exists()


def test_an_output_that_is_a_file_is_refused(tmp_path, capsys):
    job().to_csv(tmp_path / "t.csv")
    (tmp_path / "f").write_text("x")
    code, err = _run(capsys, "--trajectory", tmp_path / "t.csv", "--out", tmp_path / "f")
    assert code == 2 and len(err.splitlines()) == 1 and "not a directory" in err


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_output_is_refused_and_leaves_nothing(tmp_path, capsys):
    job().to_csv(tmp_path / "t.csv")
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        code, err = _run(capsys, "--trajectory", tmp_path / "t.csv", "--out", out)
    finally:
        out.chmod(0o700)
    assert code == 2 and len(err.splitlines()) == 1 and "cannot write" in err
    assert list(out.iterdir()) == []


def test_an_unwritable_output_under_a_file_is_refused(tmp_path, capsys):
    job().to_csv(tmp_path / "t.csv")
    (tmp_path / "f").write_text("x")
    code, err = _run(capsys, "--trajectory", tmp_path / "t.csv", "--out", tmp_path / "f" / "sub")
    assert code == 2 and len(err.splitlines()) == 1 and "is a file" in err


def test_a_nan_tolerance_is_refused(tmp_path, capsys):
    job().to_csv(tmp_path / "t.csv")
    code, err = _run(capsys, "--trajectory", tmp_path / "t.csv", "--out", tmp_path / "r", "--tcp-tolerance", "nan")
    assert code == 2 and len(err.splitlines()) == 1


def test_brew_writes_the_modules_unless_no_rapid():
    from lattebot.cli import build_parser

    assert build_parser().parse_args(["brew"]).rapid is True
    assert build_parser().parse_args(["brew", "--no-rapid"]).rapid is False


def test_rated_gripper_waits_lengthen_the_program_after_fast_openings(tmp_path, capsys):
    import json

    from lattebot.rapid.export import parse_program
    from lattebot.rapid.lint import lint
    from lattebot.rapid.program import TASKS, schedule

    tr = job()
    g = tr.gripper.copy()
    g[-125:-40, 0] = 0.0  # the left still holds; it opens 0 -> 25 mm 0.16 s before the end
    g[-40:, 0] = 0.025
    Trajectory(tr.t, tr.q, tr.qd, tr.qdd, g).to_csv(tmp_path / "t.csv")
    summary, total = {}, {}
    for mode in ("plan", "rated"):
        assert main(["rapid", "--trajectory", str(tmp_path / "t.csv"), "--out", str(tmp_path / mode),
                     "--gripper-wait", mode]) == 0
        summary[mode] = json.loads(capsys.readouterr().out)
        program, used = parse_program({t: (tmp_path / mode / f"{t}.mod").read_text() for t in TASKS})
        assert lint(program, used) == []
        total[mode] = schedule(program).total
    assert total["plan"] == pytest.approx(tr.duration, abs=1e-3)
    # a SmartGripper opens those 5 mm (from the 20 mm it closed from) in 0.2 s: 0.044 s more than the plan gives
    assert total["rated"] == pytest.approx(tr.duration + 0.045, abs=1e-3)
    assert summary["rated"]["program_time_s"] == pytest.approx(total["rated"], abs=1e-3)
    assert summary["plan"]["warnings"] and "WaitTime 0.045;" in (tmp_path / "rated" / "T_ROB_L.mod").read_text()
