"""The one check of an output folder, made before a command does any work.

Every command that writes takes ``--out FOLDER``. :func:`check_out_dir` refuses, as one
:class:`~planet_nn.errors.InputError`, a path that is an existing file (or lies below one),
and a folder that cannot be created or written (read-only file system, no permission). It
creates nothing, so a refused command leaves no empty folder behind.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from planet_nn.errors import InputError

# OSError numbers that mean "your disk or folder", not "a bug": the CLI reports them as one line.
USER_OS_ERRORS = frozenset({errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES})


def check_out_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Return ``path`` if it is, or can be made, a writable folder; else raise InputError.

    ``flag`` names the option in the message (``--out``, ``out=`` ...).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{flag} {path} is an existing file, not a folder; choose a folder path")
    existing = path
    while not existing.exists():  # the nearest existing ancestor decides whether mkdir can work
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise InputError(f"{flag} {path} lies below {existing}, which is a file; choose a folder path")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {path} cannot be written: {existing} is {_why_not_writable(existing)}")
    return path


def os_error_message(exc: OSError) -> str:
    """One line for an OSError a user's disk or folder caused (see :data:`USER_OS_ERRORS`)."""
    where = f" {exc.filename}" if exc.filename else ""
    return f"cannot write{where}: {exc.strerror or exc}; free space or choose another --out"


def _why_not_writable(folder: Path) -> str:
    try:
        if os.statvfs(folder).f_flag & os.ST_RDONLY:
            return "on a read-only file system"
    except OSError:
        pass
    return "not writable by you (permissions)"
