"""The complete IK, ik_nearest and path tracking of an earlier commit against this checkout, on the same
poses and paths, interleaved call by call in one process (so that a loaded machine slows both alike).

    git archive 166f9e7 lattebot | tar -x -C /tmp/ik_base      # the earlier commit's package, once
    .venv/bin/python benchmarks/bench_ik_vs_base.py /tmp/ik_base [--poses 1000]

The earlier package is copied next to it as ``lattebot_base`` (imports renamed) and imported beside
this checkout's ``lattebot``; both load the same URDF. For every pose it also checks that both return
the same solutions (to 1e-9 rad) and whether each finds the configuration the pose came from.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from _bench_util import sample_q, wrap_to_pi
from bench_ik_nearest import smooth_path


def load_base(base: Path):  # type: ignore[no-untyped-def]
    """The earlier checkout's package as ``lattebot_base`` (a renamed copy under base/.renamed)."""
    dest = base / ".renamed"
    if not (dest / "lattebot_base").exists():
        shutil.copytree(base / "lattebot", dest / "lattebot_base")
        for f in (dest / "lattebot_base").rglob("*.py"):
            f.write_text(re.sub(r"\blattebot(\.|\b(?= import))", r"lattebot_base\1", f.read_text()))
    sys.path.insert(0, str(dest))
    from lattebot_base.robot import yumi as base_yumi

    return base_yumi


def found(Q: np.ndarray, q: np.ndarray) -> bool:
    return len(Q) > 0 and bool((np.abs(wrap_to_pi(Q - q)).max(axis=1) < 1e-6).any())


def _timed_ik(arm, T: np.ndarray, psi: float) -> tuple[np.ndarray, float]:  # type: ignore[no-untyped-def]
    """arm.ik(T, psi) and its wall time (s)."""
    t0 = time.perf_counter()
    Q = arm.ik(T, psi)
    return Q, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("base", type=Path, help="a directory holding the earlier commit's lattebot/ (git archive)")
    ap.add_argument("--poses", type=int, default=1000)
    args = ap.parse_args()
    base_yumi = load_base(args.base)
    from lattebot.robot import yumi

    N = args.poses
    for side in ["right", "left"]:
        A, B = base_yumi.arm(side), yumi.arm(side)
        rng = np.random.default_rng([42, 0 if side == "right" else 1])
        q = sample_q(B, N, rng)
        T, psi = B.fk(q), B.sew_angle(q)
        for i in range(3):
            A.ik(T[i], psi[i]), B.ik(T[i], psi[i])
        ta, tb = np.empty(N), np.empty(N)
        same = missed_a = missed_b = 0
        for i in range(N):
            # alternate which goes first: in a fixed order the first call of each pair ran about 2x
            # slower, even with the same code on both sides (bench_ik_vs_base.py against a copy of itself)
            if i % 2:
                (Qa, ta[i]), (Qb, tb[i]) = _timed_ik(A, T[i], psi[i]), _timed_ik(B, T[i], psi[i])
            else:
                (Qb, tb[i]), (Qa, ta[i]) = _timed_ik(B, T[i], psi[i]), _timed_ik(A, T[i], psi[i])
            same += len(Qa) == len(Qb) and (len(Qa) == 0 or float(np.abs(Qa - Qb).max()) < 1e-9)
            missed_a += not found(Qa, q[i])
            missed_b += not found(Qb, q[i])
        print(f"{side} ik: old median {np.median(ta) * 1e3:.3f} ms, new {np.median(tb) * 1e3:.3f} ms, old/new "
              f"{np.median(ta) / np.median(tb):.2f}x (p90 {np.percentile(ta, 90) * 1e3:.2f} / "
              f"{np.percentile(tb, 90) * 1e3:.2f} ms); same solutions {same}/{N}; missed {missed_a} / {missed_b}")
        paths = [smooth_path(B, 1000, rng) for _ in range(2)]
        for hold in (False, True):
            ta_l, tb_l = [], []
            for qp in paths:
                Tp, ps = B.fk(qp), B.sew_angle(qp)
                sa = sb = qp[0].copy()
                for Ti, p in zip(Tp, ps):
                    kw = dict(psi=float(p)) if hold else dict(max_jump=1.0)
                    t0 = time.perf_counter()
                    try:
                        sa = A.ik_nearest(Ti, sa, **kw)
                    except Exception:
                        pass
                    t1 = time.perf_counter()
                    try:
                        sb = B.ik_nearest(Ti, sb, **kw)
                    except Exception:
                        pass
                    t2 = time.perf_counter()
                    ta_l.append(t1 - t0)
                    tb_l.append(t2 - t1)
            print(f"{side} ik_nearest{' psi held' if hold else ''}: old median {np.median(ta_l) * 1e6:.1f} us, new "
                  f"{np.median(tb_l) * 1e6:.1f} us, old/new {np.median(ta_l) / np.median(tb_l):.2f}x")
        # a whole path holding the arm angle: the old per-sample loop against ik_track (one call)
        Tp, ps = B.fk(paths[0]), B.sew_angle(paths[0])
        t_loop, t_track, identical = [], [], True
        for _ in range(5):
            t0 = time.perf_counter()
            s, loop = paths[0][0].copy(), []
            for Ti, p in zip(Tp, ps):
                s = A.ik_nearest(Ti, s, psi=float(p))
                loop.append(s)
            t1 = time.perf_counter()
            tracked = B.ik_track(Tp, paths[0][0], ps)
            t2 = time.perf_counter()
            t_loop.append(t1 - t0)
            t_track.append(t2 - t1)
            identical &= bool(np.array_equal(np.array(loop), tracked))
        print(f"{side} path of {len(Tp)} samples, psi held: old per-sample loop {np.median(t_loop) * 1e3:.2f} ms, "
              f"ik_track {np.median(t_track) * 1e3:.2f} ms, {np.median(t_loop) / np.median(t_track):.2f}x; "
              f"bit-identical answers: {identical}")


if __name__ == "__main__":
    main()
