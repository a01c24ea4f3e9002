"""The pour program: the timed interface between the robot and the latte.

Frame (the *cup frame*): origin at the centre of the liquid surface at the start of the
pour, z up, +y from the cup centre toward the pitcher at the start.  Units: metres,
seconds, ml/s for ``flow`` and degrees for ``cup_tilt``.  Samples must be 50 Hz or finer.

CSV form: a header with exactly the columns ``t,x,y,height,flow`` and optionally
``cup_tilt``, then one row per sample.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lattebot.errors import InputError, read_user_text

REQUIRED_COLUMNS: tuple[str, ...] = ("t", "x", "y", "height", "flow")
OPTIONAL_COLUMNS: tuple[str, ...] = ("cup_tilt",)
#: Coarsest sample spacing accepted (s): 50 Hz, with a little slack for rounding.
MAX_SAMPLE_DT: float = 0.02 + 1e-6
#: Longest pour accepted (s); a latte pours in 8-15 s, so anything longer is a mistake.
MAX_DURATION: float = 120.0
#: Highest spout accepted above the liquid (m); above 15 cm the stream breaks anyway.
MAX_HEIGHT: float = 0.5
#: Largest horizontal offset of the spout from the cup centre accepted (m).
MAX_OFFSET: float = 0.5
#: Largest flow accepted (ml/s); a 350 ml pitcher cannot pour faster than this.
MAX_FLOW: float = 200.0
#: Largest cup tilt accepted (deg).
MAX_TILT: float = 60.0
#: Caps on a pour program file (docs/limits.md): bytes and sample rows.
MAX_FILE_BYTES: int = 16 * 1024 * 1024
MAX_SAMPLES: int = 200_000


@dataclass(frozen=True)
class PourSample:
    """One instant of a pour: spout position over the surface (m), flow (ml/s), tilt (deg)."""

    t: float
    x: float
    y: float
    height: float
    flow: float
    cup_tilt: float = 0.0


@dataclass(frozen=True, eq=False)
class PourProgram:
    """A validated, timed pour in the cup frame (see module docstring).

    All arrays are 1-D float64 of equal length, ``t`` strictly increasing with steps of at
    most 20 ms.  ``has_tilt`` records whether the ``cup_tilt`` column was given.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    height: np.ndarray
    flow: np.ndarray
    cup_tilt: np.ndarray
    has_tilt: bool = False

    def __post_init__(self) -> None:
        cols = {}
        for name in REQUIRED_COLUMNS + OPTIONAL_COLUMNS:
            try:
                arr = np.asarray(getattr(self, name), dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise InputError(f"pour program column {name!r} is not numeric: {exc}") from None
            if arr.ndim != 1:
                raise InputError(f"pour program column {name!r} must be 1-D, got shape {arr.shape}")
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
            cols[name] = arr
        _validate(cols)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_samples(cls, samples: list[PourSample], has_tilt: bool | None = None) -> "PourProgram":
        """Build a program from :class:`PourSample` objects."""
        if has_tilt is None:
            has_tilt = any(s.cup_tilt != 0.0 for s in samples)
        return cls(
            t=np.array([s.t for s in samples]),
            x=np.array([s.x for s in samples]),
            y=np.array([s.y for s in samples]),
            height=np.array([s.height for s in samples]),
            flow=np.array([s.flow for s in samples]),
            cup_tilt=np.array([s.cup_tilt for s in samples]),
            has_tilt=has_tilt,
        )

    # ----------------------------------------------------------------- properties
    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.t[-1] - self.t[0])

    @property
    def volume_ml(self) -> float:
        """Milk the program pours (ml): trapezoidal integral of ``flow`` over ``t``."""
        return float(np.sum(0.5 * (self.flow[1:] + self.flow[:-1]) * np.diff(self.t)))

    def __len__(self) -> int:
        return int(self.t.size)

    def at(self, times: np.ndarray | float) -> dict[str, np.ndarray]:
        """Linearly interpolated state at ``times`` (s); clamps outside the program."""
        tt = np.asarray(times, dtype=np.float64)
        return {
            name: np.interp(tt, self.t, getattr(self, name))
            for name in ("x", "y", "height", "flow", "cup_tilt")
        }

    # ----------------------------------------------------------------- CSV
    def to_csv(self, path: str | Path | None = None) -> str:
        """Write the program as CSV (to ``path`` if given) and return the text."""
        names = list(REQUIRED_COLUMNS) + (["cup_tilt"] if self.has_tilt else [])
        buf = io.StringIO()
        buf.write(",".join(names) + "\n")
        data = np.column_stack([getattr(self, n) for n in names])
        for row in data:
            # repr: the shortest text that reads back as the same float, so what is written reads back
            # exactly (a fixed 6 decimals turned 1e-12 s steps into equal times).
            buf.write(",".join(repr(float(v)) for v in row) + "\n")
        text = buf.getvalue()
        if path is not None:
            from lattebot.outputs import write_text

            write_text(path, text)
        return text

    @classmethod
    def from_csv_text(cls, text: str, source: str = "pour program") -> "PourProgram":
        """Parse CSV text with the header ``t,x,y,height,flow[,cup_tilt]``."""
        try:
            rows = list(csv.reader(io.StringIO(text, newline="")))
        except csv.Error as exc:
            raise InputError(f"{source} is not valid CSV ({exc}); write plain comma-separated rows") from None
        rows = [r for r in rows if any(cell.strip() for cell in r)]
        if not rows:
            raise InputError(f"{source} is empty; expected a header 't,x,y,height,flow' and rows of numbers")
        header = [h.strip() for h in rows[0]]
        allowed = set(REQUIRED_COLUMNS + OPTIONAL_COLUMNS)
        problems = []
        dup = sorted({h for h in header if header.count(h) > 1})
        if dup:
            problems.append(f"duplicate column(s) {', '.join(dup)}")
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            problems.append(f"missing column(s) {', '.join(missing)}")
        extra = [h for h in header if h not in allowed]
        if extra:
            problems.append(f"unknown column(s) {', '.join(repr(e) for e in extra)}")
        if problems:
            raise InputError(
                f"{source}: bad header {','.join(header)!r}: {'; '.join(problems)}. "
                "The header must be exactly 't,x,y,height,flow' with an optional ',cup_tilt' "
                "(t in s, x/y/height in m, flow in ml/s, cup_tilt in deg)"
            )
        if len(rows) < 3:
            raise InputError(f"{source} has {len(rows) - 1} sample row(s); a pour needs at least 2")
        if len(rows) - 1 > MAX_SAMPLES:
            raise InputError(f"{source} has {len(rows) - 1:,} sample rows, more than the cap of {MAX_SAMPLES:,} "
                             "(docs/limits.md); 100 Hz is plenty")
        values: dict[str, list[float]] = {h: [] for h in header}
        for lineno, row in enumerate(rows[1:], start=2):
            if len(row) != len(header):
                raise InputError(
                    f"{source} line {lineno}: {len(row)} field(s) but the header has {len(header)} "
                    f"({','.join(header)}); every row needs one number per column"
                )
            for name, cell in zip(header, row):
                try:
                    v = float(cell.strip())
                except ValueError:
                    shown = repr(cell.strip()) if len(cell.strip()) <= 30 else repr(cell.strip()[:26]) + "..."
                    raise InputError(
                        f"{source} line {lineno}: {name}={shown} is not a number; "
                        "write plain decimal numbers such as 0.02"
                    ) from None
                if not math.isfinite(v):
                    raise InputError(
                        f"{source} line {lineno}: {name} is {v}; every value must be a finite number"
                    )
                values[name].append(v)
        has_tilt = "cup_tilt" in header
        return cls(
            t=np.array(values["t"]),
            x=np.array(values["x"]),
            y=np.array(values["y"]),
            height=np.array(values["height"]),
            flow=np.array(values["flow"]),
            cup_tilt=np.array(values["cup_tilt"]) if has_tilt else np.zeros(len(values["t"])),
            has_tilt=has_tilt,
        )

    @classmethod
    def read_csv(cls, path: str | Path) -> "PourProgram":
        """Read a program from a CSV file (see :meth:`from_csv_text`)."""
        if str(path).strip() == "":
            raise InputError("the file name is empty; give the path of a file")
        p = Path(path)
        text = read_user_text(p, "pour program", "the path of a CSV file", max_bytes=MAX_FILE_BYTES)
        return cls.from_csv_text(text, source=f"pour program {p.name!r}")


def _validate(c: dict[str, np.ndarray]) -> None:
    """Check shapes, finiteness, ranges and sampling; raise :class:`InputError` on the first fault."""
    n = c["t"].size
    for name, arr in c.items():
        if arr.size != n:
            raise InputError(f"pour program column {name!r} has {arr.size} values but 't' has {n}; all columns need equal length")
    if n < 2:
        raise InputError(f"a pour program needs at least 2 samples, got {n}")
    if n > MAX_SAMPLES:
        raise InputError(f"a pour program may have at most {MAX_SAMPLES:,} samples (docs/limits.md), got {n:,}")
    for name, arr in c.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError(
                f"pour program sample {bad[0]} (t index): {name} is {arr[bad[0]]}; every value must be a finite number"
            )
    t = c["t"]
    if t[0] < 0:
        raise InputError(f"pour program starts at t={t[0]:g} s; time must start at 0 s or later")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"pour program time is not strictly increasing: sample {i + 1} has t={t[i + 1]:g} s after t={t[i]:g} s; "
            "sort the rows by t and remove duplicates"
        )
    bad = np.flatnonzero(dt > MAX_SAMPLE_DT)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"pour program samples {i} and {i + 1} are {dt[i] * 1000:.1f} ms apart (t={t[i]:g} s); "
            "samples must be 50 Hz or finer (at most 20 ms apart)"
        )
    if t[-1] - t[0] > MAX_DURATION:
        raise InputError(f"pour program lasts {t[-1] - t[0]:.1f} s; a latte pours in 8-15 s, at most {MAX_DURATION:.0f} s is accepted")
    checks = (
        ("flow", c["flow"] < 0, "flow must be >= 0 ml/s (0 means no milk)"),
        ("flow", c["flow"] > MAX_FLOW, f"flow must be <= {MAX_FLOW:g} ml/s (a pour runs 5-30 ml/s)"),
        ("height", c["height"] <= 0, "height is the spout height above the liquid and must be > 0 m"),
        ("height", c["height"] > MAX_HEIGHT, f"height must be <= {MAX_HEIGHT} m (metres, not mm? a pour runs 0.005-0.15 m)"),
        ("x", np.abs(c["x"]) > MAX_OFFSET, f"|x| must be <= {MAX_OFFSET} m (metres, not mm?)"),
        ("y", np.abs(c["y"]) > MAX_OFFSET, f"|y| must be <= {MAX_OFFSET} m (metres, not mm?)"),
        ("cup_tilt", np.abs(c["cup_tilt"]) > MAX_TILT, f"|cup_tilt| must be <= {MAX_TILT:g} deg"),
    )
    for name, mask, rule in checks:
        bad = np.flatnonzero(mask)
        if bad.size:
            i = int(bad[0])
            raise InputError(f"pour program sample {i} (t={t[i]:g} s): {name}={c[name][i]:g}; {rule}")
    if not np.any(c["flow"] > 0):
        raise InputError("pour program never pours: flow is 0 everywhere; give flow in ml/s (10-30 for a latte)")


def resample(program: PourProgram, rate_hz: float = 100.0) -> PourProgram:
    """Return ``program`` resampled uniformly at ``rate_hz`` (>= 50 Hz) by linear interpolation."""
    if not rate_hz >= 50.0:
        raise InputError(f"resample rate {rate_hz} Hz is below 50 Hz")
    n = int(math.floor(program.duration * rate_hz + 1e-9)) + 1
    t = program.t[0] + np.arange(n) / rate_hz
    if t[-1] < program.t[-1] - 1e-9:
        t = np.append(t, program.t[-1])
    s = program.at(t)
    return PourProgram(t=t, x=s["x"], y=s["y"], height=s["height"], flow=s["flow"], cup_tilt=s["cup_tilt"], has_tilt=program.has_tilt)
