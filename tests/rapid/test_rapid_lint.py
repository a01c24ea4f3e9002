"""The exporter on a small two-arm job: structure, grammar, and each lint rule broken once."""

from __future__ import annotations

import re

import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.rapid.build import build_program
from lattebot.rapid.export import parse_program
from lattebot.rapid.grammar import parse_module
from lattebot.rapid.lint import lint
from lattebot.rapid.program import TASKS, LoadData, Move, module_text, schedule
from lattebot.rapid.roundtrip import deviation, replay_trajectory, round_trip
from rapid_job import job

LOADS = {"left": LoadData(0.2, (0.0, 0.0, 40.0)), "right": LoadData(0.3, (0.0, 10.0, 50.0))}


@pytest.fixture(scope="module")
def texts() -> dict[str, str]:
    program, _ = build_program(job(), LOADS, 20.0)
    return {t: module_text(program.tasks[t]) for t in TASKS}


def _lint(texts: dict[str, str]) -> list[str]:
    program, used = parse_program(texts)
    return lint(program, used)


def test_the_exported_job_parses_lints_round_trips_and_keeps_the_plans_time(texts):
    plan = job()
    program, used = parse_program(texts)
    assert lint(program, used) == []
    rt = round_trip(program, plan)
    assert rt.ok and rt.max_tcp_m < 1e-5
    dev = deviation(replay_trajectory(program), plan)
    assert dev.tcp <= 0.0007 + 1e-7 and dev.joint <= np.deg2rad(0.17 + 1e-4)
    assert abs(schedule(program).total - plan.duration) / plan.duration < 0.02


def test_both_arms_moving_together_is_one_sync_block_and_one_arm_alone_waits(texts):
    L, R = texts["T_ROB_L"], texts["T_ROB_R"]
    for text in (L, R):
        assert text.count("SyncMoveOn") == 1 and text.count("SyncMoveOff") == 1
        assert "WaitSyncTask" in text and 'PERS tasks tl_yumi{2} := [["T_ROB_L"],["T_ROB_R"]];' in text
    ids = [re.findall(r"\\ID:=(\d+)", t) for t in (L, R)]
    assert ids[0] == ids[1] and len(ids[0]) > 1
    assert re.findall(r"Wait\w*Task (\w+)", L) == re.findall(r"Wait\w*Task (\w+)", R)
    assert "g_GripIn \\holdForce:=20 \\NoWait;" in L and "GripLoad ldCup;" in L and "GripLoad load0;" in L
    assert "g_GripIn" not in R
    # a stop is fine, a target in between flies by
    assert ", fine, tSmartGripper;" in L and ", z0, tSmartGripper;" in L


def test_every_move_is_a_jointtarget_with_unused_axes_9e9(texts):
    for task, text in texts.items():
        tp, _ = parse_module(text, task)
        moves = [i for i in tp.body if isinstance(i, Move)]
        assert moves and all(m.extax[1:] == (9e9,) * 5 for m in moves)
        assert all(m.duration and m.duration > 0 for m in moves[1:])


def test_a_syntax_error_names_its_line():
    with pytest.raises(InputError, match=r"T_ROB_L.mod:3:"):
        parse_module("MODULE M\n    PERS tasks t{1} := [[\"T_ROB_L\"]];\n    MoveL p10, v100, z1, tool0;\n", "T_ROB_L",
                     source="T_ROB_L.mod")


def test_keywords_are_case_insensitive_as_in_rapid(texts):
    tp, _ = parse_module(texts["T_ROB_L"].replace("MoveAbsJ", "moveabsj").replace("WaitTime", "WAITTIME"), "T_ROB_L")
    assert any(isinstance(i, Move) for i in tp.body)


def _break(texts, task, old, new, count=1):  # type: ignore[no-untyped-def]
    assert old in texts[task], old
    return {**texts, task: texts[task].replace(old, new, count)}


def test_lint_rule_same_task_list(texts):
    bad = _break(texts, "T_ROB_R", '[["T_ROB_L"],["T_ROB_R"]]', '[["T_ROB_R"],["T_ROB_L"]]')
    assert any("task list" in p for p in _lint(bad))


def test_lint_rule_same_syncidents(texts):
    bad = _break(texts, "T_ROB_R", "VAR syncident start_1;", "VAR syncident begin_1;")
    assert any("syncidents" in p for p in _lint(bad))


def test_lint_rule_same_sync_sequence(texts):
    first = re.search(r"WaitSyncTask (wait_\d+)", texts["T_ROB_R"]).group(1)
    bad = _break(texts, "T_ROB_R", f"WaitSyncTask {first}, tl_yumi;", "")
    assert any("sync sequences differ" in p for p in _lint(bad))


def test_lint_rule_same_number_of_moves_per_sync_block(texts):
    line = next(ln for ln in texts["T_ROB_R"].splitlines() if "\\ID:=" in ln)
    bad = _break(texts, "T_ROB_R", line + "\n", "")
    assert any("has" in p and "moves" in p for p in _lint(bad))


def test_lint_rule_same_id_sequence(texts):
    ident = re.search(r"\\ID:=(\d+)", texts["T_ROB_R"].split("SyncMoveOn")[1]).group(1)
    bad = _break(texts, "T_ROB_R", f"\\ID:={ident} ", f"\\ID:={int(ident) + 5} ")
    assert any("\\ID sequences differ" in p for p in _lint(bad))


def test_lint_rule_no_id_outside_a_sync_block(texts):
    after = texts["T_ROB_L"].split("SyncMoveOff")[1]
    line = next(ln for ln in after.splitlines() if "MoveAbsJ" in ln)
    bad = _break(texts, "T_ROB_L", line, line.replace(" \\NoEOffs", " \\ID:=999 \\NoEOffs"))
    assert any("outside a sync block" in p for p in _lint(bad))


def test_lint_rule_targets_within_joint_limits(texts):
    line = next(ln for ln in texts["T_ROB_L"].splitlines() if "MoveAbsJ [[" in ln and "\\T" in ln)
    rax1 = re.search(r"\[\[([-\d.]+),", line).group(1)
    bad = _break(texts, "T_ROB_L", line, line.replace(f"[[{rax1},", "[[170.0,", 1))
    assert any("outside" in p and "yumi_joint_1_l" in p for p in _lint(bad))


def test_lint_rule_unused_external_axes_are_9e9(texts):
    line = next(ln for ln in texts["T_ROB_R"].splitlines() if "MoveAbsJ [[" in ln and "\\T" in ln)
    bad = _break(texts, "T_ROB_R", line, line.replace(",9E9,9E9,9E9,9E9,9E9]", ",0,9E9,9E9,9E9,9E9]", 1))
    assert any("9E9" in p for p in _lint(bad))


def test_a_load_schedule_switches_the_load_before_the_move_under_way_and_load0_at_the_release():
    plan = job()
    cup, full = LoadData(0.2, (0.0, 0.0, 40.0)), LoadData(0.3, (0.0, 0.0, 45.0))
    # the left grips at 2.3 s, lifts from 2.6 s; its load grows at 2.7 s (during the lift)
    program, _ = build_program(plan, {"left": [(0.0, "ldCup", cup), (2.7, "ldCupFull", full)],
                                      "right": LOADS["right"]}, 20.0)
    text = module_text(program.tasks["T_ROB_L"])
    lines = [ln.strip() for ln in text.splitlines()]
    grip = lines.index("g_GripIn \\holdForce:=20 \\NoWait;")
    assert lines[grip + 1] == "GripLoad ldCup;"
    switch = lines.index("GripLoad ldCupFull;")
    assert switch > grip and lines[switch + 1].startswith("MoveAbsJ")  # before the lift, which is under way at 2.7 s
    release = lines.index("g_MoveTo 25 \\NoWait;")
    assert lines[release + 1] == "GripLoad load0;" and release > switch
    assert "TASK PERS loaddata ldCupFull := [0.3,[0,0,45],[1,0,0,0],0,0,0];" in text
    parsed, used = parse_program({t: module_text(program.tasks[t]) for t in TASKS})
    assert lint(parsed, used) == []


def test_a_payload_over_half_a_kilo_is_refused(tmp_path):
    from lattebot.rapid.export import export

    with pytest.raises(InputError, match="0.5"):
        export(job(), tmp_path / "r", {"left": LoadData(0.6, (0.0, 0.0, 40.0))}, 20.0)
    assert not (tmp_path / "r").exists()


def test_lint_rule_positive_t(texts):
    line = next(ln for ln in texts["T_ROB_L"].splitlines() if "\\T:=" in ln)
    t = re.search(r"\\T:=([\d.]+)", line).group(1)
    bad = _break(texts, "T_ROB_L", line, line.replace(f"\\T:={t},", "\\T:=0,"))
    assert any("positive \\T" in p for p in _lint(bad))


def test_lint_rule_gripper_positions_and_forces(texts):
    bad = _break(texts, "T_ROB_L", "g_GripIn \\holdForce:=20", "g_GripIn \\holdForce:=35")
    assert any("hold force" in p for p in _lint(bad))
    bad = _break(texts, "T_ROB_L", "g_MoveTo 25 \\NoWait;", "g_MoveTo 40 \\NoWait;")
    assert any("0-25 mm" in p for p in _lint(bad))


def test_lint_rule_declared_loads_and_tool(texts):
    bad = _break(texts, "T_ROB_L", "GripLoad ldCup;", "GripLoad ldMug;")
    assert any("not a declared loaddata" in p for p in _lint(bad))
    line = next(ln for ln in texts["T_ROB_R"].splitlines() if "MoveAbsJ" in ln)
    bad = _break(texts, "T_ROB_R", line, line.replace("tSmartGripper;", "tool0;"))
    assert any("undeclared tools" in p for p in _lint(bad))


def test_lint_rule_sync_points_inside_a_block_and_unbalanced_blocks(texts):
    bad = _break(texts, "T_ROB_L", "SyncMoveOff off_3;", "")
    problems = _lint(bad)
    assert any("never switched off" in p for p in problems)
