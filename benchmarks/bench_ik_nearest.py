"""Per-call time of the local solver ``arm.ik_nearest(T, q_seed)`` along dense paths, against a Pinocchio
damped-least-squares (CLIK) loop on the same paths.

    .venv/bin/python benchmarks/bench_ik_nearest.py [--samples 1000] [--paths 3] [--arms right left]

Each path is a smooth joint-space trajectory q(t) = c + a sin(2 pi f t + phi) inside the limits (c the
middle of the range, a = 35 % of the half range, f in [0.5, 1.5] per joint), sampled densely; its FK poses
are the targets. Every solver is seeded with the true start q, then with its own previous solution (after
a failure, with its last good one). A call succeeds when it returns and the answer's pose error, recomputed
from our FK, is below 1e-10 m and rad.

Pinocchio variants (URDF reduced to the arm's 7 joints; world -> yumi_body handled):
- ``pin CLIK dt=0.1``: the standard Pinocchio inverse-kinematics example (forwardKinematics,
  updateFramePlacement, log6 error, computeFrameJacobian, Jlog6, damped solve with damp 1e-12, integrate
  with dt = 0.1), with the stopping tolerance of ik_nearest (max |error| < 1e-12, then accepted < 1e-10);
- ``pin DLS dt=1``: the same loop with full steps (dt = 1), the fastest form of that loop.
Pinocchio runs on the URDF chain, so with --model abb (the default) the targets come from our ABB chain
and each solver uses its own kinematics (1.4 mm apart); --model urdf makes them identical.

Targets: issue 2, ik_nearest <= 50 us per call; issue 17, <= 10 us, with or without the arm angle held.
Writes benchmarks/results/ik_nearest.json.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Callable

import numpy as np
from tqdm import tqdm

from _bench_util import PinArm, machine_info, pinocchio_arm, pose_errors, stats_us, table, write_json

SUCCESS_TOL = 1e-10
PIN_STOP_TOL = 1e-12


def smooth_path(arm: Any, n: int, rng: np.random.Generator) -> np.ndarray:
    """A smooth (n, 7) joint trajectory well inside the limits."""
    c = 0.5 * (arm.lower + arm.upper)
    a = 0.35 * 0.5 * (arm.upper - arm.lower)
    f = rng.uniform(0.5, 1.5, 7)
    phi = rng.uniform(0, 2 * np.pi, 7)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return c + a * np.sin(2 * np.pi * f * t + phi)


def pin_clik(p: PinArm, T_world: np.ndarray, q0: np.ndarray, dt: float, it_max: int,
             damp: float = 1e-12) -> tuple[np.ndarray, bool, int]:
    """Pinocchio's CLIK example for a frame target; q0 and the result are Pinocchio vectors."""
    import pinocchio as pin

    model, data, fid = p.model, p.data, p.frame_id
    oMdes = pin.SE3(T_world)
    q = q0.copy()
    eye6 = np.eye(6)
    for i in range(it_max):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log6(iMd).vector
        if np.abs(err).max() < PIN_STOP_TOL:
            return q, True, i
        J = pin.computeFrameJacobian(model, data, q, fid)  # LOCAL
        J = -pin.Jlog6(iMd.inverse()) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + damp * eye6, err)
        q = pin.integrate(model, q, v * dt)
    return q, False, it_max


def track(name: str, solve: Callable[[np.ndarray, np.ndarray], np.ndarray], arm: Any, q_path: np.ndarray,
          T_path: np.ndarray) -> dict[str, Any]:
    """Run one solver along one path; solve(T, seed) returns q or raises. ``arm`` is the model whose FK
    verifies the answers: the solver's own kinematics (ours, or the URDF chain for Pinocchio)."""
    n = len(q_path)
    times = np.empty(n)
    ok = np.zeros(n, bool)
    qs = np.full((n, 7), np.nan)
    seed = q_path[0].copy()
    for i in range(n):
        t0 = time.perf_counter()
        try:
            q = solve(T_path[i], seed)
        except Exception:  # noqa: BLE001 - a failure of the solver is a data point here
            times[i] = time.perf_counter() - t0
            continue
        times[i] = time.perf_counter() - t0
        dp, dr = pose_errors(arm.fk(q), T_path[i])
        if max(float(dp), float(dr)) < SUCCESS_TOL:
            ok[i] = True
            qs[i] = q
            seed = q
    good = qs[ok]
    fails = np.nonzero(~ok)[0]
    steps = np.abs(np.diff(good, axis=0)).max(axis=1) if len(good) > 1 else np.zeros(1)
    return {
        "solver": name,
        "times_s": times,
        "success": ok,
        "within_limits": bool(np.all(arm.within_limits(good))) if len(good) else True,
        "max_joint_step_rad": float(steps.max()),
        "max_dev_from_path_rad": float(np.abs(good - q_path[ok]).max()) if len(good) else float("nan"),
        "failures": int(len(fails)),
        "first_failure": int(fails[0]) if len(fails) else None,
        "recovered_after_first_failure": bool(len(fails) and ok[fails[0]:].any()),
    }


def main() -> None:
    """Run the ik_nearest benchmark, print a table and write results/ik_nearest.json."""
    from lattebot.robot import yumi

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=1000, help="samples per path (default 1000)")
    ap.add_argument("--paths", type=int, default=3, help="paths per arm (default 3)")
    ap.add_argument("--arms", nargs="+", default=["right", "left"], choices=["right", "left"])
    ap.add_argument("--model", default="abb", choices=["abb", "urdf"])
    ap.add_argument("--no-pin", action="store_true", help="skip the Pinocchio loops")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    results: list[dict[str, Any]] = []
    for side in args.arms:
        arm = yumi.arm(side, model=args.model)
        pa = pinocchio_arm(side, reduced=True)
        body = np.linalg.inv(pa.body_inv)
        rng = np.random.default_rng([args.seed, 0 if side == "right" else 1])
        paths = [smooth_path(arm, args.samples, rng) for _ in range(args.paths)]
        # warm-up: numba kernels, lazy set-up
        T0 = arm.fk(paths[0][0])
        for _ in range(20):
            arm.ik_nearest(T0, paths[0][0] + 1e-3)

        def ours(T: np.ndarray, seed: np.ndarray, arm: Any = arm) -> np.ndarray:
            return arm.ik_nearest(T, seed, max_jump=1.0)  # refuse branch switches, as a path tracker must

        psi_of = {}  # id of each path's pose array -> that path's arm angles

        def ours_psi(T: np.ndarray, seed: np.ndarray, arm: Any = arm) -> np.ndarray:
            """Holding the path's own arm angle: the recommended way to track a path."""
            return arm.ik_nearest(T, seed, psi=psi_of[T.ctypes.data])

        def make_pin(dt: float, it_max: int, pa: PinArm = pa, body: np.ndarray = body) -> Callable:
            def solve(T: np.ndarray, seed: np.ndarray) -> np.ndarray:
                q, conv, _ = pin_clik(pa, body @ T, pa.full_q(seed), dt, it_max)
                if not conv:
                    raise RuntimeError("CLIK did not converge")
                return q[pa.idx_q]
            return solve

        urdf_arm = yumi.arm(side, model="urdf")
        solvers: list[tuple[str, Callable, Any]] = [("lattebot ik_nearest", ours, arm),
                                                    ("lattebot ik_nearest psi held", ours_psi, arm)]
        if not args.no_pin:
            solvers += [("pin CLIK dt=0.1", make_pin(0.1, 1000), urdf_arm),
                        ("pin DLS dt=1", make_pin(1.0, 100), urdf_arm)]
        max_step = max(float(np.abs(np.diff(qp, axis=0)).max()) for qp in paths)
        poses = [arm.fk(qp) for qp in paths]
        for qp, Tp in zip(paths, poses):
            for T, psi in zip(Tp, arm.sew_angle(qp)):
                psi_of[T.ctypes.data] = float(psi)
        for name, solve, check_arm in solvers:
            runs = [track(name, solve, check_arm, qp, Tp)
                    for qp, Tp in tqdm(list(zip(paths, poses)), desc=f"{side}: {name}", unit="path", file=sys.stderr)]
            times = np.concatenate([r["times_s"] for r in runs])
            success = np.concatenate([r["success"] for r in runs])
            results.append({
                "arm": side, "solver": name, "calls": int(len(times)), "path_max_step_rad": max_step,
                "success_fraction": float(success.mean()),
                "time": stats_us(times),
                "time_successful": stats_us(times[success]),
                "within_limits": all(r["within_limits"] for r in runs),
                "max_joint_step_rad": max(r["max_joint_step_rad"] for r in runs),
                "max_dev_from_path_rad": max(r["max_dev_from_path_rad"] for r in runs),
                "per_path": [{k: r[k] for k in ("failures", "first_failure", "recovered_after_first_failure",
                                                 "max_joint_step_rad", "max_dev_from_path_rad")} for r in runs],
            })

    step = max(r["path_max_step_rad"] for r in results)
    print(f"\n== ik_nearest along dense paths: model={args.model!r}, {args.paths} paths x {args.samples} samples "
          f"per arm (largest joint step between samples {step * 1e3:.1f} mrad) ==")
    rows = []
    for r in results:
        ours = next(x for x in results if x["arm"] == r["arm"] and x["solver"] == "lattebot ik_nearest")
        r["ratio_vs_ours_median"] = r["time"]["median_us"] / ours["time"]["median_us"]
        rows.append((r["arm"], r["solver"], f"{r['time']['median_us']:.1f}", f"{r['time']['p90_us']:.1f}",
                     f"{r['ratio_vs_ours_median']:.1f}x", f"{r['success_fraction'] * 100:.2f} %",
                     "yes" if r["within_limits"] else "NO", f"{r['max_joint_step_rad']:.3f}"))
    print(table(rows, ("arm", "solver", "median us", "p90 us", "time / ours", "success", "in limits",
                       "max step rad")))
    for r in results:
        for k, pp in enumerate(r["per_path"]):
            if pp["failures"]:
                print(f"{r['arm']} {r['solver']}: path {k} fails {pp['failures']} of {args.samples} calls from sample "
                      f"{pp['first_failure']} on ({'recovers later' if pp['recovered_after_first_failure'] else 'never recovers'})")
    print("max step: largest joint change between consecutive solutions (a jump means a branch switch or a\n"
          "singularity); the solutions drift along the self-motion from the path's own q, since no solver here\n"
          "holds the arm angle")
    ok = all(r["time"]["median_us"] <= 50 for r in results if r["solver"] == "lattebot ik_nearest")
    ok17 = all(r["time"]["median_us"] <= 10 for r in results if r["solver"].startswith("lattebot"))
    print(f"\ntarget ik_nearest median <= 50 us per call (issue 2): {'MET' if ok else 'NOT MET'}; "
          f"<= 10 us, arm angle held or not (issue 17): {'MET' if ok17 else 'NOT MET'}")
    path = write_json("ik_nearest.json", {"machine": machine_info(), "args": vars(args), "results": results})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
