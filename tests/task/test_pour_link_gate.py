"""The closed-loop pour starts only over a link that delivers the robot's cycles: a cell that lost
more than POUR_LINK_LOSS_MAX of them in the last second stops the brew before the pitcher comes to
the cup (over EGM, 10 % packet loss let the flow control pour 223 ml for 158 and still "serve")."""

from __future__ import annotations

import pytest

from lattebot.kinematic import KinematicCell, KinematicWorld
from lattebot.task import pour, skills
from lattebot.task.brew import run_recipe
from lattebot.task.scenario import load_scenario

SCENARIO = load_scenario()


def _brew_losing(monkeypatch: pytest.MonkeyPatch, loss: float):  # type: ignore[no-untyped-def]
    world = KinematicWorld(SCENARIO)
    cell = KinematicCell(SCENARIO, world)
    windows: list[float] = []

    def link_loss(window_s: float = 1.0) -> float:
        windows.append(window_s)
        return loss

    monkeypatch.setattr(cell, "link_loss", link_loss)
    motions: list[str] = []
    execute = skills.execute
    monkeypatch.setattr(skills, "execute", lambda c, st, traj, what, monitor=None: (
        motions.append(what), execute(c, st, traj, what, monitor))[1])
    return run_recipe(cell, world, SCENARIO).report, motions, windows


def test_a_link_losing_a_tenth_of_the_cycles_stops_the_brew_before_the_pitcher_comes_to_the_cup(monkeypatch):
    rep, motions, windows = _brew_losing(monkeypatch, 0.12)
    assert not rep.success
    assert "pour" in rep.failure and "lost 12% of its control cycles" in rep.failure and "at most 5%" in rep.failure
    assert windows == [pour.POUR_LINK_WINDOW_S]
    assert "holding the cup out for the pour" in motions and "bringing the pitcher to the cup" not in motions
    assert rep.limit_violations == 0


def test_a_link_within_the_bound_pours(monkeypatch):
    rep, motions, windows = _brew_losing(monkeypatch, pour.POUR_LINK_LOSS_MAX)
    assert rep.success, rep.failure
    assert "bringing the pitcher to the cup" in motions and windows == [pour.POUR_LINK_WINDOW_S]
