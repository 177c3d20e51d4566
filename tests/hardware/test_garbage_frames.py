"""Garbage frames: what the RealSense adapter, the marker tracker and the visual-servo loop do with frames that
cannot be (wrong shape or dtype, sizes that differ, depth saturated or not finite), stale ones (repeated, left
in the queue), timestamps that go back or run ahead, frames that stop arriving, and a marker that jumps.

The adapter runs with pyrealsense2's real classes for its construction (an ``rs.software_device``), then is fed
fake framesets in place of librealsense's syncer, so that each fault is exactly the one named. The loop runs on
fakes of the arm and the camera.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from dmsnn.control.visual_servo import VisualServoSettings, visual_servo_trial
from dmsnn.errors import SensorError
from dmsnn.hardware import RealSenseCamera
from dmsnn.sensing import CameraIntrinsics, Frame, MarkerLost, MarkerTracker, Observation

K = CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
UNITS_M = 1e-3  # a D415's depth scale


@pytest.fixture(scope="module")
def rs():
    return pytest.importorskip("pyrealsense2")


def _image(u0: int = 30, v0: int = 20) -> np.ndarray:
    """A black image with an 8 x 8 green marker whose top-left pixel is (u0, v0)."""
    rgb = np.zeros((K.height, K.width, 3), np.uint8)
    rgb[v0 : v0 + 8, u0 : u0 + 8] = (0, 200, 0)
    return rgb


# --- the adapter ---------------------------------------------------------------------------------------------


def _software_device(rs, depth_units_m: float = UNITS_M):
    dev = rs.software_device()
    dev.register_info(rs.camera_info.name, "Software D415")
    dev.register_info(rs.camera_info.serial_number, "garbage")
    for name, stream, fmt, bpp, uid in (
        ("Stereo Module", rs.stream.depth, rs.format.z16, 2, 0),
        ("RGB Camera", rs.stream.color, rs.format.rgb8, 3, 1),
    ):
        sensor = dev.add_sensor(name)
        if stream == rs.stream.depth:
            sensor.add_read_only_option(rs.option.depth_units, depth_units_m)
        intr = rs.intrinsics()
        intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = K.width, K.height, K.fx, K.fy, K.cx, K.cy
        intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid, vs.fmt, vs.bpp, vs.fps = stream, 0, uid, fmt, bpp, 30
        vs.width, vs.height, vs.intrinsics = K.width, K.height, intr
        sensor.add_video_stream(vs, True)
    return dev


class FakeFrame:
    def __init__(self, data, stamp_ms, number, domain) -> None:
        self.data, self.stamp_ms, self.number, self.domain = data, stamp_ms, number, domain

    def get_data(self):
        return self.data

    def get_timestamp(self):
        return self.stamp_ms

    def get_frame_number(self):
        return self.number

    def get_frame_timestamp_domain(self):
        return self.domain


class FakeSet:
    def __init__(self, color: FakeFrame, depth: FakeFrame) -> None:
        self.color, self.depth = color, depth

    def get_color_frame(self):
        return self.color

    def get_depth_frame(self):
        return self.depth


class FakeSyncer:
    """Hands out the queued framesets, then times out (as librealsense's syncer does when frames stop)."""

    def __init__(self) -> None:
        self.queue: list[FakeSet] = []

    def try_wait_for_frames(self, timeout_ms: int):
        if self.queue:
            return True, self.queue.pop(0)
        time.sleep(timeout_ms / 1e3)
        return False, None


class Identity:
    def process(self, frames):
        return frames


class Fed:
    """A RealSenseCamera fed fake pairs: ``push`` queues one, ``cam.capture()`` takes it."""

    def __init__(self, rs, **kwargs) -> None:
        self.rs = rs
        self.cam = RealSenseCamera(device=_software_device(rs), width=K.width, height=K.height, **kwargs)
        self.cam._syncer, self.cam._align = FakeSyncer(), Identity()

    def push(self, stamp_ms, number, rgb=None, z16=None, domain=None) -> None:
        rgb = _image() if rgb is None else rgb
        z16 = np.full((K.height, K.width), 1000, np.uint16) if z16 is None else z16
        domain = self.rs.timestamp_domain.hardware_clock if domain is None else domain
        self.cam._syncer.queue.append(
            FakeSet(FakeFrame(rgb, stamp_ms, number, domain), FakeFrame(z16, stamp_ms, number, domain))
        )


@pytest.mark.hardware
def test_a_good_pair_passes(rs):
    fed = Fed(rs)
    fed.push(1000.0, 1)
    fed.push(1033.3, 2)
    for t in (1.0, 1.0333):
        frame = fed.cam.capture()
        assert frame.time_s == pytest.approx(t)
        assert frame.rgb.dtype == np.uint8 and frame.depth.dtype == np.float32
        np.testing.assert_allclose(frame.depth, 1.0)
    assert MarkerTracker().detect(frame).depth_m == pytest.approx(1.02, abs=1e-3)


@pytest.mark.hardware
@pytest.mark.parametrize(
    ("second", "match"),
    [
        ((1000.0, 1), r"colour frame 1 at 1\.000 s repeats the last one \(frame 1 at 1\.000 s\): it is stale"),
        ((1000.0, 2), "repeats the last one"),  # a new number, the same timestamp
        ((1040.0, 1), "repeats the last one"),  # the same number again
        ((900.0, 2), r"timestamp went back from 1\.000 s to 0\.900 s"),
        ((1000.0 + 3.6e6, 2), r"jumped 3600\.000 s ahead in .* \(at most 1 s more allowed\)"),
        ((float("nan"), 2), r"colour frame 2 has timestamp nan; expected a finite time"),
    ],
)
def test_stale_repeated_backward_and_runaway_timestamps_are_refused(rs, second, match):
    fed = Fed(rs)
    fed.push(1000.0, 1)
    fed.push(*second)
    fed.cam.capture()
    with pytest.raises(SensorError, match="^RealSense garbage: .*" + match):
        fed.cam.capture()


@pytest.mark.hardware
def test_system_time_stamps_are_held_to_the_wall_clock(rs):
    fed = Fed(rs)
    system = rs.timestamp_domain.system_time
    now_ms = time.time() * 1e3
    fed.push(now_ms + 3.6e6, 1, domain=system)
    with pytest.raises(SensorError, match=r"stamped 3600\.\d+ s in the future \(more than 1 s ahead"):
        fed.cam.capture()
    fed.push(now_ms - 2000.0, 2, domain=system)  # a pair left in the queue when the stream stopped
    with pytest.raises(SensorError, match=r"colour frame 2 is stale: taken 2\.\d+ s ago \(more than 0\.5 s"):
        fed.cam.capture()
    fed.push(time.time() * 1e3, 3, domain=system)
    assert fed.cam.capture().time_s == pytest.approx(time.time(), abs=0.5)


@pytest.mark.hardware
@pytest.mark.parametrize(
    ("rgb", "z16", "match"),
    [
        (np.zeros((24, 32, 3), np.uint8), None, r"colour frame 1 is uint8 of shape \(24, 32, 3\); expected rgb8 of "),
        (np.zeros((48, 64), np.uint8), None, r"colour frame 1 is uint8 of shape \(48, 64\)"),
        (np.zeros((48, 64, 3), np.uint16), None, "colour frame 1 is uint16"),
        (None, np.zeros((24, 32), np.uint16), r"depth frame is uint16 of shape \(24, 32\); expected z16 .*64 x 48"),
        (None, np.zeros((48, 64), np.float32), r"depth frame is float32 of shape \(48, 64\)"),
    ],
)
def test_frames_of_the_wrong_shape_or_dtype_or_of_different_sizes_are_refused(rs, rgb, z16, match):
    fed = Fed(rs)
    fed.push(1000.0, 1, rgb=rgb, z16=z16)
    with pytest.raises(SensorError, match="^RealSense garbage: " + match):
        fed.cam.capture()


@pytest.mark.hardware
def test_frames_that_stop_arriving_time_out(rs):
    fed = Fed(rs, timeout_ms=100)
    with pytest.raises(SensorError, match=r"no depth \+ colour pair within 100 ms"):
        fed.cam.capture()


@pytest.mark.hardware
def test_saturated_depth_reaches_the_tracker_as_no_valid_depth(rs):
    fed = Fed(rs)
    fed.push(1000.0, 1, z16=np.full((K.height, K.width), 65535, np.uint16))
    frame = fed.cam.capture()  # 65.5 m: a D415 reports it for a saturated pixel; the tracker refuses it
    with pytest.raises(MarkerLost, match=r"is 65\.5 m, beyond the camera's range \(0, 10\] m"):
        MarkerTracker().detect(frame)


@pytest.mark.hardware
@pytest.mark.parametrize("units", [0.0, 1.0])
def test_an_impossible_depth_scale_is_refused(rs, units):
    with pytest.raises(SensorError, match=r"reports a depth scale of .* m per unit; expected \(0, 0\.01\] m"):
        RealSenseCamera(device=_software_device(rs, units), width=K.width, height=K.height)


# --- the tracker (any camera: the simulated one too) ---------------------------------------------------------


def _frame(rgb=None, depth=None, time_s=0.0) -> Frame:
    rgb = _image() if rgb is None else rgb
    depth = np.full((K.height, K.width), 1.0, np.float32) if depth is None else depth
    return Frame(rgb, depth, K, time_s)


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        (_frame(rgb=_image().astype(float)), r"colour frame of shape \(48, 64, 3\) and dtype float64; expected"),
        (_frame(rgb=_image()[..., 1]), r"colour frame of shape \(48, 64\)"),
        (_frame(rgb=np.dstack([_image(), _image()[..., :1]])), r"shape \(48, 64, 4\)"),
        (_frame(rgb=np.zeros((96, 128, 3), np.uint8), depth=np.ones((96, 128), np.float32)), r"64 x 48 px"),
        (_frame(depth=np.ones((24, 32), np.float32)), r"depth frame of shape \(24, 32\) .*expected \(48, 64\)"),
        (_frame(depth=np.ones((48, 64, 3), np.float32)), r"depth frame of shape \(48, 64, 3\)"),
        (_frame(depth=np.full((48, 64), 1000, np.uint16)), r"dtype uint16; expected \(48, 64\) float metres"),
        (_frame(time_s=float("nan")), "frame time nan is not a finite time"),
    ],
)
def test_the_tracker_refuses_an_impossible_frame(frame, match):
    with pytest.raises(SensorError, match=match) as info:
        MarkerTracker().detect(frame)
    assert not isinstance(info.value, MarkerLost)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("frame", "match"),
    [
        (_frame(rgb=np.zeros((48, 64, 3), np.uint8)), "marker not found"),
        (_frame(rgb=np.full((48, 64, 3), 255, np.uint8)), "marker not found"),
        (_frame(depth=np.full((48, 64), np.nan, np.float32)), "no valid depth"),
        (_frame(depth=np.full((48, 64), np.inf, np.float32)), "no valid depth"),
        (_frame(depth=np.full((48, 64), -1.0, np.float32)), "no valid depth"),
        (_frame(depth=np.zeros((48, 64), np.float32)), "no valid depth"),
        (_frame(depth=np.full((48, 64), 65.535, np.float32)), "beyond the camera's range"),
    ],
)
def test_black_white_and_invalid_depth_frames_lose_the_marker(frame, match):
    with pytest.raises(MarkerLost, match=match):
        MarkerTracker().detect(frame)


# --- the visual-servo loop -----------------------------------------------------------------------------------


class Arm:
    n_joints = 2

    def __init__(self) -> None:
        self.log: list[str] = []

    def read_joints(self):
        return np.zeros(2)

    def send_velocity(self, qdot) -> None:
        assert np.all(np.isfinite(qdot))
        self.log.append("send")

    def wait(self, duration_s: float) -> None:
        self.log.append("wait")

    def stop(self) -> None:
        self.log.append("stop")


class Script:
    """A camera playing a list of frames and exceptions, then the last item forever."""

    intrinsics = K

    def __init__(self, items) -> None:
        self.items = list(items)

    def capture(self) -> Frame:
        item = self.items.pop(0) if len(self.items) > 1 else self.items[0]
        if isinstance(item, BaseException):
            raise item
        return item


class Controller:
    def reset(self, q) -> None:
        pass

    def command(self, q, v_d):
        return np.array([0.1, -0.1])


TARGET = Observation(10.0, 10.0, 1.0, K.back_project(10.0, 10.0, 1.0), float("nan"))
SETTINGS = VisualServoSettings(period_s=0.04, max_time_s=0.4)


def _run(items):
    arm = Arm()
    trial = visual_servo_trial(arm, Script(items), MarkerTracker(), Controller(), TARGET, SETTINGS)
    return arm, trial


def test_a_camera_error_stops_the_arm_and_ends_the_trial_as_a_lost_marker():
    timeout = SensorError("RealSense x: no depth + colour pair within 1000 ms (is the camera on USB 3?)")
    arm, trial = _run([_frame(), timeout])
    assert arm.log[:2] == ["send", "wait"]  # the good frame is servoed
    assert arm.log[2:] == ["stop", "wait"] * 4 + ["stop", "stop"]  # then held still, never commanded again
    assert trial.lost and not trial.success
    assert trial.lost_reason == str(timeout)


def test_a_garbage_frame_is_held_still_like_a_lost_marker_and_servoing_resumes():
    bad = _frame(depth=np.ones((24, 32), np.float32))
    arm, trial = _run([_frame(), bad, _frame()])
    assert arm.log[:5] == ["send", "wait", "stop", "wait", "send"]
    assert not trial.lost and trial.lost_reason == ""
    assert len(trial.times_s) == 10  # every period but the refused one


def test_a_marker_that_jumps_implausibly_is_not_servoed_on():
    far = _frame(rgb=_image(u0=2, v0=2), depth=np.full((48, 64), 3.0, np.float32))  # 2 m farther in 40 ms
    arm, trial = _run([_frame(), far])
    assert "send" not in arm.log[2:]
    assert trial.lost
    # the last of max_lost_frames refusals: 2.8 m in the 0.2 s since the marker was last seen
    assert trial.lost_reason.startswith("the marker jumped 2.803 m in 0.200 s, more than the arm carries it")
    assert "(1 m/s + 0.05 m = 0.250 m); the observation is implausible" in trial.lost_reason


def test_a_marker_back_after_a_hold_may_have_moved_as_far_as_the_arm_carries_it():
    moved = _frame(rgb=_image(u0=24))  # 6 px at 1 m: 0.12 m, more than one period allows, less than two
    arm, trial = _run([_frame(), _frame(rgb=np.zeros((48, 64, 3), np.uint8)), moved])
    assert arm.log[:5] == ["send", "wait", "stop", "wait", "send"]
    assert not trial.lost


def test_any_other_error_stops_the_arm_before_it_propagates():
    arm = Arm()
    with pytest.raises(RuntimeError, match="driver crashed"):
        visual_servo_trial(
            arm, Script([_frame(), RuntimeError("driver crashed")]), MarkerTracker(), Controller(), TARGET, SETTINGS
        )
    assert arm.log == ["send", "wait", "stop"]


def test_babbling_stops_the_arm_when_the_camera_fails():
    from dmsnn.config import load_config
    from dmsnn.robots import make_robot
    from dmsnn.worlds.camera import record_babbling

    cfg = load_config("ur3-planar")
    robot = make_robot(cfg["robot"])
    arm = Arm()
    arm.n_joints = robot.n_joints
    arm.read_joints = lambda: robot.joint_ranges_rad.mean(axis=1)
    timeout = SensorError("RealSense x: no depth + colour pair within 1000 ms (is the camera on USB 3?)")
    with pytest.raises(SensorError, match="no depth"):
        record_babbling(cfg, arm, Script([timeout]), robot, 10, np.random.default_rng(0))
    assert arm.log == ["send", "wait", "stop"]
