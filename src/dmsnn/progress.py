"""Progress bars on stderr, drawn only where someone watches them live: on a terminal or in a Jupyter kernel. In a
log file or a pipe each redraw of the line would be kept (thousands of them in a training run's log)."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any

from tqdm import tqdm


def watched() -> bool:
    """Whether stderr is shown live: a terminal, or a Jupyter kernel's stream (not a terminal to Python: tqdm's own
    ``disable=None`` would hide the bar there)."""
    return sys.stderr.isatty() or "ipykernel" in sys.modules


def progress_bar(iterable: Iterable[Any] | None = None, *, show: bool, desc: str, unit: str, **options: Any) -> tqdm:
    """A tqdm bar over ``iterable`` (or one updated by hand), left off the screen when done; ``show``: draw it where
    stderr is :func:`watched` (False: never). ``options`` go to tqdm (``total``)."""
    return tqdm(iterable, desc=desc, unit=unit, disable=not (show and watched()), leave=False, **options)
