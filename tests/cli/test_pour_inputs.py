"""pour: caps, SVG parsing, output that reads back, links never followed (issue 18)."""

import json

import numpy as np
import pytest
from cli_helpers import assert_clean_refusal, files_under, no_partial_files, cli, in_tmp  # noqa: F401 (fixtures)

from lattebot.latte.program import PourProgram

FAST = ["--grid", "32", "--no-video", "--quiet", "--image-size", "512"]
SVG = '<svg xmlns="http://www.w3.org/2000/svg">{}</svg>'


def svg(tmp_path, body, name="d.svg"):
    p = tmp_path / name
    p.write_text(SVG.format(body))
    return p


def test_program_from_dev_zero_is_capped(cli, in_tmp):
    code, _, err = cli(["pour", "--program", "/dev/zero", "--out", "o", *FAST])
    assert_clean_refusal(code, err, "16 MiB")
    assert files_under(in_tmp) == set()


@pytest.mark.parametrize("grid", ["0", "2048", "33"])
def test_grid_outside_its_cap_is_refused_before_the_folder(cli, in_tmp, grid):
    code, _, err = cli(["pour", "--pattern", "heart", "--out", "o", "--grid", grid, "--no-video", "--quiet"])
    assert_clean_refusal(code, err, "1024")
    assert not (in_tmp / "o").exists()


@pytest.mark.parametrize("d, fragment", [("M 0 0 X 5 5 L 10 10", "'X'"), ("M 0 0 L 1e308 1e308", "cap"),
                                         ("L 5 5", "start with a command")])
def test_bad_path_data_is_refused(cli, in_tmp, d, fragment):
    code, _, err = cli(["pour", "--svg", svg(in_tmp, f'<path d="{d}"/>'), "--out", "o", *FAST])
    assert_clean_refusal(code, err, fragment)
    assert not (in_tmp / "o").exists()


def test_transform_with_bad_numbers_says_so(cli, in_tmp):
    code, _, err = cli(["pour", "--svg", svg(in_tmp, '<g transform="scale(abc)"><path d="M0 0 L9 9"/></g>'),
                        "--out", "o", *FAST])
    assert_clean_refusal(code, err, "scale(abc) needs 1 or 2 numbers")
    assert "not supported" not in err


def test_deep_nesting_is_refused_by_its_cap(cli, in_tmp):
    body = "<g>" * 5000 + '<path d="M0 0 L 1 1"/>' + "</g>" * 5000
    code, _, err = cli(["pour", "--svg", svg(in_tmp, body), "--out", "o", *FAST])
    assert_clean_refusal(code, err, "64 deep")


def test_any_dtd_is_refused(cli, in_tmp):
    p = in_tmp / "e.svg"
    p.write_text('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;">]>'
                 '<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L 1 1"/><text>&b;</text></svg>')
    code, _, err = cli(["pour", "--svg", p, "--out", "o", *FAST])
    assert_clean_refusal(code, err, "DTD")


def test_a_folder_named_like_an_svg_is_called_a_folder(cli, in_tmp):
    (in_tmp / "x.svg").mkdir()
    code, _, err = cli(["pour", "--svg", "x.svg", "--out", "o", *FAST])
    assert_clean_refusal(code, err, "is a directory")


@pytest.mark.parametrize("flag", ["--svg", "--program"])
def test_empty_input_names_are_refused(cli, in_tmp, flag):
    code, _, err = cli(["pour", flag, "", "--out", "o", *FAST])
    assert_clean_refusal(code, err, "empty")


def test_a_tiny_time_step_reads_back(cli, in_tmp):
    t = np.arange(3) * 1e-12
    rows = ["t,x,y,height,flow"] + [f"{float(v)!r},0,0,0.05,10" for v in t]
    (in_tmp / "p.csv").write_text("\n".join(rows) + "\n")
    code, _, err = cli(["pour", "--program", "p.csv", "--out", "o", *FAST])
    assert code == 0, err
    back = PourProgram.read_csv(in_tmp / "o" / "pour.csv")
    assert np.array_equal(back.t, t)


def test_pour_replaces_links_and_stale_files(cli, in_tmp):
    victim = in_tmp / "victim.txt"
    victim.write_text("keep me")
    (in_tmp / "d").mkdir()
    (in_tmp / "d" / "latte.json").symlink_to(victim)
    (in_tmp / "d" / "pour.mp4").write_text("stale video from an earlier run")
    code, _, err = cli(["pour", "--pattern", "heart", "--out", "d", *FAST])
    assert code == 0, err
    assert victim.read_text() == "keep me"
    rec = json.loads((in_tmp / "d" / "latte.json").read_text())
    assert not (in_tmp / "d" / "pour.mp4").exists()  # not written this time, so not left behind
    assert set(rec["files"]) == {p.name for p in files_under(in_tmp / "d")}
    no_partial_files(in_tmp / "d")


def test_short_program_row_names_its_line(cli, in_tmp):
    (in_tmp / "p.csv").write_text("t,x,y,height,flow\n0,0,0,0.05,10\n0.01,0,0\n")
    code, _, err = cli(["pour", "--program", "p.csv", "--out", "o", *FAST])
    assert_clean_refusal(code, err, "line 3")
