"""The default brew's RAPID program: written by the brew, parses, lints, round-trips, stays within the
tolerance and the plan's time, and replays in the MuJoCo workcell without contact."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lattebot.motion.trajectory import Trajectory
from lattebot.rapid.export import parse_program
from lattebot.rapid.lint import lint
from lattebot.rapid.program import TASKS, schedule
from lattebot.rapid.roundtrip import deviation, replay_checks, replay_trajectory, round_trip
from lattebot.rapid_command import replay_check
from lattebot.task.scenario import load_scenario


@pytest.fixture(scope="module")
def brewed(default_brew):  # type: ignore[no-untyped-def]
    report, out = default_brew  # the session's one default brew (tests/conftest.py)
    assert report["success"], report.get("failure")
    texts = {t: (out / "rapid" / f"{t}.mod").read_text() for t in TASKS}
    return out, report, texts


def test_the_brew_writes_both_modules_and_reports_them(brewed):
    out, report, _ = brewed
    assert report["rapid"]["written"] and {"rapid/T_ROB_L.mod", "rapid/T_ROB_R.mod"} <= set(report["files"])
    assert json.loads((out / "report.json").read_text())["rapid"]["written"]


def test_the_brews_program_parses_lints_round_trips_and_keeps_time_and_tolerance(brewed):
    out, _, texts = brewed
    plan = Trajectory.from_csv(out / "trajectory.csv")
    program, used = parse_program(texts)
    assert lint(program, used) == []
    rt = round_trip(program, plan)
    assert rt.ok and rt.max_tcp_m < 2e-6
    dev = deviation(replay_trajectory(program), plan)
    assert dev.tcp <= 0.0007 + 1e-7 and dev.joint <= np.deg2rad(0.17 + 0.5e-4) + 1e-9
    assert abs(schedule(program).total - plan.duration) <= 0.02 * plan.duration
    assert "EGM" in texts["T_ROB_R"] and texts["T_ROB_L"].count("SyncMoveOn") >= 1
    # the loads follow the vessels: empty cup, with the espresso, with the milk; the pitcher poured
    order = [ln.strip() for ln in texts["T_ROB_L"].splitlines() if ln.strip().startswith("GripLoad")]
    assert order == ["GripLoad load0;", "GripLoad ldCup;", "GripLoad ldCupEspresso;", "GripLoad ldCupLatte;",
                     "GripLoad load0;"]
    order = [ln.strip() for ln in texts["T_ROB_R"].splitlines() if ln.strip().startswith("GripLoad")]
    assert order == ["GripLoad load0;", "GripLoad ldPitcher;", "GripLoad ldPitcherPoured;", "GripLoad load0;"]


def test_the_brews_program_replays_in_the_workcell_without_contact(brewed):
    out, _, texts = brewed
    figures = replay_check(out / "rapid", Trajectory.from_csv(out / "trajectory.csv"), load_scenario(None))
    assert figures["ok"], figures
    assert figures["problems"] == [] and figures["workcell"]["completed"]
    assert figures["workcell"]["unexpected_contacts"] == 0
