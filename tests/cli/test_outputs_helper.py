"""lattebot.outputs: output names checked before any work, atomic writes, links never followed."""

import os

import pytest

from lattebot import outputs
from lattebot.errors import InputError


@pytest.mark.parametrize("bad, fragment", [("", "empty"), ("   ", "empty"), ("/", "filesystem root"),
                                           ("/proc/self", "/proc"), ("/dev/null", "/dev"), ("/sys/x", "/sys")])
def test_odd_folder_names_are_refused(bad, fragment):
    with pytest.raises(InputError, match=fragment):
        outputs.output_dir(bad)


def test_a_file_or_a_file_parent_is_not_a_folder(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        outputs.output_dir(f)
    with pytest.raises(InputError, match="is a file"):
        outputs.output_dir(f / "sub")
    with pytest.raises(InputError, match="is a file"):
        outputs.output_file(f / "r.json", "--report", (".json",))


def test_checking_creates_nothing(tmp_path):
    outputs.output_dir(tmp_path / "a" / "b")
    outputs.output_file(tmp_path / "c" / "r.json", "--report", (".json",))
    assert list(tmp_path.iterdir()) == []


def test_file_names_need_their_suffix_and_no_folder(tmp_path):
    with pytest.raises(InputError, match=r"\.json"):
        outputs.output_file(tmp_path / "r.txt", "--report", (".json",))
    with pytest.raises(InputError, match="is a folder"):
        outputs.output_file(tmp_path, "--report", (".json",))


def test_atomic_write_replaces_a_symlink_and_leaves_its_target(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    link = tmp_path / "out.json"
    link.symlink_to(victim)
    outputs.write_text(link, "new")
    assert victim.read_text() == "keep me"
    assert not link.is_symlink() and link.read_text() == "new"


def test_a_failed_write_leaves_nothing(tmp_path):
    final = tmp_path / "x.csv"
    with pytest.raises(RuntimeError):
        with outputs.atomic_path(final) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_remove_owned_removes_links_not_targets(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (tmp_path / "latte.png").symlink_to(victim)
    (tmp_path / "mine.txt").write_text("not owned")
    assert outputs.remove_owned(tmp_path, ["latte.png", "foam.npy"]) == ["latte.png"]
    assert victim.read_text() == "keep me" and (tmp_path / "mine.txt").exists()


def test_shown_cuts_long_values():
    assert len(outputs.shown("9" * 300)) <= 60
    assert outputs.shown("abc") == "'abc'"
    assert os.path.sep  # noqa: the module is importable without side effects


def test_an_unwritable_folder_is_found_before_the_work(tmp_path, monkeypatch):
    # As root every folder is writable, so the refusal is provoked where the probe is made.
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(outputs.tempfile, "mkstemp", refuse)
    with pytest.raises(InputError, match="cannot write into"):
        outputs.output_dir(tmp_path / "new")
    with pytest.raises(InputError, match="cannot write into"):
        outputs.output_file(tmp_path / "r.json", "--report", (".json",))


def test_runtime_warnings_of_a_refused_input_are_not_shown(capsys, monkeypatch):
    import warnings

    from lattebot import cli

    def noisy(args):
        warnings.warn("overflow encountered in multiply", RuntimeWarning)
        raise InputError("bad input")

    parser = cli.build_parser()
    args = parser.parse_args(["fk", *["0"] * 7])
    args.func = noisy
    monkeypatch.setattr(cli.argparse.ArgumentParser, "parse_args", lambda self, argv=None: args)
    assert cli.main(["fk", *["0"] * 7]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "lattebot fk: error: bad input"
