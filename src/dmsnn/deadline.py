"""Calls that must answer within a deadline: a network peer that accepts a connection and then stays silent
must not hold a command for ever (Dask's and ur_rtde's own timeouts cover the TCP connect, not what follows)."""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


class DeadlinePassed(TimeoutError):
    """The call had not returned at its deadline (raised by :func:`call_within`, never by the call itself)."""


def call_within(
    fn: Callable[[], T], seconds: float, name: str = "dmsnn-deadline", on_late: Callable[[T], None] | None = None
) -> T:
    """``fn()``'s result, or its exception; DeadlinePassed if it has not returned after ``seconds``.

    ``fn`` runs in a daemon thread, which is abandoned at the deadline (it cannot be interrupted); the process can
    still exit. Meant for the one blocking call that opens a connection, not for work. A result that arrives after
    the deadline is late, also when the call kept this thread from running until it returned (an extension that
    holds the GIL while it blocks): it is handed to ``on_late`` (to close the connection it opened, which nobody
    else holds) and DeadlinePassed is raised. An exception raised by ``on_late`` becomes a RuntimeWarning."""
    box: dict[str, Any] = {}
    lock = threading.Lock()

    def attempt() -> None:
        try:
            result = fn()
        except BaseException as exc:  # noqa: BLE001 -- re-raised in the calling thread
            with lock:
                box["error"] = exc
            return
        with lock:
            late = box.get("abandoned", False)
            box["result"] = result
        if late:
            _hand_over(result, on_late)

    start = time.monotonic()
    thread = threading.Thread(target=attempt, name=name, daemon=True)
    thread.start()
    thread.join(seconds)
    with lock:
        if "result" not in box and "error" not in box:
            box["abandoned"] = True
            raise DeadlinePassed(f"no answer within {seconds:g} s")
    if "error" in box:
        raise box["error"]
    elapsed = time.monotonic() - start
    if elapsed > seconds:
        _hand_over(box["result"], on_late)
        raise DeadlinePassed(f"the answer came after {elapsed:.1f} s, past the deadline of {seconds:g} s")
    return box["result"]


def _hand_over(result: T, on_late: Callable[[T], None] | None) -> None:
    """Give a late result to ``on_late``; its exception becomes a warning (the caller has gone, or has its own
    error to raise)."""
    if on_late is None:
        return
    try:
        on_late(result)
    except Exception as exc:  # noqa: BLE001
        warnings.warn(f"closing what came after its deadline failed: {exc!r}", RuntimeWarning, stacklevel=2)
