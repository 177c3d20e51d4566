"""What a world is to the commands: where a config's samples come from and how its servo protocol runs.

A world is picked once from ``world.kind`` by :func:`dmsnn.worlds.make_world`; ``dmsnn train``, ``babble``,
``servo``, ``sweep`` and ``reproduce`` then ask it and never branch on its kind again (as dm_control's
``Environment`` asks its ``Task``). How one trial runs is the world's :class:`~dmsnn.control.protocol.Trials`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from ..control.observer import ServoObserver
from ..errors import DmsnnError
from ..trained import TrainedModel
from ..training.trainer import TrainingRun

Log = Callable[[str], None]
Checkpoint = Callable[[int, TrainedModel], None]  # told each training checkpoint: iterations done, the model then


@dataclass(frozen=True)
class ServoRequest:
    """What ``dmsnn servo`` was asked, the protocol's keys already resolved against the model's own section
    (``targets``, ``seed``, ``repeats``; ``repeats`` is None where the world's protocol has none). The device flags
    (``robot``, ``camera``, ``target_px``, ``dataset``, ``dry_run``) and the cable world's ``target_set`` are None /
    False when not given; ``observer`` is shown every control period (``--view`` / ``--record``; None: no one);
    ``loop``: the ``[servo]`` keys of the loop's clock and sensor latency given on the command line (``rate_hz``,
    ``sensor_delay_ms``, ``sensor_jitter_ms``, checked), over the model's own."""

    targets: int
    seed: int
    repeats: int | None = None
    controller: str = "dmsnn"
    robot: str | None = None
    camera: str | None = None
    target_px: str | None = None
    dataset: str | Path | None = None
    dry_run: bool = False
    target_set: str | None = None
    observer: ServoObserver | None = None
    loop: Mapping[str, Any] = field(default_factory=dict)

    def device_flags(self) -> dict[str, Any]:
        """The flags given that only a world with devices takes, by their command-line names."""
        flags = {"--robot": self.robot, "--camera": self.camera, "--target-px": self.target_px}
        flags |= {"--dataset": self.dataset, "--dry-run": self.dry_run or None}
        return {k: v for k, v in flags.items() if v is not None}

    def refuse_loop_flags(self, kind: str) -> None:
        """DmsnnError where the loop's flags (``--rate``, ``--sensor-delay-ms``, ``--sensor-jitter-ms``) were given
        to a world that steps by its own moves (``kind``)."""
        if self.loop:
            raise DmsnnError(
                f"--rate, --sensor-delay-ms and --sensor-jitter-ms apply to the kinematic and camera worlds; this "
                f"model's world.kind is {kind!r}, which steps by settled moves"
            )

    def refuse_cable_flags(self, kind: str) -> None:
        """DmsnnError where a flag only the cable world takes (``--target-set``) was given to a ``kind`` model."""
        if self.target_set is not None:
            raise DmsnnError(
                f'--target-set applies to cable-world models only (world.kind = "cable"); this model\'s world.kind is '
                f"{kind!r}"
            )


class World(Protocol):
    """A validated config's world: ``kind`` is its ``world.kind``; ``protocol_section`` the settings section of
    its servo protocol; ``takes_dataset`` whether it trains on a recorded babbling run (``--dataset``)."""

    kind: ClassVar[str]
    protocol_section: ClassVar[str]
    takes_dataset: ClassVar[bool]
    cfg: Mapping[str, Any]

    def train(
        self,
        dataset: str | Path | None,
        record_to: Path,
        progress: bool,
        log: Log,
        on_checkpoint: Checkpoint | None = None,
    ) -> TrainingRun:
        """Babble (or read ``dataset``) and train; a world that records its babbling saves it to ``record_to``;
        ``on_checkpoint`` is told every ``training.checkpoint_every`` iterations."""
        ...

    def babble(self, out: str | Path | None, robot: str | None, camera: str | None, dry_run: bool, log: Log) -> None:
        """``dmsnn babble``: record a babbling run to ``out`` on the chosen devices."""
        ...

    def servo(self, model: TrainedModel, model_path: str | Path, request: ServoRequest, log: Log) -> dict[str, Any]:
        """``dmsnn servo``: the protocol's summary (the JSON's fields), its table or line logged."""
        ...

    def sweep_data(
        self, dataset: str | Path | None, loaded: dict[str, dict[str, np.ndarray]], where: str
    ) -> dict[str, np.ndarray] | None:
        """The arrays a sweep's run of this config trains on (each distinct setup loaded once into ``loaded``), or
        None where the world babbles its own."""
        ...

    def sweep_run(self, data: Mapping[str, np.ndarray] | None) -> dict[str, Any]:
        """Train and servo this config for a sweep (a task of the executor): the metrics of one row."""
        ...
