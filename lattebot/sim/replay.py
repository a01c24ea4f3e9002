"""A brew's workcell without the brew: the scenario's props, the vessels' loads as the grippers hold
them, and an open-loop replay of a joint trajectory (such as an exported RAPID program's).

Frames: table frame for the workcell, as in :mod:`lattebot.sim.brew`; loads in the TCP frame (mm).
"""

from __future__ import annotations

import numpy as np

from lattebot.motion.trajectory import Trajectory
from lattebot.sim.run import RunConfig, execute
from lattebot.sim.scene import COFFEE_DENSITY, MILK_DENSITY, SceneConfig, Workcell
from lattebot.task.scenario import Placement, Scenario


def workcell_for(scenario: Scenario, visual_meshes: str = "coarse") -> Workcell:
    """The workcell a brew of ``scenario`` starts in: its props where they stand (the cup where the
    faults put it), the pitcher with the brew's milk."""
    from lattebot.sim.brew import MILK_RESERVE_ML

    f = scenario.faults
    cup = Placement(scenario.cup.x + f.cup_offset[0], scenario.cup.y + f.cup_offset[1], scenario.cup.yaw)
    return Workcell.build(SceneConfig(visual_meshes=visual_meshes, cup=cup, pitcher=scenario.pitcher,
                                      machine=scenario.machine, serving=scenario.serving,
                                      pitcher_milk_ml=scenario.milk_ml + MILK_RESERVE_ML))


def held_loads(scenario: Scenario) -> dict[str, tuple[float, tuple[float, float, float]]]:
    """The heaviest load each gripper holds in a brew of ``scenario``: the cup (left) with the
    espresso and all the milk, the pitcher (right) full. Mass (kg) and centre of gravity (mm) in
    the TCP frame of the brew's grips, from the workcell's bodies."""
    import mujoco

    from lattebot.sim.brew import MILK_RESERVE_ML, Grips

    cell = workcell_for(scenario)
    grips = Grips.of(cell)
    m = cell.model
    out = {}
    milk_in_cup = scenario.espresso_ml + scenario.milk_ml
    density = (scenario.espresso_ml * COFFEE_DENSITY + scenario.milk_ml * MILK_DENSITY) / milk_in_cup
    for side, vessel, ml, rho, grip in (("left", "cup", milk_in_cup, density, grips.cup),
                                       ("right", "pitcher", scenario.milk_ml + MILK_RESERVE_ML, MILK_DENSITY,
                                        grips.pitcher)):
        cell.set_liquid(vessel, ml, rho)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, vessel)
        lb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{vessel}_liquid")
        shell, liquid = float(m.body_mass[b]), float(m.body_mass[lb])
        com = (shell * m.body_ipos[b] + liquid * (m.body_pos[lb] + m.body_ipos[lb])) / (shell + liquid)
        inv = np.linalg.inv(grip)
        cog = inv[:3, :3] @ com + inv[:3, 3]
        out[side] = (shell + liquid, tuple(float(v) * 1e3 for v in cog))
    return out


def replay(traj: Trajectory, scenario: Scenario, contact_limit: float = 15.0) -> dict:
    """Execute ``traj`` open loop in the workcell of ``scenario`` (the arms start at its first
    sample); returns whether it completed, its unexpected contacts and where the cup ended."""
    cell = workcell_for(scenario)
    result = execute(cell, traj, RunConfig(contact_limit=contact_limit, hold_after=0.5))
    cup = cell.body_position("cup")
    summary = result.summary()
    return {"completed": result.completed, "stop_reason": result.stop_reason,
            "unexpected_contacts": len(result.contacts),
            "max_unexpected_contact_N": summary["max_unexpected_contact_N"],
            "tracking_max_mrad": summary["tracking_max_mrad"],
            "cup_final_position_m": [round(float(v), 4) for v in cup]}
