"""Writing a command's outputs safely: paths refused before any work, atomic writes (a file is whole or absent; a
full disk is named), the exclusive lock of an output directory, and text and JSON writers (NaN as null)."""

from __future__ import annotations

import errno
import fcntl
import json
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from .errors import OutputPathError

LOCK_NAME = ".dmsnn.lock"


def _writable_ancestor(path: Path, what: str) -> None:
    """The nearest existing ancestor of ``path`` must be a directory this process can write into."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputPathError(f"{what} {path} lies under {parent}, which is a file")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputPathError(f"{what} {path} cannot be written: no write permission in {parent}")
            return


def _name_fits(path: Path, what: str) -> None:
    """Each component of ``path`` within the file system's name limit (checked, not left to the write)."""
    limit = _name_max(path)
    for part in path.parts:
        if len(os.fsencode(part)) > limit:
            raise OutputPathError(
                f"{what}: the name {part[:40]}... is longer than the file system allows ({limit} bytes)"
            )


def _name_max(path: Path) -> int:
    for parent in path.absolute().parents:
        try:
            return int(os.pathconf(parent, "PC_NAME_MAX"))
        except (OSError, ValueError):
            continue
    return 255


def check_output_file(path: str | Path, what: str = "output file") -> Path:
    """Refuse, before any work, a file output that is a directory or cannot be created; returns the path."""
    path = Path(path)
    _name_fits(path, what)
    if path.is_dir():
        raise OutputPathError(f"{what} {path} is a directory; give a file name")
    _writable_ancestor(path, what)
    return path


def check_output_dir(path: str | Path, what: str = "output directory") -> Path:
    """Refuse, before any work, a directory output that is a file or cannot be created; returns the path."""
    path = Path(path)
    _name_fits(path, what)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{what} {path} is a file, not a directory")
    _writable_ancestor(path, what)
    return path


# what a write that ran out of room raises, and how the refusal says it
DISK_FULL = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is used up"}


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Write via a temporary file in the same directory, fsync, then rename over ``path``.

    The file gets the mode a plain ``open`` would give it (0666 less the umask), not the
    temporary file's 0600. A disk that fills (ENOSPC, EDQUOT) is an :class:`OutputPathError` naming ``path``;
    as on any failure, the old file is left as it was and the temporary file removed.
    """
    path = Path(path)
    try:
        return _write_and_rename(path, write)
    except OSError as exc:
        if exc.errno not in DISK_FULL:
            raise
        raise OutputPathError(
            f"cannot write {path}: {DISK_FULL[exc.errno]} ({exc.strerror}); any older {path.name} is "
            "unchanged: free some space or write elsewhere"
        ) from exc


def _write_and_rename(path: Path, write: Callable[[IO[bytes]], None]) -> Path:
    """:func:`atomic_write`'s steps, removing the temporary file on any failure."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@contextmanager
def locked_dir(path: str | Path, what: str = "directory") -> Iterator[Path]:
    """Hold an exclusive lock on directory ``path`` (created if need be) for the block: a second process that
    asks for it meanwhile gets OutputPathError at once (naming the holder's pid) instead of writing beside the
    first. The lock is the kernel's (``flock`` on ``path/.dmsnn.lock``): it ends with the process, so a killed
    run leaves no stale lock. The lock file is opened without following links and used only when it is a regular
    file of this user's with no other name: a planted symlink or hard link would have the run truncate and write
    the file it points to."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o666 & ~_umask())
    except OSError as exc:
        kind = "a symbolic link" if lock.is_symlink() else f"not openable ({exc.strerror})"
        raise OutputPathError(
            f"{what} {path}: its lock file {LOCK_NAME} is {kind}; it must be a regular file of this user's "
            "(remove it: a run makes a new one)"
        ) from None
    try:
        found = _lock_file_problem(os.fstat(fd))
        if found:
            raise OutputPathError(
                f"{what} {path}: its lock file {LOCK_NAME} is {found}; it must be a regular file of this user's "
                "with one name (remove it: a run makes a new one)"
            )
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            raise OutputPathError(
                f"{what} {path} is in use by another dmsnn run (pid {holder}); wait for it to end or give another "
                f"{what}"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield path
    finally:
        os.close(fd)  # releases the lock


def _lock_file_problem(st: os.stat_result) -> str | None:
    """What makes an opened lock file unsafe to truncate and write (None: nothing)."""
    if not stat.S_ISREG(st.st_mode):
        return "not a regular file"
    if st.st_uid != os.geteuid():
        return f"owned by uid {st.st_uid}, not {os.geteuid()}"
    if st.st_nlink != 1:
        return f"a file with {st.st_nlink} names (a hard link)"
    return None


def _umask() -> int:
    """The process umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_text(path: str | Path, text: str) -> Path:
    """Atomically write ``text`` (UTF-8)."""
    return atomic_write(path, lambda fh: fh.write(text.encode()))


def write_json(path: str | Path, data: Any) -> Path:
    """Atomically write ``data`` as indented JSON (NaN written as null)."""
    return write_text(path, json.dumps(jsonable(data), indent=2, allow_nan=False))


def jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
