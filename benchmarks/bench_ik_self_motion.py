"""What ``arm.ik_self_motion(T, n)`` finds and what it costs, by how often it solves completely.

    .venv/bin/python benchmarks/bench_ik_self_motion.py [--poses 30] [--n 64] [--arms right left] [--seed 3]

For each pose (random in-limit configurations, model abb) the self-motion is sampled by the default
(the walk seeded by pose-only probes, no complete solve: "probes") and with a complete solve at every
full_every-th of n arm angles as well, for full_every = n, 16, 8, 1; full_every = 1 (a complete solve at
every arm angle) is the reference: the table gives the fraction of its samples that each setting
finds, the branches, and the median time. Writes benchmarks/results/ik_self_motion.json.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from tqdm import tqdm

from _bench_util import machine_info, sample_q, stats_us, table, write_json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=30)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--arms", nargs="+", default=["right", "left"], choices=["right", "left"])
    ap.add_argument("--seed", type=int, default=3, help="pose sample (the self-motion's constants were tuned on 3)")
    args = ap.parse_args()
    from lattebot.robot import yumi

    settings = [None, args.n, 16, 8, 1]
    rows, out = [], {}
    for side in args.arms:
        arm = yumi.arm(side)
        T = arm.fk(sample_q(arm, args.poses, np.random.default_rng([args.seed, 0 if side == "right" else 1])))
        arm.ik_self_motion(T[0], args.n)
        res = {s: {"times": [], "found": [], "branches": []} for s in settings}
        print(f"{side}: load {open('/proc/loadavg').read().split()[:3]}", file=sys.stderr)
        for Ti in tqdm(T, desc=side, file=sys.stderr):
            ref = None
            for s in reversed(settings):  # full_every = 1 first: the reference
                t0 = time.perf_counter()
                sm = arm.ik_self_motion(Ti, args.n, full_every=s)
                res[s]["times"].append(time.perf_counter() - t0)
                res[s]["branches"].append(sm.n_branches)
                if ref is None:
                    ref = sm
                hit = 0
                for k in range(args.n):
                    mine = sm.at(k)
                    hit += sum(bool(len(mine)) and np.abs(mine - r).max(axis=1).min() < 1e-6 for r in ref.at(k))
                if len(ref):  # poses without any in-limit solution say nothing about completeness
                    res[s]["found"].append(hit / len(ref))
                res[s].setdefault("hits", []).append(hit)
                res[s].setdefault("ref", []).append(len(ref))
        out[side] = {}
        for s in settings:
            t = stats_us(res[s]["times"])
            pooled = sum(res[s]["hits"]) / max(sum(res[s]["ref"]), 1)
            out[side][str(s)] = {"time": t, "found_fraction_of_full": float(np.mean(res[s]["found"])),
                                 "found_pooled": pooled, "found_min": float(np.min(res[s]["found"])),
                            "branches_mean": float(np.mean(res[s]["branches"]))}
            rows.append((side, "probes" if s is None else str(s), f"{t['median_us'] / 1e3:.2f}", f"{np.mean(res[s]['found']) * 100:.1f} % (pooled {pooled * 100:.1f} %, worst pose {np.min(res[s]['found']) * 100:.0f} %)",
                         f"{np.mean(res[s]['branches']):.1f}"))
    print(f"\n== ik_self_motion(T, {args.n}): {args.poses} random poses per arm ==")
    print(table(rows, ("arm", "full_every", "median ms", "samples found (of full_every=1)", "branches")))
    path = write_json("ik_self_motion.json", {"machine": machine_info(), "args": vars(args), "results": out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
