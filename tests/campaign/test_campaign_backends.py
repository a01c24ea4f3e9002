"""A 4-episode campaign end to end on the local pool (through the command line) and on Ray: the
same records but for timings, the summary, the figures, and scenario files that rerun alone."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from campaign_files import GRID4, ray_local  # noqa: F401  (fixture)
from lattebot.campaign.episode import TIMING_KEYS
from lattebot.campaign.runner import Options, read_records, run_campaign
from lattebot.campaign.spec import draw_episodes, parse_campaign
from lattebot.cli import main
from lattebot.task import scenario as sc


def _untimed(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if k not in TIMING_KEYS}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("campaign_local")
    (d / "grid4.toml").write_text(GRID4)
    code = main(["campaign", "--campaign", str(d / "grid4.toml"), "--out", str(d / "out"), "--workers", "2",
                 "--no-latte", "--quiet", "--timeout", "600"])
    assert code == 0
    return d / "out"


def test_local_campaign_writes_records_summary_and_figures(local_run: Path) -> None:
    lines = (local_run / "episodes.jsonl").read_text().splitlines()
    recs = sorted((json.loads(line) for line in lines), key=lambda r: r["index"])
    assert [r["index"] for r in recs] == [0, 1, 2, 3]
    by_outcome = {r["index"]: r["outcome"] for r in recs}
    assert by_outcome == {0: "refused", 1: "stopped", 2: "refused", 3: "refused"}
    brewed = recs[1]
    assert brewed["exit_code"] == 3 and brewed["failure_step"] == "espresso + pick pitcher"
    assert "no pitcher" in brewed["failure_reason"] and brewed["scenario"]["pitcher_missing"] is True
    assert 10 < brewed["cycle_time_s"] < 40 and brewed["poured_ml"] == 0 and brewed["limit_violations"] == 0
    assert brewed["peak_ft_force_n"] > 0 and brewed["software_time_s"] > 0
    # the robot's contact with the world, as only the simulator knows it (the cup put back down)
    assert brewed["peak_contact_force_n"] > 0 and brewed["peak_contact_between"]
    for r in (recs[0], recs[2], recs[3]):
        assert r["exit_code"] == 2 and "outside the area where the left arm can take the cup" in r["failure_reason"]
    summary = json.loads((local_run / "summary.json").read_text())
    assert summary["episodes"] == 4 and summary["outcomes"] == {"refused": 3, "stopped": 1}
    assert summary["success"]["served"] == 0 and summary["success"]["wilson95"] == [0.0, 0.4899]
    assert summary["failures_by_step"] == {"check scenario": 3, "espresso + pick pitcher": 1}
    refused = [f for f in summary["failures"] if f["outcome"] == "refused"]
    assert len(refused) == 1 and refused[0]["count"] == 3  # one kind of failure, numbers aside
    assert set(summary["factors"]) == {"cup_x", "cup_y"}
    for name in ("table_map.png", "cycle_times.png", "factors.png"):
        assert (local_run / name).stat().st_size > 5000
    # light episodes: scenario, result, report; no trajectory or plots without --keep-episodes
    ep = local_run / "episodes" / "00001"
    assert sorted(p.name for p in ep.iterdir()) == ["report.json", "result.json", "scenario.toml"]
    s = sc.load_scenario(ep / "scenario.toml")
    assert (s.cup.x, s.cup.y, s.faults.pitcher_missing, s.seed) == (0.4, 0.12, True, brewed["seed"])


def test_ray_gives_the_same_records(local_run: Path, ray_local, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    base = sc.load_scenario()
    episodes = draw_episodes(parse_campaign(GRID4, base=base), base)
    recs = run_campaign(tmp_path, episodes, Options(latte=False, timeout_s=600), workers=2, ray_address="auto",
                        progress=False)
    local = read_records(local_run / "episodes.jsonl")
    assert [_untimed(r) for r in recs] == [_untimed(local[i]) for i in sorted(local)]
    assert (tmp_path / "episodes" / "00001" / "report.json").is_file()
