"""The ``dmsnn`` command line (train, babble, servo, reproduce, sweep, tune, bench, crosscheck, export, import,
deploycheck, demo): :func:`main` runs one command and maps its failures to exit codes. The commands sit by group
(:mod:`~dmsnn.cli.world`, :mod:`~dmsnn.cli.experiments`, :mod:`~dmsnn.cli.tools`, :mod:`~dmsnn.cli.nir`), their
arguments in :mod:`~dmsnn.cli.parser`."""

from __future__ import annotations

import os
import signal
import sys
import threading

from ..errors import DmsnnError
from .common import shown
from .parser import build_parser


class Terminated(BaseException):
    """SIGTERM, raised in the main thread as Ctrl-C raises KeyboardInterrupt, so that the same cleanups run (a
    temporary file of an atomic write is removed)."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    """Run one command; exit 2 on bad input, 130 on Ctrl-C, 143 on SIGTERM, 1 on an unexpected error
    (``--debug``: traceback)."""
    args = build_parser().parse_args(argv)
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    try:
        return args.func(args)
    except DmsnnError as exc:
        print(f"dmsnn: error: {shown(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dmsnn: interrupted; files already written are complete (writes are atomic)", file=sys.stderr)
        return 130
    except Terminated:
        print("dmsnn: terminated (SIGTERM); files already written are complete (writes are atomic)", file=sys.stderr)
        return 143
    except BrokenPipeError:  # the reader of stdout has gone (``dmsnn config | head``): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that the exit's flush does not fail too
        return 141
    except Exception as exc:
        if args.debug:
            raise
        print(
            f"dmsnn: unexpected error: {type(exc).__name__}: {shown(str(exc))} (rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
