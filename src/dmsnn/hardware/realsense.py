"""An Intel RealSense RGB-D camera (the paper's D415) over pyrealsense2, as a :class:`~dmsnn.sensing.Camera`.

The depth (z16) and colour (rgb8) sensors stream into one ``rs.syncer``, which pairs their frames
by timestamp; ``rs.align(rs.stream.color)`` maps each depth frame into the colour camera, so that
depth pixel (u, v) lies behind colour pixel (u, v), as the marker tracker assumes. The intrinsics
are the colour stream's, the depth scale (m per z16 unit) the depth sensor's, both read from the
device. The same path streams from an ``rs.software_device`` (``device=``), which the tests feed
with MuJoCo-rendered frames.

Every pair is checked before it is returned, as :class:`~dmsnn.hardware.URArm` checks its joint readings
(docs/hardware.md); one that fails raises :class:`~dmsnn.errors.SensorError` naming what was wrong:

- **Possible:** colour (H, W, 3) and depth (H, W) z16 of the intrinsics' width x height, a finite timestamp;
  the device's depth scale (at construction) in (0, 0.01] m per unit.
- **Fresh:** the colour frame's timestamp moves forward and its frame number is not the last one again (a
  repeated frame is stale); one that goes back is refused. It may not run ahead of this computer's clock
  by more than :data:`MAX_AHEAD_S` since the last pair, and a system-time stamp not more than that ahead
  of the wall clock nor more than :data:`MAX_AGE_S` behind it (a pair left in the syncer when the stream
  stopped).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import ConfigError, SensorError
from ..sensing.camera import CameraIntrinsics, Frame
from .errors import DeviceNotFound, import_extra

MAX_AHEAD_S = 1.0  # a timestamp this far ahead of this computer's clock is impossible
MAX_AGE_S = 0.5  # a system-time stamp older than this is a stale pair (15 frames at 30 fps)
DEPTH_SCALE_RANGE_M = (0.0, 0.01)  # m per z16 unit: D400s report 1e-3 (D405 1e-4); 65535 units = 655 m at most


def _info(rs: ModuleType, device: Any, key: Any) -> str:
    return device.get_info(key) if device.supports(key) else "?"


def select_device(rs: ModuleType, devices: Sequence[Any], serial: str | None) -> Any:
    """The device with ``serial`` (or the only one when None); DeviceNotFound listing the connected ones."""
    found = [(d, _info(rs, d, rs.camera_info.name), _info(rs, d, rs.camera_info.serial_number)) for d in devices]
    listing = "; ".join(f"{name} (serial {sn})" for _, name, sn in found) or "none connected"
    hint = "check the USB 3 cable; rs-enumerate-devices lists what librealsense sees"
    if serial is None:
        if len(found) == 1:
            return found[0][0]
        if not found:
            raise DeviceNotFound(f"no RealSense device connected ({hint})")
        raise DeviceNotFound(f"{len(found)} RealSense devices connected, choose one by serial: {listing}")
    for device, _, sn in found:
        if sn == serial:
            return device
    raise DeviceNotFound(f"no RealSense device with serial {serial}; connected: {listing} ({hint})")


def _find_profile(rs: ModuleType, device: Any, stream: Any, fmt: Any, width: int, height: int, fps: int) -> tuple:
    """(sensor, video profile) of ``device`` streaming ``stream`` in ``fmt`` at width x height (px) and fps."""
    offered = set()
    for sensor in device.query_sensors():
        for p in sensor.get_stream_profiles():
            if (p.stream_type(), p.format()) != (stream, fmt) or not p.is_video_stream_profile():
                continue
            vp = p.as_video_stream_profile()
            if (vp.width(), vp.height(), vp.fps()) == (width, height, fps):
                return sensor, vp
            offered.add(f"{vp.width()}x{vp.height()}@{vp.fps()}")
    raise ConfigError(
        f"RealSense {_info(rs, device, rs.camera_info.name)} has no {stream.name} {fmt.name} stream of "
        f"{width}x{height} at {fps} fps; it offers: {', '.join(sorted(offered)) or 'none'}"
    )


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
        raise ConfigError(f"RealSenseCamera {name} must be a positive integer; got {value!r}")
    return int(value)


class RealSenseCamera:
    """Colour + depth of one RealSense device, depth aligned to colour, as a :class:`Camera`.

    ``serial``: the device's serial number (``rs-enumerate-devices``); None takes the only connected
    device. ``width`` x ``height`` (px) at ``fps`` for both streams (the simulated D415's 640 x 480
    at 30 fps by default). ``timeout_ms``: how long :meth:`capture` waits for a depth + colour pair.
    ``device``: stream from this ``rs.device`` (e.g. an ``rs.software_device``) instead of looking
    ``serial`` up among the connected ones. Lens distortion is ignored, as in the tracker's pinhole
    model (D400 colour streams report zero coefficients). Use it as a context manager, or call
    :meth:`close`.
    """

    def __init__(
        self,
        serial: str | None = None,
        *,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        timeout_ms: int = 1000,
        device: Any = None,
    ) -> None:
        width, height, fps = (_positive_int(n, v) for n, v in (("width", width), ("height", height), ("fps", fps)))
        self.timeout_ms = _positive_int("timeout_ms", timeout_ms)
        if serial is not None and (not isinstance(serial, str) or not serial):
            raise ConfigError(f"RealSenseCamera serial must be a non-empty string or None; got {serial!r}")
        rs = import_extra("pyrealsense2")
        devices = [device] if device is not None else list(rs.context().query_devices())
        dev = select_device(rs, devices, serial)
        self.serial = _info(rs, dev, rs.camera_info.serial_number)
        depth_sensor, depth = _find_profile(rs, dev, rs.stream.depth, rs.format.z16, width, height, fps)
        color_sensor, color = _find_profile(rs, dev, rs.stream.color, rs.format.rgb8, width, height, fps)
        k = color.get_intrinsics()
        self.intrinsics = CameraIntrinsics(k.width, k.height, k.fx, k.fy, k.ppx, k.ppy)
        self.depth_scale_m = float(depth_sensor.as_depth_sensor().get_depth_scale())
        lo, hi = DEPTH_SCALE_RANGE_M
        if not lo < self.depth_scale_m <= hi:  # NaN fails too
            raise SensorError(
                f"RealSense {self.serial} reports a depth scale of {self.depth_scale_m:g} m per unit; expected "
                f"({lo:g}, {hi:g}] m (D400s: 0.001)"
            )
        self._rs = rs
        self._last: tuple[float, int, float] | None = None  # the last pair's timestamp (ms), frame number, monotonic
        name = rs.camera_info.name
        if _info(rs, depth_sensor, name) == _info(rs, color_sensor, name):  # one sensor streams both (e.g. D405)
            plan = [(depth_sensor, [depth, color])]
        else:  # the D415: "Stereo Module" and "RGB Camera"
            plan = [(depth_sensor, [depth]), (color_sensor, [color])]
        self._align = rs.align(rs.stream.color)
        self._syncer = rs.syncer()
        self._opened: list[Any] = []
        self._started: list[Any] = []
        try:
            for sensor, profiles in plan:
                sensor.open(profiles)
                self._opened.append(sensor)
                sensor.start(self._syncer)
                self._started.append(sensor)
        except BaseException:
            self.close()
            raise

    def capture(self) -> Frame:
        """The next depth + colour pair: rgb (H, W, 3) uint8, depth (H, W) float32 m (0 = no return), colour
        frame's timestamp (s, in the device's timestamp domain). SensorError if none comes within ``timeout_ms``,
        or the pair is stale or impossible (see the module's docstring)."""
        deadline = time.monotonic() + self.timeout_ms / 1e3
        while (left_ms := int((deadline - time.monotonic()) * 1e3)) > 0:
            ok, frames = self._syncer.try_wait_for_frames(left_ms)
            if ok and frames.get_depth_frame() and frames.get_color_frame():  # the syncer also emits unpaired frames
                return self._to_frame(self._align.process(frames))
        raise SensorError(
            f"RealSense {self.serial}: no depth + colour pair within {self.timeout_ms} ms (is the camera on USB 3?)"
        )

    def _to_frame(self, aligned: Any) -> Frame:
        color, depth = aligned.get_color_frame(), aligned.get_depth_frame()
        where, k = f"RealSense {self.serial}", self.intrinsics
        stamp_ms, number = self._check_fresh(where, color)
        rgb = np.array(color.get_data())  # copies: librealsense recycles the frame buffers
        raw = np.asarray(depth.get_data())
        if rgb.dtype != np.uint8 or rgb.shape != (k.height, k.width, 3):
            raise SensorError(
                f"{where}: colour frame {number} is {rgb.dtype} of shape {rgb.shape}; expected rgb8 of shape "
                f"({k.height}, {k.width}, 3), the stream's {k.width} x {k.height} px"
            )
        if raw.dtype != np.uint16 or raw.shape != (k.height, k.width):
            raise SensorError(
                f"{where}: depth frame is {raw.dtype} of shape {raw.shape}; expected z16 (uint16) of shape "
                f"({k.height}, {k.width}), the colour frame's {k.width} x {k.height} px"
            )
        z = raw.astype(np.float32) * np.float32(self.depth_scale_m)
        return Frame(rgb, z, self.intrinsics, stamp_ms / 1e3)

    def _check_fresh(self, where: str, color: Any) -> tuple[float, int]:
        """The colour frame's timestamp (ms) and frame number, if it is fresh (see the module's docstring)."""
        now = time.monotonic()
        stamp, number = color.get_timestamp(), color.get_frame_number()
        if not isinstance(stamp, int | float) or isinstance(stamp, bool) or not np.isfinite(stamp):
            raise SensorError(f"{where}: colour frame {number!r} has timestamp {stamp!r}; expected a finite time (ms)")
        if color.get_frame_timestamp_domain() == self._rs.timestamp_domain.system_time:
            age_s = time.time() - stamp / 1e3
            if age_s < -MAX_AHEAD_S:
                raise SensorError(
                    f"{where}: colour frame {number} is stamped {-age_s:.3f} s in the future (more than "
                    f"{MAX_AHEAD_S:g} s ahead of this computer's clock); the timestamp is impossible"
                )
            if age_s > MAX_AGE_S:
                raise SensorError(
                    f"{where}: colour frame {number} is stale: taken {age_s:.3f} s ago (more than {MAX_AGE_S:g} s; "
                    "the stream stopped and this pair waited in the queue)"
                )
        if self._last is not None:
            last_stamp, last_number, last_now = self._last
            if stamp < last_stamp:
                raise SensorError(
                    f"{where}: the frame timestamp went back from {last_stamp / 1e3:.3f} s to {stamp / 1e3:.3f} s "
                    f"(frame {number}; the camera restarted, or the stream is corrupt)"
                )
            if stamp == last_stamp or number == last_number:
                raise SensorError(
                    f"{where}: colour frame {number} at {stamp / 1e3:.3f} s repeats the last one (frame "
                    f"{last_number} at {last_stamp / 1e3:.3f} s): it is stale"
                )
            ahead_s = (stamp - last_stamp) / 1e3 - (now - last_now)
            if ahead_s > MAX_AHEAD_S:
                raise SensorError(
                    f"{where}: the frame timestamp jumped {(stamp - last_stamp) / 1e3:.3f} s ahead in "
                    f"{now - last_now:.3f} s of this computer's clock (at most {MAX_AHEAD_S:g} s more allowed); "
                    "the timestamp is impossible"
                )
        self._last = (float(stamp), number, now)
        return float(stamp), number

    def close(self) -> None:
        """Stop streaming and release the sensors (idempotent)."""
        while self._started:
            self._started.pop().stop()
        while self._opened:
            self._opened.pop().close()

    def __enter__(self) -> RealSenseCamera:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
