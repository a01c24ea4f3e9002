"""Writing the files a command produces: checked before the work starts, never half-written.

One helper for every command (the brew can adopt it too):

* :func:`output_dir` / :func:`output_file` check an output name *before* any work is done and
  create nothing: an empty name, the filesystem root, a path under ``/proc``, ``/sys`` or ``/dev``,
  an existing file where a folder is wanted (or a folder where a file is wanted), a non-regular
  file (``/dev/null``) and a folder that cannot be written are refused with an
  :class:`~lattebot.errors.InputError` that says what would work.
* :func:`atomic_path` gives a temporary name in the same folder; the file appears under its real
  name only when it is complete (``os.replace``). A symlink at the output name is replaced by the
  new file, never followed, so a link to another file cannot make a command overwrite it.
* :func:`remove_owned` deletes the files a command owns in its output folder at the start of a run
  (links are removed, not followed), so a failed run never leaves old files beside new ones.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

from lattebot.errors import InputError

#: Folders a command never writes into (kernel and device file systems).
FORBIDDEN_ROOTS = ("/proc", "/sys", "/dev")


def shown(text: object, limit: int = 60) -> str:
    """``repr`` of a user-given value, cut to ``limit`` characters (a 300-digit number is not echoed)."""
    r = repr(text) if isinstance(text, str) else str(text)
    if len(r) <= limit:
        return r
    return r[: limit - 4] + "...'" if isinstance(text, str) else r[: limit - 3] + "..."


def _common(path: str | os.PathLike[str] | None, what: str, example: str = "out/run") -> Path:
    if path is None or str(path).strip() == "":
        raise InputError(f"{what} is empty; give a path such as {example}")
    if "\x00" in str(path):
        raise InputError(f"{what} contains a NUL character")
    p = Path(path)
    absolute = Path(os.path.abspath(p))
    if absolute == Path(absolute.anchor):
        raise InputError(f"{what} {shown(str(path))} is the filesystem root; give a path of its own such as {example}")
    real = Path(os.path.realpath(absolute))
    for root in FORBIDDEN_ROOTS:
        for candidate in (absolute, real):
            if candidate == Path(root) or Path(root) in candidate.parents:
                raise InputError(f"{what} {shown(str(path))} is under {root}, which holds no ordinary files; "
                                 f"give a path such as {example}")
    return p


def _writable_ancestor(p: Path, what: str, shown_path: str) -> None:
    """The nearest existing folder at or above ``p`` must be a folder we can create files in."""
    a = Path(os.path.abspath(p))
    while not os.path.lexists(a):
        a = a.parent
    if not a.is_dir():
        raise InputError(f"{what} {shown_path}: {str(a)!r} is a file, so no folder can be made there; "
                         "give a path whose parents are folders")
    try:
        fd, probe = tempfile.mkstemp(dir=a, prefix=".lattebot-probe-")
    except OSError as exc:
        raise InputError(f"{what} {shown_path}: cannot write into {str(a)!r} ({exc.strerror or exc}); "
                         "give a folder you can write to") from None
    os.close(fd)
    os.unlink(probe)


def output_dir(path: str | os.PathLike[str] | None, what: str = "--out") -> Path:
    """Check that ``path`` can be used as an output folder; creates nothing. Returns it as a Path."""
    p = _common(path, what)
    s = shown(str(path))
    if os.path.lexists(p) and not p.is_dir():
        kind = "a symlink" if p.is_symlink() else ("a file" if p.is_file() else "not a folder")
        raise InputError(f"{what} {s} exists and is {kind}, not a directory; give a folder (it is created if needed)")
    _writable_ancestor(p, what, s)
    return p


def output_file(path: str | os.PathLike[str] | None, what: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Check that ``path`` can be written as a file (replacing a regular file or a link there);
    creates nothing. ``suffixes`` (such as ``(".json",)``) are the endings allowed."""
    p = _common(path, what, "out/run" + (suffixes[0] if suffixes else ".txt"))
    s = shown(str(path))
    if str(path).endswith(("/", os.sep)) or (p.is_dir() and not p.is_symlink()):
        raise InputError(f"{what} {s} is a folder; give a file name such as {p / ('out' + (suffixes[0] if suffixes else ''))}")
    if os.path.lexists(p) and not p.is_symlink():
        mode = os.lstat(p).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(f"{what} {s} exists and is not a regular file; give an ordinary file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"{what} {s} must end in {' or '.join(suffixes)}")
    _writable_ancestor(p.parent if str(p.parent) else Path("."), what, s)
    return p


def make_dir(p: Path, what: str = "--out") -> Path:
    """Create the output folder (after validation), as a one-line error if that fails."""
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create {what} folder {shown(str(p))}: {exc.strerror or exc}") from None
    return p


def remove_owned(folder: Path, names: Iterable[str]) -> list[str]:
    """Delete the files ``names`` that a command owns in ``folder`` (links are removed, not
    followed; folders are left alone). Returns the names removed."""
    removed = []
    for name in names:
        p = folder / name
        if p.is_symlink() or p.is_file():
            try:
                p.unlink()
            except OSError as exc:
                raise InputError(f"cannot remove the old {str(p)!r}: {exc.strerror or exc}") from None
            removed.append(name)
    return removed


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary name in ``final``'s folder, with the same suffix, that becomes ``final`` when the
    block ends without an exception (and is deleted otherwise). The folder is created if needed."""
    final = Path(final)
    folder = final.parent if str(final.parent) else Path(".")
    make_dir(folder, "output")
    if final.is_dir() and not final.is_symlink():
        raise InputError(f"cannot write {str(final)!r}: a folder of that name is in the way")
    try:
        fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f".{final.stem}-", suffix=final.suffix or ".part")
    except OSError as exc:
        raise InputError(f"cannot write into {str(folder)!r}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text(final: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``final`` atomically."""
    with atomic_path(final) as tmp:
        tmp.write_text(text)
    return Path(final)


def write_bytes(final: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``final`` atomically."""
    with atomic_path(final) as tmp:
        tmp.write_bytes(data)
    return Path(final)
