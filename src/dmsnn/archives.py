"""Reading ``.npz`` archives as untrusted input (model files, babbling runs): the zip directory and every member's
declared shape, dtype and size are checked before any array is inflated, and whatever a damaged or foreign file
raises becomes one :class:`~dmsnn.errors.ModelFileError` that names it."""

from __future__ import annotations

import os
import struct
import tokenize
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ModelFileError

# what reading a damaged or foreign .npz can raise (UnicodeDecodeError is a ValueError)
# zipfile raises NotImplementedError for a member of a zip version or compression it cannot read: a damaged field
NPZ_READ_ERRORS = (zipfile.BadZipFile, zlib.error, KeyError, ValueError, OSError, EOFError, NotImplementedError)
MAX_MEMBER_BYTES = 4 << 30  # any array of a model file, as its .npy header declares it (the weights of 20M synapses)
MAX_DIRECTORY_BYTES = 64 << 10  # the zip directory of a model or dataset file: a few members of short names
MAX_LISTED = 64  # members a zip directory may list before its names are read (the names then say which is extra)


def check_directory(where: str, path: str | Path, allowed: Mapping[str, Member], holds: str) -> None:
    """ModelFileError, from the zip's end record alone (before its directory is parsed or any member opened), for
    an archive that lists more members than ``allowed`` names or a directory larger than a few members need; then,
    from the directory's names, for a member ``allowed`` does not name. A file that is no zip is left to the
    reader (its error)."""
    with open(path, "rb") as fh:
        size = fh.seek(0, os.SEEK_END)
        fh.seek(max(0, size - (22 + 0xFFFF)))  # the end record: 22 bytes and a comment of at most 64 KiB
        tail = fh.read()
        at = tail.rfind(b"PK\x05\x06")
        if at < 0 or at + 22 > len(tail):
            return
        _, _, _, _, entries, dir_bytes, _, _ = struct.unpack("<4s4H2LH", tail[at : at + 22])
        locator = tail[at - 20 : at] if at >= 20 else b""
        if (entries == 0xFFFF or dir_bytes == 0xFFFFFFFF) and locator[:4] == b"PK\x06\x07":  # zip64: the real counts
            fh.seek(struct.unpack("<Q", locator[8:16])[0])
            record = fh.read(56)
            if len(record) == 56 and record[:4] == b"PK\x06\x06":
                entries, dir_bytes = struct.unpack("<QQ", record[32:48])
    names = ", ".join(f"{n}.npy" for n in allowed)
    if entries > MAX_LISTED:
        raise ModelFileError(f"{where} lists {entries} members; {holds} holds at most {len(allowed)} ({names})")
    if dir_bytes > MAX_DIRECTORY_BYTES:
        raise ModelFileError(
            f"{where}: its zip directory is {dir_bytes} bytes; {holds} needs at most {MAX_DIRECTORY_BYTES} "
            f"({len(allowed)} members: {names})"
        )
    with zipfile.ZipFile(path) as zf:
        listed = zf.namelist()
    for name in listed:
        stem = name[: -len(".npy")] if name.endswith(".npy") else name
        if stem not in allowed or stem == name:
            raise ModelFileError(f"{where} is not {holds}: unexpected array {stem[:80]!r} ({holds} holds only {names})")
    if len(listed) != len(set(listed)):
        raise ModelFileError(f"{where} lists a member twice ({holds} holds each of {names} at most once)")


def npz_members(path: str | Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of each ``.npy`` member of an ``.npz``, read from the member headers alone (nothing else is
    inflated), so that a caller can refuse declared sizes before reading; ValueError for a member that is not a
    plain array."""
    out: dict[str, tuple[tuple[int, ...], np.dtype]] = {}
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            if not info.filename.endswith(".npy"):
                raise ValueError(f"member {info.filename!r} is not a .npy array")
            with zf.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                try:
                    shape, _, dtype = read(fh)
                except (SyntaxError, tokenize.TokenError) as exc:  # what NumPy's header parser lets through
                    raise ValueError(f"member {info.filename!r} has a corrupt .npy header") from exc
            if dtype.hasobject:
                raise ValueError(f"member {info.filename!r} holds Python objects")
            out[info.filename[: -len(".npy")]] = (tuple(int(n) for n in shape), dtype)
    return out


@dataclass(frozen=True)
class Member:
    """What an ``.npz`` member may be: its rank (None: any), the dtype kinds allowed (``dtype.kind`` letters) and
    how they are named in errors, the item size (None: any) and the most bytes it may declare."""

    rank: int | None
    kinds: str
    kinds_text: str
    itemsize: int | None = None
    max_bytes: int = MAX_MEMBER_BYTES


def check_members(
    where: str, members: Mapping[str, tuple[tuple[int, ...], np.dtype]], allowed: Mapping[str, Member], holds: str
) -> None:
    """ModelFileError, before any array is read, for a member of ``members`` (:func:`npz_members`) that ``allowed``
    does not name, or of the wrong rank or kind, or declaring more bytes than its bound. ``where`` starts each
    message (e.g. "model file PATH"); ``holds`` ends the size one ("more than a model holds")."""
    for name, (shape, dtype) in members.items():
        rule = allowed.get(name)
        if rule is None:
            raise ModelFileError(f"{where}: unexpected array {name!r}")
        if rule.rank is not None and len(shape) != rule.rank:
            raise ModelFileError(f"{where}: {name} must have {rule.rank} dimensions, got shape {shape}")
        if dtype.kind not in rule.kinds or (rule.itemsize is not None and dtype.itemsize != rule.itemsize):
            raise ModelFileError(f"{where}: {name} must hold {rule.kinds_text}, got dtype {dtype}")
        size = int(np.prod(shape, dtype=object)) * dtype.itemsize
        if size > rule.max_bytes:
            raise ModelFileError(
                f"{where}: {name} declares shape {shape} ({size / 2**30:.3g} GiB), more than {holds} holds"
            )


def read_checked_npz(where: str, path: str | Path, allowed: Mapping[str, Member], holds: str) -> dict[str, np.ndarray]:
    """Every array of the npz file at ``path``, once :func:`check_directory` and :func:`check_members` passed
    (``where`` starts each message, e.g. "babbling run PATH"; ``holds`` ends the size one); ModelFileError if it
    does not exist or is corrupt (a recording: the babbling runs of the camera and cable worlds)."""
    if not Path(path).is_file():
        raise ModelFileError(f"{where} does not exist")
    try:
        check_directory(where, path, allowed, holds)
        check_members(where, npz_members(path), allowed, holds)
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except ModelFileError:
        raise
    except NPZ_READ_ERRORS as exc:
        raise ModelFileError(f"{where} is corrupt ({type(exc).__name__}: {exc})") from exc
