"""Tests for dmsnn.hardware.RealSenseCamera against the real pyrealsense2, with no camera attached.

Ground truth: an ``rs.software_device`` with a z16 depth and an rgb8 colour sensor of known
intrinsics and depth units, streamed like a D415 (a thread pushes frames at 30 Hz with wall-clock
timestamps) with MuJoCo-rendered colour and depth frames of the ur3 presets. librealsense's own
syncer and ``rs.align`` run on them; the adapter's output is compared with the rendered frames, and
the marker tracker with its result on the direct MuJoCo frame. The device-lookup error runs on the
real (empty) device list of this machine. Skipped without pyrealsense2 (``.ci/run`` installs it).
"""

from __future__ import annotations

import os
import sys
import threading
import time

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from dmsnn.config import load_config  # noqa: E402
from dmsnn.errors import ConfigError, SensorError  # noqa: E402
from dmsnn.hardware import DeviceNotFound, HardwareNotInstalled, RealSenseCamera  # noqa: E402
from dmsnn.hardware.errors import import_extra  # noqa: E402
from dmsnn.hardware.realsense import select_device  # noqa: E402
from dmsnn.robots import make_robot  # noqa: E402
from dmsnn.sensing import Camera, CameraIntrinsics, MarkerTracker  # noqa: E402
from dmsnn.worlds.camera import make_scene  # noqa: E402
from dmsnn.worlds.camera.rendered_arm import MujocoCameraArm  # noqa: E402

pytestmark = pytest.mark.hardware

DEPTH_UNITS_M = 1e-4  # not the D415's 1 mm default, so that a scale assumed instead of read would show
SERIAL = "sim-d415"
SMALL = CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)  # a small stream for the tests that need no scene


@pytest.fixture(scope="module")
def rs():
    return pytest.importorskip("pyrealsense2")


class SoftwareD415:
    """A software RealSense device streaming the frame pair last given to :meth:`show` at ``fps``.

    Both streams have intrinsics ``k``; the depth camera sits ``baseline_m`` along -x of the colour
    camera (p_colour = p_depth + (baseline_m, 0, 0)), as the D415's left imager does (about 15 mm).
    """

    def __init__(self, rs, k: CameraIntrinsics, serial: str = SERIAL, fps: int = 30, baseline_m: float = 0.0) -> None:
        self.rs, self.fps = rs, fps
        self.device = rs.software_device()
        self.device.register_info(rs.camera_info.name, "Software D415")
        self.device.register_info(rs.camera_info.serial_number, serial)
        self.depth_sensor = self.device.add_sensor("Stereo Module")
        self.color_sensor = self.device.add_sensor("RGB Camera")
        self.depth_sensor.add_read_only_option(rs.option.depth_units, DEPTH_UNITS_M)
        self.depth_profile = self._add_stream(self.depth_sensor, rs.stream.depth, rs.format.z16, 2, k, uid=0)
        self.color_profile = self._add_stream(self.color_sensor, rs.stream.color, rs.format.rgb8, 3, k, uid=1)
        shift = rs.extrinsics()
        shift.rotation, shift.translation = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], [baseline_m, 0.0, 0.0]
        self.depth_profile.register_extrinsics_to(self.color_profile, shift)
        self.device.create_matcher(rs.matchers.default)
        self.timestamps_ms: list[float] = []
        self.n_pushed = 0
        self._pair: tuple[np.ndarray, np.ndarray] | None = None
        self._running = False
        self._thread: threading.Thread | None = None

    def _add_stream(self, sensor, stream, fmt, bpp: int, k: CameraIntrinsics, uid: int):
        rs = self.rs
        intr = rs.intrinsics()
        intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = k.width, k.height, k.fx, k.fy, k.cx, k.cy
        intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid, vs.fmt, vs.bpp, vs.fps = stream, 0, uid, fmt, bpp, self.fps
        vs.width, vs.height, vs.intrinsics = k.width, k.height, intr
        return sensor.add_video_stream(vs, True).as_video_stream_profile()

    def show(self, rgb: np.ndarray, depth_m: np.ndarray) -> None:
        """Stream this pair from now on; depth is quantised to z16 units, 0 where out of range (as a D415)."""
        z = np.round(depth_m / DEPTH_UNITS_M)
        z16 = np.where(np.isfinite(z) & (z > 0) & (z <= 65535), z, 0).astype(np.uint16)
        self._pair = (np.ascontiguousarray(rgb), z16)

    def _push(self, k: int) -> None:
        rgb, z16 = self._pair
        t_ms = time.time() * 1e3
        for sensor, profile, pixels in (
            (self.depth_sensor, self.depth_profile, z16),
            (self.color_sensor, self.color_profile, rgb),
        ):
            f = self.rs.software_video_frame()
            f.pixels, f.bpp = pixels, pixels.itemsize * (pixels.shape[2] if pixels.ndim == 3 else 1)
            f.stride, f.timestamp, f.frame_number = f.bpp * pixels.shape[1], t_ms, k
            f.domain, f.profile = self.rs.timestamp_domain.system_time, profile
            if pixels is z16:
                f.depth_units = DEPTH_UNITS_M
            sensor.on_video_frame(f)
        self.timestamps_ms.append(t_ms)

    def __enter__(self) -> SoftwareD415:
        self._running = True

        def stream() -> None:  # frame numbers go on across streaming blocks, as a running D415's do
            while self._running:
                self._push(self.n_pushed)
                self.n_pushed += 1
                time.sleep(1.0 / self.fps)

        self._thread = threading.Thread(target=stream, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self._running = False
        self._thread.join()


def _sim(preset: str) -> tuple[MujocoCameraArm, dict]:
    cfg = load_config(preset)
    return make_scene(cfg), cfg


def _pose(cfg: dict, rng: np.random.Generator) -> np.ndarray:
    """A random posture of the preset's controlled joints (rad), uniform in their ranges."""
    return make_robot(cfg["robot"]).sample_joints(rng, 1)[0]


@pytest.mark.render
@pytest.mark.parametrize("preset", ["ur3-planar", "ur3-spatial"])
def test_mujoco_frames_through_librealsense_match_the_rendered_ones(rs, preset):
    sim, cfg = _sim(preset)
    tracker = MarkerTracker.from_config(cfg["vision"])
    soft = SoftwareD415(rs, sim.intrinsics)
    try:
        with RealSenseCamera(SERIAL, device=soft.device) as cam:
            assert isinstance(cam, Camera)
            assert cam.serial == SERIAL
            # intrinsics and depth scale come from the device (float32 there: these values are exact)
            assert cam.intrinsics == sim.intrinsics
            assert cam.depth_scale_m == pytest.approx(DEPTH_UNITS_M, rel=1e-6)
            rng = np.random.default_rng(3)
            for _ in range(3):
                sim.place(_pose(cfg, rng))
                direct = sim.capture()
                soft.show(direct.rgb, direct.depth)
                first_push = len(soft.timestamps_ms)
                with soft:
                    try:
                        cam.capture()  # may be the last pair of the previous pose, still in the syncer
                    except SensorError as exc:  # if so, refused as stale
                        assert "is stale: taken" in str(exc)
                    frame = cam.capture()
                assert frame.intrinsics == sim.intrinsics
                np.testing.assert_array_equal(frame.rgb, direct.rgb)
                assert frame.rgb.dtype == np.uint8 and frame.depth.dtype == np.float32
                assert min(abs(t - 1e3 * frame.time_s) for t in soft.timestamps_ms[first_push:]) < 1e-3  # ms
                _check_depth(frame.depth, direct.depth)
                seen, truth = tracker.detect(frame), tracker.detect(direct)
                assert (seen.u, seen.v) == (truth.u, truth.v)  # the colour image is passed through unchanged
                assert abs(seen.depth_m - truth.depth_m) <= 2 * DEPTH_UNITS_M  # measured <= 0.05 mm
    finally:
        sim.close()


def _check_depth(aligned: np.ndarray, rendered: np.ndarray) -> None:
    """Aligned depth (m) against the rendered one: each pixel with a value holds the fed depth of a pixel in its
    3 x 3 neighbourhood to within one z16 unit (librealsense maps pixel footprints, so a few edge pixels take a
    neighbour's value, and rounding leaves a few holes); most pixels hold their own."""
    quantum = DEPTH_UNITS_M * (1 + 1e-5)
    fed = np.where(rendered <= 65535 * DEPTH_UNITS_M, rendered, 0.0)  # a D415 returns 0 beyond its range
    valid = aligned > 0
    assert not np.any(valid & _no_neighbour(aligned, fed, quantum))
    own = np.abs(aligned - fed) <= quantum
    assert own[fed > 0].mean() >= 0.95  # measured 0.969-0.971 over 5 poses of each preset
    assert (~valid)[fed > 0].mean() <= 0.04  # holes: measured 0.022


def _no_neighbour(aligned: np.ndarray, fed: np.ndarray, tol: float) -> np.ndarray:
    """Pixels whose aligned value is within ``tol`` of no fed value in their 3 x 3 neighbourhood."""
    pad = np.pad(fed, 1, constant_values=np.inf)
    h, w = fed.shape
    near = [
        np.abs(aligned - pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]) <= tol for dy in (-1, 0, 1) for dx in (-1, 0, 1)
    ]
    return ~np.any(near, axis=0)


def test_depth_is_mapped_into_the_colour_camera(rs):
    """A plane 1 m away seen by a depth camera 4 cm beside the colour one: f b / Z = 50 * 0.04 / 1 = 2 px shift."""
    soft = SoftwareD415(rs, SMALL, baseline_m=0.04)
    depth = np.full((SMALL.height, SMALL.width), 1.0)
    depth[:, 20:24] = 0.0  # a band with no return
    soft.show(np.zeros((SMALL.height, SMALL.width, 3), np.uint8), depth)
    with RealSenseCamera(device=soft.device, width=SMALL.width, height=SMALL.height) as cam, soft:
        cam.capture()
        aligned = cam.capture().depth
    assert np.all(aligned[:, 22:26] == 0.0)  # the band, 2 px to the right
    for col in (20, 21, 26, 27):  # where it was, and beyond it: depth (a stray rounding hole allowed)
        assert (aligned[:, col] > 0).mean() >= 0.9
    assert np.all(aligned[:, :2] == 0.0)  # nothing maps left of u = 2
    np.testing.assert_allclose(aligned[aligned > 0], 1.0)


def test_capture_times_out_when_nothing_streams(rs):
    soft = SoftwareD415(rs, SMALL)
    with RealSenseCamera(device=soft.device, width=64, height=48, timeout_ms=200) as cam:
        t0 = time.monotonic()
        with pytest.raises(SensorError, match=f"RealSense {SERIAL}: no depth \\+ colour pair within 200 ms"):
            cam.capture()
        assert 0.15 <= time.monotonic() - t0 <= 1.0
    cam.close()  # idempotent


def test_a_stream_mode_the_device_lacks_is_refused_listing_its_modes(rs):
    soft = SoftwareD415(rs, SMALL)
    with pytest.raises(ConfigError, match=r"no depth z16 stream of 1280x720 at 30 fps; it offers: 64x48@30"):
        RealSenseCamera(device=soft.device, width=1280, height=720)


def test_an_absent_device_is_reported_with_the_connected_ones(rs):
    connected = list(rs.context().query_devices())  # the real device list (empty on CI)
    serials = [d.get_info(rs.camera_info.serial_number) for d in connected]
    with pytest.raises(DeviceNotFound, match="no RealSense device with serial 000000000000; connected: ") as info:
        RealSenseCamera("000000000000")
    for serial in serials:
        assert serial in str(info.value)
    if not connected:
        assert "none connected" in str(info.value)
        with pytest.raises(DeviceNotFound, match="no RealSense device connected"):
            RealSenseCamera()


def test_device_selection_lists_names_and_serials(rs):
    a, b = SoftwareD415(rs, SMALL, serial="111"), SoftwareD415(rs, SMALL, serial="222")
    assert select_device(rs, [a.device, b.device], "222") is b.device
    assert select_device(rs, [a.device], None) is a.device
    with pytest.raises(
        DeviceNotFound, match=r"serial 333; connected: Software D415 \(serial 111\); Software D415 \(serial 222\)"
    ):
        select_device(rs, [a.device, b.device], "333")
    with pytest.raises(DeviceNotFound, match="2 RealSense devices connected, choose one by serial"):
        select_device(rs, [a.device, b.device], None)
    with pytest.raises(DeviceNotFound, match=r"connected: Software D415 \(serial 111\)"):
        RealSenseCamera("222", device=a.device)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"width": 0}, "width must be a positive integer"), ({"fps": 30.0}, "fps"), ({"timeout_ms": -1}, "timeout_ms")],
)
def test_bad_arguments_are_refused_naming_the_field(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        RealSenseCamera(**kwargs)


def test_missing_pyrealsense2_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    with pytest.raises(HardwareNotInstalled, match=r'pip install -e "\.\[hardware\]"'):
        RealSenseCamera()


def test_a_missing_libusb_is_named(monkeypatch):
    def fail(name: str):
        raise ImportError("libusb-1.0.so.0: cannot open shared object file: No such file or directory")

    monkeypatch.setattr("importlib.import_module", fail)
    with pytest.raises(HardwareNotInstalled, match="apt-get install libusb-1.0-0"):
        import_extra("pyrealsense2")
