"""The milk that moves from the held pitcher into the held cup during a pour: the plant of the pour.

MuJoCo does not simulate liquids; the workcell's vessels carry their contents as mass
(:meth:`Workcell.set_liquid`). During a pour, milk leaves the *simulated* pitcher by the pour model
(:class:`lattebot.latte.pitcher.Pitcher`) at the pitcher's real (simulated) tilt, its stream lands
where the stream model says, in the cup's surface or outside it (spilled), and the two vessels'
masses follow every few samples. What the robot's sensors read comes from these masses; what the
latte-art simulation sees is the lip's real place over the cup's real surface (:class:`PourSample`).

Positions in metres (the pour frame: the cup's surface centre, turned by the station's ``frame_yaw``),
angles in degrees, volumes in ml, flows in ml/s.
"""

from __future__ import annotations

import math

import numpy as np

from lattebot.latte.pitcher import Pitcher
from lattebot.latte.transfer import PourSample, transfer_step  # noqa: F401
from lattebot.sim.scene import COFFEE_DENSITY, MILK_DENSITY, Workcell
from lattebot.task.pour_plan import PourPlan, lip_local, rot_z

#: The vessels' masses are updated every this many samples (a mass update recomputes the model).
MASS_UPDATE_EVERY = 5


class MilkTransfer:
    """The pour's liquid ledger in the workcell: :meth:`step` after each physics step.

    ``grips``: (cup, pitcher) TCP poses in the vessels' body frames (4, 4), to measure how far the
    vessels turned in the fingers."""

    def __init__(self, cell: Workcell, plan: PourPlan, grips: tuple[np.ndarray, np.ndarray], rate: float) -> None:
        import mujoco

        self.cell, self.plan = cell, plan
        self.grips = grips
        self.dt = 1.0 / rate
        self.milk_ml = cell.liquid_ml["pitcher"]  # the plant's truth from here on
        self.cup_ml = cell.liquid_ml["cup"]
        self.spilled_ml = 0.0
        m = cell.model
        self._bid = {v: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, v) for v in ("cup", "pitcher")}
        self._tcp = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"tcp_{s}") for s in ("l", "r")]
        self._lip = lip_local(plan.pitcher)
        self._level0 = float(plan.level[0])
        self._frame = rot_z(plan.station.frame_yaw)

    def step(self, k: int, last: bool = False) -> PourSample:
        """Move sample ``k``'s milk (``last``: the pour's final sample, when the masses are updated)."""
        d = self.cell.data
        R_tcp = [d.site_xmat[s].reshape(3, 3) for s in self._tcp]
        sample, vol, into_cup = transfer_step(
            self.plan.pitcher, self.plan.cup, d.xmat[self._bid["pitcher"]].reshape(3, 3), d.xpos[self._bid["pitcher"]],
            d.xmat[self._bid["cup"]].reshape(3, 3), d.xpos[self._bid["cup"]], R_tcp, self.grips, self.milk_ml,
            self.cup_ml, self._lip, self._level0, self._frame, self.dt)
        if into_cup:
            self.cup_ml += vol
        else:
            self.spilled_ml += vol
        self.milk_ml -= vol
        if k % MASS_UPDATE_EVERY == 0 or last:
            self.cell.set_liquid("pitcher", max(self.milk_ml, 0.0), MILK_DENSITY)
            self.cell.set_liquid("cup", min(self.cup_ml, self.plan.cup.brim_ml), COFFEE_DENSITY)
        return sample


class PourPlant:
    """The milk transfer as an observer of the cell's streams (:attr:`MujocoCell.stream_observers`),
    installed when the episode starts. A stream whose context is a :class:`PourPlan` is a pour: its
    k-th setpoint moves sample k's milk (:class:`MilkTransfer`, started at the first setpoint).
    :attr:`record` is what the simulator knows of the executed pour (per sample, table and pour
    frames as :class:`PourSample`): the latte-art simulation's input, never the recipe's."""

    FIELDS = ("t", "x", "y", "height", "flow", "cup_tilt", "cup_in_hand", "pitcher_in_hand")

    def __init__(self, cell: Workcell, grips: tuple[np.ndarray, np.ndarray], rate: float) -> None:
        self.cell, self.grips, self.rate = cell, grips, rate
        self.transfer: MilkTransfer | None = None
        self.record: dict | None = None
        #: Whether a pour stream is under way (its first setpoint seen, its last not yet).
        self.pouring = False

    def __call__(self, context: object, k: int, last: bool) -> None:
        if not isinstance(context, PourPlan):
            return
        if self.transfer is None or self.transfer.plan is not context:
            self.transfer = MilkTransfer(self.cell, context, self.grips, self.rate)
            self.record = {f: [] for f in self.FIELDS}
        self.pouring = not last
        s = self.transfer.step(k, last=last)
        for f, v in zip(self.FIELDS, (k * (1.0 / self.rate), s.x, s.y, s.height, s.flow, s.cup_tilt, s.cup_in_hand,
                                      s.pitcher_in_hand)):
            self.record[f].append(v)

    def executed(self) -> dict | None:
        """The executed pour as arrays, with ``poured_ml``, ``spilled_ml`` and ``cup_ml`` (the plant's
        totals), or None if no pour ran."""
        if self.record is None or self.transfer is None:
            return None
        out: dict = {k: np.asarray(v) for k, v in self.record.items()}
        out.update(poured_ml=float(np.sum(out["flow"]) * (1.0 / self.rate)), spilled_ml=self.transfer.spilled_ml,
                   cup_ml=self.transfer.cup_ml)
        return out


class SpillWatch:
    """Milk that leaves the pitcher outside a pour, a workcell observer: the pour plant moves the
    milk during a pour stream; at every other period a pitcher tilted past the pour model's onset of
    flow for the milk it holds pours it onto the table (a move that tipped it, a knocked pitcher).
    ``spilled_ml`` is the total, ``first`` (time s, tilt deg) when it began; None if never."""

    #: Below this tilt (deg) no fill of the pitcher flows: the per-period check ends there.
    QUICK_TILT_DEG = 20.0

    def __init__(self, cell: Workcell, plant: PourPlant, rate: float) -> None:
        import mujoco

        self.cell, self.plant, self.dt = cell, plant, 1.0 / rate
        self.pitcher = Pitcher()
        self._bid = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_BODY, "pitcher")
        self._cos_quick = math.cos(math.radians(self.QUICK_TILT_DEG))
        self.spilled_ml = 0.0
        self.first: tuple[float, float] | None = None

    def __call__(self, servo) -> None:  # type: ignore[no-untyped-def]
        if self.plant.pouring:
            return
        cos_tilt = float(self.cell.data.xmat[self._bid][8])
        milk = self.cell.liquid_ml["pitcher"]
        if cos_tilt > self._cos_quick or milk <= 0.0:
            return
        tilt = math.degrees(math.acos(max(-1.0, cos_tilt)))
        vol = min(self.pitcher.flow(tilt, milk) * self.dt, milk)
        if vol <= 0.0:
            return
        if self.first is None:
            self.first = (float(self.cell.data.time), tilt)
        self.spilled_ml += vol
        self.cell.set_liquid("pitcher", milk - vol, MILK_DENSITY)
