"""The parallel surface kernels give the same bits for every thread count and every run."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.latte import foam, patterns


@pytest.mark.parametrize("name", ["heart", "rosetta"])  # one population; many, with film repulsion
def test_same_bits_for_one_thread_and_all(name):
    prog = patterns.pattern_program(name)
    one = foam.SurfaceSim(n=64, threads=1).run(prog)
    many = foam.SurfaceSim(n=64, threads=numba.config.NUMBA_NUM_THREADS).run(prog)
    again = foam.SurfaceSim(n=64).run(prog)
    for a, b in ((one, many), (many, again)):
        assert np.array_equal(a.foam, b.foam)
        assert np.array_equal(a.crema, b.crema)
        assert np.array_equal(a.milk, b.milk)
    assert one.foam_volume_ml > 1.0


def test_thread_count_is_restored_and_checked():
    before = numba.get_num_threads()
    foam.SurfaceSim(n=32, threads=1).run(patterns.pattern_program("heart"))
    assert numba.get_num_threads() == before
    with pytest.raises(InputError, match="threads"):
        foam.SurfaceSim(n=32, threads=0)
