"""Simulation benchmarks: real-time factor, tracking, F/T accuracy, cup localisation, render cost.

Run from the repository root: ``.venv/bin/python benchmarks/bench_sim.py [--placements 50] [--json PATH]``.
Prints one line per figure; with ``--json`` also writes them (with the machine's load) to PATH.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import lattebot.sim  # noqa: F401  (MUJOCO_GL default)

import mujoco
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _bench_util import machine_info  # noqa: E402

from lattebot.robot import yumi  # noqa: E402
from lattebot.sim import grasp, perception, render, run, scene  # noqa: E402
from lattebot.sim.cell import MujocoCell
from lattebot.task import grasping, skills


def _joint_move(q0, q1, speed):
    """A Ruckig joint move at ``speed`` of the limits, grippers at 20 mm."""
    from lattebot.motion.joint_move import move_to_config

    return move_to_config(q0, q1, speed=speed, gripper=np.array([0.02, 0.02]))


def far_moves(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    arms = [yumi.arm(s) for s in ("left", "right")]
    lo = np.concatenate([a.lower for a in arms]) * 0.8
    hi = np.concatenate([a.upper for a in arms]) * 0.8
    return [rng.uniform(lo, hi) for _ in range(n)]


def bench_realtime(cell: scene.Workcell) -> dict:
    """Physics alone (mj_step with the servo targets fixed) and the full executor (ID feedforward,
    interpolation, F/T, contact checks), both on the full workcell, arms moving at full speed."""
    cell.reset()
    q = scene.ready_qpos14()
    trajs = []
    for q1 in far_moves(4):
        trajs.append(_joint_move(q, q1, 1.0))
        q = q1
    sim_t = wall = 0.0
    rms, contact = [], []
    for tr in trajs:
        t0 = time.perf_counter()
        r = run.execute(cell, tr, run.RunConfig(stop_on_contact=False, hold_after=0.0))
        wall += time.perf_counter() - t0
        sim_t += r.t[-1] - r.t[0]
        rms.append(r.tracking_rms)
        contact.append(float(r.contact_force.max()))
    m, d = cell.model, cell.data
    n = 5000
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    raw = n * m.opt.timestep / (time.perf_counter() - t0)
    return {"executor_realtime_factor": sim_t / wall, "physics_only_realtime_factor": raw,
            "random_move_tracking_rms_mrad": [1e3 * x for x in rms],
            "random_move_max_unexpected_contact_N": contact, "timestep_s": float(m.opt.timestep)}


def bench_tracking(cell: scene.Workcell) -> dict:
    cell.reset()
    q1 = scene.ready_qpos14()
    q1[7:] = np.deg2rad([40, -60, -100, 10, 60, 20, 90])
    q1[:7] = np.deg2rad([-40, -60, 100, 10, -60, 20, -90])
    r = run.execute(cell, _joint_move(scene.ready_qpos14(), q1, 1.0))
    return {"full_speed_quintic_tracking_rms_mrad": 1e3 * r.tracking_rms,
            "full_speed_quintic_tracking_max_mrad": 1e3 * r.tracking_max, "stable": r.stable}


def bench_ft() -> dict:
    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    R = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])

    def T(p):
        M = np.eye(4)
        M[:3, :3] = R
        M[:3, 3] = np.asarray(p) - [0, 0, 0.1]
        return M

    h = cell.site_position("pitcher_handle")
    q = cell.arm_q()
    q1 = q.copy()
    q1[7:] = yumi.arm("right").ik_nearest(T(h + [0, 0, 0.08]), q[7:], frame="tcp")
    run.execute(cell, _joint_move(q, q1, 0.5), start="measured")
    grasping.move_tcp(MujocoCell(cell), "right", T(h), 1.0, [0.02, 0.02])
    grasp.close_gripper(cell, "right")
    grasping.move_tcp(MujocoCell(cell), "right", T(h + [0, 0, 0.06]), 1.0, [0.02, 0.0])
    m = skills.payload_kg(MujocoCell(cell), "right", duration=0.2)
    return {"held_pitcher_true_g": 1e3 * cell.vessel_mass("pitcher"), "held_pitcher_measured_g": 1e3 * m,
            "held_pitcher_error_percent": 100 * (m - cell.vessel_mass("pitcher")) / cell.vessel_mass("pitcher"),
            "ft_force_noise_N": cell.config.ft.force_noise}


def bench_perception(n: int) -> dict:
    ok, why = render.rendering_available()
    if not ok:
        return {"skipped": why}
    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    rng = np.random.default_rng(2024)
    errs = []
    t0 = time.perf_counter()
    with render.Camera(cell, "overhead", 640, 480) as cam:
        for _ in range(n):
            cell.place("cup", perception.random_cup_placement(rng, cell))
            det = perception.locate_cup_in_cell(cell, cam)
            errs.append(float(np.hypot(*(det.position[:2] - cell.body_position("cup")[:2]))))
    el = (time.perf_counter() - t0) / n
    return {"placements": n, "cup_error_mean_mm": 1e3 * float(np.mean(errs)),
            "cup_error_max_mm": 1e3 * float(np.max(errs)), "seconds_per_locate": el}


def bench_render() -> dict:
    ok, why = render.rendering_available()
    if not ok:
        return {"skipped": why}
    out = {}
    for shadows in (True, False):
        cell = scene.Workcell.build(scene.SceneConfig(shadows=shadows))
        with render.Camera(cell, "front", 640, 480, shadows=shadows) as cam:
            cam.rgb()
            t0 = time.perf_counter()
            for _ in range(5):
                cam.rgb()
            out[f"front_640x480_fine_meshes_s_per_frame_shadows_{'on' if shadows else 'off'}"] = (
                time.perf_counter() - t0) / 5
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--placements", type=int, default=50)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse"))
    res = {"machine": machine_info(), "gl": render.rendering_available()[1]}
    for name, fn in (("realtime", lambda: bench_realtime(cell)), ("tracking", lambda: bench_tracking(cell)),
                     ("ft", bench_ft), ("perception", lambda: bench_perception(args.placements)),
                     ("render", bench_render)):
        res[name] = fn()
        print(name, json.dumps(res[name]), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
