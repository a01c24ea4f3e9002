"""The complete IK and ik_nearest of an earlier commit against this one, on the same poses and paths,
interleaved call by call in one process (so that a loaded machine slows both alike).

    git archive cca46ea | tar -x -C /tmp/ik_base     # the earlier commit's lattebot, once
    .venv/bin/python benchmarks/bench_ik_vs_base.py /tmp/ik_base [--poses 1000]

Loads the earlier ``lattebot/robot/_fast.py`` and ``ik.py`` from that checkout on top of this
checkout's kinematics (the chain and frames are unchanged), so only the IK code differs.
"""
import argparse
import importlib.util
import sys
import time
import types

import numpy as np

from bench_ik_nearest import smooth_path
from lattebot.robot import ik as newik
from lattebot.robot.description import load_description

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("base", help="a checkout (git archive) of the earlier commit")
ap.add_argument("--poses", type=int, default=1000)
args = ap.parse_args()
spec = importlib.util.spec_from_file_location("oldfast", f"{args.base}/lattebot/robot/_fast.py")
oldfast = importlib.util.module_from_spec(spec)
spec.loader.exec_module(oldfast)
src = open(f"{args.base}/lattebot/robot/ik.py").read().replace("from lattebot.robot import _fast\n", "")
oldik = types.ModuleType("oldik")
oldik.__dict__["_fast"] = oldfast
exec(compile(src, "old_ik.py", "exec"), oldik.__dict__)
N = args.poses
for side in ["right", "left"]:
    d = load_description().arm(side, "abb")
    A, B = oldik.IKArm(d), newik.IKArm(d)
    rng = np.random.default_rng([42, 0 if side == "right" else 1])
    q = rng.uniform(A.lower, A.upper, (N, 7)); T = A.fk(q); psi = A.sew_angle(q)
    for i in range(3): A.ik(T[i], psi[i]); B.ik(T[i], psi[i])
    ta, tb = np.empty(N), np.empty(N)
    for i in range(N):
        t0 = time.perf_counter(); A.ik(T[i], psi[i]); t1 = time.perf_counter(); B.ik(T[i], psi[i]); t2 = time.perf_counter()
        ta[i], tb[i] = t1 - t0, t2 - t1
    print(f"{side} ik: old median {np.median(ta)*1e3:.3f} ms, new {np.median(tb)*1e3:.3f} ms, old/new {np.median(ta)/np.median(tb):.2f}x (p90 {np.percentile(ta,90)*1e3:.2f} / {np.percentile(tb,90)*1e3:.2f} ms)")
    paths = [smooth_path(A, 1000, rng) for _ in range(2)]
    for hold in (False, True):
        ta, tb = [], []
        for qp in paths:
            Tp = A.fk(qp); ps = A.sew_angle(qp); sa = sb = qp[0].copy()
            for Ti, p in zip(Tp, ps):
                kw = dict(psi=float(p)) if hold else dict(max_jump=1.0)
                t0 = time.perf_counter()
                try: sa = A.ik_nearest(Ti, sa, **kw)
                except Exception: pass
                t1 = time.perf_counter()
                try: sb = B.ik_nearest(Ti, sb, **kw)
                except Exception: pass
                t2 = time.perf_counter(); ta.append(t1 - t0); tb.append(t2 - t1)
        print(f"{side} ik_nearest{' psi held' if hold else ''}: old median {np.median(ta)*1e6:.1f} us, new {np.median(tb)*1e6:.1f} us, old/new {np.median(ta)/np.median(tb):.2f}x")
