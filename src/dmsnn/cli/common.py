"""What the commands share: the arguments several take (CONFIG and --set, the devices, the executor, the viewer),
a flag's check by the validator of its config key, and the terminal-safe printing of paths and values."""

from __future__ import annotations

import argparse
import contextlib
import re
from typing import Any

from ..config import preset_names

TARGET_SET_KEY = ("shape_servo", "target_set")  # --target-set is checked as this config key
LOOP_FLAGS = (  # dmsnn servo's flags of the loop's clock and sensor latency: flag, argparse dest, [servo] key
    ("--rate", "rate", "rate_hz"),
    ("--sensor-delay-ms", "sensor_delay_ms", "sensor_delay_ms"),
    ("--sensor-jitter-ms", "sensor_jitter_ms", "sensor_jitter_ms"),
)
DEFAULT_CONFIG = "planar2dof"  # of the commands whose CONFIG may be left out (None until resolved: given or not)

_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")  # C0, DEL and C1: what a terminal may act on instead of show


def shown(text: str, keep: str = "") -> str:
    """``text`` for the terminal: each control character but those in ``keep`` as its Python escape (``\\x1b``),
    so that a path or value printed cannot move the cursor, recolour the screen or forge a line of output."""
    return _CONTROL.sub(lambda m: m[0] if m[0] in keep else m[0].encode("unicode_escape").decode(), text)


def say(text: str) -> None:
    """Print a message (lines: newlines kept) with its other control characters escaped (:func:`shown`)."""
    print(shown(text, keep="\n"))


def add_config_args(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument(
        "config",
        nargs=None if required else "?",
        help=f"TOML file or preset name ({', '.join(preset_names())})" + ("" if required else f"; {DEFAULT_CONFIG}"),
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override any config value, e.g. --set training.iterations=500 (repeatable)",
    )


def add_device_args(p: argparse.ArgumentParser) -> None:
    """``--robot``, ``--camera`` and ``--dry-run`` of the UR3 commands that move an arm."""
    p.add_argument("--robot", metavar="sim|ur:HOST", help="UR3: the MuJoCo arm (default) or a UR at HOST")
    p.add_argument(
        "--camera", metavar="sim|realsense[:SERIAL]", help="UR3: the rendered camera (default) or a RealSense"
    )
    p.add_argument("--dry-run", action="store_true", help="read the sensors, print the commands, send none")


def checked_flag(name: str, value: object, section: str, key: str) -> Any:
    """A command-line value checked by the validator of config key ``section.key`` (section "cli": CLI_FLAGS[key])."""
    from ..config import CLI_FLAGS, SCHEMA

    return (CLI_FLAGS if section == "cli" else SCHEMA[section])[key](name, value)


def given_or(value: object, default: object) -> object:
    """A flag's value, or ``default`` where it was not given (flags default to None, so a command can tell)."""
    return default if value is None else value


def add_executor_args(p: argparse.ArgumentParser, workers: int | None, runs: str) -> None:
    """--workers N (an embedded Dask cluster) or --scheduler ADDRESS (a running one) for the parallel ``runs``."""
    where = p.add_mutually_exclusive_group()
    default = "the number of cores" if workers is None else str(workers)
    where.add_argument(
        "--workers", type=int, default=workers, help=f"{runs} run in this many local processes (default {default})"
    )
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help=f"{runs} run on the Dask cluster of this scheduler ('dask scheduler' + 'dask worker') instead",
    )


def add_view_args(p: argparse.ArgumentParser, what: str) -> None:
    """``--view`` and ``--record FILE.rrd``: watch ``what`` in the Rerun viewer, live or later (docs/viewer.md)."""
    p.add_argument(
        "--view",
        action="store_true",
        help=f'watch {what} live in the Rerun viewer (spawned; the optional extra: pip install -e ".[viewer]")',
    )
    p.add_argument(
        "--record",
        metavar="FILE.rrd",
        help=f"save a Rerun recording of {what} here, written whole at the end (open it with: rerun FILE.rrd)",
    )


def open_recording(args: argparse.Namespace, name: str) -> contextlib.AbstractContextManager[Any]:
    """The Rerun :class:`~dmsnn.viewer.Recording` of ``--view`` / ``--record`` (None without either), opened before
    any work so that a missing extra or an unwritable file is refused first."""
    if not args.view and args.record is None:
        return contextlib.nullcontext()
    from ..outputs import check_output_file
    from ..viewer import Recording

    if args.record is not None:
        check_output_file(args.record, "--record")
    return Recording(name, view=args.view, record_to=args.record)


def make_executor(args: argparse.Namespace) -> Any:
    """The :class:`~dmsnn.executor.Executor` of --workers / --scheduler (connected on first use)."""
    from ..executor import Executor, default_workers

    if args.scheduler is not None:
        return Executor(scheduler=args.scheduler)
    workers = min(default_workers(), 64) if args.workers is None else args.workers
    return Executor(workers=checked_flag("--workers", workers, "cli", "workers"))
