"""Progress bars on stderr, drawn only on a terminal: in a log file or a pipe each redraw of the line would be kept
(thousands of them in a training run's log)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from tqdm import tqdm


def progress_bar(iterable: Iterable[Any] | None = None, *, show: bool, desc: str, unit: str, **options: Any) -> tqdm:
    """A tqdm bar over ``iterable`` (or one updated by hand), left off the screen when done; ``show``: draw it
    where stderr is a terminal (False: never). ``options`` go to tqdm (``total``)."""
    return tqdm(iterable, desc=desc, unit=unit, disable=None if show else True, leave=False, **options)
