"""Fixtures of the command-line input tests (helpers: cli_helpers.py)."""

import pytest
from cli_helpers import run_cli


@pytest.fixture
def cli(capsys):  # type: ignore[no-untyped-def]
    """``cli([...]) -> (exit status, stdout, stderr)`` of ``lattebot.cli.main``, in-process."""
    return lambda argv: run_cli([str(a) for a in argv], capsys)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    """Run in an empty working folder, so that anything written outside --out shows."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
