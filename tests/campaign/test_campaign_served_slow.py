"""A served episode with the latte-art simulation: its pattern measures and the contact sheet
(one full brew, a few minutes on two cores: behind the ``slow`` marker)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lattebot.cli import main


@pytest.mark.slow
def test_a_served_heart_has_its_measures_and_its_latte(tmp_path: Path) -> None:
    (tmp_path / "one.toml").write_text("episodes = 1\nseed = 5\n")
    out = tmp_path / "out"
    assert main(["campaign", "--campaign", str(tmp_path / "one.toml"), "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    (rec,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert rec["outcome"] == "served" and rec["exit_code"] == 0 and rec["failure_step"] == ""
    assert rec["poured_ml"] > 150 and rec["limit_violations"] == 0
    m = rec["measures"]
    assert 0 < m["white_fraction"] < 1 and m["heart"]["recognisable"] is True
    assert (out / "episodes" / "00000" / "latte.png").is_file() and (out / "lattes.png").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"]["served"] == 1
    assert summary["cycle_time_s"]["median"] == pytest.approx(rec["cycle_time_s"], abs=0.01)
