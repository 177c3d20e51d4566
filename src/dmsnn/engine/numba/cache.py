"""Numba's cache, kept true to the sources: a cached kernel is dropped when any module it may inline has changed.

Numba stamps each cached kernel with its own source file only, and the kernels inline helpers from the other
modules of this package (and the Izhikevich threshold from :mod:`dmsnn.model.neurons`): after a change there, a
kernel whose own file is unchanged would load its old machine code. :func:`drop_stale` therefore keeps, beside
each cache directory, a fingerprint of all those sources (:func:`fingerprint`), and empties the cache index of
every kernel there when it differs; the kernels then compile once, and are cached again.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterable
from importlib import import_module
from pathlib import Path

from numba.core.caching import Cache
from numba.core.dispatcher import Dispatcher

MODULES = ("budget", "integrate", "parts", "propagate", "stdp", "weights")  # the modules with cached kernels
MARK = "dmsnn-kernel-sources.sha256"  # the fingerprint's file in each cache directory


def fingerprint() -> str:
    """SHA-256 of the sources compiled into the kernels: this package's modules and the neuron models'."""
    package = Path(__file__).resolve().parent
    root = package.parents[1]  # src/dmsnn
    digest = hashlib.sha256()
    for path in sorted([*package.rglob("*.py"), *(root / "model" / "neurons").glob("*.py")]):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def cached_kernels() -> list[Dispatcher]:
    """Every ``cache=True`` kernel of :data:`MODULES`."""
    modules = [import_module(f"{__package__}.{name}") for name in MODULES]
    return [
        obj
        for module in modules
        for obj in vars(module).values()
        if isinstance(obj, Dispatcher) and isinstance(obj._cache, Cache) and obj.__module__ == module.__name__
    ]


def drop_stale(kernels: Iterable[Dispatcher], stamp: str) -> int:
    """Empty the cache index of each of ``kernels`` whose cache directory's fingerprint is not ``stamp``, then
    record ``stamp`` there; returns how many were emptied."""
    by_dir: dict[str, list[Dispatcher]] = {}
    for kernel in kernels:
        by_dir.setdefault(kernel._cache.cache_path, []).append(kernel)
    dropped = 0
    for directory, group in by_dir.items():
        mark = Path(directory) / MARK
        try:
            if mark.read_text() == stamp:
                continue
        except OSError:
            pass  # no fingerprint yet
        try:
            mark.parent.mkdir(parents=True, exist_ok=True)
            for kernel in group:
                kernel._cache.flush()
            _write_atomically(mark, stamp)
        except OSError:
            continue  # a cache directory it cannot write: Numba cannot save there either
        dropped += len(group)
    return dropped


def _write_atomically(path: Path, text: str) -> None:
    """``text`` into ``path`` through a temporary file and a rename (two processes may start at once)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)
