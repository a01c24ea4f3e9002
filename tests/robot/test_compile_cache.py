"""The IK gives the same bits whether numba has just compiled it or loaded it from its cache.

``fastmath`` let a fresh compile and a cache load round differently, so the first brew after an
install differed from every later one (cycle 48.76 vs 46.88 s). A campaign episode must be
reproducible alone with ``lattebot brew --scenario``, whatever the cache held.

The IK's first compile takes most of a minute, so it is paid once: this process hashes the IK's
answers, having compiled the kernels or loaded them from the package's cache; one subprocess then
does the other (loads the cache this process wrote, or compiles afresh into an empty cache).
"""

from __future__ import annotations

import os
import subprocess
import sys

_SCRIPT = """
import hashlib, numpy as np
from lattebot.robot import _search, yumi
arm = yumi.arm("left")
rng = np.random.default_rng(3)
h = hashlib.sha256()
for _ in range(20):
    T = arm.fk(rng.uniform(arm.lower, arm.upper))
    for q in arm.ik_solutions(T, 0.3).q:
        h.update(np.ascontiguousarray(q).tobytes())
stats = _search.solve.stats
print(h.hexdigest(), "compiled" if stats.cache_misses else "loaded" if stats.cache_hits else "neither")
"""


def _here() -> tuple[str, str]:
    """(hash, how the kernel came) in this process, by the same script."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_SCRIPT, "<ik bits>", "exec"), {})  # noqa: S102 - our own script, run here as in the subprocess
    digest, how = out.getvalue().split()
    return digest, how


def test_a_fresh_compile_and_a_cache_load_give_the_same_ik_bits(tmp_path):
    here, how = _here()
    assert how in ("compiled", "loaded"), "numba kept no cache statistics, so nothing was compared"
    env = dict(os.environ)
    if how == "loaded":  # the other side: a compile into an empty cache
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    run = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, check=True)
    there, how_there = run.stdout.split()
    assert how_there == ("compiled" if how == "loaded" else "loaded"), (how, how_there)
    assert len(here) == 64 and here == there
