"""URArm against a faulty robot link (round 3 of hostile faults): a receive stream that stops or goes back,
readings that are impossible or not numbers, links that drop, connections that complete after their deadline,
and a controller that accepts a connection and never speaks RTDE.

Ground truth: the scripted doubles of tests/doubles.py record every call; a fake clock makes the freshness limit
exact; the RTDE handshake is checked against local TCP servers that answer, stay silent or answer nonsense.
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import time

import numpy as np
import pytest
from doubles import HOME_RAD, JOINTS, LIMIT, RANGES_DEG, RANGES_RAD, FakeControl, FakeReceive
from test_hardware_ur import _patch_rtde
from test_hardware_ur import make_arm as make_fake_arm

from dmsnn import deadline as deadline_module
from dmsnn.deadline import DeadlinePassed, call_within
from dmsnn.errors import ConfigError, SensorError
from dmsnn.hardware import DeviceNotFound, RobotSafetyStop, URArm
from dmsnn.hardware import ur_arm as ur_arm_module
from dmsnn.hardware.rtde import probe_rtde

pytestmark = pytest.mark.hardware


class FakeClock:
    """Monotonic time (s) that moves only when told: ``sleep`` advances it."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


def make_arm(receive: FakeReceive | None = None, **options):
    """test_hardware_ur's arm on a fake clock: also the clock."""
    clock = FakeClock()
    return (*make_fake_arm(receive, clock=clock, sleep=clock.sleep, **options), clock)


def test_a_frozen_stream_stops_the_arm_within_stale_after_s():
    """The issue's case: the receive stream stops while the control link lives. The joint whose range ends at
    -90 deg stands 2 deg inside it; commands drive it out at 0.5 rad/s every 40 ms. Without the check the frozen
    reading would let every command through (50 commands: 57 deg past the limit)."""
    q = HOME_RAD.copy()
    q[1] = RANGES_RAD[0, 1] - math.radians(2.0)
    arm, ctrl, recv, clock = make_arm(FakeReceive(q), stale_after_s=0.1)
    arm.send_velocity(np.array([0.5, 0.0, 0.0]))  # the stream is live: sent
    recv.frozen = True
    sent_after_freeze = 0
    with pytest.raises(SensorError, match=r"stale.*has not advanced for 0\.12\d s.*stale_after_s = 0\.1 s"):
        for _ in range(50):
            clock.sleep(0.04)
            arm.send_velocity(np.array([0.5, 0.0, 0.0]))
            sent_after_freeze += 1
    assert sent_after_freeze == 2  # 40 and 80 ms old: still within 0.1 s; the third (120 ms) is refused
    assert ctrl.names()[-1] == "speedStop"


def test_a_stream_that_ticks_slowly_but_steadily_is_fresh():
    arm, ctrl, recv, clock = make_arm(stale_after_s=0.1)
    for _ in range(20):
        clock.sleep(0.09)  # each read comes 90 ms after the last, and the stamp moved: fresh every time
        arm.read_joints()
    assert ctrl.count("speedStop") == 0


def test_two_reads_within_one_rtde_period_are_not_stale():
    """The servo loop reads, then commands at once: the second read may see the same sample."""
    arm, ctrl, recv, clock = make_arm()
    arm.read_joints()
    recv.frozen = True
    clock.sleep(0.002)
    arm.send_velocity(np.array([0.1, 0.0, 0.0]))
    assert ctrl.count("speedJ") == 1


def test_a_timestamp_going_back_stops_the_arm():
    arm, ctrl, recv, _ = make_arm()
    arm.read_joints()
    recv.stamp -= 5.0
    with pytest.raises(SensorError, match=r"timestamp went back from 100\.\d+ s to 95\.\d+ s.*restarted"):
        arm.read_joints()
    assert ctrl.names()[-1] == "speedStop"


@pytest.mark.parametrize("stamp", [math.nan, math.inf, "12.5", None])
def test_a_timestamp_that_is_not_a_finite_time_stops_the_arm(stamp):
    arm, ctrl, recv, _ = make_arm()
    recv.getTimestamp = lambda: stamp
    with pytest.raises(SensorError, match="getTimestamp returned"):
        arm.read_joints()
    assert ctrl.names()[-1] == "speedStop"


def test_a_dropped_receive_link_stops_the_arm_and_sends_nothing():
    arm, ctrl, recv, _ = make_arm()
    recv.connected = False  # ur_rtde keeps serving its last sample after a disconnect
    with pytest.raises(SensorError, match=r"receive link is down"):
        arm.send_velocity(np.array([0.1, 0.0, 0.0]))
    assert ctrl.count("speedJ") == 0 and ctrl.names()[-1] == "speedStop"


def test_a_dropped_control_link_sends_nothing():
    arm, ctrl, _, _ = make_arm()
    ctrl.connected = False
    with pytest.raises(RobotSafetyStop, match=r"control link is down"):
        arm.send_velocity(np.array([0.1, 0.0, 0.0]))
    assert ctrl.count("speedJ") == 0


@pytest.mark.parametrize("value", [1e6, -1e6, math.radians(366.0)])
def test_an_impossible_angle_is_refused_and_no_command_sent(value):
    """The issue's case: 1e6 rad is finite, yet no UR joint reads it."""
    q = HOME_RAD.copy()
    q[2] = value
    arm, ctrl, _, _ = make_arm(FakeReceive(q))
    with pytest.raises(SensorError, match=r"joint index\(es\) \[2\] is outside the joint's span of \+-365 deg"):
        arm.send_velocity(np.array([0.5, 0.5, 0.5]))
    assert ctrl.count("speedJ") == 0 and ctrl.names()[-1] == "speedStop"


def test_a_jump_faster_than_any_ur_joint_is_refused():
    arm, ctrl, recv, clock = make_arm()
    arm.read_joints()
    clock.sleep(0.01)
    recv.q = recv.q.copy()
    recv.q[3] += 0.2  # 20 rad/s over 10 ms: the wrists turn at most 2 pi rad/s
    with pytest.raises(SensorError, match=r"joint index\(es\) \[3\] jumped .* in 0\.010 s"):
        arm.read_joints()
    assert ctrl.names()[-1] == "speedStop"


def test_a_fast_but_possible_motion_is_accepted():
    arm, _, recv, clock = make_arm()
    arm.read_joints()
    clock.sleep(0.1)
    recv.q = recv.q.copy()
    recv.q[3] += 0.5  # 5 rad/s over 0.1 s: within 2 pi rad/s
    arm.read_joints()


@pytest.mark.parametrize("reading", [None, ["a", "b", "c", "d", "e", "f"], [[0.0]] * 6, "000000", object()])
def test_a_reading_that_is_not_numbers_raises_the_adapters_error_and_stops(reading):
    arm, ctrl, recv, _ = make_arm()
    recv.getActualQ = lambda: reading
    with pytest.raises(SensorError, match=r"UR at ur3\.test: getActualQ returned"):
        arm.read_joints()
    assert ctrl.names()[-1] == "speedStop"


def test_wait_checks_the_stream_while_the_arm_keeps_its_command():
    arm, ctrl, recv, _ = make_arm(stale_after_s=0.1)
    arm.send_velocity(np.array([0.2, 0.0, 0.0]))
    recv.frozen = True
    with pytest.raises(SensorError, match="stale"):
        arm.wait(1.0)
    assert ctrl.names()[-1] == "speedStop"


@pytest.mark.parametrize("bad", [0.0, 0.005, 2.0, math.nan, "0.1", True])
def test_stale_after_s_is_checked(bad):
    with pytest.raises(ConfigError, match=r"stale_after_s must be a finite number in \[0\.01, 1\] s"):
        make_arm(stale_after_s=bad)


# --- connections ------------------------------------------------------------------------------


def test_a_control_connection_completing_after_its_deadline_is_stopped_and_released(monkeypatch):
    """The issue's case: the control interface connects after the connect deadline. The adapter has already
    reported the failure, so nobody holds that interface: it is stopped, its script ended and it is disconnected."""
    release, done = threading.Event(), threading.Event()
    late: list[FakeControl] = []

    class LateControl(FakeControl):
        def __init__(self, host: str) -> None:
            release.wait(10)
            super().__init__()
            late.append(self)
            original = self.disconnect

            def disconnect() -> None:
                original()
                done.set()

            self.disconnect = disconnect

    class Receive(FakeReceive):
        def __init__(self, host: str) -> None:
            super().__init__()

    _patch_rtde(monkeypatch, LateControl, Receive)
    monkeypatch.setattr(ur_arm_module, "CONNECT_TIMEOUT_S", 0.3)
    with pytest.raises(DeviceNotFound, match=r"did not complete the LateControl connection within 0\.3 s"):
        URArm("10.0.0.5", JOINTS, max_joint_speed_rad_s=LIMIT, joint_ranges_deg=RANGES_DEG)
    release.set()
    assert done.wait(10)
    assert late[0].names() == ["speedStop", "stopScript", "disconnect"]


def test_call_within_hands_a_late_result_over_also_when_the_call_held_this_thread(monkeypatch):
    """An extension that holds the GIL while it blocks returns before the caller can see the deadline pass: the
    result is there, but late. It must not be used; it goes to on_late."""
    ticks = iter([0.0, 20.0])
    monkeypatch.setattr(deadline_module.time, "monotonic", lambda: next(ticks))
    handed: list[str] = []
    with pytest.raises(DeadlinePassed, match=r"after 20\.0 s, past the deadline of 1 s"):
        call_within(lambda: "link", 1.0, on_late=handed.append)
    assert handed == ["link"]


def test_call_within_returns_an_answer_on_time_and_hands_nothing_over():
    handed: list[str] = []
    assert call_within(lambda: "link", 5.0, on_late=handed.append) == "link"
    assert handed == []


def test_a_failing_on_late_becomes_a_warning():
    release = threading.Event()
    finished = threading.Event()

    def slow() -> str:
        release.wait(10)
        return "link"

    def on_late(_: str) -> None:
        finished.set()
        raise OSError("socket already closed")

    with pytest.raises(DeadlinePassed):
        call_within(slow, 0.1, on_late=on_late)
    with pytest.warns(RuntimeWarning, match="socket already closed"):
        release.set()
        assert finished.wait(10)
        time.sleep(0.2)  # let the thread's warning be issued inside this block


class RTDEPeer:
    """A TCP server on a free local port that answers each connection as ``mode`` says: ``rtde`` replies to the
    protocol-version request as a UR controller does, ``silent`` accepts and says nothing, ``http`` answers
    something else."""

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.links: list[socket.socket] = []
        self.requests: list[bytes] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                link, _ = self.server.accept()
            except OSError:
                return
            self.links.append(link)
            if self.mode == "silent":
                continue
            self.requests.append(link.recv(5))
            link.sendall(struct.pack(">HBB", 4, 86, 1) if self.mode == "rtde" else b"HTTP/1.1 400 Bad Request\r\n")

    def close(self) -> None:
        self.server.close()
        for link in self.links:
            link.close()


@pytest.fixture
def peer(request):
    p = RTDEPeer(request.param)
    yield p
    p.close()


@pytest.mark.parametrize("peer", ["rtde"], indirect=True)
def test_the_probe_sends_a_protocol_version_request_and_accepts_the_reply(peer):
    probe_rtde("127.0.0.1", timeout_s=5.0, port=peer.port)
    assert peer.requests == [struct.pack(">HBH", 5, 86, 2)]  # size 5, 'V', protocol version 2


@pytest.mark.parametrize("peer", ["silent"], indirect=True)
def test_the_probe_reports_a_silent_peer_within_its_timeout(peer):
    t0 = time.perf_counter()
    with pytest.raises(DeviceNotFound, match=r"did not answer the RTDE handshake on port \d+ within 0\.5 s"):
        probe_rtde("127.0.0.1", timeout_s=0.5, port=peer.port)
    assert time.perf_counter() - t0 < 5


@pytest.mark.parametrize("peer", ["http"], indirect=True)
def test_the_probe_refuses_a_peer_that_is_not_rtde(peer):
    with pytest.raises(DeviceNotFound, match="not an RTDE protocol-version reply"):
        probe_rtde("127.0.0.1", timeout_s=5.0, port=peer.port)


def test_the_probe_reports_a_closed_port():
    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]
    with pytest.raises(DeviceNotFound, match=rf"cannot reach the UR controller's RTDE server at 127\.0\.0\.1:{port}"):
        probe_rtde("127.0.0.1", timeout_s=2.0, port=port)


@pytest.mark.parametrize("peer", ["silent"], indirect=True)
def test_a_silent_controller_is_reported_before_ur_rtde_is_entered(peer, monkeypatch):
    """ur_rtde's constructors hold the GIL while a silent peer keeps them waiting (measured with ur_rtde 1.6:
    a 2 s deadline had not fired after 60 s), so the handshake is checked in Python first."""
    entered: list[str] = []

    class Interface(FakeReceive):
        def __init__(self, host: str) -> None:
            entered.append(host)
            super().__init__()

    _patch_rtde(monkeypatch, Interface, Interface)
    monkeypatch.setattr(ur_arm_module, "probe_rtde", probe_rtde)  # the real probe, undoing _patch_rtde's
    monkeypatch.setattr(ur_arm_module, "RTDE_PORT", peer.port)
    monkeypatch.setattr(ur_arm_module, "CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(DeviceNotFound, match="did not answer the RTDE handshake"):
        URArm("127.0.0.1", JOINTS, max_joint_speed_rad_s=LIMIT, joint_ranges_deg=RANGES_DEG)
    assert entered == []
