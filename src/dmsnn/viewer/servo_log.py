"""The servo loops' observer that logs each control period to a :class:`~.recording.Recording`.

Entities (docs/viewer.md), on the ``step`` timeline (one step per control period, counted over the whole run):

- every world: ``joints/q`` (rad; the cable world: gripper pose, m, m, rad), ``command/v_desired`` (the task's
  units per second), ``command/decoded`` (the controller's joint velocity, rad/s) and ``command/applied`` (after
  the joint limits), ``trial`` (a text line at each trial's start and end);
- the DMSNN: ``network/output_spikes`` (the output layer's raster of the period: each spike at ms since the period
  started x output neuron index) and ``network/bundles`` (the value decoded from each output bundle, in its own
  units);
- kinematic world: ``world/arm`` (the links), ``world/end_effector``, ``world/target``, ``world/straight_line``,
  ``world/path`` (at each trial's end), ``error/task_mm``;
- camera world: ``camera/image`` (JPEG) with ``camera/image/marker`` and ``camera/image/target`` (px),
  ``camera/marker`` (camera frame, m), ``error/pixel`` (u, v; px), ``error/depth_mm``;
- cable world: ``cable/contour`` and ``cable/target`` (the x-z plane, m), ``cable/gripper``,
  ``error/contour_rms_mm``.

Colours and sizes are logged once per entity, as static components, and each period only the data: a Rerun log call
costs about 0.1 ms plus what its archetype's conversions cost (docs/viewer.md, Size and cost).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control.controllers import Controller, DmsnnController
from ..control.observer import CableStep, CameraStep, KinematicStep, StepRecord
from ..control.servo import Trial
from ..robots import link_points
from ..trained import TrainedModel
from .recording import Recording

JPEG_QUALITY = 80  # a ur3-planar run took 11 kB a 640 x 480 frame with its other records (900 kB raw)
OUTPUT_COLOUR = (220, 40, 40)
TARGET_COLOUR = (40, 160, 40)
PATH_COLOUR = (40, 90, 220)


def _in_3d(point: np.ndarray) -> np.ndarray:
    """A task-space point or chain (..., 2 or 3) in 3-D: a planar task lies in the z = 0 plane."""
    p = np.asarray(point, dtype=float)
    return p if p.shape[-1] == 3 else np.concatenate([p, np.zeros((*p.shape[:-1], 3 - p.shape[-1]))], axis=-1)


def _plane_xz(points_m: np.ndarray) -> np.ndarray:
    """The cable world's (x, z) points (n, 2) as 3-D points in the y = 0 plane."""
    p = np.asarray(points_m, dtype=float)
    return np.stack([p[:, 0], np.zeros(len(p)), p[:, 1]], axis=1)


def _styles(rr: Any) -> dict[str, Any]:
    """The static look of each drawn entity (colour, point radius or line width), by entity path."""
    return {
        "world/arm": rr.LineStrips3D.from_fields(radii=0.006),
        "world/end_effector": rr.Points3D.from_fields(colors=[PATH_COLOUR], radii=0.008),
        "world/target": rr.Points3D.from_fields(colors=[TARGET_COLOUR], radii=0.01),
        "world/straight_line": rr.LineStrips3D.from_fields(colors=[TARGET_COLOUR]),
        "world/path": rr.LineStrips3D.from_fields(colors=[PATH_COLOUR]),
        "network/output_spikes": rr.Points2D.from_fields(colors=[OUTPUT_COLOUR], radii=0.5),
        "camera/image/marker": rr.Points2D.from_fields(colors=[PATH_COLOUR], radii=4.0),
        "camera/image/target": rr.Points2D.from_fields(colors=[TARGET_COLOUR], radii=4.0),
        "camera/marker": rr.Points3D.from_fields(colors=[PATH_COLOUR], radii=0.005),
        "cable/contour": rr.LineStrips3D.from_fields(colors=[PATH_COLOUR]),
        "cable/target": rr.LineStrips3D.from_fields(colors=[TARGET_COLOUR]),
        "cable/gripper": rr.Points3D.from_fields(radii=0.004),
    }


class ServoLog:
    """A :class:`~dmsnn.control.observer.ServoObserver` logging to ``recording``; ``model``: the model servoed,
    whose arm's links the kinematic world draws (None: the end effector alone)."""

    def __init__(self, recording: Recording, model: TrainedModel | None = None) -> None:
        self.recording = recording
        self.rr = recording.rr
        self.model = model
        self.step_count = 0
        self.trials = 0
        self.controller: Controller | None = None
        self._styles = _styles(self.rr)

    def _log(self, entity: str, data: Any) -> None:
        """Log ``data`` as ``entity`` at the current step, after the entity's static look the first time."""
        style = self._styles.pop(entity, None)
        if style is not None:
            self.recording.log(entity, style, static=True)
        self.recording.log(entity, data)

    def trial_started(self, controller: Controller, index: int) -> None:
        self.controller = controller
        self.trials += 1
        self.recording.at(self.step_count)
        self._log("trial", self.rr.TextLog(f"trial {self.trials}: {controller.name} to target {index}"))
        self._log("world/path", self.rr.LineStrips3D([]))

    def step(self, record: StepRecord) -> None:
        rr = self.rr
        self.recording.at(self.step_count)
        self.step_count += 1
        self._log("joints/q", rr.Scalars(record.q))
        for entity, value in (
            ("command/v_desired", record.v_desired),
            ("command/decoded", record.commanded),
            ("command/applied", record.applied),
        ):
            if value is not None:
                self._log(entity, rr.Scalars(value))
        if record.commanded is not None and isinstance(self.controller, DmsnnController):
            self._network(self.controller)
        if isinstance(record, KinematicStep):
            self._kinematic(record)
        elif isinstance(record, CameraStep):
            self._camera(record)
        elif isinstance(record, CableStep):
            self._cable(record)

    def trial_ended(self, result: Any) -> None:
        rr = self.rr
        if isinstance(result, Trial):
            self._log("world/path", rr.LineStrips3D([_in_3d(result.path)]))
        self._log("trial", rr.TextLog(f"trial {self.trials}: {'reached' if result.success else 'not reached'}"))

    def _network(self, controller: DmsnnController) -> None:
        """The output layer's raster and the decoded bundles of the controller's last period."""
        activity = controller.last_period
        if activity is None:
            return
        rr = self.rr
        output = activity.neurons >= activity.n_inputs
        neuron = activity.neurons[output] - activity.n_inputs
        raster = np.stack([activity.spike_ms[output], neuron], axis=1).astype(np.float32)
        self._log("network/output_spikes", rr.Points2D(raster))
        self._log("network/bundles", rr.Scalars(activity.decoded))

    def _kinematic(self, record: KinematicStep) -> None:
        rr = self.rr
        if record.index == 0:
            start, target = _in_3d(record.position_m), _in_3d(record.target_m)
            self._log("world/target", rr.Points3D([target]))
            self._log("world/straight_line", rr.LineStrips3D([[start, target]]))
        if self.model is not None:
            self._log("world/arm", rr.LineStrips3D([_in_3d(link_points(self.model.robot, record.q))]))
        self._log("world/end_effector", rr.Points3D([_in_3d(record.position_m)]))
        self._log("error/task_mm", rr.Scalars(1e3 * float(np.linalg.norm(record.target_m - record.position_m))))

    def _camera(self, record: CameraStep) -> None:
        rr = self.rr
        self._log("camera/image", rr.Image(record.rgb).compress(jpeg_quality=JPEG_QUALITY))
        self._log("camera/image/marker", rr.Points2D([record.marker_px]))
        self._log("camera/image/target", rr.Points2D([record.target_px]))
        self._log("camera/marker", rr.Points3D([record.marker_m]))
        error = np.subtract(record.marker_px, record.target_px)
        self._log("error/pixel", rr.Scalars(error))
        if np.isfinite(record.depth_error_m):
            self._log("error/depth_mm", rr.Scalars(1e3 * record.depth_error_m))

    def _cable(self, record: CableStep) -> None:
        rr = self.rr
        if record.index == 0:
            self._log("cable/target", rr.LineStrips3D([_plane_xz(record.target_m)]))
        self._log("cable/contour", rr.LineStrips3D([_plane_xz(record.contour_m)]))
        gripper = _plane_xz(np.asarray(record.q[:2])[None])
        self._log("cable/gripper", rr.Points3D(gripper))
        self._log("error/contour_rms_mm", rr.Scalars(1e3 * record.rms_m))
