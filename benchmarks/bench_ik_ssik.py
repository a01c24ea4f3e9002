"""lattebot's IK against ssik 8.2.0 (prebuilt YuMi solvers, BSD-3) on the same poses, in the same run.

    .venv/bin/python benchmarks/bench_ik_ssik.py [--poses 300] [--samples 1000] [--paths 3] [--arms right left]

ssik runs in benchmarks/.venv-ssik (``bash benchmarks/peers/setup_peer.sh ssik`` once) through
benchmarks/peers/ssik_peer.py. Both solve the URDF chain (``model="urdf"``), so the kinematics are
identical.

Frames: ssik solves for ``yumi_link_7_<s>``; our flange (``gripper_<s>_base``) is 7 mm further along
its z axis, turned pi about it. The fixed transform X = link7^-1 flange is read from our own model (and
checked to be the same at every sampled q); ssik gets T_flange X^-1. Every ssik answer is checked with
our FK in the flange frame, every one of ours too, and ssik's own FK of 50 configurations is compared
with ours of yumi_link_7.

(a) The self-motion: ssik's full solve ``solve(T)`` (it samples the self-motion) against
    ``arm.ik_self_motion(T, 64)`` (solutions at 64 arm angles over the circle), on --poses random
    in-limit configurations per arm.
(b) Tracking: ssik's seeded single solution ``solve(T, max_solutions=1, q_seed=previous)`` against
    ``arm.ik_nearest(T, previous)`` (any arm angle) and ``ik_nearest(..., psi=...)`` (arm angle held)
    along the dense paths of bench_ik_nearest.py. Success: pose error below 1e-10 (m, rad); a branch
    switch is a joint step above 0.1 rad between consecutive answers (the paths move at most 15 mrad).
Writes benchmarks/results/ik_ssik.json.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from _bench_util import BENCH_DIR, machine_info, pose_errors, sample_q, stats_us, table, write_json
from bench_ik_nearest import smooth_path

SSIK_PYTHON = BENCH_DIR / ".venv-ssik" / "bin" / "python"
SSIK_SCRIPT = BENCH_DIR / "peers" / "ssik_peer.py"
TOL = 1e-10
JUMP = 0.1


def link7_offset(arm: Any, rng: np.random.Generator) -> np.ndarray:
    """X with T_flange = T_link7 X, checked constant over random configurations."""
    q = sample_q(arm, 20, rng)
    link7 = f"yumi_link_7_{arm.side[0]}"
    X = np.linalg.inv(arm.fk(q, frame=link7)) @ arm.fk(q)
    assert np.abs(X - X[0]).max() < 1e-12, "flange is not rigidly attached to link 7"
    return X[0]


def run_ssik(side: str, poses: np.ndarray, mode: str, q0: np.ndarray | None = None,
             q_check: np.ndarray | None = None) -> dict[str, np.ndarray]:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        np.save(d / "poses.npy", poses)
        cmd = [str(SSIK_PYTHON), str(SSIK_SCRIPT), "--side", side, "--poses", str(d / "poses.npy"),
               "--out", str(d / "out.npz"), "--mode", mode]
        if q0 is not None:
            np.save(d / "q0.npy", q0)
            cmd += ["--q0", str(d / "q0.npy")]
        if q_check is not None:
            np.save(d / "qc.npy", q_check)
            cmd += ["--q-check", str(d / "qc.npy")]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"ssik peer failed:\n{proc.stderr[-3000:]}")
        with np.load(d / "out.npz") as z:
            return {k: z[k] for k in z.files}


def pose_err(arm: Any, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    if len(q) == 0:
        return np.zeros(0)
    dp, dr = pose_errors(arm.fk(q), T)
    return np.maximum(dp, dr)


def self_motion_part(arm: Any, X: np.ndarray, n_poses: int, rng: np.random.Generator, rounds: int = 1) -> dict[str, Any]:
    side = arm.side
    q = sample_q(arm, n_poses, rng)
    T = arm.fk(q)
    peer = run_ssik(side, T @ np.linalg.inv(X), "full", q_check=q[:50])
    # with rounds > 1, ssik's batch and ours alternate and each pose keeps its best time of the rounds
    # (the machine's load moves between the two processes' runs)
    ours_best = np.full(n_poses, np.inf)
    for r in range(1, rounds):
        arm.ik_self_motion(T[0], 64)
        for i in range(n_poses):
            t0 = time.perf_counter()
            arm.ik_self_motion(T[i], 64)
            ours_best[i] = min(ours_best[i], time.perf_counter() - t0)
        again = run_ssik(side, T @ np.linalg.inv(X), "full")
        peer["times"] = np.minimum(peer["times"], again["times"])
    fk_check = float(np.abs(peer["fk_check"] - arm.fk(q[:50], frame=f"yumi_link_7_{side[0]}")).max())
    ends = np.cumsum(peer["counts"])
    peer_err = np.concatenate([pose_err(arm, peer["q"][e - c:e], T[i]) for i, (c, e) in
                               enumerate(zip(peer["counts"], ends))])
    arm.ik_self_motion(T[0], 64)  # warm-up
    times, samples, branches, errs, t_ik, n_ik = [], [], [], [], [], []
    for i in tqdm(range(n_poses), desc=f"{side}: self-motion", file=sys.stderr, mininterval=0.5):
        t0 = time.perf_counter()
        sm = arm.ik_self_motion(T[i], 64)
        times.append(min(time.perf_counter() - t0, ours_best[i]))
        samples.append(len(sm))
        branches.append(sm.n_branches)
        errs.append(float(pose_err(arm, sm.q, T[i]).max(initial=0.0)))
        psi = float(arm.sew_angle(q[i]))
        t0 = time.perf_counter()
        n_ik.append(len(arm.ik(T[i], psi)))
        t_ik.append(time.perf_counter() - t0)
    ours, theirs = stats_us(times), stats_us(peer["times"])
    return {"poses": n_poses, "fk_check_link7_max_abs_diff": fk_check,
            "ssik_full": {"time": theirs, "solutions_mean": float(peer["counts"].mean()),
                          "poses_with_none": int(np.sum(peer["counts"] == 0)),
                          "worst_pose_error_our_fk": float(peer_err.max(initial=0.0)),
                          "fraction_below_1e-10": float(np.mean(peer_err < TOL)) if len(peer_err) else 0.0},
            "ours_self_motion_64": {"time": ours, "samples_mean": float(np.mean(samples)),
                                    "branches_mean": float(np.mean(branches)), "worst_pose_error": max(errs)},
            "ours_ik_one_psi": {"time": stats_us(t_ik), "solutions_mean": float(np.mean(n_ik))},
            "ratio_ssik_over_ours_median": theirs["median_us"] / ours["median_us"]}


def tracking_part(arm: Any, X: np.ndarray, samples: int, n_paths: int, seed: int) -> dict[str, Any]:
    side = arm.side
    rng = np.random.default_rng([seed, 0 if side == "right" else 1])
    paths = [smooth_path(arm, samples, rng) for _ in range(n_paths)]
    out: dict[str, Any] = {}
    runs: dict[str, list[dict[str, np.ndarray]]] = {"ssik seeded": [], "ik_nearest": [], "ik_nearest psi held": []}
    arm.ik_nearest(arm.fk(paths[0][0]), paths[0][0] + 1e-3)
    for qp in paths:
        Tp = arm.fk(qp)
        psis = arm.sew_angle(qp)
        peer = run_ssik(side, Tp @ np.linalg.inv(X), "track", q0=qp[0])
        runs["ssik seeded"].append({"times": peer["times"], "q": peer["q"]})
        for name in ("ik_nearest", "ik_nearest psi held"):
            seed_q = qp[0].copy()
            times = np.empty(len(qp))
            qs = np.full((len(qp), 7), np.nan)
            for i, T in enumerate(Tp):
                t0 = time.perf_counter()
                try:
                    qi = (arm.ik_nearest(T, seed_q, max_jump=1.0) if name == "ik_nearest"
                          else arm.ik_nearest(T, seed_q, psi=float(psis[i])))
                except Exception:  # noqa: BLE001 - a failure is a data point
                    qi = None
                times[i] = time.perf_counter() - t0
                if qi is not None:
                    qs[i] = qi
                    seed_q = qi
            runs[name].append({"times": times, "q": qs})
    for name, rs in runs.items():
        times = np.concatenate([r["times"] for r in rs])
        ok_all, jumps = [], []
        for r, qp in zip(rs, paths):
            good = ~np.isnan(r["q"][:, 0])
            err = np.full(len(qp), np.inf)
            err[good] = pose_err(arm, r["q"][good], arm.fk(qp)[good])
            ok = err < TOL
            ok_all.append(ok)
            qq = r["q"][ok]
            jumps.append(float(np.abs(np.diff(qq, axis=0)).max(initial=0.0)) if len(qq) > 1 else 0.0)
        ok = np.concatenate(ok_all)
        out[name] = {"time": stats_us(times), "success_fraction": float(ok.mean()), "max_joint_step_rad": max(jumps),
                     "branch_switch": max(jumps) > JUMP}
    base = out["ik_nearest"]["time"]["median_us"]
    for name in out:
        out[name]["ratio_over_ik_nearest_median"] = out[name]["time"]["median_us"] / base
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=300, help="random poses per arm for the self-motion part")
    ap.add_argument("--samples", type=int, default=1000, help="samples per tracking path")
    ap.add_argument("--paths", type=int, default=3)
    ap.add_argument("--arms", nargs="+", default=["right", "left"], choices=["right", "left"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=1,
                    help="self-motion: alternate ssik's batch and ours this many times, best time per pose")
    args = ap.parse_args()
    if not SSIK_PYTHON.exists():
        raise SystemExit(f"{SSIK_PYTHON} not found: set the peer up once with  bash benchmarks/peers/setup_peer.sh ssik")
    from lattebot.robot import yumi

    results = {}
    for side in args.arms:
        arm = yumi.arm(side, model="urdf")
        rng = np.random.default_rng([args.seed, 7, 0 if side == "right" else 1])
        X = link7_offset(arm, rng)
        results[side] = {"flange_in_link7": X, "self_motion": self_motion_part(arm, X, args.poses, rng, args.rounds),
                         "tracking": tracking_part(arm, X, args.samples, args.paths, args.seed)}
    rows = []
    for side, r in results.items():
        s = r["self_motion"]
        rows.append((side, "ssik solve(T), full", f"{s['ssik_full']['time']['median_us'] / 1e3:.3f}",
                     f"{s['ssik_full']['time']['p90_us'] / 1e3:.3f}", f"{s['ssik_full']['solutions_mean']:.1f}",
                     f"{s['ssik_full']['worst_pose_error_our_fk']:.1e}", "1"))
        rows.append((side, "ours ik_self_motion(T, 64)", f"{s['ours_self_motion_64']['time']['median_us'] / 1e3:.3f}",
                     f"{s['ours_self_motion_64']['time']['p90_us'] / 1e3:.3f}",
                     f"{s['ours_self_motion_64']['samples_mean']:.1f}",
                     f"{s['ours_self_motion_64']['worst_pose_error']:.1e}",
                     f"{1 / s['ratio_ssik_over_ours_median']:.2f}"))
        rows.append((side, "ours ik(T, psi), one arm angle", f"{s['ours_ik_one_psi']['time']['median_us'] / 1e3:.3f}",
                     f"{s['ours_ik_one_psi']['time']['p90_us'] / 1e3:.3f}", f"{s['ours_ik_one_psi']['solutions_mean']:.1f}",
                     "", f"{s['ours_ik_one_psi']['time']['median_us'] / s['ssik_full']['time']['median_us']:.2f}"))
    print(f"\n== Self-motion vs ssik's full solve ({args.poses} random poses per arm, model='urdf') ==")
    print(table(rows, ("arm", "solver", "median ms", "p90 ms", "solutions", "worst pose err", "time / ssik")))
    rows = []
    for side, r in results.items():
        for name, x in r["tracking"].items():
            rows.append((side, name, f"{x['time']['median_us']:.1f}", f"{x['time']['p90_us']:.1f}",
                         f"{x['ratio_over_ik_nearest_median']:.2f}", f"{x['success_fraction'] * 100:.2f} %",
                         f"{x['max_joint_step_rad']:.3f}"))
    print(f"\n== Tracking, {args.paths} paths x {args.samples} samples per arm (success: pose error < 1e-10) ==")
    print(table(rows, ("arm", "solver", "median us", "p90 us", "time / ik_nearest", "success", "max step rad")))
    for side, r in results.items():
        print(f"frame check ({side}): ssik FK of yumi_link_7 vs ours max |diff| "
              f"{r['self_motion']['fk_check_link7_max_abs_diff']:.1e}")
    path = write_json("ik_ssik.json", {"machine": machine_info(), "args": vars(args), "results": results})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
