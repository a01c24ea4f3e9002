"""The ``pour`` subcommand, exercised through a tiny argparse (the project CLI wires it too)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from lattebot.errors import InputError
from lattebot.latte import command


def cli(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="lattebot")
    sub = ap.add_subparsers(dest="cmd", required=True)
    command.add_parser(sub)
    args = ap.parse_args(argv)
    return args.func(args)


def test_pour_pattern_writes_all_outputs(tmp_path) -> None:
    out = tmp_path / "heart"
    assert cli(["pour", "--pattern", "heart", "--out", str(out), "--grid", "64", "--no-video", "--quiet",
                "--image-size", "512"]) == 0
    rec = json.loads((out / "latte.json").read_text())
    for key in ("pixel_size_mm", "cup_diameter_mm", "milk_poured_ml", "foam_on_surface_ml", "spill_ml", "duration_s"):
        assert key in rec
    foam = np.load(out / "foam.npy")
    assert foam.dtype == np.float32 and foam.shape == (64, 64)
    assert np.isnan(foam[0, 0]) and np.isfinite(foam[32, 32])
    assert np.nanmin(foam) >= 0 and np.nanmax(foam) <= 1
    assert rec["pixel_size_mm"] == pytest.approx(rec["surface_diameter_mm"] / 64, rel=1e-3)
    import matplotlib.image as mpimg

    img = mpimg.imread(out / "latte.png")
    assert img.shape[0] >= 512 and img.shape[1] >= 512
    assert (out / "pour.csv").read_text().startswith("t,x,y,height,flow")


def test_pour_program_roundtrip(tmp_path) -> None:
    cli(["pour", "--pattern", "heart", "--out", str(tmp_path / "a"), "--grid", "32", "--no-video", "--quiet",
         "--image-size", "512"])
    assert cli(["pour", "--program", str(tmp_path / "a" / "pour.csv"), "--out", str(tmp_path / "b"),
                "--grid", "32", "--no-video", "--quiet", "--image-size", "512"]) == 0
    a = json.loads((tmp_path / "a" / "latte.json").read_text())
    b = json.loads((tmp_path / "b" / "latte.json").read_text())
    assert b["milk_poured_ml"] == pytest.approx(a["milk_poured_ml"], rel=1e-3)


def test_pour_svg(tmp_path) -> None:
    svg = tmp_path / "l.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg"><polyline points="0,0 0,50 30,50"/></svg>')
    assert cli(["pour", "--svg", str(svg), "--out", str(tmp_path / "o"), "--grid", "32", "--no-video",
                "--quiet", "--image-size", "512"]) == 0


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--program", "/nonexistent/p.csv"], "does not exist"),
        (["--svg", "/nonexistent/p.svg"], "does not exist"),
        (["--pattern", "heart", "--grid", "7"], "grid size"),
        (["--pattern", "heart", "--image-size", "100"], "image size"),
    ],
)
def test_user_errors_are_input_errors(tmp_path, argv: list[str], fragment: str, capsys) -> None:
    with pytest.raises(InputError) as exc:
        cli(["pour", *argv, "--out", str(tmp_path / "o"), "--no-video", "--quiet"])
    assert fragment in str(exc.value) and "\n" not in str(exc.value)  # one line, saying what was wrong
    # Through the real entry point: exit code 2, that line on stderr, no traceback, nothing written.
    from lattebot.cli import main

    assert main(["pour", *argv, "--out", str(tmp_path / "p"), "--no-video", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p" / "latte.json").exists()


def test_bad_csv_and_out_is_a_file(tmp_path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,height,flow\n0,0,0,0.1,-3\n0.01,0,0,0.1,1\n")
    with pytest.raises(InputError, match="flow must be >= 0"):
        cli(["pour", "--program", str(bad), "--out", str(tmp_path / "o"), "--no-video", "--quiet"])
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        cli(["pour", "--pattern", "heart", "--out", str(f), "--grid", "32", "--no-video", "--quiet"])


def test_argparse_rejects_two_sources(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit):
        cli(["pour", "--pattern", "heart", "--svg", "x.svg", "--out", str(tmp_path)])
    assert "not allowed" in capsys.readouterr().err


def test_video_when_available(tmp_path) -> None:
    from lattebot.latte import output

    if not output.video_available():
        pytest.skip("imageio-ffmpeg not installed")
    out = tmp_path / "v"
    assert cli(["pour", "--pattern", "heart", "--out", str(out), "--grid", "32", "--video", "--quiet",
                "--image-size", "512"]) == 0
    assert (out / "pour.mp4").stat().st_size > 10_000
