"""scene --out: a file name, checked first, written atomically."""

import pytest
from cli_helpers import assert_clean_refusal, files_under, cli, in_tmp  # noqa: F401 (fixtures)


@pytest.mark.parametrize("out, fragment", [("", "empty"), (".", "is a folder"), ("/dev/null", "/dev"),
                                           ("scene.txt", ".xml"), ("d/", "is a folder")])
def test_bad_scene_paths_are_refused(cli, in_tmp, out, fragment):
    code, _, err = cli(["scene", "--out", out, "--meshes", "coarse"])
    assert_clean_refusal(code, err, fragment)
    assert files_under(in_tmp) == set()


def test_scene_replaces_a_link_without_following_it(cli, in_tmp):
    victim = in_tmp / "victim.txt"
    victim.write_text("keep me")
    (in_tmp / "s.xml").symlink_to(victim)
    code, _, err = cli(["scene", "--out", "s.xml", "--meshes", "coarse"])
    assert code == 0, err
    assert victim.read_text() == "keep me" and (in_tmp / "s.xml").read_text().startswith("<mujoco")
