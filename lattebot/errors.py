"""Exception types for everything a user can get wrong.

Every error a user can trigger derives from :class:`LattebotError`, so the CLI can print
a clear message instead of a traceback.
"""

import os


class LattebotError(Exception):
    """Base class of all user-facing lattebot errors."""


class InputError(LattebotError, ValueError):
    """An argument has the wrong shape, a NaN, or a value outside its domain."""


class NotRigidError(InputError):
    """A 4x4 matrix is not a rigid transform (rotation part not orthonormal, det != 1)."""


class UnreachableError(LattebotError):
    """A pose lies outside the arm's reach. ``distance`` says by how much (metres)."""

    def __init__(self, message: str, distance: float = float("nan")) -> None:
        super().__init__(message)
        self.distance = distance


class JointLimitError(LattebotError):
    """A configuration lies outside the joint limits."""


class ConvergenceError(LattebotError):
    """A local solver could not converge, typically because its seed is too far away."""


#: Largest file any command reads (bytes) unless it names a smaller cap: see docs/limits.md.
MAX_INPUT_BYTES = 64 * 1024 * 1024


def read_user_text(path: "str | os.PathLike[str]", what: str, expected: str,
                   max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The text of a file a user named, or an :class:`InputError` that says what was wrong.

    ``what`` names the file ("pour program"), ``expected`` says what would work ("a CSV file").
    At most ``max_bytes`` are read: a larger file (or an endless one such as /dev/zero) is refused
    with a message naming the cap.
    """
    from pathlib import Path

    if path is None or str(path).strip() == "":
        raise InputError(f"the {what} path is empty; give {expected}")
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise InputError(f"{what} {_short(p)} does not exist; give {expected}") from None
    except IsADirectoryError:
        raise InputError(f"{what} {_short(p)} is a directory; give {expected}") from None
    except OSError as exc:
        raise InputError(f"cannot read {what} {_short(p)}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise InputError(f"{what} {_short(p)} is larger than the {max_bytes / 2**20:g} MiB cap on {what} files "
                         "(docs/limits.md); give a smaller file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {_short(p)} is not a UTF-8 text file; give {expected}") from None
    if "\x00" in text:
        raise InputError(f"{what} {_short(p)} contains NUL bytes, so it is not a text file; give {expected}")
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _short(p: "os.PathLike[str]", limit: int = 120) -> str:
    r = repr(str(p))
    return r if len(r) <= limit else r[: limit - 4] + "...'"
