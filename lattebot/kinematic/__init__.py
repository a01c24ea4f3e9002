"""A second robot-cell backend: kinematic, perfect tracking, the pour model as the plant.

    from lattebot.kinematic import KinematicCell, KinematicWorld
    from lattebot.task.brew import run_recipe
    world = KinematicWorld(scenario)
    state = run_recipe(KinematicCell(scenario, world), world, scenario)   # seconds, no MuJoCo

It runs the same recipe as :class:`lattebot.sim.cell.MujocoCell`, so the recipe's logic and failure
paths are tested in seconds (tests/task).
"""

from lattebot.kinematic.cell import KinematicCell, KinematicFaults
from lattebot.kinematic.world import KinematicWorld

__all__ = ["KinematicCell", "KinematicFaults", "KinematicWorld"]
