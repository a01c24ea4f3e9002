"""Small campaigns for the tests: the cheapest episodes there are."""

from __future__ import annotations

import pytest

#: Four episodes on a 2 x 2 grid with the pitcher missing: the cup at (0.40, 0.12) m is brewed for
#: real and stops safely when the gripper closes on no pitcher (about 18 s of robot time); the other
#: three places are outside the cup's area (out of the left arm's reach) and refused before anything moves.
GRID4 = """
episodes = 4
seed = 7
[cup]
position = "grid"
area = [[0.40, 0.62], [-0.40, 0.12]]
grid = [2, 2]
[faults]
pitcher_missing = 1.0
"""

#: Places outside the cup's area only: every episode is a real episode process refused by the brew's check.
UNREACHABLE = """
episodes = {n}
seed = 3
[cup]
position = "grid"
area = [[0.62, 0.62], [-0.40, -0.30]]
grid = [1, {n}]
"""


@pytest.fixture(scope="session")
def ray_local():  # type: ignore[no-untyped-def]
    """One local Ray instance (2 CPUs) for the whole test run, started only when a test asks; a
    module that needs it imports this fixture (no conftest.py here: tests import the top one by name)."""
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]'); the Ray backend's "
                              "tests need it")
    if not ray.is_initialized():
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()

#: Two episodes: the first refused by the layout rules before any process starts (2 cm from the
#: pitcher), the second brewed for real (the pitcher missing: about 18 s of robot time), so a kill
#: after the first record always finds the second still running.
ONE_QUICK_ONE_SLOW = """
episodes = 2
seed = 3
[cup]
position = "grid"
area = [[0.40, 0.40], [-0.20, 0.12]]
grid = [1, 2]
[faults]
pitcher_missing = 1.0
"""

