"""The pour's flow control: the poured milk weighed by the right wrist, and the pitcher corrections
that keep the executed flow on the planned one.

Closed on the weighed mass against the pour model (:class:`lattebot.latte.pitcher.Pitcher`):

- :class:`PourWeigher` turns the wrist's vertical force into poured millilitres: the force less what
  the *planned* motion asks of the gripper and of the pitcher's centre of mass (a lift at 1 m/s^2
  would read as 10 % more milk), low-passed and tared at rest in the pour's lead-in.
- :class:`FlowController` estimates how far the pitcher has turned in its friction grip (deg, about
  the jaws' axis) by comparing the weighed flow *rate* with the model's flow for the commanded tilt,
  and corrects for the milk actually left (less milk needs more tilt for the same flow and starts
  pouring later): the model's own count of what it poured, pulled toward the weighing over
  MILK_BLEND_S (the wrist misreads by a few ml while the pitcher lifts and tilts quickly, and a thin
  stream late in the pour changes by 0.5 ml/s per ml of milk: a heart's cut ran 12-18 % above plan).
  Rates, not totals, are compared: milk poured before the estimate converged is not won back by
  distorting the pattern that follows.

All times in seconds, angles in degrees, volumes in ml, accelerations in m/s^2 (table frame, z up).
"""

from __future__ import annotations

import math

import numpy as np

from lattebot.errors import LattebotError
from lattebot.latte.pitcher import Pitcher
from lattebot.robot.geometry import rot, transform
from lattebot.task.pour_plan import PourPlan

#: Time constant of the low-pass filter the pour is weighed through (s).
WEIGH_FILTER_S = 0.3
#: Time constant (s) of each of the three low-pass stages the corrections go through: the wrist's
#: jerk stays small.
CORRECTION_FILTER_S = 0.1
#: The in-hand turn is estimated from the flow rate over windows of FLOW_WINDOW_S, converging with
#: time constant FLOW_ADAPT_S, and only where the plan has poured at least FLOW_ADAPT_MIN_ML_S for
#: two windows, varying less than FLOW_ADAPT_STEADY_ML_S (ml/s): through the weighing's filter and
#: the arm's lag, quick onsets and stops (a heart's cut-through) look like model errors.
FLOW_WINDOW_S = 0.4
FLOW_ADAPT_S = 0.8
FLOW_ADAPT_MIN_ML_S = 3.0
FLOW_ADAPT_STEADY_ML_S = 2.0
#: Bound of each correction (deg).
FLOW_CORRECTION_MAX_DEG = 10.0
#: The milk correction is recomputed every this many samples (the milk changes slowly).
MILK_UPDATE_EVERY = 5
#: Time constant (s) over which the milk left is pulled from the pour model's own count toward the
#: weighing: the wrist reads the poured milk to within 3-5 ml while the pitcher tilts and moves quickly
#: (a heart's lift and cut), and near the end of a pour the flow changes by 0.5 ml/s per ml of milk.
MILK_BLEND_S = 1.0


def turn_about(point: np.ndarray, angle_deg: float) -> np.ndarray:
    """A turn (4, 4) of ``angle_deg`` about the y axis through ``point`` (same frame): in the pitcher's
    frame, its tilt axis through the grip."""
    R = rot(np.array([0.0, 1.0, 0.0]), math.radians(angle_deg))
    return transform(R, point - R @ point)


def planned_vertical_accelerations(plan: PourPlan, grip: np.ndarray, com: np.ndarray,
                                   rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertical accelerations (m/s^2, per plan sample) of the TCP holding the pitcher (``grip``: the
    TCP in the pitcher frame) and of the held pitcher's centre of mass (``com``, pitcher frame, m),
    placed by the planned pitcher poses: what the wrist feels besides the weight."""
    poses = np.array([plan.pitcher_pose(k) for k in range(len(plan.t))])
    com_z = poses[:, 2, :3] @ com + poses[:, 2, 3]
    tcp_z = (poses @ grip)[:, 2, 3]
    dt = 1.0 / rate
    return tuple(np.gradient(np.gradient(z, dt), dt) for z in (tcp_z, com_z))  # type: ignore[return-value]


class ThreeStageLowPass:
    """Three first-order low-pass stages in series (time constant CORRECTION_FILTER_S each): a
    correction that enters a joint command through it has continuous velocity and acceleration."""

    def __init__(self, rate: float, shape: tuple[int, ...] = ()) -> None:
        self.beta = 1.0 / (CORRECTION_FILTER_S * rate)
        self.stages = np.zeros((3,) + shape)

    def update(self, target: float | np.ndarray) -> np.ndarray:
        s, b = self.stages, self.beta
        s[0] += b * (target - s[0])
        s[1] += b * (s[0] - s[1])
        s[2] += b * (s[1] - s[2])
        return s[2].copy()


class PourWeigher:
    """Poured volume (ml) from the wrist's vertical force, one sample at a time.

    ``a_tcp``, ``a_com``: the planned vertical accelerations (:func:`planned_vertical_accelerations`);
    ``gripper_mass`` (kg) hangs on the sensor besides the pitcher; the reading is tared at sample
    ``tare_sample`` (at rest); ``density`` of the milk (kg/m^3); ``gravity`` (m/s^2)."""

    def __init__(self, a_tcp: np.ndarray, a_com: np.ndarray, gripper_mass: float, tare_sample: int,
                 density: float, gravity: float, rate: float) -> None:
        self.a_tcp, self.a_com = a_tcp, a_com
        self.gripper_mass, self.tare_sample = gripper_mass, tare_sample
        self.density, self.gravity = density, gravity
        self.alpha = 1.0 / (WEIGH_FILTER_S * rate)
        self.filtered: float | None = None
        self.tare: float | None = None
        self.weighed = 0.0

    @property
    def tared(self) -> bool:
        return self.tare is not None

    def update(self, k: int, force_z: float) -> float:
        """Take sample ``k``'s vertical force on the flange (N, world z, bias compensated) and return
        the poured volume (ml; 0 until tared)."""
        g = self.gravity
        mass = (-force_z - self.gripper_mass * (g + self.a_tcp[k])) / (g + self.a_com[k])
        self.filtered = mass if self.filtered is None else self.filtered + self.alpha * (mass - self.filtered)
        if k == self.tare_sample:
            self.tare = self.filtered
        if self.tare is not None:
            self.weighed = (self.tare - self.filtered) / (self.density * 1e-6)
        return self.weighed


class FlowController:
    """The pitcher corrections of a pour, from the weighed volume: per sample, :meth:`update` with
    the weighing, then the command, then :meth:`predict` with the commanded tilt."""

    def __init__(self, plan: PourPlan, pitcher: Pitcher, tare_sample: int, rate: float) -> None:
        self.plan, self.pitcher, self.tare_sample = plan, pitcher, tare_sample
        self.dt = 1.0 / rate
        self.alpha = 1.0 / (WEIGH_FILTER_S * rate)
        self.window = int(round(FLOW_WINDOW_S * rate))
        #: The estimated in-hand turn (deg, more tilt than commanded is positive) and the milk's tilt
        #: correction (deg about the lip), before their low-pass filters.
        self.sag = 0.0
        self.milk_corr = 0.0
        self.milk_est = plan.milk_start_ml
        # What the pour model says should have been weighed with the estimate, filtered as the
        # weighing is, so that the two are compared with the same lag.
        self.predicted = 0.0
        self._predicted_filt = 0.0
        # The weighing less the model's count (ml), low-passed over MILK_BLEND_S.
        self._milk_offset: float | None = None
        self._blend = 1.0 / (MILK_BLEND_S * rate)
        self._weighed_hist: list[float] = []
        self._predicted_hist: list[float] = []
        self._sag_s = ThreeStageLowPass(rate)
        self._milk_s = ThreeStageLowPass(rate)

    def update(self, k: int, weighed: float, tared: bool) -> tuple[float, float]:
        """Learn from sample ``k``'s weighed volume (ml); returns the filtered corrections (deg):
        the grip's turn (about the jaws) and the milk's tilt (about the lip)."""
        plan, pitcher = self.plan, self.pitcher
        # Learnt only while the plan pours (the flow says nothing about the tilt below the lip), held
        # otherwise.
        if tared:
            self._predicted_filt = (self.predicted if k == self.tare_sample
                                    else self._predicted_filt + self.alpha * (self.predicted - self._predicted_filt))
            self._weighed_hist.append(weighed)
            self._predicted_hist.append(self._predicted_filt)
            w = self.window
            recent = plan.flow[max(k - 2 * w, 0):k + 1]
            if (len(self._weighed_hist) > w and recent.min() > FLOW_ADAPT_MIN_ML_S
                    and recent.max() - recent.min() < FLOW_ADAPT_STEADY_ML_S):
                rate_err = ((self._weighed_hist[-1] - self._weighed_hist[-1 - w])
                            - (self._predicted_hist[-1] - self._predicted_hist[-1 - w])) / FLOW_WINDOW_S
                tilt_now = float(plan.pitcher_tilt[k])
                gain = max((pitcher.flow(tilt_now + 0.5, self.milk_est) - pitcher.flow(tilt_now - 0.5, self.milk_est)),
                           0.5)
                self.sag = float(np.clip(self.sag + self.dt * rate_err / (gain * FLOW_ADAPT_S),
                                         -FLOW_CORRECTION_MAX_DEG, FLOW_CORRECTION_MAX_DEG))
        if tared and k % MILK_UPDATE_EVERY == 0:
            milk_plan = plan.milk_start_ml - float(plan.poured[k])
            reference = max(float(plan.flow[k]), 5.0)
            try:
                self.milk_corr = (pitcher.tilt_for_flow(reference, self.milk_est)
                                  - pitcher.tilt_for_flow(reference, milk_plan))
            except LattebotError:  # nearly empty: the sag estimate still corrects, the milk's holds
                pass
            self.milk_corr = float(np.clip(self.milk_corr, -FLOW_CORRECTION_MAX_DEG, FLOW_CORRECTION_MAX_DEG))
        # Both are kept to the end: faded out, a sagging pitcher would pour again as it rocks back.
        return float(self._sag_s.update(-self.sag)), float(self._milk_s.update(self.milk_corr))

    def predict(self, tilt_cmd: float, weighed: float, tared: bool) -> None:
        """What the pour model expects to flow at the commanded tilt (deg, as if the grip were rigid)
        turned by the estimated sag, with the milk the wrist weighs (the filter's lag, flow x time
        constant, added back)."""
        flow_pred = self.pitcher.flow(tilt_cmd + self.sag, self.milk_est) if self.milk_est > 0 else 0.0
        self.predicted += flow_pred * self.dt
        if tared:
            # The weighing (its filter's lag, flow x time constant, added back) against the model's
            # count of what it poured; their difference moves slowly, the weighing's errors do not.
            diff = weighed + WEIGH_FILTER_S * flow_pred - self.predicted
            self._milk_offset = diff if self._milk_offset is None else self._milk_offset + self._blend * (
                diff - self._milk_offset)
            self.milk_est = self.plan.milk_start_ml - self.predicted - self._milk_offset
