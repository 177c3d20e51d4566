"""A Rerun recording of one dmsnn command, shown live in a spawned Rerun viewer, saved to an ``.rrd`` file, or
both.

The file is written atomically when the command ends without error (:func:`~dmsnn.modelio.atomic_write`): the
recording is kept in memory (Rerun's binary stream) while the run goes on, so an interrupted run leaves no
partial ``.rrd`` and an older file of that name as it was.
"""

from __future__ import annotations

import shutil
import sys
import uuid
from pathlib import Path
from types import ModuleType, TracebackType
from typing import Any

from ..errors import DmsnnError
from ..outputs import atomic_write

INSTALL_HINT = 'pip install -e ".[viewer]"'  # the optional extra of pyproject.toml that brings the Rerun SDK
APPLICATION_ID = "dmsnn"  # what the Rerun viewer groups dmsnn's recordings under
STEP_TIMELINE = "step"  # the timeline every record is logged on: a servo period or a training checkpoint
VIEWER_FLUSH_S = 10.0  # how long the end of a run waits for the viewer to take what is still queued for it


def import_rerun(flag: str) -> ModuleType:
    """The ``rerun`` module, or a DmsnnError naming ``flag``, the extra and how to install it."""
    try:
        import rerun
    except ImportError as exc:
        raise DmsnnError(
            f"{flag} needs the Rerun SDK (rerun-sdk), the optional extra 'viewer' of dmsnn: {INSTALL_HINT}"
        ) from exc
    return rerun


def viewer_executable() -> str:
    """The Rerun viewer that ``--view`` spawns: ``rerun`` on PATH, else the one installed beside this Python (a
    virtual environment that is not activated); DmsnnError where neither is."""
    found = shutil.which("rerun")
    beside = Path(sys.executable).with_name("rerun")
    if found is None and not beside.is_file():
        raise DmsnnError(f"--view needs the Rerun viewer, the executable 'rerun' of rerun-sdk: {INSTALL_HINT}")
    return found or str(beside)


class Recording:
    """One Rerun recording (a context manager): ``view`` spawns the Rerun viewer and streams to it, ``record_to``
    saves the ``.rrd`` there at the end; at least one of the two. ``name`` is the recording's name in the viewer
    (e.g. ``servo model.npz``).

    The viewer and the file get a stream each (one recording id), so that a viewer closed during the run or never
    reached costs the run nothing (a line on stderr) and the file still holds everything. Inside the block,
    :meth:`at` sets the step every later record is logged at and :meth:`log` logs one entity; :attr:`rr` is the
    ``rerun`` module (for its archetypes)."""

    def __init__(self, name: str, *, view: bool = False, record_to: str | Path | None = None) -> None:
        if not view and record_to is None:
            raise ValueError("a Recording needs view=True or a record_to path")
        self.rr = import_rerun("--view" if view else "--record")
        self.name = name
        self.record_to = None if record_to is None else Path(record_to)
        self._viewer = viewer_executable() if view else None
        self._to_viewer: Any = None
        self._to_file: Any = None
        self._saved: Any = None

    def _stream(self, recording_id: str) -> Any:
        stream = self.rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
        stream.send_recording_name(self.name)
        return stream

    def __enter__(self) -> Recording:
        recording_id = str(uuid.uuid4())
        if self.record_to is not None:
            self._to_file = self._stream(recording_id)
            self._saved = self._to_file.binary_stream()
        if self._viewer is not None:
            self._to_viewer = self._stream(recording_id)
            self._to_viewer.spawn(executable_path=self._viewer)
        return self

    def _streams(self) -> list[Any]:
        return [s for s in (self._to_file, self._to_viewer) if s is not None]

    def at(self, step: int) -> None:
        """Log the following records at ``step`` of the :data:`STEP_TIMELINE`."""
        for stream in self._streams():
            stream.set_time(STEP_TIMELINE, sequence=step)

    def log(self, entity: str, data: Any, static: bool = False) -> None:
        """Log ``data`` (a Rerun archetype) as ``entity`` at the current step; ``static``: for every step (an
        entity's colour and size)."""
        for stream in self._streams():
            stream.log(entity, data, static=static)

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if self._to_viewer is not None:
            try:
                self._to_viewer.flush(timeout_sec=VIEWER_FLUSH_S)
            except RuntimeError as lost:  # the viewer closed or never reached: the file, if any, still has it all
                print(f"dmsnn: --view: the Rerun viewer did not get the whole run ({lost})", file=sys.stderr)
            self._to_viewer.disconnect()
        if self._to_file is not None:
            data = self._saved.read()
            self._to_file.disconnect()
            if kind is None and self.record_to is not None:
                atomic_write(self.record_to, lambda fh: fh.write(data or b""))
        self._to_viewer = self._to_file = self._saved = None
