"""The cafe workcell in MuJoCo: the YuMi generated from its URDF description, smart grippers,
flange force/torque sensors, an overhead RGB-D camera, a table, a cup, a milk pitcher, an espresso
machine and a serving spot; trajectory execution, the grippers, the camera and video; the robot
cell the recipe talks to (:class:`lattebot.sim.cell.MujocoCell`), its planning world
(:class:`lattebot.sim.world.MujocoWorld`) and the brew episode around the recipe (``brew.py``).

    from lattebot.sim import scene, run
    cell = scene.Workcell.build()          # compiles the generated MJCF
    result = run.execute(cell, trajectory)  # 250 Hz setpoints, 1 kHz physics

Offscreen rendering needs an OpenGL backend; MuJoCo reads ``MUJOCO_GL`` when it is first imported,
so this package defaults it to ``egl`` (Mesa's EGL works headless) unless the user set it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
