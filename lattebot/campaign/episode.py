"""One campaign episode: a brew in its own process, turned into one record.

    python -m lattebot.campaign.episode DIR [--latte] [--video] [--keep]

reads ``DIR/scenario.toml``, brews it into ``DIR/brew`` and writes ``DIR/result.json`` (atomically).
The process boundary is what makes a campaign robust: a crash (even of MuJoCo) or a hang (killed at
the per-episode timeout) costs one record, never the campaign. Both execution backends run this same
command, so their records are identical but for the timings.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

#: What a finished episode keeps unless the campaign keeps everything (``--keep-episodes``).
LIGHT_FILES = ("scenario.toml", "result.json", "report.json", "latte.png")
#: Exit codes, as ``lattebot brew`` uses them.
EXIT_SERVED, EXIT_INPUT, EXIT_STOPPED = 0, 2, 3
#: Keys of a record that are timings (allowed to differ between backends and reruns).
TIMING_KEYS = ("software_time_s", "plan_and_simulate_time_s", "speed_ratio", "wall_time_s")


def _measures(out: Path, report: dict) -> dict:
    """The pattern's measures: the latte simulation's summary, and for a heart its shape (mm)."""
    m = dict(report.get("latte", {}))
    if report.get("success") and report.get("pattern") == "heart" and (out / "foam.npy").is_file():
        import numpy as np

        from lattebot.latte import analysis

        meta = json.loads((out / "latte.json").read_text())
        s = analysis.heart_shape(np.load(out / "foam.npy") > 0.5, meta["pixel_size_mm"] / 1000)
        blob_point = 0.134 * s.width / 2
        m["heart"] = {"notch_mm": round(s.notch_depth * 1e3, 1), "point_mm": round(s.point_length * 1e3, 1),
                      "symmetry": round(float(s.symmetry), 3),
                      "recognisable": bool(s.notch_depth > 0.004 and s.point_length > blob_point + 0.001
                                           and s.symmetry > 0.85)}
    return m


def record_from_report(report: dict, exit_code: int, out: Path) -> dict:
    """The campaign's fields of one brew's report.json."""
    failed = [s for s in report.get("steps", []) if not s.get("ok")]
    return {
        "outcome": "served" if report["success"] else "stopped",
        "success": bool(report["success"]),
        "exit_code": exit_code,
        "failure_step": failed[0]["name"] if failed else "",
        "failure_reason": report.get("failure", ""),
        "cycle_time_s": report.get("cycle_time_s"),
        "poured_ml": report.get("poured_ml"),
        "spilled_ml": report.get("spilled_ml"),
        "limit_violations": report.get("limit_violations"),
        "peak_ft_force_n": report.get("peak_ft_force_n"),
        "peak_contact_force_n": report.get("peak_contact_force_n"),
        "peak_contact_between": report.get("peak_contact_between"),
        "max_tracking_error_rad": report.get("max_tracking_error_rad"),
        "events": len(report.get("events", [])),
        "measures": _measures(out, report),
        "software_time_s": report.get("software_time_s"),
        "plan_and_simulate_time_s": report.get("plan_and_simulate_time_s"),
        "speed_ratio": report.get("speed_ratio"),
    }


def refused_record(reason: str) -> dict:
    """A scenario the brew refused before anything moved (bad layout, out of reach): exit 2."""
    return {"outcome": "refused", "success": False, "exit_code": EXIT_INPUT, "failure_step": "check scenario",
            "failure_reason": reason}


def error_record(outcome: str, reason: str, exit_code: int | None) -> dict:
    """An episode that crashed or hung: no report, only what went wrong."""
    return {"outcome": outcome, "success": False, "exit_code": exit_code, "failure_step": "",
            "failure_reason": reason}


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, default=float) + "\n")
    os.replace(tmp, path)


def _die_with_parent() -> None:
    """Linux: be killed when the campaign that started this episode dies (a kill -9 of the campaign
    must not leave episodes running on)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lattebot.campaign.episode")
    ap.add_argument("dir")
    ap.add_argument("--latte", action="store_true", help="run the latte-art simulation of the executed pour")
    ap.add_argument("--video", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep the brew's heavy files (trajectory, plots, video)")
    args = ap.parse_args(argv)
    _die_with_parent()
    d = Path(args.dir)
    t0 = time.perf_counter()
    from lattebot.brew_command import brew
    from lattebot.errors import LattebotError
    from lattebot.task.scenario import load_scenario

    out = d / "brew"
    try:
        scenario = load_scenario(d / "scenario.toml")
        report = brew(scenario, out, video=args.video, progress=False, latte=args.latte, figures=args.keep,
                       rapid=args.keep)
        code = EXIT_SERVED if report["success"] else EXIT_STOPPED
        rec = record_from_report(report, code, out)
    except LattebotError as exc:
        rec = refused_record(str(exc))
        code = EXIT_INPUT
    rec["wall_time_s"] = round(time.perf_counter() - t0, 2)
    if out.is_dir():
        for name in ("report.json", "latte.png"):
            if (out / name).is_file():
                os.replace(out / name, d / name)
        if args.keep:
            for f in out.iterdir():
                os.replace(f, d / f.name)
        shutil.rmtree(out, ignore_errors=True)
    _write_json(d / "result.json", rec)
    return code


#: Episode processes still running (so an interrupted campaign can kill them).
LIVE: set[subprocess.Popen] = set()


def kill_live() -> None:
    """Kill every episode process still running (on Ctrl-C or any other end of a campaign)."""
    for proc in list(LIVE):
        _kill(proc)


def run_episode(directory: str | Path, latte: bool, video: bool, keep: bool, timeout_s: float,
                command: list[str] | None = None) -> dict:
    """Run one episode's process on an existing ``directory`` (holding scenario.toml) and return its
    record (without index and scenario): what result.json says, or what went wrong."""
    d = Path(directory)
    (d / "result.json").unlink(missing_ok=True)
    cmd = list(command or [sys.executable, "-m", "lattebot.campaign.episode"]) + [str(d)]
    cmd += ["--latte"] * latte + ["--video"] * video + ["--keep"] * keep
    t0 = time.perf_counter()
    with open(d / "stderr.txt", "wb") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
        LIVE.add(proc)
        try:
            code = proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            _kill(proc)
            return {**error_record("timeout", f"the episode ran past the {timeout_s:g} s per-episode timeout "
                                   "and was killed", None), "wall_time_s": round(time.perf_counter() - t0, 2)}
        except BaseException:
            _kill(proc)
            raise
        finally:
            LIVE.discard(proc)
    result = d / "result.json"
    if result.is_file():
        (d / "stderr.txt").unlink(missing_ok=True)
        return json.loads(result.read_text())
    tail = (d / "stderr.txt").read_text(errors="replace").strip().splitlines()[-1:] or [""]
    return {**error_record("error", f"the episode's process died (exit code {code}) without a result: "
                           f"{tail[0][:300]}", code), "wall_time_s": round(time.perf_counter() - t0, 2)}


def _kill(proc: subprocess.Popen) -> None:
    import signal

    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


if __name__ == "__main__":
    sys.exit(main())
