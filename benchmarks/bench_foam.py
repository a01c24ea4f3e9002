"""Benchmark: simulate a full heart at 256 x 256 and report sim seconds / wall seconds.

Target (issue 14): at least 5x faster than real time on the 2-core dev machine.
Run: ``.venv/bin/python benchmarks/bench_foam.py [--grid N] [--repeat K] [--threads T ...]``.

Each repeat runs every thread count in turn (default: 1 and all cores), back to back, so a
shared, busy machine slows them alike and the speed-up between them is measured in the same
run; the result's bits are checked to be the same for every thread count.  The first run of
a fresh checkout also compiles the numba kernels (cached afterwards); that one-off cost is
reported separately and excluded from the ratio.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from lattebot.latte import foam, patterns


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=None,
                    help=f"thread counts to compare (default: 1 and {numba.config.NUMBA_NUM_THREADS})")
    ap.add_argument("--pattern", default="heart", choices=sorted(patterns.PATTERNS))
    ap.add_argument("--default-heart", action="store_true",
                    help="the CLI's default heart (10.5 s) instead of the ~15 s heart")
    args = ap.parse_args()
    threads = args.threads or sorted({1, numba.config.NUMBA_NUM_THREADS})
    if args.pattern == "heart" and not args.default_heart:
        # a "full heart, about 15 s of pour": canvas at 10 ml/s, a 4 s blob (14.3 s, 166 ml)
        program = patterns.heart(patterns.HeartParams(base=patterns.BaseParams(flow=10.0), blob_time=4.0))
    else:
        program = patterns.pattern_program(args.pattern)
    t0 = time.perf_counter()
    for t in threads:
        foam.SurfaceSim(n=32, threads=t).run(program)  # JIT warm-up (compiles or loads the numba cache)
    warm = time.perf_counter() - t0
    walls: dict[int, list[float]] = {t: [] for t in threads}
    results = {}
    for _ in range(args.repeat):
        for t in threads:
            t0 = time.perf_counter()
            res = foam.SurfaceSim(n=args.grid, threads=t).run(program)
            walls[t].append(time.perf_counter() - t0)
            results[t] = res.foam
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    same = all(np.array_equal(results[threads[0]], results[t]) for t in threads)
    print(f"pattern {args.pattern}: {program.duration:.2f} s of pour, {res.milk_poured_ml:.0f} ml, grid {args.grid}x{args.grid}")
    print(f"warm-up (JIT compile/cache load, 32x32 runs): {warm:.2f} s; load average {load:.2f} on {os.cpu_count()} CPUs")
    for t in threads:
        best, worst = min(walls[t]), max(walls[t])
        print(f"threads {t}: wall best {best:.2f} s, worst {worst:.2f} s over {args.repeat} runs; "
              f"ratio (sim s / wall s) best {program.duration / best:.2f}x, worst {program.duration / worst:.2f}x")
    if len(threads) > 1:
        base = min(walls[threads[0]])
        for t in threads[1:]:
            print(f"speed-up threads {t} over threads {threads[0]} (best vs best, same run): {base / min(walls[t]):.2f}x")
    print(f"same foam bits for every thread count: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
