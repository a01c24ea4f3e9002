"""A campaign survives a crashing and a hung episode, and a kill of the campaign itself (--resume)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from campaign_files import ONE_QUICK_ONE_SLOW, UNREACHABLE
from lattebot.campaign.runner import Options, read_records, run_campaign
from lattebot.campaign.spec import draw_episodes, parse_campaign
from lattebot.cli import main
from lattebot.errors import InputError
from lattebot.task import scenario as sc

HERE = Path(__file__).resolve().parent


def test_a_crashing_and_a_hung_episode_become_records(tmp_path: Path) -> None:
    base = sc.load_scenario()
    episodes = draw_episodes(parse_campaign(UNREACHABLE.format(n=3), base=base), base)
    opts = Options(latte=False, timeout_s=30, command=(sys.executable, str(HERE / "crashing_episode.py")))
    t0 = time.perf_counter()
    recs = run_campaign(tmp_path, episodes, opts, workers=3, progress=False)
    assert time.perf_counter() - t0 < 200
    crash, hang, ok = recs
    assert crash["outcome"] == "error" and crash["exit_code"] == -signal.SIGABRT
    assert "died" in crash["failure_reason"] and "simulated crash" in crash["failure_reason"]
    assert hang["outcome"] == "timeout" and "30 s" in hang["failure_reason"] and hang["exit_code"] is None
    assert ok["outcome"] == "refused" and ok["exit_code"] == 2  # the campaign went on with a real episode
    assert sorted(read_records(tmp_path / "episodes.jsonl")) == [0, 1, 2]


def test_resume_after_a_kill_runs_only_what_is_missing(tmp_path: Path) -> None:
    (tmp_path / "c.toml").write_text(ONE_QUICK_ONE_SLOW)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "lattebot.cli", "campaign", "--campaign", str(tmp_path / "c.toml"), "--out", str(out),
           "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    jsonl = out / "episodes.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (jsonl.is_file() and jsonl.read_text().count("\n") >= 1):
        assert proc.poll() is None, "the campaign ended before it could be killed"
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    first = read_records(jsonl)
    assert len(first) == 1 and all(line.strip() for line in jsonl.read_text().splitlines())
    assert main(["campaign", "--campaign", str(tmp_path / "c.toml"), "--out", str(out)]) == 2  # no silent overwrite
    assert main(["campaign", "--campaign", str(tmp_path / "c.toml"), "--out", str(out), "--workers", "1",
                 "--resume", "--quiet"]) == 0
    recs = read_records(jsonl)
    assert sorted(recs) == [0, 1] and len(jsonl.read_text().splitlines()) == 2
    for i, rec in first.items():
        assert recs[i] == rec  # finished records are kept, not rerun
    assert json.loads((out / "summary.json").read_text())["episodes"] == 2


def test_a_torn_last_line_is_run_again(tmp_path: Path) -> None:
    base = sc.load_scenario()
    # corners of a grid: 0 stands on the pitcher, 3 in the espresso machine (refused without a
    # process); 1 and 2 are finished already, and a torn line of 3 was left by a kill mid-write
    episodes = draw_episodes(parse_campaign("episodes = 4\n[cup]\nposition = 'grid'\n"
                                            "area = [[0.38, 0.62], [-0.20, 0.30]]\ngrid = [2, 2]"), base)
    kept = "".join(json.dumps({"index": i, "outcome": "stopped", "success": False, "kept": True,
                               "scenario": episodes[i].values}) + "\n" for i in (1, 2))
    (tmp_path / "episodes.jsonl").write_text(kept + '{"index": 3, "outc')
    recs = run_campaign(tmp_path, episodes, Options(latte=False, timeout_s=300), resume=True, progress=False)
    assert [r["index"] for r in recs] == [0, 1, 2, 3] and recs[1]["kept"] and recs[2]["kept"]
    assert "pitcher" in recs[0]["failure_reason"] and "espresso machine" in recs[3]["failure_reason"]
    assert len((tmp_path / "episodes.jsonl").read_text().splitlines()) == 4
    # resuming with another campaign (another seed: other F/T noise seeds) is refused
    other = draw_episodes(parse_campaign("episodes = 4\nseed = 1\n[cup]\nposition = 'grid'\n"
                                         "area = [[0.38, 0.62], [-0.20, 0.30]]\ngrid = [2, 2]"), base)
    with pytest.raises(InputError, match="another scenario for episode 0"):
        run_campaign(tmp_path, other, Options(latte=False), resume=True, progress=False)


@pytest.mark.parametrize("flag", ["--workers=0", "--timeout=0.5", "--ray=not an address"])
def test_bad_options_are_refused(tmp_path: Path, flag: str) -> None:
    (tmp_path / "c.toml").write_text(UNREACHABLE.format(n=1))
    args = ["campaign", "--campaign", str(tmp_path / "c.toml"), "--out", str(tmp_path / "o"), flag, "--quiet"]
    if flag.startswith("--ray"):
        assert main(args) == 2 and not (tmp_path / "o").exists()
    else:
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 2
