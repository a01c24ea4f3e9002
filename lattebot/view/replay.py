"""A finished brew folder read back for the replay: the trajectory, the report and the recording.

Everything here is on the report's clock: seconds since the brew started (``report.json``'s steps
and events). ``trajectory.csv`` starts at the first setpoint, ``trajectory_offset_s`` later.
Joint angles in rad, rad/s, URDF names and order (left arm chain, then right); forces N, torques
N m (sensor frames, as read); volumes ml; positions m in the world frame (the URDF's ``world``).
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lattebot.errors import InputError

RECORDING = "recording.npz"
#: Time step of the replay's timeline (s): the recording's 25 Hz.
TIMELINE_STEP = 0.04


class NotABrewError(InputError):
    """The folder is not something ``lattebot brew`` wrote."""


@dataclass(frozen=True)
class Step:
    name: str
    start_s: float
    end_s: float
    ok: bool
    detail: str


@dataclass(frozen=True)
class Marker:
    """One of the report's events, a point on the timeline."""

    time_s: float
    kind: str
    detail: str


@dataclass
class Recording:
    """``recording.npz`` (see :mod:`lattebot.sim.recording`)."""

    meta: dict
    arrays: dict[str, np.ndarray]
    size_bytes: int

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def has(self, key: str) -> bool:
        return key in self.arrays

    def latte_jpeg(self, i: int) -> bytes:
        off = self.arrays["latte_offsets"]
        return self.arrays["latte_jpeg"][off[i]:off[i + 1]].tobytes()


@dataclass
class Replay:
    folder: Path
    report: dict
    t: np.ndarray  # (n,) trajectory times on the report's clock
    q: np.ndarray  # (n, 14)
    qd: np.ndarray  # (n, 14)
    gripper: np.ndarray  # (n, 2) commanded openings (m)
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    steps: list[Step]
    markers: list[Marker]
    recording: Recording | None
    missing_recording: str = ""

    @property
    def duration(self) -> float:
        return float(max(self.t[-1], self.report.get("cycle_time_s", 0.0)))

    def step_at(self, t: float) -> Step | None:
        now = None
        for s in self.steps:
            if s.start_s <= t + 1e-9:
                now = s
        return now

    def index(self, t: float) -> int:
        """The trajectory sample at or before ``t``."""
        return int(np.clip(np.searchsorted(self.t, t + 1e-9) - 1, 0, len(self.t) - 1))


def _rerun_hint(folder: Path) -> str:
    return (f"rerun `lattebot brew --out {folder} --no-video` (with the --scenario/--pattern you used), "
            f"then `lattebot view {folder}`")


def load_recording(path: Path) -> Recording:
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays.pop("meta_json")))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise NotABrewError(f"{path} is not a readable recording ({exc}); {_rerun_hint(path.parent)}") from None
    if meta.get("format_version") != 1:
        raise NotABrewError(f"{path} has recording format {meta.get('format_version')!r}, this viewer reads 1; "
                            f"{_rerun_hint(path.parent)}")
    return Recording(meta, arrays, path.stat().st_size)


def load(folder: str | Path) -> Replay:
    """Read a brew folder; raises :class:`NotABrewError` with what to do when it is not one."""
    from lattebot.motion.limits import default_limits
    from lattebot.motion.trajectory import Trajectory, joint_names

    d = Path(folder)
    if not d.is_dir():
        raise NotABrewError(f"{str(d)!r} is not a folder; give the folder `lattebot brew --out DIR` wrote "
                            "(default out/brew)")
    missing = [n for n in ("report.json", "trajectory.csv") if not (d / n).is_file()]
    if missing:
        raise NotABrewError(f"{str(d)!r} is not a brew folder (no {' or '.join(missing)}); run "
                            f"`lattebot brew --out {d}` first, or give the folder it wrote")
    try:
        report = json.loads((d / "report.json").read_text())
        steps = [Step(s["name"], float(s["start_s"]), float(s["end_s"]), bool(s["ok"]), str(s.get("detail", "")))
                 for s in report["steps"]]
        markers = [Marker(float(e["time_s"]), str(e["kind"]), str(e["detail"])) for e in report.get("events", [])]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise NotABrewError(f"{d / 'report.json'} is not a lattebot brew report ({exc}); {_rerun_hint(d)}") from None
    traj = Trajectory.from_csv(d / "trajectory.csv")
    recording, why = None, ""
    if (d / RECORDING).is_file():
        recording = load_recording(d / RECORDING)
        offset = float(recording.meta["trajectory_offset_s"])
        lasts, cycle = float(recording["t"][-1]), float(report.get("cycle_time_s", recording["t"][-1]))
        if abs(lasts - cycle) > 0.1:  # left over from another brew into the same folder
            raise NotABrewError(f"{d / RECORDING} lasts {lasts:.2f} s but report.json's brew {cycle:.2f} s: it belongs "
                                f"to another brew; {_rerun_hint(d)}")
    else:
        why = (f"this brew folder has no {RECORDING} (it was written before the replay recorder existed, so the "
               f"props and the latte cannot be shown); {_rerun_hint(d)}")
        offset = 0.0
    lim = default_limits()
    return Replay(folder=d, report=report, t=traj.t + offset, q=traj.q, qd=traj.qd, gripper=traj.gripper,
                  joint_names=tuple(joint_names()), lower=lim.lower, upper=lim.upper, velocity_limit=lim.velocity,
                  steps=steps, markers=markers, recording=recording, missing_recording=why)


def decode_jpeg(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
