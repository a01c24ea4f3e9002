"""Small campaigns for the tests: the cheapest episodes there are."""

from __future__ import annotations

#: Four episodes on a 2 x 2 grid with the pitcher missing: the cup at (0.40, 0.12) m is brewed for
#: real and stops safely when the gripper closes on no pitcher (about 18 s of robot time); the other
#: three places are out of the left arm's reach and refused before anything moves.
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

#: Out-of-reach places only: every episode is a real episode process refused by the brew's check.
UNREACHABLE = """
episodes = {n}
seed = 3
[cup]
position = "grid"
area = [[0.62, 0.62], [-0.40, -0.30]]
grid = [1, {n}]
"""
