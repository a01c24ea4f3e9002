"""Off-centre grasp and abnormal-force benchmark on the cup handle (left arm, tool down).

For each displacement of the cup from where the grasp expects it (along the closing axis, and a few
mm along the jaws as well): descend under the force guard, re-centring grasp, lift, weigh. Reports
whether the uneven grip was detected, the offset estimate's error, how centred the handle ended, how
far the cup was dragged, the payload error, and the approach attempts (a finger landing on the handle
past about 2.1 cm). Run from the repository root:
``.venv/bin/python benchmarks/bench_sim_grasp.py [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import lattebot.sim  # noqa: F401  (MUJOCO_GL default)

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _bench_util import machine_info  # noqa: E402

from lattebot.robot import yumi  # noqa: E402
from lattebot.sim import grasp, run, scene  # noqa: E402
from lattebot.sim.cell import MujocoCell
from lattebot.task import grasping, skills

DOWN = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
EXPECTED = scene.SceneConfig().cup
GRASP = np.array([EXPECTED.x + scene.CupGeometry().handle_offset, EXPECTED.y,
                  scene.CupGeometry().handle_height + 0.015])


def _joint_move(q0, q1, speed):
    """A Ruckig joint move at ``speed`` of the limits, grippers at 20 mm."""
    from lattebot.motion.joint_move import move_to_config

    return move_to_config(q0, q1, speed=speed, gripper=np.array([0.02, 0.02]))


def _T(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = DOWN
    T[:3, 3] = np.asarray(p) + [0, 0, scene.TABLE_TOP_Z - 0.1]
    return T


def trial(dx: float, dy: float, noise: float = 0.05, seed: int = 0) -> dict:
    cell = scene.Workcell.build(scene.SceneConfig(visual_meshes="coarse",
                                                  cup=scene.Placement(EXPECTED.x + dx, EXPECTED.y + dy),
                                                  ft=scene.FTConfig(force_noise=noise, seed=seed)))
    q = cell.arm_q()
    sols = yumi.arm("left").ik(_T(GRASP + [0, 0, 0.08]), np.deg2rad(-150), frame="tcp")
    q1 = q.copy()
    q1[:7] = sols[np.argmin(np.abs(sols - q[:7]).max(axis=1))]
    assert run.execute(cell, _joint_move(q, q1, 0.5), start="measured").completed
    grasp.open_gripper(cell, "left", 0.025)
    t0 = time.perf_counter()
    ap = grasping.guarded_approach(MujocoCell(cell), "left", _T(GRASP))
    axis = grasping.closing_axis(MujocoCell(cell), "left")

    def handle_offset() -> float:
        tcp = skills.tcp_pose(MujocoCell(cell), "left")[:3, 3] + [0, 0, 0.1 - scene.TABLE_TOP_Z]
        return float((cell.site_position("cup_handle") - tcp) @ axis)

    out = {"dx_mm": 1e3 * dx, "dy_mm": 1e3 * dy, "noise_N": noise, "attempts": len(ap.attempts),
           "changes": [a.change for a in ap.attempts if a.change],
           "peak_guard_force_N": max(a.peak_force for a in ap.attempts)}
    if not ap.reached:
        return {**out, "reached": False}
    truth = handle_offset()
    cup0 = cell.body_position("cup").copy()
    res = grasping.centred_grasp(MujocoCell(cell), "left", scene.CupGeometry().handle_width)
    dragged = float(np.linalg.norm(cell.body_position("cup")[:2] - cup0[:2]))
    centred = handle_offset()
    T = skills.tcp_pose(MujocoCell(cell), "left")
    T[2, 3] += 0.06
    lift = grasping.move_tcp(MujocoCell(cell), "left", T, 1.0, [0.0, 0.02])
    check = grasping.verify_grasp(MujocoCell(cell), "left", cell.vessel_mass("cup"))
    return {**out, "reached": True, "offset_before_probe_mm": 1e3 * truth,
            "detected_off_centre": res.off_centre, "first_estimate_mm": 1e3 * res.offsets[0] if res.offsets else None,
            "estimate_error_mm": 1e3 * abs(res.offsets[0] - truth) if res.offsets else None,
            "corrections": res.corrections, "centred": res.centred, "final_offset_mm": 1e3 * centred,
            "cup_dragged_mm": 1e3 * dragged, "lifted": lift.completed, "payload_error_pct": 100 * check.relative_error,
            "grasp_ok": check.ok, "wall_s": time.perf_counter() - t0}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    cases = [(0.0, dy) for dy in (-0.026, -0.02, -0.015, -0.01, -0.005, 0.0, 0.005, 0.01, 0.015, 0.02, 0.026)]
    cases += [(dx, dy) for dx in (-0.004, 0.004) for dy in (-0.02, 0.02)]
    rows = [trial(dx, dy) for dx, dy in cases]
    rows += [trial(0.0, dy, noise=0.2, seed=s) for s, dy in enumerate((-0.02, 0.02))]
    for r in rows:
        print(json.dumps(r), flush=True)
    ok = [r for r in rows if r.get("reached")]
    summary = {
        "cases": len(rows), "reached": len(ok),
        "detected_when_off_by_more_than_3mm": sum(r["detected_off_centre"] for r in ok if abs(r["offset_before_probe_mm"]) > 3),
        "off_by_more_than_3mm": sum(abs(r["offset_before_probe_mm"]) > 3 for r in ok),
        "max_estimate_error_mm": max(r["estimate_error_mm"] for r in ok),
        "max_final_offset_mm": max(abs(r["final_offset_mm"]) for r in ok),
        "max_cup_dragged_mm": max(r["cup_dragged_mm"] for r in ok),
        "max_abs_payload_error_pct": max(abs(r["payload_error_pct"]) for r in ok),
        "all_grasps_ok": all(r["grasp_ok"] for r in ok),
    }
    print("summary", json.dumps(summary))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": machine_info(), "summary": summary, "trials": rows}, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
