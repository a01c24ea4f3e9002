"""workspace and demo: caps and output folders checked before anything is made."""

import pytest
from cli_helpers import assert_clean_refusal, files_under, no_partial_files, cli, in_tmp  # noqa: F401 (fixtures)


@pytest.mark.parametrize("n", ["0", "-5", "100000000000"])
def test_samples_outside_the_cap_are_refused_before_the_folder(cli, in_tmp, n):
    code, _, err = cli(["workspace", "--samples", n, "--out", "w"])
    assert_clean_refusal(code, err, "10,000,000")
    assert files_under(in_tmp) == set() and not (in_tmp / "w").exists()


def test_workspace_writes_its_files_and_removes_its_old_ones(cli, in_tmp):
    (in_tmp / "w").mkdir()
    (in_tmp / "w" / "reachability.csv").write_text("stale")
    (in_tmp / "w" / "notes.txt").write_text("not ours")
    code, _, err = cli(["workspace", "--samples", "200", "--out", "w"])
    assert code == 0, err
    assert (in_tmp / "w" / "reachability.csv").read_text().startswith("x,y,z")
    assert (in_tmp / "w" / "notes.txt").read_text() == "not ours"
    no_partial_files(in_tmp / "w")


@pytest.mark.parametrize("cmd", [["demo"], ["workspace", "--samples", "100"]])
def test_out_naming_a_file_is_refused(cli, in_tmp, cmd):
    (in_tmp / "f").write_text("x")
    code, _, err = cli([*cmd, "--out", "f"])
    assert_clean_refusal(code, err, "not a directory")
