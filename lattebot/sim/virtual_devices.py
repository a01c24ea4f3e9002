"""The virtual YuMi's devices beside the arms, each run once per controller cycle.

- :class:`SmartGrippers`: both SmartGrippers as the RAPID loop of each arm task drives them
  (:mod:`.virtual_rws`): ``lb_grip_cmd`` 1 ``g_MoveTo`` (``lb_grip_arg`` mm between the fingers),
  2 ``g_GripIn`` (``lb_grip_arg`` N), 3 ``g_JogIn`` (close until stopped), 4 ``g_Stop``; the
  fingers' target moves at ``lb_grip_spd`` (mm/s between the fingers, ``g_SetMaxSpd``);
  ``lb_grip_ack`` follows when the fingers have stopped (1, 2: at least 40 ms, at most 2 s; 3, 4 at
  once); ``lb_grip_pos`` (mm) and ``lb_grip_force`` (N) are measured.
- :class:`EspressoIO`: the workcell's espresso machine wired to the controller's I/O signals
  (``lb_espresso_ml``, ``lb_espresso_start``, ``lb_espresso_done``).
- :class:`WorldPour`: the milk leaving the pitcher whenever the physics tilts it, into the cup or
  onto the table (:func:`lattebot.latte.transfer.transfer_step`, the same pour model as the
  in-process brew), knowing nothing of the recipe's plan; what it records is the executed pour.
"""

from __future__ import annotations

import math

import numpy as np

from lattebot.latte.pitcher import Cup, Pitcher
from lattebot.latte.transfer import transfer_step
from lattebot.motion.trajectory import SIDES
from lattebot.sim.cell import EspressoMachine
from lattebot.sim.run import SQUEEZE_TARGET
from lattebot.sim.scene import COFFEE_DENSITY, MILK_DENSITY, Workcell
from lattebot.sim.virtual_rws import TASKS, RapidVariables
from lattebot.task.pour_plan import lip_local, rot_z


class SmartGrippers:
    """See the module docstring; :meth:`cycle` returns both fingers' targets (m, below 0 squeezes)."""

    SETTLE_S, TIMEOUT_S, STILL = 0.04, 2.0, 1e-3  # s, s, m/s

    def __init__(self, cell: Workcell, variables: RapidVariables, rate: float = 250.0) -> None:
        self.cell, self.vars, self.dt = cell, variables, 1.0 / rate
        self.targets = cell.data.ctrl[cell.finger_actuators[:, 0]].copy()
        self.goals = self.targets.copy()
        self.speed = np.full(2, 0.025)  # m/s per finger
        self.kind = [0, 0]  # the running command
        self.busy: dict[str, tuple[float, float] | None] = {s: None for s in SIDES}  # (seq, since)
        self.force = float(cell.config.grip_force)
        for i, side in enumerate(SIDES):  # the controller knows where its fingers are from the start
            variables.set(TASKS[side], "lb_grip_pos", round(2e3 * float(cell.gripper_opening()[i]), 3))
            variables.set(TASKS[side], "lb_grip_spd", 50.0)

    def _start(self, i: int, cmd: float, arg: float, spd: float) -> bool:
        """Start a command; whether it is acknowledged at once."""
        c = self.cell
        acts = c.finger_actuators[i]
        self.speed[i] = float(np.clip(spd, 0.1, 50.0)) / 2e3
        self.kind[i] = int(cmd)
        c.model.actuator_forcerange[acts] = [-self.force, self.force]
        if cmd == 2:
            f = float(np.clip(arg, 0.0, self.force))
            c.model.actuator_forcerange[acts] = [-f, f]
            self.goals[i] = SQUEEZE_TARGET
        elif cmd == 3:
            f = float(np.clip(arg, 0.0, self.force)) or self.force
            c.model.actuator_forcerange[acts] = [-f, f]
            self.goals[i] = SQUEEZE_TARGET
            return True
        elif cmd == 4:
            self.goals[i] = self.targets[i] = float(c.gripper_opening()[i])
            return True
        else:
            self.goals[i] = float(np.clip(arg, 0.0, 50.0)) / 2e3
        return False

    def cycle(self, t: float) -> np.ndarray:
        c, v = self.cell, self.vars
        opening = c.gripper_opening()
        speed = np.abs(c.data.qvel[c.finger_dofadr]).max(axis=1)
        for i, side in enumerate(SIDES):
            task = TASKS[side]
            v.set(task, "lb_grip_pos", round(2e3 * float(opening[i]), 3))
            v.set(task, "lb_grip_force", round(float(-c.data.actuator_force[c.finger_actuators[i]].mean()), 3))
            seq = v.get(task, "lb_grip_seq")
            if self.busy[side] is None and seq != v.get(task, "lb_grip_ack"):
                at_once = self._start(i, v.get(task, "lb_grip_cmd"), v.get(task, "lb_grip_arg"),
                                      v.get(task, "lb_grip_spd"))
                if at_once:
                    v.set(task, "lb_grip_ack", seq)
                else:
                    self.busy[side] = (seq, t)
            elif self.busy[side] is not None:
                seq0, since = self.busy[side]
                # g_MoveTo is done when its target is reached and the fingers stopped; g_GripIn when
                # they stopped (on the object, or closed)
                moving = self.kind[i] == 1 and abs(self.targets[i] - self.goals[i]) > 1e-9
                if t - since >= self.TIMEOUT_S or (t - since >= self.SETTLE_S and speed[i] < self.STILL and not moving):
                    v.set(task, "lb_grip_ack", seq0)
                    self.busy[side] = None
            step = self.speed[i] * self.dt
            self.targets[i] += float(np.clip(self.goals[i] - self.targets[i], -step, step))
        return self.targets.copy()


class EspressoIO:
    """The workcell's espresso machine (:class:`lattebot.sim.cell.EspressoMachine`, a servo observer)
    started by ``lb_espresso_start`` rising to 1 with the dose ``lb_espresso_ml``; it sets
    ``lb_espresso_done`` when it has dispensed it."""

    def __init__(self, cell: Workcell, variables: RapidVariables, flow_ml_s: float) -> None:
        self.machine = EspressoMachine(cell, flow_ml_s, COFFEE_DENSITY)
        cell.observers.append(self.machine)
        self.vars = variables
        self.start_was = 0.0
        self.shots = 0

    def cycle(self, t: float) -> None:
        start = self.vars.signal("lb_espresso_start")
        if start >= 0.5 > self.start_was:
            self.machine.pull_shot(float(self.vars.signal("lb_espresso_ml")))
            self.vars.set_signal("lb_espresso_done", 0.0)
            self.shots += 1
        self.start_was = start
        if self.shots and self.machine.shot_done():
            self.vars.set_signal("lb_espresso_done", 1.0)


class WorldPour:
    """Milk moves whenever the pitcher is tilted past ``TILT_DEG``; the executed pour is recorded
    from the first such tilt until the tilt has stayed below it for ``END_S`` s (one recorded pour
    per job; milk a later tip pours is counted in ``after_ml`` and the totals, not recorded). The
    vessels' masses follow every ``MASS_EVERY`` cycles; ``record`` holds the executed pour per cycle,
    contiguous (as :class:`lattebot.sim.milk_transfer.PourPlant` records it)."""

    TILT_DEG, MASS_EVERY, END_S = 20.0, 5, 2.0
    FIELDS = ("t", "x", "y", "height", "flow", "cup_tilt", "cup_in_hand", "pitcher_in_hand")

    def __init__(self, cell: Workcell, grips: tuple[np.ndarray, np.ndarray], frame_yaw: float, rate: float = 250.0) -> None:
        import mujoco

        m = cell.model
        self.cell, self.grips, self.dt = cell, grips, 1.0 / rate
        self.frame = rot_z(frame_yaw)
        self.pitcher = Pitcher()
        self._bid = {v: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, v) for v in ("cup", "pitcher")}
        self._tcp = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"tcp_{s}") for s in ("l", "r")]
        self._lip = lip_local(self.pitcher)
        self.record: dict | None = None
        self.milk_ml = self.cup_ml = self.spilled_ml = 0.0
        self.k = 0
        self.t0 = 0.0
        self.below = 0
        self.finished = False
        #: Milk (ml) that left the pitcher after the recorded pour ended (a later tip).
        self.after_ml = 0.0

    def cycle(self, t: float) -> None:
        d = self.cell.data
        Rp = d.xmat[self._bid["pitcher"]].reshape(3, 3)
        tilt = math.degrees(math.acos(float(np.clip(Rp[2, 2], -1, 1))))
        if self.finished:  # after the pour, a tipped pitcher still pours (onto the table, most likely)
            if tilt >= self.TILT_DEG:
                self.after_ml += self._transfer(Rp)[1]
                if self.k % self.MASS_EVERY == 0:
                    self._masses()
            return
        if self.record is None and tilt < self.TILT_DEG:
            return
        self.below = self.below + 1 if tilt < self.TILT_DEG else 0
        if self.below * self.dt > self.END_S:  # the pour is over: the record ends where the tilt fell
            for v in self.record.values():
                del v[-(self.below - 1):]
            self._masses()
            self.finished = True
            return
        if self.record is None:
            self.milk_ml, self.cup_ml = self.cell.liquid_ml["pitcher"], self.cell.liquid_ml["cup"]
            c = Cup()
            self.cup = Cup(c.bottom_radius, c.rim_radius, c.depth, float(self.cup_ml))
            self.level0 = float(self.cup.level_at(self.cup_ml))
            self.record = {f: [] for f in self.FIELDS}
            self.t0 = t
        s, _ = self._transfer(Rp)
        if self.k % self.MASS_EVERY == 0:
            self._masses()
        for f, v in zip(self.FIELDS, (t - self.t0, s.x, s.y, s.height, s.flow, s.cup_tilt, s.cup_in_hand,
                                      s.pitcher_in_hand)):
            self.record[f].append(v)

    def _transfer(self, Rp: np.ndarray):  # type: ignore[no-untyped-def]
        """One cycle's milk moved (into the cup or onto the table): the sample and the volume (ml)."""
        d = self.cell.data
        R_tcp = [d.site_xmat[s].reshape(3, 3) for s in self._tcp]
        s, vol, into = transfer_step(self.pitcher, self.cup, Rp, d.xpos[self._bid["pitcher"]],
                                     d.xmat[self._bid["cup"]].reshape(3, 3), d.xpos[self._bid["cup"]], R_tcp,
                                     self.grips, self.milk_ml, self.cup_ml, self._lip, self.level0, self.frame, self.dt)
        if into:
            self.cup_ml += vol
        else:
            self.spilled_ml += vol
        self.milk_ml -= vol
        self.k += 1
        return s, vol

    def _masses(self) -> None:
        self.cell.set_liquid("pitcher", max(self.milk_ml, 0.0), MILK_DENSITY)
        self.cell.set_liquid("cup", min(self.cup_ml, self.cup.brim_ml), COFFEE_DENSITY)

    def executed(self) -> dict | None:
        """The executed pour as arrays with ``poured_ml``, ``spilled_ml``, ``cup_ml``; None if none."""
        if self.record is None:
            return None
        out: dict = {k: np.asarray(v) for k, v in self.record.items()}
        out.update(poured_ml=float(np.sum(out["flow"]) * self.dt) + self.after_ml, spilled_ml=self.spilled_ml,
                   cup_ml=self.cup_ml, after_pour_ml=self.after_ml)
        return out
