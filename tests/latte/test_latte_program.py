"""Pour program value type, CSV I/O and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from lattebot.errors import InputError
from lattebot.latte.program import PourProgram, resample


def _rows(n: int = 20, dt: float = 0.01, flow: float = 10.0) -> list[list[float]]:
    return [[i * dt, 0.001 * i, -0.002 * i, 0.05, flow] for i in range(n)]


def _csv(rows, header: str = "t,x,y,height,flow") -> str:
    return header + "\n" + "\n".join(",".join(repr(v) for v in r) for r in rows) + "\n"


def test_roundtrip_csv(tmp_path) -> None:
    p = PourProgram.from_csv_text(_csv(_rows()))
    path = tmp_path / "pour.csv"
    text = p.to_csv(path)
    assert text.splitlines()[0] == "t,x,y,height,flow"
    q = PourProgram.read_csv(path)
    for name in ("t", "x", "y", "height", "flow"):
        np.testing.assert_allclose(getattr(q, name), getattr(p, name), rtol=1e-5, atol=1e-9)
    assert not q.has_tilt


def test_cup_tilt_column_roundtrip() -> None:
    rows = [r + [30.0 - i] for i, r in enumerate(_rows())]
    p = PourProgram.from_csv_text(_csv(rows, "t,x,y,height,flow,cup_tilt"))
    assert p.has_tilt and p.cup_tilt[0] == 30.0
    assert p.to_csv().splitlines()[0] == "t,x,y,height,flow,cup_tilt"


def test_volume_and_interpolation() -> None:
    p = PourProgram.from_csv_text(_csv(_rows(101, 0.01, 12.0)))
    assert p.duration == pytest.approx(1.0)
    assert p.volume_ml == pytest.approx(12.0)
    s = p.at(0.005)
    assert s["x"] == pytest.approx(0.0005)
    r = resample(p, 50.0)
    assert r.duration == pytest.approx(1.0) and len(r) == 51


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("", "empty"),
        ("t,x,y,height\n0,0,0,0.1\n0.01,0,0,0.1\n", "missing column(s) flow"),
        ("t,x,y,height,flow,speed\n0,0,0,0.1,1,2\n0.01,0,0,0.1,1,2\n", "unknown column"),
        ("t,x,y,height,flow,flow\n0,0,0,0.1,1,1\n0.01,0,0,0.1,1,1\n", "duplicate"),
        ("t,x,y,height,flow\n0,0,0,0.1,1\n", "at least 2"),
        ("t,x,y,height,flow\n0,0,0,0.1,1\n0.01,0,0,0.1\n", "field(s)"),
        ("t,x,y,height,flow\n0,0,0,0.1,abc\n0.01,0,0,0.1,1\n", "not a number"),
        ("t,x,y,height,flow\n0,0,0,0.1,nan\n0.01,0,0,0.1,1\n", "finite"),
        ("t,x,y,height,flow\n0,0,0,0.1,inf\n0.01,0,0,0.1,1\n", "finite"),
        ("t,x,y,height,flow\n0,0,0,0.1,-1\n0.01,0,0,0.1,1\n", "flow must be >= 0"),
        ("t,x,y,height,flow\n0.01,0,0,0.1,1\n0.0,0,0,0.1,1\n", "strictly increasing"),
        ("t,x,y,height,flow\n0,0,0,0.1,1\n0,0,0,0.1,1\n", "strictly increasing"),
        ("t,x,y,height,flow\n0,0,0,0.1,1\n0.1,0,0,0.1,1\n", "50 Hz"),
        ("t,x,y,height,flow\n0,0,0,0,1\n0.01,0,0,0.1,1\n", "height"),
        ("t,x,y,height,flow\n0,0,0,100,1\n0.01,0,0,0.1,1\n", "metres, not mm"),
        ("t,x,y,height,flow\n0,20,0,0.1,1\n0.01,0,0,0.1,1\n", "|x|"),
        ("t,x,y,height,flow\n0,0,0,0.1,0\n0.01,0,0,0.1,0\n", "never pours"),
        ("t,x,y,height,flow\n-1,0,0,0.1,1\n-0.99,0,0,0.1,1\n", "start at 0"),
        ("t,x,y,height,flow,cup_tilt\n0,0,0,0.1,1,80\n0.01,0,0,0.1,1,0\n", "cup_tilt"),
    ],
)
def test_bad_csv_gives_clear_input_error(text: str, fragment: str) -> None:
    with pytest.raises(InputError) as exc:
        PourProgram.from_csv_text(text)
    assert fragment in str(exc.value)


def test_read_csv_missing_file_and_directory(tmp_path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        PourProgram.read_csv(tmp_path / "nope.csv")
    with pytest.raises(InputError, match="directory"):
        PourProgram.read_csv(tmp_path)
    binf = tmp_path / "bin.csv"
    binf.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(InputError):
        PourProgram.read_csv(binf)


def test_direct_construction_validates() -> None:
    t = np.arange(5) * 0.01
    z = np.zeros(5)
    with pytest.raises(InputError, match="equal length"):
        PourProgram(t=t, x=z[:4], y=z, height=z + 0.1, flow=z + 1, cup_tilt=z)
    with pytest.raises(InputError, match="1-D"):
        PourProgram(t=t[None], x=z, y=z, height=z + 0.1, flow=z + 1, cup_tilt=z)
    with pytest.raises(InputError, match="not numeric"):
        PourProgram(t=["a"] * 5, x=z, y=z, height=z + 0.1, flow=z + 1, cup_tilt=z)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=300))
def test_arbitrary_text_never_crashes(text: str) -> None:
    """Any text either parses into a valid program or raises InputError -- nothing else."""
    try:
        p = PourProgram.from_csv_text(text)
    except InputError:
        return
    assert np.all(np.diff(p.t) > 0) and np.all(p.flow >= 0)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(-1, 1, width=32),
            st.floats(-1, 1, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
        ),
        min_size=0,
        max_size=30,
    )
)
def test_random_samples_valid_or_input_error(rows) -> None:
    """Random numeric rows: the program is valid in every checked respect, or InputError."""
    text = _csv([list(r) for r in rows])
    try:
        p = PourProgram.from_csv_text(text)
    except InputError:
        return
    assert np.all(np.isfinite(p.flow)) and np.all(p.flow >= 0)
    assert np.all(np.diff(p.t) > 0) and np.all(np.diff(p.t) <= 0.02 + 1e-6)
    assert np.all(p.height > 0) and p.flow.max() > 0


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 60), st.integers(0, 59), st.sampled_from(["nan", "-5", "inf", "x"]))
def test_one_bad_value_is_named(n: int, k: int, bad: str) -> None:
    rows = _rows(n)
    k = k % n
    lines = _csv(rows).splitlines()
    cells = lines[1 + k].split(",")
    cells[4] = bad
    lines[1 + k] = ",".join(cells)
    with pytest.raises(InputError) as exc:
        PourProgram.from_csv_text("\n".join(lines))
    assert "flow" in str(exc.value)
    assert not math.isnan(len(str(exc.value)))
