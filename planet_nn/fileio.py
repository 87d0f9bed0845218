"""Atomic file writing: a crash never leaves half a file behind; the one --out check.

Everything is written to a temporary name in the destination folder, flushed, fsynced and
then ``os.replace``d over the destination, which is atomic on POSIX file systems.

:func:`check_out_dir` refuses, as one :class:`~planet_nn.errors.InputError` before any work,
an output path that is an existing file (or lies below one) and a folder that cannot be
created or written (read-only file system, no permission). It creates nothing, so a refused
command leaves no empty folder behind; every command's ``--out`` goes through it (through
:func:`check_out_file` where ``--out`` names a file, as for ``planet-nn index``).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from planet_nn.errors import InputError


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_DEFAULT_MODE = _default_mode()


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on clean exit it replaces ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, _DEFAULT_MODE)  # mkstemp makes 0600; outputs are shared like any file
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def write_json_atomic(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    with atomic_open(path, "w") as f:
        json.dump(obj, f, indent=2, sort_keys=True, default=_json_default)
        f.write("\n")
    return Path(path)


def write_results(out: str | os.PathLike, results: Any, table: str) -> None:
    """An evaluation's ``OUT/results.json`` and ``OUT/table.md`` (atomically); the table is printed."""
    out = Path(out)
    write_json_atomic(out / "results.json", results)
    write_bytes_atomic(out / "table.md", (table + "\n").encode())
    print(table)


def save_torch_atomic(path: str | os.PathLike, obj: Any) -> Path:
    """``torch.save`` to ``path`` atomically (tensors, dicts of plain types only)."""
    import torch

    with atomic_open(path, "wb") as f:
        torch.save(obj, f)
    return Path(path)


def save_image_atomic(path: str | os.PathLike, image) -> Path:
    """Write a uint8/uint16 numpy image with OpenCV atomically; format from the suffix."""
    import cv2

    path = Path(path)
    ok, buf = cv2.imencode(path.suffix, image)
    if not ok:
        raise OSError(f"OpenCV could not encode an image as {path.suffix!r}")
    return write_bytes_atomic(path, buf.tobytes())


def sha256_file(path: str | os.PathLike, chunk_bytes: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(chunk_bytes):
            h.update(chunk)
    return h.hexdigest()


def _json_default(obj: Any) -> Any:
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):  # numpy scalars and arrays
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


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


def check_out_file(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Return ``path`` if a file can be written there (not a folder, its folder writable)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{flag} {path} is a folder; give the path of the file to write")
    check_out_dir(path.parent, f"{flag} {path}: its folder")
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
