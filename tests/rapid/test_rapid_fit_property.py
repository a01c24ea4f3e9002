"""Property: for any smooth two-arm path, the exported program round-trips, stays within the stated
tolerance of the plan and keeps its time."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lattebot.motion.trajectory import Trajectory
from lattebot.rapid.build import Tolerance, build_program
from lattebot.rapid.export import parse_program
from lattebot.rapid.lint import lint
from lattebot.rapid.program import TASKS, LoadData, module_text, schedule
from lattebot.rapid.roundtrip import deviation, replay_trajectory, round_trip
from lattebot.robot import yumi

LOADS = {"left": LoadData(0.2, (0.0, 0.0, 40.0)), "right": LoadData(0.2, (0.0, 0.0, 40.0))}


def _path(amp: np.ndarray, freq: float, duration: float, left_only: bool) -> Trajectory:
    home = np.concatenate([yumi.HOME["left"], yumi.HOME["right"]])
    lo = np.concatenate([yumi.arm(s).lower for s in ("left", "right")])
    hi = np.concatenate([yumi.arm(s).upper for s in ("left", "right")])
    amp = np.minimum(amp, np.minimum(home - lo, hi - home) - 0.02)  # inside the joint limits
    t = np.arange(int(round(duration * 250)) + 1) / 250.0
    s = t / t[-1]
    window = np.sin(np.pi * s) ** 2  # at rest at both ends
    q = home + window[:, None] * amp[None, :] * np.sin(2 * np.pi * freq * t)[:, None]
    if left_only:
        q[:, 7:] = home[7:]
    qd = np.gradient(q, t, axis=0)
    return Trajectory(t, q, qd, np.gradient(qd, t, axis=0), np.full((len(t), 2), 0.02))


@settings(max_examples=6, deadline=None)
@given(st.lists(st.floats(0.05, 0.3), min_size=14, max_size=14), st.floats(0.2, 1.5), st.floats(1.0, 2.0),
       st.booleans(), st.sampled_from([0.0003, 0.0007, 0.002]))
def test_any_smooth_path_round_trips_within_tolerance_and_time(amp, freq, duration, left_only, tcp_tol):
    plan = _path(np.array(amp), freq, duration, left_only)
    tol = Tolerance(tcp=tcp_tol)
    program, _ = build_program(plan, LOADS, 20.0, tol)
    parsed, used = parse_program({t: module_text(program.tasks[t]) for t in TASKS})
    assert lint(parsed, used) == []
    assert round_trip(parsed, plan).ok
    dev = deviation(replay_trajectory(parsed), plan)
    assert dev.tcp <= tol.tcp + 1e-7 and dev.joint <= tol.joint + np.deg2rad(0.5e-4) + 1e-9
    assert abs(schedule(parsed).total - plan.duration) <= 0.02 * plan.duration
    n_sync = module_text(parsed.tasks["T_ROB_L"]).count("SyncMoveOn")
    assert n_sync == (0 if left_only else 1)
