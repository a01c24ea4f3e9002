"""Batched complete IK ``arm.ik(T[N], psi[N])`` against N single calls, on the same poses, in one run.

    .venv/bin/python benchmarks/bench_ik_batch.py [--poses 1000] [--rounds 3] [--arms right left]

Random in-limit configurations (model abb), psi their own arm angles. The batch (one call; N >=
ik.PARALLEL_FROM runs the poses on numba's threads, ``NUMBA_NUM_THREADS`` of them) and the N single
calls are timed alternately --rounds times, best of each; the answers are compared bit for bit.
Also times the serial batch kernel (``_search.solve_batch``, no threads) to separate the gain of the
threads from that of the removed per-call overhead. Writes benchmarks/results/ik_batch.json.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from _bench_util import machine_info, sample_q, table, write_json


def _timed(fn) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--arms", nargs="+", default=["right", "left"], choices=["right", "left"])
    args = ap.parse_args()
    import numba

    from lattebot.robot import _pack, _search, ik, yumi

    rows, out = [], {}
    for side in args.arms:
        arm = yumi.arm(side)
        q = sample_q(arm, args.poses, np.random.default_rng([5, 0 if side == "right" else 1]))
        T, psi = arm.fk(q), arm.sew_angle(q)
        arm.ik(T[:16], psi[:16])
        arm.ik(T[0], psi[0])
        poses = np.empty((len(T), _pack.POSE_SIZE))
        _pack.prepare_poses(arm._pack, np.ascontiguousarray(T), psi, poses)

        def serial() -> None:
            _search.solve_batch(arm._pack, arm._grid_pack, poses, ik.NEAR_MISS, ik.NEAR_FOLD, ik.SUBGRID,
                                ik.NEWTON_ITERS, ik.PARTNER_SIGMA, ik.ACCEPT_TOL)

        load0 = open("/proc/loadavg").read().split()[:3]
        tb, ts, tk = [], [], []
        for _ in range(args.rounds):
            tb.append(_timed(lambda: arm.ik(T, psi)))
            ts.append(_timed(lambda: [arm.ik(T[i], psi[i]) for i in range(len(T))]))
            tk.append(_timed(serial))
        load1 = open("/proc/loadavg").read().split()[:3]
        batch = arm.ik(T, psi)
        single = [arm.ik(T[i], psi[i]) for i in range(len(T))]
        same = sum(a.shape == b.shape and np.array_equal(a, b) for a, b in zip(batch, single))
        b, s, k = min(tb), min(ts), min(tk)
        out[side] = {"poses": len(T), "batched_s": b, "single_calls_s": s, "serial_kernel_s": k,
                     "throughput_ratio": s / b, "serial_kernel_ratio": s / k, "bit_identical_poses": same,
                     "threads": numba.get_num_threads(), "load_before": load0, "load_after": load1}
        rows.append((side, str(len(T)), f"{s / len(T) * 1e3:.3f}", f"{k / len(T) * 1e3:.3f}", f"{b / len(T) * 1e3:.3f}",
                     f"{s / k:.2f}x", f"{s / b:.2f}x", f"{same}/{len(T)}", str(numba.get_num_threads())))
        print(f"{side}: load {load0} -> {load1}")
    print(table(rows, ("arm", "N", "single ms/pose", "serial batch ms/pose", "batch ms/pose", "serial gain",
                       "batch gain", "bit-identical", "threads")))
    print(f"cores {os.cpu_count()}")
    path = write_json("ik_batch.json", {"machine": machine_info(), "args": vars(args), "results": out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
