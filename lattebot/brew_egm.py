"""``lattebot brew --cell egm``: the same recipe over the network, against a YuMi or ``lattebot
virtual-yumi``.

    lattebot brew --cell egm --virtual                      # starts the virtual YuMi on loopback
    lattebot brew --cell egm --robot 192.168.125.1 --camera http://192.168.125.60:8080/overhead

The recipe (:func:`lattebot.task.brew.run_recipe`) drives an :class:`~lattebot.egm.cell.EgmCell`:
arms and wrist wrenches over EGM, grippers and the espresso machine over RWS, the overhead camera
as a frame source. It plans in a :class:`~lattebot.sim.world.MujocoWorld` built from the scenario
(the computer's model of the cell: collision geometry and the props where the scenario says, never
where the robot's world has them). With ``--virtual``, ``lattebot virtual-yumi --scenario`` is
started as a separate process on ports the OS chooses, stopped at the end, and what only its world
knows (the milk poured and spilled, where the cup truly stood, the executed pour for the latte-art
simulation) is added to the report, as the in-process brew does. The outputs are those of the
in-process brew (report.json, trajectory.csv of the references sent, joint and F/T plots,
latte.png) without the video; report.json has an ``egm`` section (link, timing, the virtual
YuMi's summary).

The robot's clock paces the job: the recipe's planning happens while the arms stand, so the cycle
time over EGM includes it (the in-process brew's clock stands still while it plans).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from lattebot.errors import InputError

DEFAULT_PORTS = (6511, 6512)
#: Real-time priority of the virtual YuMi and the sensor where the host allows it.
AUTO_PRIORITY = 20


def realtime_allowed() -> bool:
    """Whether this process may use SCHED_FIFO (root or CAP_SYS_NICE): tried on this thread and undone."""
    try:
        before = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, before[0], before[1])
        return True
    except (PermissionError, AttributeError, OSError):
        return False


class _Record:
    """The EGM cell's rows as the in-process brew's job log (what the report's writer reads)."""

    def __init__(self, rec: dict[str, np.ndarray]) -> None:
        keep = np.r_[True, np.diff(rec["t"]) > 0]  # a row per robot clock
        self.rec = {k: v[keep] for k, v in rec.items()}
        self.t = self.rec["t"]

    def trajectory(self):  # type: ignore[no-untyped-def]
        """The references sent (rad), speeds and accelerations by finite differences, grippers."""
        from lattebot.motion.trajectory import Trajectory

        t, q = self.rec["t"], self.rec["q_ref"]
        qd = np.gradient(q, t, axis=0) if len(t) > 2 else np.zeros_like(q)
        qdd = np.gradient(qd, t, axis=0) if len(t) > 2 else np.zeros_like(q)
        return Trajectory(t - t[0], q, qd, qdd, np.clip(self.rec["grip"], 0.0, None))

    def arrays(self) -> dict[str, np.ndarray]:
        return {"t": self.t, "q_ref": self.rec["q_ref"], "q": self.rec["q"], "grip": self.rec["grip"],
                "force": self.rec["force"], "torque": self.rec["torque"]}


@dataclasses.dataclass
class _Run:
    """What the report's writer reads from a brew: ``log``, ``executed_pour``."""

    log: _Record
    executed_pour: dict | None


def brew_over_egm(scenario, scenario_path: str | None, out: Path, robot: str | None = None,  # type: ignore[no-untyped-def]
                  virtual: bool = False, camera: str | None = None, bind: str = "127.0.0.1",
                  ports: tuple[int, int] = DEFAULT_PORTS, realtime: int | None | str = "auto", progress: bool = True,
                  latte: bool = True, figures: bool = True, vy_extra: list[str] | None = None) -> dict:
    """One brew over EGM (see the module docstring); the report.json record (with ``files``)."""
    import lattebot.sim  # noqa: F401  (MUJOCO_GL default)
    from lattebot.brew_command import _json_default, _write_outputs, step_progress
    from lattebot.egm.cell import EgmCell, EgmCellConfig
    from lattebot.egm.link import LinkConfig, LinkError
    from lattebot.egm.virtual import VirtualYumiProcess
    from lattebot.sim.brew import scene_config
    from lattebot.sim.scene import Workcell
    from lattebot.sim.world import MujocoWorld
    from lattebot.task.brew import run_recipe
    from lattebot.task.recipe import BrewReport
    from lattebot.task.scenario import Faults, check_reachable
    from lattebot.task.skills import BrewState

    if virtual == (robot is not None):
        raise InputError("--cell egm needs either --virtual (start the virtual YuMi here) or --robot ADDRESS")
    check_reachable(scenario)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    if realtime == "auto":
        realtime = AUTO_PRIORITY if virtual and realtime_allowed() else None
    wall0 = time.perf_counter()
    # The planner's model of the cell: the scenario as written (faults are the robot's world's).
    planning = Workcell.build(scene_config(dataclasses.replace(scenario, faults=Faults())))
    world = MujocoWorld(planning, scenario.cup, scenario.pitcher)
    if virtual:
        vy = VirtualYumiProcess(scenario_path, realtime=realtime, extra=vy_extra, workdir=out / "virtual_yumi")
        # the virtual YuMi starts after the sensor (it needs its ports): a generous wait for it
        config = EgmCellConfig(link=LinkConfig(bind, 0, 0, wait_timeout=120.0, pause_limit=1.0, realtime=realtime))
        start = vy.start
    else:
        vy, start = None, None
        config = EgmCellConfig(link=LinkConfig(bind, *ports, realtime=realtime), rws_url=f"http://{robot}",
                               camera_url=camera or f"http://{robot}:8080/camera/overhead")
    bar, cell, summary = None, None, {}
    try:
        cell = EgmCell(config, start)
        bar, on_step = step_progress(progress, "brewing over EGM")

        rep = BrewReport(pattern=scenario.pattern)
        state = BrewState(scenario, rep, cell.time(), on_step)
        try:
            run_recipe(cell, world, scenario, on_step, state=state)
        except LinkError as exc:  # the robot went away or stopped: nothing more can be commanded
            rep.success, rep.failure = False, f"EGM link: {exc}"
            rep.cycle_time_s = round(cell.time_of(cell.row) - state.t0, 3)
        link = cell.close()
    finally:
        if bar is not None:
            bar.close()
        if vy is not None:
            if cell is None:
                vy.cleanup()  # it never got going: nothing to wait for
            else:
                summary = vy.stop()
    run = _Run(_Record(cell.record()), _executed_pour(vy))
    stop = summary.get("motion_supervision")
    if stop:  # the controller's collision detection ended EGM: say what touched what
        rep.success = False
        rep.failure = (f"{rep.failure}; " if rep.failure else "") + (
            f"the robot's motion supervision stopped the arms: {stop['robot_body']} touched {stop['touched']} "
            f"with {stop['force_n']:.0f} N at robot time {stop['t']:.2f} s")
    truth = summary.get("world", {})
    if truth:
        rep.poured_ml = round(truth["poured_ml"], 2)
        rep.spilled_ml = round(truth["spilled_ml"], 2)
        rep.cup_position_true = truth["cup_position"]
    rec = cell.record()
    np.savez_compressed(out / "egm_record.npz", **rec)
    try:
        files = _write_outputs(run, rep, out, None, progress, None, latte=latte, figures=figures)
    except InputError as exc:  # the executed pour is not one the latte simulation takes
        rep.extra["latte_error"] = str(exc)
        files = _write_outputs(run, rep, out, None, progress, None, latte=False, figures=figures)
    files.insert(-1, "egm_record.npz")
    d = rep.to_dict()
    d["files"] = files
    d["cell"] = "egm (virtual YuMi on loopback)" if virtual else f"egm ({robot})"
    d["software_time_s"] = round(time.perf_counter() - wall0, 2)
    d["egm"] = {"link": link, "realtime_priority": realtime, "virtual_yumi": summary}
    (out / "report.json").write_text(json.dumps(d, indent=2, default=_json_default) + "\n")
    return d


def _executed_pour(vy) -> dict | None:  # type: ignore[no-untyped-def]
    """The virtual world's executed pour (its log's ``pour_*`` arrays), or None."""
    if vy is None or not vy.log.exists():
        return None
    z = np.load(vy.log)
    ex = {k[5:]: z[k] for k in z.files if k.startswith("pour_")}
    if "t" not in ex or len(ex["t"]) < 2:
        return None
    return ex
