"""plan on bad input and bad output paths (issue 18: files and paths, nonsense accepted)."""

import csv

import pytest
from cli_helpers import assert_clean_refusal, files_under, no_partial_files, cli, in_tmp  # noqa: F401 (fixtures)


def test_line_with_to_is_refused(cli, in_tmp):
    code, _, err = cli(["plan", "--line", "0.3", "-0.2", "0.3", "0", "1", "0", "0", "--to", "bogus", "--out", "o"])
    assert_clean_refusal(code, err, "not both")
    assert files_under(in_tmp) == set()


@pytest.mark.parametrize("out, fragment", [("", "empty"), ("/", "filesystem root"), ("/proc/self", "/proc"),
                                           ("/dev/null", "/dev")])
def test_odd_out_paths_are_refused(cli, in_tmp, out, fragment):
    code, _, err = cli(["plan", "--to", "home", "--out", out])
    assert_clean_refusal(code, err, fragment)
    assert files_under(in_tmp) == set()


def test_out_naming_a_file_is_refused(cli, in_tmp):
    (in_tmp / "f").write_text("x")
    code, _, err = cli(["plan", "--to", "home", "--out", "f"])
    assert_clean_refusal(code, err, "not a directory")
    assert (in_tmp / "f").read_text() == "x"


@pytest.mark.parametrize("to, fragment", [("1 2 3", "got 3"), ("9" * 300 + "x", "is not a number"),
                                          (" ".join(["nan"] * 14), "finite")])
def test_bad_configurations_are_refused_briefly(cli, in_tmp, to, fragment):
    code, _, err = cli(["plan", "--to", to, "--out", "o"])
    assert_clean_refusal(code, err, fragment)
    assert len(err) < 300  # a 300-digit number is not echoed
    assert not (in_tmp / "o").exists()  # validation before the folder


def test_line_quaternion_is_checked(cli, in_tmp):
    code, _, err = cli(["plan", "--line", "0.3", "-0.2", "0.3", "0", "2", "0", "0", "--out", "o"])
    assert_clean_refusal(code, err, "norm 1")


def test_a_symlink_at_an_output_name_is_replaced_not_followed(cli, in_tmp):
    victim = in_tmp / "victim.txt"
    victim.write_text("keep me")
    (in_tmp / "o").mkdir()
    (in_tmp / "o" / "trajectory.csv").symlink_to(victim)
    code, _, err = cli(["plan", "--to", "home", "--out", "o"])
    assert code == 0, err
    assert victim.read_text() == "keep me"
    rows = list(csv.reader((in_tmp / "o" / "trajectory.csv").read_text().splitlines()))
    assert rows[0][0] == "t" and len(rows) == 2
    no_partial_files(in_tmp / "o")
    assert files_under(in_tmp) == {victim} | {in_tmp / "o" / n for n in
                                              ("trajectory.csv", "joints_left.png", "joints_right.png")}
