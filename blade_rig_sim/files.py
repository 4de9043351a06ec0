"""Files the package reads and writes, bounded and atomic.

* :func:`read_text` reads a user's file only if it is a regular file of at most
  ``MAX_TEXT_BYTES`` and UTF-8: a device, a FIFO, a huge or a binary file is one clear error.
* :func:`atomic_output` writes to a temporary name beside the target and renames it into
  place only when the write succeeded, so a full disk or a killed process leaves either the
  old file or nothing, never a partial one.
* :func:`check_memory` refuses work whose arrays would not fit, with the estimate.
* :func:`plain_name` keeps a name from a user, a file or a peer inside its folder.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from blade_rig_sim.errors import InputError

__all__ = ["MAX_TEXT_BYTES", "MEMORY_SHARE", "atomic_output", "check_memory", "memory_budget",
           "output_dir", "plain_name", "read_text", "write_text"]


#: The largest configuration, run sheet or parameters file read [bytes].
MAX_TEXT_BYTES = 1 << 20
#: Share of the machine's memory one computation may plan to use.
MEMORY_SHARE = 0.5


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a regular file of at most ``MAX_TEXT_BYTES``.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What it is, for the error message.
    """
    p = Path(path)
    try:
        info = p.stat()
    except FileNotFoundError:
        raise InputError(f"{what}: no such file: {p}") from None
    except OSError as exc:
        raise InputError(f"{what}: cannot read {p}: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{what}: {p} is not a regular file")
    try:
        with p.open("rb") as f:
            data = f.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{what}: cannot read {p}: {exc.strerror}") from None
    if len(data) > MAX_TEXT_BYTES:
        raise InputError(f"{what}: {p} is larger than {MAX_TEXT_BYTES >> 20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what}: {p} is not UTF-8 text (byte {exc.start})") from None


@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) to write to.

    Renamed onto ``path`` when the block ends without an error, removed when it raises. Write errors
    become :class:`~blade_rig_sim.errors.InputError` naming the target.

    Parameters
    ----------
    path : str or Path
        The file to be written.
    """
    target = Path(path)
    tmp = target.with_name(f".{target.stem}.partial-{os.getpid()}{target.suffix}")
    if target.is_dir():
        raise InputError(f"cannot write {target}: it is a directory")
    try:
        output_dir(target.parent)
        yield tmp
        os.replace(tmp, target)
    except OSError as exc:
        raise InputError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        with suppress(OSError):
            tmp.unlink(missing_ok=True)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (:func:`atomic_output`).

    Parameters
    ----------
    path : str or Path
        The file.
    text : str
        Its text.
    """
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def output_dir(path: str | Path) -> Path:
    """``path`` as a directory to write into, created if need be, or one clear error.

    Parameters
    ----------
    path : str or Path
        The directory.
    """
    p = Path(path)
    if p.is_symlink() and not p.exists():
        raise InputError(f"{p} is a link to nothing, not a directory")
    if p.exists() and not p.is_dir():
        raise InputError(f"{p} is a file, not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        what = "a path through a file" if isinstance(exc, (FileExistsError, NotADirectoryError)) \
            else exc.strerror
        raise InputError(f"cannot write into {p}: {what}") from None
    if not os.access(p, os.W_OK):
        raise InputError(f"cannot write into {p}: permission denied")
    return p


def memory_budget() -> int:
    """Bytes one computation may plan to use: a share of the machine's physical memory."""
    return int(MEMORY_SHARE * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def check_memory(nbytes: float, what: str) -> None:
    """Refuse ``what`` when its arrays would need more than :func:`memory_budget`.

    Parameters
    ----------
    nbytes : float
        The estimated size of the arrays [bytes].
    what : str
        The work, as the error names it.
    """
    budget = memory_budget()
    if nbytes > budget:
        raise InputError(f"{what} would need {nbytes / 2**30:.1f} GiB of memory; the limit "
                         f"here is {budget / 2**30:.1f} GiB")


def plain_name(name: str, what: str) -> str:
    """``name`` if it names something inside a folder: one path component, not .

    or .., and no control character (a newline in a bag's name would break every line that names
    it).

    Parameters
    ----------
    name : str
        The name to check.
    what : str
        What it names, for the error message.
    """
    if (not name or name in (".", "..") or "/" in name or "\\" in name
            or any(ord(c) < 32 or ord(c) == 127 for c in name)):
        raise InputError(f"{what} {name!r} must be a plain name (no path, not . or .., no "
                         "control characters)")
    return name
