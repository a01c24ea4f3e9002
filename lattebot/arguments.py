"""Argument types for the command line: numbers whose error messages do not echo a 300-digit value.

argparse's own ``type=float`` repeats whatever was typed; these cut it to 30 characters.
"""

from __future__ import annotations

import argparse


def _shown(text: str, limit: int = 30) -> str:
    return repr(text) if len(text) <= limit else repr(text[: limit - 4]) + "..."


def real(text: str) -> float:
    """A float argument (nan and inf parse, and the commands refuse them with their own message)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a number") from None


def integer(text: str) -> int:
    """An integer argument; '1e6' and '1_000_000' are accepted when they are whole numbers."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a whole number") from None
    if not value.is_integer() or abs(value) > 1e15:
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a whole number")
    return int(value)
