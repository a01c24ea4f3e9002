"""Helpers for the command-line input tests: run ``lattebot.cli.main`` in-process and collect the
exit status and what it printed, and the rule every run must keep."""

from __future__ import annotations

from pathlib import Path

import pytest

from lattebot.cli import main


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of one in-process run; argparse's exits count as statuses."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: usage errors exit 2
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file() or p.is_symlink()}


def assert_clean_refusal(code: int, err: str, *fragments: str) -> None:
    """Exit 2, one error line (argparse's usage lines aside), naming each fragment; no traceback."""
    assert code == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("usage:", "  ", "note:"))]
    assert len(lines) == 1, err
    for f in fragments:
        assert f in err, (f, err)


def no_partial_files(folder: Path) -> None:
    """No temporary file of an interrupted atomic write is left, and no file is empty."""
    for p in files_under(folder):
        assert not (p.name.startswith(".") and p.name.endswith((".part", ".csv", ".png", ".json", ".npy", ".mp4",
                                                                ".xml"))), p
        assert p.is_symlink() or p.stat().st_size > 0, p


@pytest.fixture
def cli(capsys):  # type: ignore[no-untyped-def]
    """``cli([...]) -> (exit status, stdout, stderr)`` of ``lattebot.cli.main``, in-process
    (a fixture: import it into a test module with ``from cli_helpers import cli``)."""
    return lambda argv: run_cli([str(a) for a in argv], capsys)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    """Run in an empty working folder, so that anything written outside --out shows."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
