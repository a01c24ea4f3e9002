"""``lattebot brew`` in the MuJoCo workcell: the episode around the recipe.

The recipe (:mod:`lattebot.task.brew`) talks to a :class:`~lattebot.sim.cell.MujocoCell` and plans
in a :class:`~lattebot.sim.world.MujocoWorld`; it never sees MuJoCo. This module builds the workcell
from the scenario, injects its faults, installs the episode's observers (the whole-job
:class:`JobLog` first, then the espresso machine; the pour's milk transfer on the cell's streams),
runs the recipe and adds to the report what only the simulator knows: where the cup really stood,
how much milk really went into the cup and how much was spilled, the executed pour for the latte-art
simulation, each step's peak contact force (:mod:`lattebot.sim.contact_log`).

Frames: table frame (m) for the workcell, ``yumi_body`` = table + 0.1 m in z for the kinematics
(:mod:`lattebot.robot.frames`).
"""

from __future__ import annotations

from typing import Callable

from lattebot.robot.description import SMART_GRIPPER_MASS
from lattebot.sim.cell import MujocoCell
from lattebot.sim.contact_log import ContactLog
from lattebot.sim.joblog import JobLog  # noqa: F401  (the brew's public log)
from lattebot.sim.milk_transfer import PourPlant, SpillWatch
from lattebot.sim.scene import COFFEE_DENSITY, FULL_PITCHER_KG, GRAVITY, FTConfig, SceneConfig, Workcell
from lattebot.sim.world import MujocoWorld
from lattebot.task import recipe
from lattebot.task.brew import run_recipe
from lattebot.task.recipe import BrewReport, Event
from lattebot.task.scenario import Faults, Placement, Scenario
from lattebot.task.skills import BrewState, StepFailed  # noqa: F401  (re-exported)

#: Where a missing pitcher is put: on the table's back corner, out of the way (table frame, m).
MISSING_PITCHER_AT = (-0.25, -0.55, 0.0)


def inject_faults(cell: Workcell, f: Faults) -> None:
    """The scenario's physical faults, applied to the workcell before anything moves: a slippery cup
    (its friction scaled) and a missing pitcher. (A cup offset is in its placement, an F/T bias in
    the sensor's configuration.)"""
    import mujoco

    m = cell.model
    if f.cup_friction != 1.0:
        cup = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup")
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == cup:
                m.geom_friction[g, 0] *= f.cup_friction
    if f.pitcher_missing:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pitcher_free")
        qa = m.jnt_qposadr[j]
        cell.data.qpos[qa:qa + 3] = MISSING_PITCHER_AT
        mujoco.mj_forward(m, cell.data)


def scene_config(scenario: Scenario, visual_meshes: str = "coarse") -> SceneConfig:
    """The workcell of a scenario: the cup where it truly stands (its placement plus the fault's
    offset), the pitcher filled as the scenario says, the F/T sensors with the
    scenario's bias and noise seed. The in-process brew and ``lattebot virtual-yumi --scenario``
    build the same one."""
    f = scenario.faults
    true_cup = Placement(scenario.cup.x + f.cup_offset[0], scenario.cup.y + f.cup_offset[1], scenario.cup.yaw)
    # A miscalibrated sensor: a constant force bias along the sensor's z, ft_bias times the static
    # reading of the gripper with the full pitcher.
    bias = (0.0, 0.0, float(f.ft_bias) * (SMART_GRIPPER_MASS + FULL_PITCHER_KG) * GRAVITY)
    return SceneConfig(visual_meshes=visual_meshes, cup=true_cup, pitcher=scenario.pitcher, machine=scenario.machine,
                       serving=scenario.serving, pitcher_milk_ml=scenario.pitcher_milk_ml,
                       ft=FTConfig(force_bias=bias, seed=scenario.seed))


class Brew:
    """One brew in the workcell: ``cell`` (the :class:`Workcell`, whose ``observers`` take recorders),
    ``robot`` (the :class:`MujocoCell` the recipe drives), ``world``, ``log``, ``report``;
    :meth:`run` does it all."""

    def __init__(self, scenario: Scenario, video: Callable | None = None, progress: Callable | None = None,
                 visual_meshes: str = "coarse") -> None:
        self.scenario = scenario
        self.config = scene_config(scenario, visual_meshes)
        true_cup = self.config.cup
        self.cell = Workcell.build(self.config)
        inject_faults(self.cell, scenario.faults)
        self.log = JobLog(video=video)
        self.cell.observers.append(self.log)
        self.contacts = ContactLog()
        self.cell.observers.append(self.contacts)
        self.robot = MujocoCell(self.cell, espresso_flow_ml_s=recipe.ESPRESSO_FLOW_ML_S, coffee_density=COFFEE_DENSITY)
        self.robot.install()
        # The planner believes the props are where the scenario put them, until it senses otherwise.
        self.world = MujocoWorld(self.cell, scenario.cup, scenario.pitcher)
        self.pour_plant = PourPlant(self.cell, (self.world.grips.cup, self.world.grips.pitcher), self.robot.rate)
        self.robot.stream_observers.append(self.pour_plant)
        self.spill_watch = SpillWatch(self.cell, self.pour_plant, self.robot.rate)
        self.cell.observers.append(self.spill_watch)
        self.report = BrewReport(pattern=scenario.pattern)
        self.report.cup_position_true = [round(true_cup.x, 5), round(true_cup.y, 5)]
        self.progress = progress
        self.state: BrewState | None = None

    @property
    def executed_pour(self) -> dict | None:
        """The executed pour as the simulator knows it (per sample: the lip's place and height over the
        milk, the flow, the cup's tilt; the totals) with what the recipe measured (weighed, commanded
        tilt, wrist force), or None if no pour ran."""
        ex = self.pour_plant.executed()
        if ex is None:
            return None
        measured = self.state.results.get("pour") if self.state is not None else None
        if measured is not None:
            p = measured.pour
            ex.update(weighed=p.weighed, tilt_cmd=p.tilt_cmd, fz=p.fz, target=p.target, sag=p.sag,
                      milk_corr=p.milk_corr, weighed_ml=p.weighed_ml, planned_ml=p.planned_ml,
                      max_correction_deg=p.max_correction_deg)
        return ex

    def run(self) -> BrewReport:
        self.state = BrewState(self.scenario, self.report, self.robot.time(), self.progress)
        run_recipe(self.robot, self.world, self.scenario, self.progress, state=self.state)
        ex = self.pour_plant.executed()
        if ex is not None:
            self.report.poured_ml = round(ex["poured_ml"], 2)
            self.report.spilled_ml = round(ex["spilled_ml"], 2)
        watch = self.spill_watch
        if watch.first is not None:
            self.report.spilled_ml = round(self.report.spilled_ml + watch.spilled_ml, 2)
            self.report.events.append(Event(round(watch.first[0] - self.state.t0, 3), "warning",
                                            f"{watch.spilled_ml:.1f} ml of milk left the pitcher outside the pour "
                                            f"(tilted {watch.first[1]:.0f} deg): on the table"))
        self._contact_peaks()
        return self.report

    def _contact_peaks(self) -> None:
        """Each step's peak contact force (N, :class:`ContactLog`), the safe stop's after a failure,
        and the job's with what it was between."""
        rep, t0 = self.report, self.state.t0
        for rec in rep.steps:
            rec.peak_contact_force_n = round(self.contacts.peak(t0 + rec.start_s, t0 + rec.end_s)[0], 2)
        if not rep.success and rep.steps:
            stop = self.contacts.peak(t0 + rep.steps[-1].end_s, t0 + rep.cycle_time_s)[0]
            rep.extra["safe_stop_peak_contact_force_n"] = round(stop, 2)
        f, between = self.contacts.peak(t0, t0 + rep.cycle_time_s)
        rep.extra["peak_contact_force_n"] = round(f, 2)
        rep.extra["peak_contact_between"] = between

