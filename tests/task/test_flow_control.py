"""The pour's flow control against a synthetic plant: the pour model with a pitcher that has turned
in its grip, weighed by a noisy wrist sensor (no MuJoCo)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lattebot.latte.pitcher import Pitcher
from lattebot.robot.geometry import rot
from lattebot.task.flow_control import FlowController, PourWeigher, turn_about
from lattebot.task.pour_plan import PLAN_RATE, plan_pour, robot_program

G = 9.81
DENSITY = 1030.0
GRIPPER = 0.23  # kg on the sensor besides the pitcher
SHELL = 0.196  # kg, the empty pitcher
TARE = int(0.9 * PLAN_RATE)


@given(st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3), st.floats(-30.0, 30.0))
@settings(max_examples=50, deadline=None)
def test_turn_about_keeps_its_point_and_turns_about_y(point, angle):
    p = np.array(point)
    T = turn_about(p, angle)
    assert np.allclose(T[:3, :3] @ p + T[:3, 3], p, atol=1e-12)
    assert np.allclose(T[:3, :3], rot(np.array([0.0, 1.0, 0.0]), math.radians(angle)), atol=1e-12)


@pytest.fixture(scope="module")
def heart_plan():
    return plan_pour(robot_program("heart"), 260.0, espresso_ml=32.0)


def _pour(plan, sag_true: float, control: bool, noise_n: float = 0.05, seed: int = 0, misread_ml=None):
    """Run the plan on a plant whose pitcher tilts ``sag_true`` deg more than commanded; returns the
    true flow (ml/s) per sample, the controller and the weighed volume per sample. ``misread_ml``
    (per sample): milk the wrist reads as poured that was not (the weighing's error)."""
    pitcher = Pitcher()
    rng = np.random.default_rng(seed)
    n = len(plan.t)
    zeros = np.zeros(n)
    weigher = PourWeigher(zeros, zeros, GRIPPER, TARE, DENSITY, G, PLAN_RATE)
    ctl = FlowController(plan, pitcher, TARE, PLAN_RATE)
    milk = plan.milk_start_ml
    flows, weighed_log = np.zeros(n), np.zeros(n)
    dt = 1.0 / PLAN_RATE
    for k in range(n):
        force_z = -(GRIPPER + SHELL + milk * DENSITY * 1e-6) * G + noise_n * rng.standard_normal()
        if misread_ml is not None:
            force_z += misread_ml[k] * DENSITY * 1e-6 * G
        weighed = weigher.update(k, force_z)
        sag_c, milk_c = ctl.update(k, weighed, weigher.tared) if control else (0.0, 0.0)
        tilt_cmd = max(0.0, plan.pitcher_tilt[k] + sag_c + milk_c)
        ctl.predict(tilt_cmd, weighed, weigher.tared)
        flows[k] = pitcher.flow(tilt_cmd + sag_true, milk) if milk > 0 else 0.0
        milk -= flows[k] * dt
        weighed_log[k] = weighed
    return flows, ctl, weighed_log


def test_the_weigher_reads_the_poured_milk_and_takes_the_planned_lift_out():
    n = int(6 * PLAN_RATE)
    t = np.arange(n) / PLAN_RATE
    # 10 ml/s from 1 s, while the pitcher is lifted 5 cm (smootherstep) from 3 to 3.5 s
    poured = 10.0 * np.clip(t - 1.0, 0.0, None)
    s = np.clip((t - 3.0) / 0.5, 0.0, 1.0)
    z = 0.05 * s**3 * (10 - 15 * s + 6 * s**2)
    acc = np.gradient(np.gradient(z, t), t)
    mass = SHELL + (260.0 - poured) * DENSITY * 1e-6
    force_z = -(GRIPPER * (G + acc) + mass * (G + acc))
    plain = PourWeigher(np.zeros(n), np.zeros(n), GRIPPER, TARE, DENSITY, G, PLAN_RATE)
    comp = PourWeigher(acc, acc, GRIPPER, TARE, DENSITY, G, PLAN_RATE)
    err_plain, err_comp = [], []
    for k in range(n):
        err_plain.append(plain.update(k, float(force_z[k])) - poured[k])
        err_comp.append(comp.update(k, float(force_z[k])) - poured[k])
    lag = 10.0 * 0.3  # ml: a first-order filter lags a ramp by rate x time constant
    assert np.abs(err_comp[int(1.5 * PLAN_RATE):]).max() < lag + 0.5
    # uncompensated, the lift reads as tens of millilitres
    assert np.abs(err_plain).max() > 5 * (lag + 0.5)


@pytest.mark.parametrize("sag_true", [3.0, -3.0])
def test_a_pitcher_that_turned_in_the_grip_is_found_and_the_design_phase_pours_the_plan(heart_plan, sag_true):
    plan = heart_plan
    design = plan.t > 1.0 + 8.0  # the heart's blob and cut, after the canvas
    flows, ctl, weighed = _pour(plan, sag_true=sag_true, control=True)
    # the estimate is the grip's turn, which the brew also uses to put the lip back on its path
    assert ctl.sag == pytest.approx(sag_true, abs=0.5)
    assert np.sqrt(np.mean((flows[design] - plan.flow[design]) ** 2)) < 1.0
    assert np.sum(flows[design]) / PLAN_RATE == pytest.approx(np.sum(plan.flow[design]) / PLAN_RATE, rel=0.05)
    # (the canvas poured before the estimate converged is not won back: rates are compared, not totals)
    assert weighed[-1] == pytest.approx(np.sum(flows) / PLAN_RATE, abs=3.0)


def test_a_rigid_grip_needs_no_correction(heart_plan):
    flows, ctl, weighed = _pour(heart_plan, sag_true=0.0, control=True)
    assert abs(ctl.sag) < 0.5
    assert np.sum(flows) / PLAN_RATE == pytest.approx(heart_plan.poured[-1], rel=0.03)


def test_the_cut_through_pours_its_plan_though_the_weighing_misreads_the_lift(heart_plan, monkeypatch):
    """A heart's lift and cut, where the wrist misread the poured milk by 3-5 ml in a brew (the pitcher
    tilts and moves quickly): the milk left comes from the pour model's own count, pulled toward the
    weighing over MILK_BLEND_S, so the cut's thin stream (where the flow changes by 0.5 ml/s per ml of
    milk) still pours about its plan. Taking the weighing at once (the old estimate), it pours 39 % more."""
    from lattebot.task import flow_control

    plan = heart_plan
    peak = int(np.argmax(plan.flow))
    after = np.arange(len(plan.t)) > peak
    misread = np.where(after & (plan.flow < 8.0), 4.0, 0.0)  # from the blob's end through the lift and cut
    cut = after & (plan.flow > 0.5) & (np.arange(len(plan.t)) > peak + np.argmax(plan.flow[peak:] < 0.1))
    ratio, blended, at_once = {}, flow_control.MILK_BLEND_S, 1.0 / PLAN_RATE
    for blend in (blended, at_once):
        monkeypatch.setattr(flow_control, "MILK_BLEND_S", blend)
        flows, _, _ = _pour(plan, sag_true=0.0, control=True, misread_ml=misread)
        ratio[blend] = float(flows[cut].mean() / plan.flow[cut].mean())
    assert 0.85 < ratio[blended] < 1.2, ratio  # measured 1.14 (1 s)
    assert ratio[at_once] > 1.3, ratio  # measured 1.39
