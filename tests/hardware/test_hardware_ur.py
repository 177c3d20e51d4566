"""Tests for dmsnn.hardware.URArm and its safety functions, with test doubles of the two ur_rtde interfaces.

Ground truth: the doubles record every call the adapter makes (what reached ``speedJ``, each
``speedStop``, ``setWatchdog`` and ``kickWatchdog``) and serve scripted joint readings and safety
flags; the safety properties are checked on random commands with hypothesis. When ur_rtde is
installed, the doubles' methods are checked against the real classes' signatures. A kinematic
double seen by the MuJoCo camera runs the babbling recorder and a visual servo trial through URArm.
"""

from __future__ import annotations

import inspect
import math
import re
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
import pytest
from doubles import HOME_RAD, JOINTS, LIMIT, RANGES_DEG, RANGES_RAD, FakeControl, FakeReceive, KinematicUR3
from hypothesis import given, settings
from hypothesis import strategies as st

from dmsnn.config import load_config
from dmsnn.control.controllers import PinvController
from dmsnn.control.visual_servo import VisualServoSettings, visual_servo_trial
from dmsnn.errors import ConfigError, DmsnnError, SensorError
from dmsnn.hardware import (
    MAX_JOINT_SPEED_RAD_S,
    DeviceNotFound,
    DryRunControl,
    HardwareNotInstalled,
    RobotSafetyStop,
    UnsafeCommand,
    URArm,
    clamp_speed,
    guard_ranges,
    safe_velocity,
)
from dmsnn.hardware import ur_arm as ur_arm_module
from dmsnn.hardware.rtde import RTDEControl, RTDEReceive
from dmsnn.robots import make_robot
from dmsnn.sensing import MarkerTracker, RobotArm
from dmsnn.worlds.camera import (
    MoveSettings,
    babbled_targets,
    estimate_camera_rotation,
    make_scene,
    move_to,
    record_babbling,
    rotation_angle_deg,
)

pytestmark = pytest.mark.hardware


def make_arm(receive: FakeReceive | None = None, **options) -> tuple[URArm, FakeControl, FakeReceive]:
    ctrl, recv = FakeControl(), receive or FakeReceive()
    arm = URArm(
        "ur3.test",
        JOINTS,
        max_joint_speed_rad_s=LIMIT,
        joint_ranges_deg=RANGES_DEG,
        control=ctrl,
        receive=recv,
        **options,
    )
    return arm, ctrl, recv


def test_is_a_robot_arm_of_the_controlled_joints():
    arm, _, recv = make_arm()
    assert isinstance(arm, RobotArm)
    assert arm.n_joints == 3
    np.testing.assert_array_equal(arm.read_joints(), HOME_RAD[JOINTS])


def test_watchdog_armed_at_construction_and_kicked_per_command_and_read():
    arm, ctrl, _ = make_arm(watchdog_hz=20.0)
    assert ctrl.calls[0] == ("setWatchdog", 20.0)
    assert ctrl.count("kickWatchdog") == 0
    arm.send_velocity(np.array([0.1, 0.0, -0.1]))
    assert ctrl.count("kickWatchdog") == 1
    arm.read_joints()
    assert ctrl.count("kickWatchdog") == 2


def test_wait_sleeps_the_duration_and_kicks_twice_per_watchdog_period():
    now = [0.0]
    slept: list[float] = []

    def sleep(s: float) -> None:
        slept.append(s)
        now[0] += s

    arm, ctrl, _ = make_arm(watchdog_hz=10.0, clock=lambda: now[0], sleep=sleep)
    arm.wait(0.32)
    assert sum(slept) == pytest.approx(0.32)
    assert max(slept) <= 0.05 + 1e-12  # half of the 0.1 s watchdog period
    assert ctrl.count("kickWatchdog") >= len(slept)
    arm.wait(0.0)
    assert sum(slept) == pytest.approx(0.32)


def test_uncontrolled_joints_always_get_zero_and_the_command_goes_to_the_controlled_ones():
    arm, ctrl, _ = make_arm(acceleration_rad_s2=3.0)
    arm.send_velocity(np.array([0.1, -0.2, 0.3]))
    name, qd, acc, t = ctrl.calls[-2]  # the last call is the watchdog kick
    assert name == "speedJ" and acc == 3.0 and t == 0.0
    np.testing.assert_allclose(qd, [0.0, 0.1, -0.2, 0.3, 0.0, 0.0])


def test_a_fast_command_is_scaled_to_the_limit_keeping_its_direction():
    arm, ctrl, _ = make_arm()
    cmd = np.array([2.0, -1.0, 0.5])
    arm.send_velocity(cmd)
    sent = ctrl.speedj()[-1][JOINTS]
    assert np.max(np.abs(sent)) == pytest.approx(LIMIT)
    np.testing.assert_allclose(sent, cmd * LIMIT / 2.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3))
def test_every_sent_command_respects_the_limit_and_the_direction(values):
    arm, ctrl, _ = make_arm()
    cmd = np.array(values)
    arm.send_velocity(cmd)
    sent = ctrl.speedj()[-1]
    assert np.all(sent[[0, 4, 5]] == 0.0)
    active = sent[JOINTS]
    assert np.max(np.abs(active)) <= LIMIT
    peak = np.max(np.abs(cmd))
    if peak <= LIMIT:
        np.testing.assert_array_equal(active, cmd)
    else:  # one positive factor: same direction
        np.testing.assert_allclose(active, cmd * (LIMIT / peak), rtol=1e-12, atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=6), st.floats(1e-3, 10.0))
def test_clamp_speed_bounds_each_joint_and_keeps_the_direction(values, limit):
    qdot = np.array(values)
    out = clamp_speed(qdot, limit)
    assert np.max(np.abs(out)) <= limit
    assert np.all(np.sign(out) == np.sign(qdot) * (np.abs(out) > 0))  # no component changes sign
    peak = np.max(np.abs(qdot))
    if peak <= limit:
        np.testing.assert_array_equal(out, qdot)
    else:
        np.testing.assert_allclose(out * peak / limit, qdot, rtol=1e-9, atol=1e-9 * peak)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
)
def test_guard_ranges_never_pushes_a_joint_at_its_limit_further_out(q, qdot):
    q, qdot = np.array(q), np.array(qdot)
    out = guard_ranges(q, qdot, RANGES_RAD)
    lo, hi = RANGES_RAD.T
    assert not np.any((q >= hi) & (out > 0)) and not np.any((q <= lo) & (out < 0))
    inside = (q > lo) & (q < hi)
    np.testing.assert_array_equal(out[inside], qdot[inside])
    inward = ((q >= hi) & (qdot <= 0)) | ((q <= lo) & (qdot >= 0))
    np.testing.assert_array_equal(out[inward], qdot[inward])


def test_safe_velocity_guards_before_it_clamps():
    q = np.array([RANGES_RAD[0, 1], -0.3, 2.0])  # joint 0 at its upper limit
    out = safe_velocity(q, np.array([3.0, 0.2, -0.1]), RANGES_RAD, 0.5)
    np.testing.assert_allclose(out, [0.0, 0.2, -0.1])  # the zeroed joint does not scale the others down


@pytest.mark.parametrize("beyond_rad", [0.0, 0.05])
def test_a_joint_at_or_beyond_its_upper_limit_may_only_move_back(beyond_rad):
    q = HOME_RAD.copy()
    q[2] = RANGES_RAD[1, 1] + beyond_rad  # joint index 2 (elbow) at/above its 0 deg limit
    arm, ctrl, _ = make_arm(FakeReceive(q))
    arm.send_velocity(np.array([0.1, 0.2, 0.1]))
    np.testing.assert_allclose(ctrl.speedj()[-1][JOINTS], [0.1, 0.0, 0.1])
    arm.send_velocity(np.array([0.1, -0.2, 0.1]))
    np.testing.assert_allclose(ctrl.speedj()[-1][JOINTS], [0.1, -0.2, 0.1])


@pytest.mark.parametrize("beyond_rad", [0.0, 0.05])
def test_a_joint_at_or_beyond_its_lower_limit_may_only_move_back(beyond_rad):
    q = HOME_RAD.copy()
    q[3] = RANGES_RAD[2, 0] - beyond_rad  # joint index 3 (wrist 1) at/below its 90 deg limit
    arm, ctrl, _ = make_arm(FakeReceive(q))
    arm.send_velocity(np.array([0.1, 0.1, -0.3]))
    np.testing.assert_allclose(ctrl.speedj()[-1][JOINTS], [0.1, 0.1, 0.0])
    arm.send_velocity(np.array([0.1, 0.1, 0.3]))
    np.testing.assert_allclose(ctrl.speedj()[-1][JOINTS], [0.1, 0.1, 0.3])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_command_raises_and_stops_the_arm(bad):
    arm, ctrl, _ = make_arm()
    with pytest.raises(UnsafeCommand, match=r"not finite for joint index\(es\) \[2\]"):
        arm.send_velocity(np.array([0.1, bad, 0.0]))
    assert ctrl.names()[-1] == "speedStop"
    assert ctrl.count("speedJ") == 0


@pytest.mark.parametrize("cmd", [np.zeros(6), np.zeros(2), np.zeros((3, 1)), 0.1])
def test_a_wrongly_shaped_command_raises_naming_the_shape_and_stops(cmd):
    arm, ctrl, _ = make_arm()
    with pytest.raises(UnsafeCommand, match=r"3 velocities \(rad/s\).*\[1, 2, 3\].*got shape"):
        arm.send_velocity(cmd)
    assert ctrl.names()[-1] == "speedStop" and ctrl.count("speedJ") == 0


def test_a_non_numeric_command_raises():
    arm, ctrl, _ = make_arm()
    with pytest.raises(UnsafeCommand, match="3 numbers"):
        arm.send_velocity(["fast", "slow", "stop"])
    assert ctrl.names()[-1] == "speedStop"


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_reading_raises_naming_the_joint_and_stops(bad):
    q = HOME_RAD.copy()
    q[3] = bad
    arm, ctrl, _ = make_arm(FakeReceive(q))
    with pytest.raises(SensorError, match=r"joint index\(es\) \[3\] is not finite"):
        arm.read_joints()
    assert ctrl.names()[-1] == "speedStop"
    with pytest.raises(SensorError, match=r"\[3\]"):
        arm.send_velocity(np.zeros(3))
    assert ctrl.names()[-1] == "speedStop" and ctrl.count("speedJ") == 0


def test_a_short_reading_raises():
    arm, ctrl, recv = make_arm()
    recv.q = np.zeros(0)  # what ur_rtde returns before its first package
    with pytest.raises(SensorError, match="expected 6 joint angles"):
        arm.read_joints()


@pytest.mark.parametrize(
    ("flag", "match"),
    [
        ("emergency", "emergency-stopped"),
        ("protective", "protective stop"),
        ("safeguard", r"safety mode SAFEGUARD_STOP \(5\)"),
        ("fault", r"safety mode FAULT \(9\)"),
    ],
)
def test_a_safety_stop_is_detected_reported_and_stops_the_arm(flag, match):
    arm, ctrl, recv = make_arm()
    arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    if flag in ("emergency", "protective"):
        setattr(recv, flag, True)
    recv.safety_mode = {"emergency": 7, "protective": 3, "safeguard": 5, "fault": 9}[flag]
    n_speedj = ctrl.count("speedJ")
    with pytest.raises(RobotSafetyStop, match=match):
        arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    assert ctrl.names()[-1] == "speedStop" and ctrl.count("speedJ") == n_speedj


def test_reduced_mode_still_moves():
    arm, ctrl, recv = make_arm()
    recv.safety_mode = 2
    arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    assert ctrl.count("speedJ") == 1


def test_a_robot_in_a_safety_stop_is_refused_at_construction():
    recv = FakeReceive()
    recv.protective = True
    with pytest.raises(RobotSafetyStop, match="protective stop"):
        make_arm(recv)


def test_a_refused_speedj_raises_and_stops():
    arm, ctrl, _ = make_arm()
    ctrl.speedj_ok = False
    with pytest.raises(RobotSafetyStop, match="refused speedJ"):
        arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    assert ctrl.names()[-1] == "speedStop"


def test_stop_calls_speedstop_with_the_deceleration():
    arm, ctrl, _ = make_arm(stop_deceleration_rad_s2=4.0)
    arm.stop()
    assert ctrl.calls[-1] == ("speedStop", 4.0)


def test_with_block_always_ends_in_speedstop():
    arm, ctrl, _ = make_arm()
    with arm:
        arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    assert ctrl.names()[-1] == "speedStop"


def test_an_exception_inside_with_ends_in_speedstop_and_propagates():
    arm, ctrl, _ = make_arm()
    with pytest.raises(ZeroDivisionError):
        with arm:
            arm.send_velocity(np.array([0.1, 0.1, 0.1]))
            _ = 1 / 0
    assert ctrl.names()[-1] == "speedStop"
    assert ctrl.count("stopScript") == 0  # injected interfaces are the caller's to close


def test_ctrl_c_inside_with_ends_in_speedstop():
    arm, ctrl, _ = make_arm()
    with pytest.raises(KeyboardInterrupt):
        with arm:
            arm.send_velocity(np.array([0.1, 0.1, 0.1]))
            raise KeyboardInterrupt
    assert ctrl.names()[-1] == "speedStop"


def test_ctrl_c_during_wait_stops_the_arm_even_without_with():
    def sleep(_s: float) -> None:
        raise KeyboardInterrupt

    arm, ctrl, _ = make_arm(sleep=sleep)
    arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    with pytest.raises(KeyboardInterrupt):
        arm.wait(1.0)
    assert ctrl.names()[-1] == "speedStop"


def test_a_failing_speedstop_keeps_the_original_error():
    arm, ctrl, _ = make_arm()

    def broken(a: float = 10.0) -> bool:
        raise RuntimeError("connection lost")

    ctrl.speedStop = broken
    with pytest.raises(UnsafeCommand) as info:
        arm.send_velocity(np.array([np.nan, 0.0, 0.0]))
    assert "connection lost" in "".join(info.value.__notes__)


def test_a_closed_arm_refuses_commands():
    arm, ctrl, _ = make_arm()
    arm.close()
    arm.close()  # idempotent
    assert ctrl.count("speedStop") == 1
    with pytest.raises(DmsnnError, match="closed"):
        arm.send_velocity(np.zeros(3))
    arm.stop()  # a no-op once closed
    assert ctrl.count("speedJ") == 0 and ctrl.count("speedStop") == 1


def _fake_rtde(monkeypatch, control_error: Exception | None = None) -> dict[str, list]:
    """Replace the lazy import of ur_rtde by modules whose classes record their instances."""
    made: dict[str, list] = {"control": [], "receive": []}

    class Control(FakeControl):
        def __init__(self, host: str) -> None:
            super().__init__()
            if control_error is not None:
                raise control_error
            made["control"].append((host, self))

    class Receive(FakeReceive):
        def __init__(self, host: str) -> None:
            super().__init__()
            made["receive"].append((host, self))

    _patch_rtde(monkeypatch, Control, Receive)
    return made


def _patch_rtde(monkeypatch, control: Callable[[str], object], receive: Callable[[str], object]) -> None:
    """URArm's lazy import of ur_rtde gives modules whose interface classes are ``control`` and ``receive``."""
    modules = {
        "rtde_control": type(sys)("rtde_control"),
        "rtde_receive": type(sys)("rtde_receive"),
    }
    modules["rtde_control"].RTDEControlInterface = control
    modules["rtde_receive"].RTDEReceiveInterface = receive
    monkeypatch.setattr(ur_arm_module, "import_extra", modules.__getitem__)
    monkeypatch.setattr(ur_arm_module, "probe_rtde", lambda host, timeout_s, port: None)  # no controller to shake hands


def test_interfaces_made_from_host_are_stopped_and_disconnected_on_close(monkeypatch):
    made = _fake_rtde(monkeypatch)
    with URArm("10.0.0.5", JOINTS, max_joint_speed_rad_s=LIMIT, joint_ranges_deg=RANGES_DEG) as arm:
        arm.send_velocity(np.array([0.1, 0.1, 0.1]))
    (host, ctrl), (rhost, recv) = made["control"][0], made["receive"][0]
    assert host == rhost == "10.0.0.5"
    assert ctrl.names()[-3:] == ["speedStop", "stopScript", "disconnect"]
    assert recv.disconnected


def test_an_unreachable_robot_is_reported_and_the_receive_link_released(monkeypatch):
    made = _fake_rtde(monkeypatch, control_error=RuntimeError("Connection refused"))
    with pytest.raises(DeviceNotFound, match=r"10\.0\.0\.9.*Connection refused.*network"):
        URArm("10.0.0.9", JOINTS, max_joint_speed_rad_s=LIMIT, joint_ranges_deg=RANGES_DEG)
    assert made["receive"][0][1].disconnected


def test_a_controller_that_accepts_and_stays_silent_is_reported_within_the_deadline(monkeypatch):
    """ur_rtde's constructors block while the peer says nothing; the deadline covers the whole connection."""
    import threading

    release = threading.Event()

    class SilentReceive(FakeReceive):
        def __init__(self, host: str) -> None:
            release.wait(60)  # a peer that accepted the TCP connection and never speaks RTDE
            super().__init__()

    _patch_rtde(monkeypatch, FakeControl, SilentReceive)
    monkeypatch.setattr(ur_arm_module, "CONNECT_TIMEOUT_S", 0.5)
    t0 = time.perf_counter()
    try:
        with pytest.raises(
            DeviceNotFound, match=r"10\.0\.0\.7 did not complete the SilentReceive connection within 0\.5 s"
        ):
            URArm("10.0.0.7", JOINTS, max_joint_speed_rad_s=LIMIT, joint_ranges_deg=RANGES_DEG)
    finally:
        release.set()
    assert time.perf_counter() - t0 < 10


@pytest.mark.parametrize("module", ["rtde_control", "rtde_receive"])
def test_missing_ur_rtde_says_how_to_install_it(monkeypatch, module):
    monkeypatch.setitem(sys.modules, module, None)  # makes the import fail as if not installed
    with pytest.raises(HardwareNotInstalled, match=re.escape('pip install -e ".[hardware]"')):
        URArm("10.0.0.5", JOINTS, max_joint_speed_rad_s=LIMIT, joint_ranges_deg=RANGES_DEG)


def test_the_package_imports_without_the_hardware_libraries():
    code = (
        "import sys\n"
        "for m in ('rtde_control', 'rtde_receive', 'pyrealsense2'): sys.modules[m] = None\n"
        "import dmsnn.hardware\n"
        "print(sorted(dmsnn.hardware.__all__)[:1])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['DeviceNotFound']"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"joints": [1, 1, 2]}, "joints must be distinct"),
        ({"joints": [1, 2, 6]}, r"in 0\.\.5"),
        ({"joints": [True, 2, 3]}, "joints must be"),
        ({"joints": []}, "joints must be"),
        ({"joints": 3}, "joints must be"),
        ({"max_joint_speed_rad_s": 0.0}, r"max_joint_speed_rad_s must be a finite number in \(0, 3\.14159\] rad/s"),
        ({"max_joint_speed_rad_s": 4.0}, "max_joint_speed_rad_s"),
        ({"max_joint_speed_rad_s": math.nan}, "max_joint_speed_rad_s"),
        ({"max_joint_speed_rad_s": "fast"}, "max_joint_speed_rad_s"),
        ({"joint_ranges_deg": [[-180.0, -90.0], [-45.0, 0.0]]}, "joint_ranges_deg must be 3"),
        ({"joint_ranges_deg": [[0.0, -90.0], [-45.0, 0.0], [90.0, 180.0]]}, "lo < hi"),
        ({"host": ""}, "host must be"),
        ({"speed": 1.0}, r"unknown URArm option\(s\) \['speed'\]; allowed: acceleration_rad_s2"),
        ({"acceleration_rad_s2": 0.0}, r"acceleration_rad_s2 must be a finite number in \(0, 20\] rad/s\^2"),
        ({"stop_deceleration_rad_s2": 50.0}, "stop_deceleration_rad_s2"),
        ({"watchdog_hz": 1.0}, r"watchdog_hz must be a finite number in \[2, 125\] Hz"),
        ({"sleep": 0.1}, "sleep must be callable"),
    ],
)
def test_bad_arguments_are_refused_naming_the_field(change, match):
    kwargs = {
        "host": "ur3.test",
        "joints": JOINTS,
        "max_joint_speed_rad_s": LIMIT,
        "joint_ranges_deg": RANGES_DEG,
        "control": FakeControl(),
        "receive": FakeReceive(),
        **change,
    }
    with pytest.raises(ConfigError, match=match):
        URArm(kwargs.pop("host"), kwargs.pop("joints"), **kwargs)


def test_dry_run_checks_everything_and_moves_nothing():
    q = HOME_RAD.copy()
    q[1] = RANGES_RAD[0, 0]  # shoulder at its lower limit
    dry = DryRunControl()
    with URArm(
        "ur3.test",
        JOINTS,
        max_joint_speed_rad_s=LIMIT,
        joint_ranges_deg=RANGES_DEG,
        control=dry,
        receive=FakeReceive(q),
    ) as arm:
        arm.send_velocity(np.array([-1.0, 0.25, 0.0]))
        with pytest.raises(UnsafeCommand):
            arm.send_velocity(np.array([np.inf, 0.0, 0.0]))
    assert dry.n_commands == 1 and dry.n_stops == 2  # the refused command, then the end of the with block
    np.testing.assert_allclose(dry.last_command, [0.0, 0.0, 0.25, 0.0, 0.0, 0.0])  # guarded, under the limit


def test_the_speed_ceiling_is_the_ur3_joint_limit():
    assert MAX_JOINT_SPEED_RAD_S == pytest.approx(np.deg2rad(180.0))
    arm, _, _ = make_arm()
    with pytest.raises(ConfigError, match="wait duration_s"):
        arm.wait(-1.0)


def _params(fn) -> list[str]:
    return [p for p in inspect.signature(fn).parameters if p != "self"]


@pytest.mark.parametrize(
    ("protocol", "fake"), [(RTDEControl, FakeControl), (RTDEControl, DryRunControl), (RTDEReceive, FakeReceive)]
)
def test_the_doubles_implement_the_protocols(protocol, fake):
    for name in [n for n in vars(protocol) if not n.startswith("_")]:
        assert _params(getattr(fake, name)) == _params(getattr(protocol, name)), name


@pytest.mark.parametrize(
    ("module", "cls", "protocol"),
    [("rtde_control", "RTDEControlInterface", RTDEControl), ("rtde_receive", "RTDEReceiveInterface", RTDEReceive)],
)
def test_the_protocols_match_the_real_ur_rtde_classes(module, cls, protocol):
    real = getattr(pytest.importorskip(module), cls)
    for name in [n for n in vars(protocol) if not n.startswith("_")]:
        assert hasattr(real, name), f"{cls} has no {name}"
        # pybind11 puts the signature on the docstring's first line: name(self: ..., qd: list[float], ...) -> bool
        sig = real.__dict__[name].__doc__.splitlines()[0]
        names = re.findall(r"(\w+):", sig[sig.index("(") + 1 : sig.rindex(")")])
        assert names[1:] == _params(getattr(protocol, name)), f"{cls}.{name}: {sig}"


class RenderedCamera:
    """The simulated D415 looking at the double's current pose (the task's ``active`` joints; the others stay at
    home, as URArm commands them 0 rad/s), time-stamped by the double's clock."""

    def __init__(self, sim, robot: KinematicUR3, active: np.ndarray) -> None:
        self.sim, self.robot, self.active, self.intrinsics = sim, robot, active, sim.intrinsics

    def capture(self):
        self.sim.place(self.robot.q[self.active])
        frame = self.sim.capture()
        return type(frame)(frame.rgb, frame.depth, frame.intrinsics, self.robot.t)


@pytest.mark.slow
@pytest.mark.render
def test_urarm_drives_the_babbling_recorder_the_start_motion_and_a_visual_servo_trial():
    """docs/hardware.md §7 with a kinematic double for the robot and the MuJoCo camera for the D415: URArm
    exposes only the controlled joints, and the recorder, move_to and the servo loop take it as it is."""
    cfg = load_config("ur3-planar")
    robot = make_robot(cfg["robot"])
    double = KinematicUR3(np.deg2rad(cfg["robot"]["home_deg"]))
    sim = make_scene(cfg)
    camera = RenderedCamera(sim, double, robot.active)
    try:
        opts = {"control": double, "receive": double, "clock": double.clock, "sleep": double.sleep}
        ranges = cfg["robot"]["joint_ranges_deg"]
        with URArm("ur3.test", robot.active, max_joint_speed_rad_s=0.6, joint_ranges_deg=ranges, **opts) as arm:
            data = record_babbling(cfg, arm, camera, robot, 60, np.random.default_rng(0))
            assert data["theta"].shape == (60, 3) and data["xdot"].shape == (60, 2)
            assert np.all(np.abs(double.qd) == 0.0)  # the recorder ends with stop()
            sent = np.array(double.speedj())
            assert np.all(sent[:, [0, 4, 5]] == 0.0) and np.abs(sent).max() <= 0.6
            rot = estimate_camera_rotation(data, robot, 0.04).rotation  # no camera model: from the babbling
            assert rotation_angle_deg(rot, sim.camera_rotation_cv) < 1.0
            target = babbled_targets(data, robot, 1, 0, 0.04, camera.intrinsics)[0]
            move_to(arm, target.start, MoveSettings(speed_rad_s=0.5))
            np.testing.assert_allclose(double.q[robot.active], target.start, atol=1e-3)
            ctrl = PinvController(robot, jacobian=lambda q: (rot.T @ robot.jacobian(q))[:2])
            trial = visual_servo_trial(
                arm,
                camera,
                MarkerTracker.from_config(cfg["vision"]),
                ctrl,
                target.target,
                VisualServoSettings.from_config(cfg),
            )
        assert trial.success, trial.final_error_px
        assert double.names()[-1] == "speedStop"
        sent = np.array(double.speedj())
        assert np.all(sent[:, [0, 4, 5]] == 0.0) and np.abs(sent).max() <= 0.6
    finally:
        sim.close()


@pytest.fixture
def ur_bench(monkeypatch):
    """``--robot ur:HOST --camera realsense[:SERIAL]`` on doubles: both ur_rtde interfaces are one kinematic UR3
    (URArm's waits run on its clock), and the RealSense is the MuJoCo camera looking at it."""
    import dmsnn.hardware

    cfg = load_config("ur3-planar")
    double = KinematicUR3(np.deg2rad(cfg["robot"]["home_deg"]))
    hosts: list[str] = []

    def connect(host: str) -> KinematicUR3:
        hosts.append(host)
        return double

    _patch_rtde(monkeypatch, connect, connect)
    monkeypatch.setitem(ur_arm_module.URARM_DEFAULTS, "clock", double.clock)
    monkeypatch.setitem(ur_arm_module.URARM_DEFAULTS, "sleep", double.sleep)
    sim = make_scene(cfg)
    cameras: list[tuple] = []

    class FakeRealSense(RenderedCamera):
        def __init__(self, serial: str | None = None, *, width: int, height: int) -> None:
            super().__init__(sim, double, make_robot(cfg["robot"]).active)
            cameras.append((serial, width, height))

        def __enter__(self):
            return self

        def __exit__(self, *exc_info: object) -> None:
            cameras.append("closed")

    monkeypatch.setattr(dmsnn.hardware, "RealSenseCamera", FakeRealSense)
    yield double, hosts, cameras
    sim.close()


@pytest.mark.render
def test_cli_babbles_trains_and_servos_on_a_ur_and_a_realsense(ur_bench, tmp_path, capsys):
    """The hardware path of the CLI end to end: URArm of the config's joints, ranges and speed limit, the RealSense
    by serial; a dataset recorded on it trains a model, and the analytic baseline servos the arm."""
    from dmsnn.cli import main

    double, hosts, cameras = ur_bench
    data_file, model_file = tmp_path / "b.npz", tmp_path / "m.npz"
    overrides = ["--set", "training.iterations=80", "--set", "hardware.max_joint_speed_rad_s=0.1"]
    devices = ["--robot", "ur:ur3.test", "--camera", "realsense:123456"]
    assert main(["babble", "ur3-planar", *overrides, *devices, "--out", str(data_file)]) == 0
    assert hosts == ["ur3.test", "ur3.test"] and cameras == [("123456", 640, 480), "closed"]
    sent = np.array(double.speedj())
    assert len(sent) >= 80 and np.all(sent[:, [0, 4, 5]] == 0.0)  # the uncontrolled joints get 0 rad/s
    assert np.abs(sent).max() == pytest.approx(0.1)  # babbling at 0.2-0.6 rad/s, scaled to the config's limit
    tail = double.names()[-5:]  # the double is both interfaces: each one's script stop and disconnect follow
    assert tail[0] == "speedStop" and tail[1:].count("disconnect") == 2
    assert "babbling dataset written to" in capsys.readouterr().out
    train = ["train", "ur3-planar", "--set", "training.iterations=80", "--dataset", str(data_file), "--quiet"]
    assert main([*train, "--out", str(model_file)]) == 0
    out = tmp_path / "servo.json"
    servo = ["servo", str(model_file), "--targets", "1", "--controller", "pinv", "--dataset", str(data_file)]
    assert main([*servo, *devices, "--json", str(out)]) == 0
    import json

    res = json.loads(out.read_text())
    assert res["controller"] == "pinv" and res["success_rate"] == 1.0 and not res["dry_run"]


@pytest.mark.render
def test_cli_dry_run_on_a_ur_reads_the_robot_and_sends_nothing(ur_bench, capsys):
    from dmsnn.cli import main

    double, hosts, _ = ur_bench
    assert main(["babble", "ur3-planar", "--robot", "ur:ur3.test", "--camera", "realsense", "--dry-run"]) == 0
    assert hosts == ["ur3.test"]  # only the receive interface: no control script is uploaded
    assert double.count("speedJ") == 0 and double.count("speedStop") == 0
    out = capsys.readouterr().out
    # 11 commands for 10 samples (the first frame only starts the filter): every check ran, six speeds, base at 0
    assert out.count("dry run: would send speedJ([+0.0000, ") == 11
    assert "dry run: would send speedStop(10 rad/s^2)" in out
    assert "no dataset was written" in out


@pytest.mark.render
def test_cli_refuses_a_robot_outside_its_ranges(ur_bench, capsys):
    from dmsnn.cli import main

    double, _, _ = ur_bench
    double.q[2] = np.deg2rad(30.0)  # the elbow beyond [-45, 0] deg
    assert main(["babble", "ur3-planar", "--robot", "ur:ur3.test", "--camera", "realsense", "--dry-run"]) == 2
    assert "joint 3 at 30.0 deg is outside [-45, 0]" in capsys.readouterr().err


@pytest.mark.render
def test_cli_servos_a_ur_on_its_clock_and_reports_the_deadlines(ur_bench, tmp_path):
    """``dmsnn servo --robot ur:HOST --rate HZ`` on the fake UR host: the loop's figures in the JSON."""
    import json

    from dmsnn.cli import main

    double, _, _ = ur_bench
    data_file, model_file, out = tmp_path / "b.npz", tmp_path / "m.npz", tmp_path / "servo.json"
    overrides = ["--set", "training.iterations=80"]
    devices = ["--robot", "ur:ur3.test", "--camera", "realsense"]
    assert main(["babble", "ur3-planar", *overrides, *devices, "--out", str(data_file)]) == 0
    assert (
        main(["train", "ur3-planar", *overrides, "--dataset", str(data_file), "--quiet", "--out", str(model_file)]) == 0
    )
    servo = ["servo", str(model_file), "--targets", "1", "--controller", "pinv", "--dataset", str(data_file)]
    assert main([*servo, *devices, "--rate", "25", "--json", str(out)]) == 0
    loop = json.loads(out.read_text())["loop"]
    assert loop["rate_hz"] == 25.0 and loop["steps"] > 0
    assert loop["compute_ms_p50"] <= loop["compute_ms_p99"] <= loop["compute_ms_max"]
    assert 0 <= loop["missed_fraction"] <= 1 and loop["achieved_rate_hz"] <= 25.0 + 1e-6
