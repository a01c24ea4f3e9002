"""The IK gives the same bits whether numba has just compiled it or loaded it from its cache.

``fastmath`` let a fresh compile and a cache load round differently, so the first brew after an
install differed from every later one (cycle 48.76 vs 46.88 s). A campaign episode must be
reproducible alone with ``lattebot brew --scenario``, whatever the cache held.
"""

from __future__ import annotations

import os
import subprocess
import sys

_SCRIPT = """
import hashlib, numpy as np
from lattebot.robot import yumi
arm = yumi.arm("left")
rng = np.random.default_rng(3)
h = hashlib.sha256()
for _ in range(20):
    T = arm.fk(rng.uniform(arm.lower, arm.upper))
    for q in arm.ik_solutions(T, 0.3).q:
        h.update(np.ascontiguousarray(q).tobytes())
print(h.hexdigest())
"""


def test_a_fresh_compile_and_a_cache_load_give_the_same_ik_bits(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    runs = [subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, check=True)
            for _ in range(2)]
    assert any((tmp_path / "numba").rglob("*.nbc")), "the first run wrote no cache, so nothing was compared"
    fresh, cached = (r.stdout.strip() for r in runs)
    assert len(fresh) == 64 and fresh == cached
