"""The brew plans the steps that depend on the cup's place in the workcell's meshes before it moves."""

from __future__ import annotations

import dataclasses

import pytest

from lattebot.task import scenario as sc


def test_a_place_whose_carry_to_the_spout_meets_the_machine_is_refused_before_any_motion(tmp_path) -> None:
    from lattebot.brew_command import brew

    s = sc.load_scenario()
    # beside the espresso machine: the capsule model lets the left arm take the cup, but carrying it
    # under the spout would sweep the wrist through the machine's meshes (no via point avoids it)
    beside = dataclasses.replace(s, cup=sc.Placement(0.60, 0.12, s.cup.yaw))
    with pytest.raises(sc.ScenarioError, match=r"refused before any motion: .* cannot plan espresso \+ pick "
                                               r"pitcher: .*espresso spout.*espresso_machine"):
        brew(beside, tmp_path / "out", video=False, progress=False, rapid=False, latte=False, figures=False)
    assert not (tmp_path / "out" / "report.json").exists()


def test_a_cup_beside_the_machine_slides_in_under_the_spout_clear_of_its_housing(monkeypatch) -> None:
    """Campaign episode 23's place: the direct carry under the spout pushed the held cup into the
    housing (39 N); now that carry does not plan, and the cup goes in front of the spout first."""
    from lattebot.sim.dry_run import plan_first_steps
    from lattebot.sim.workcell import Workcell
    from lattebot.task import skills

    motions: list[str] = []
    execute = skills.execute
    monkeypatch.setattr(skills, "execute", lambda cell, st, traj, what, monitor=None: (
        motions.append(what), execute(cell, st, traj, what, monitor))[1])
    s = sc.load_scenario()
    place = sc.Placement(0.514388, 0.072405, s.cup.yaw)
    assert plan_first_steps(Workcell.build(), s, place) is None
    carry = motions[motions.index("lifting the cup") + 1:motions.index("drawing the cup out from under the spout")]
    assert carry[:2] == ["bringing the cup in front of the espresso spout", "sliding the cup under the espresso spout"]
