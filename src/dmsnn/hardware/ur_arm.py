"""A Universal Robots arm (the paper's UR3) over ur_rtde, as a :class:`~dmsnn.sensing.RobotArm`.

Only the controlled joints are seen: ``read_joints`` returns their angles (rad), ``send_velocity``
takes their velocities (rad/s); the other joints are always commanded 0 rad/s. Whatever the caller
sends, the adapter enforces (docs/hardware.md):

- a non-finite or wrongly shaped command raises :class:`UnsafeCommand` and stops the arm;
- every joint reading is checked before it is used: the receive link up, the sample's timestamp advancing
  (not frozen for more than ``stale_after_s``, never going back), the angles numbers, finite, within the
  joints' span and no farther from the last reading than the joints can turn; a reading that fails raises
  :class:`~dmsnn.errors.SensorError` naming what was wrong, and stops the arm;
- a joint at or beyond its range is not driven further out (it may move back in);
- the command is scaled by one factor so that no joint exceeds ``max_joint_speed_rad_s``;
- an emergency, protective or other safety stop raises :class:`RobotSafetyStop`;
- the RTDE watchdog is armed: if this process stops kicking it (crash, hang, kill), the robot stops;
- :meth:`URArm.stop`, :meth:`URArm.close`, the end of a ``with`` block, and any exception or Ctrl-C
  inside :meth:`URArm.read_joints`, :meth:`URArm.send_velocity` or :meth:`URArm.wait` end in ``speedStop``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypedDict, Unpack

import numpy as np

from ..deadline import DeadlinePassed, call_within
from ..errors import ConfigError, DmsnnError, SensorError
from ..robots.base import check_joint_ranges
from .errors import DeviceNotFound, RobotSafetyStop, UnsafeCommand, import_extra
from .rtde import RTDE_PORT, RTDEControl, RTDEReceive, probe_rtde, release_interface
from .safety import MAX_JOINT_SPEED_RAD_S, safe_velocity

N_UR_JOINTS = 6
MAX_ACCELERATION_RAD_S2 = 20.0
CONNECT_TIMEOUT_S = 15.0  # an RTDE interface's whole connection (TCP connect, protocol handshake, script upload)
WATCHDOG_RANGE_HZ = (2.0, 125.0)  # at least 2 Hz: the robot stops within 0.5 s; at most the CB3's RTDE rate
STALE_RANGE_S = (0.01, 1.0)  # a sample older than this stops the arm; the RTDE stream sends one every 2 or 8 ms
# A UR3 joint turns +-360 deg (+-363 at the hardware limit), wrist 3 without limit; getActualQ reports the angle
# within that span. Speeds: base, shoulder, elbow 180 deg/s, the wrists 360 deg/s (the maker's data sheet).
JOINT_SPAN_RAD = (math.radians(365.0),) * 5 + (math.inf,)
MAX_PHYSICAL_SPEED_RAD_S = 2.0 * math.pi
JUMP_SLACK_RAD = 0.1  # reading noise and clock jitter allowed on top of the fastest physical motion

# Safety modes reported by the UR controller (RTDE ``safety_mode``); the arm moves only in the first two.
SAFETY_MODES = {
    1: "NORMAL",
    2: "REDUCED",
    3: "PROTECTIVE_STOP",
    4: "RECOVERY",
    5: "SAFEGUARD_STOP",
    6: "SYSTEM_EMERGENCY_STOP",
    7: "ROBOT_EMERGENCY_STOP",
    8: "VIOLATION",
    9: "FAULT",
    10: "VALIDATE_JOINT_ID",
    11: "UNDEFINED_SAFETY_MODE",
    12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
    13: "SYSTEM_THREE_POSITION_ENABLING_STOP",
}
MOVING_SAFETY_MODES = (1, 2)


class URArmOptions(TypedDict, total=False):
    """The ``**options`` of :class:`URArm` (all optional; defaults in ``URARM_DEFAULTS``)."""

    acceleration_rad_s2: float  # speedJ acceleration of the leading joint, (0, 20] rad/s^2
    stop_deceleration_rad_s2: float  # speedStop deceleration of the leading joint, (0, 20] rad/s^2
    watchdog_hz: float  # RTDE watchdog minimum frequency, [2, 125] Hz
    stale_after_s: float  # a sample whose timestamp has not advanced for longer stops the arm, [0.01, 1] s
    clock: Callable[[], float]  # monotonic time (s), for wait(); tests inject a fake
    sleep: Callable[[float], None]  # sleep (s), for wait(); tests inject a fake


URARM_DEFAULTS: URArmOptions = {
    "acceleration_rad_s2": 2.0,
    "stop_deceleration_rad_s2": 10.0,  # ur_rtde's default for speedStop
    "watchdog_hz": 10.0,  # ur_rtde's default for setWatchdog
    "stale_after_s": 0.1,  # 12 samples of a CB3's 125 Hz stream, 50 of an e-Series' 500 Hz
    "clock": time.monotonic,
    "sleep": time.sleep,
}


def _in_range(name: str, value: Any, lo: float, hi: float, unit: str, *, lo_open: bool) -> float:
    """``value`` as a float if finite and in (lo, hi] (``lo_open``) or [lo, hi]; else ConfigError naming ``name``."""
    ok = isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (lo < value if lo_open else lo <= value) and value <= hi
    if not ok:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ConfigError(f"{name} must be a finite number in {interval} {unit}; got {value!r}")
    return float(value)


def _check_joints(joints: Sequence[int]) -> tuple[int, ...]:
    try:
        idx = tuple(joints)
    except TypeError:
        idx = ()
    ints = all(isinstance(j, int | np.integer) and not isinstance(j, bool) for j in idx)
    if not idx or not ints or len(set(idx)) != len(idx) or not all(0 <= j < N_UR_JOINTS for j in idx):
        raise ConfigError(
            f"joints must be distinct 0-based joint indices in 0..{N_UR_JOINTS - 1} (0 = base, 5 = wrist 3); "
            f"got {joints!r}"
        )
    return tuple(int(j) for j in idx)


def _check_options(options: dict[str, Any]) -> URArmOptions:
    unknown = sorted(set(options) - set(URARM_DEFAULTS))
    if unknown:
        raise ConfigError(f"unknown URArm option(s) {unknown}; allowed: {', '.join(URARM_DEFAULTS)}")
    opts: dict[str, Any] = {**URARM_DEFAULTS, **options}
    for key in ("acceleration_rad_s2", "stop_deceleration_rad_s2"):
        opts[key] = _in_range(key, opts[key], 0.0, MAX_ACCELERATION_RAD_S2, "rad/s^2", lo_open=True)
    opts["watchdog_hz"] = _in_range("watchdog_hz", opts["watchdog_hz"], *WATCHDOG_RANGE_HZ, "Hz", lo_open=False)
    opts["stale_after_s"] = _in_range("stale_after_s", opts["stale_after_s"], *STALE_RANGE_S, "s", lo_open=False)
    for key in ("clock", "sleep"):
        if not callable(opts[key]):
            raise ConfigError(f"URArm option {key} must be callable; got {opts[key]!r}")
    return URArmOptions(**opts)


class URArm:
    """A UR arm's ``joints`` (0-based indices, 0 = base) as a velocity-controlled :class:`RobotArm`.

    ``max_joint_speed_rad_s`` (at most pi, the UR3's slowest joint limit) bounds every joint's
    speed; ``joint_ranges_deg`` holds one [lo, hi] pair (deg) per controlled joint. ``control`` and
    ``receive`` are ``rtde_control.RTDEControlInterface`` / ``rtde_receive.RTDEReceiveInterface``
    objects (or test doubles with the same methods); when None they are connected to ``host``, and
    :meth:`close` then also stops the ur_rtde script and disconnects them. ``options``: see
    :class:`URArmOptions`. Use it as a context manager, so that the arm stops whatever happens.
    """

    def __init__(
        self,
        host: str,
        joints: Sequence[int],
        *,
        max_joint_speed_rad_s: float,
        joint_ranges_deg: Sequence[Sequence[float]],
        control: RTDEControl | None = None,
        receive: RTDEReceive | None = None,
        **options: Unpack[URArmOptions],
    ) -> None:
        if not isinstance(host, str) or not host:
            raise ConfigError(f"host must be the robot's IP address or host name; got {host!r}")
        self.host = host
        self.joints = _check_joints(joints)
        self.n_joints = len(self.joints)
        self.max_joint_speed_rad_s = _in_range(
            "max_joint_speed_rad_s", max_joint_speed_rad_s, 0.0, MAX_JOINT_SPEED_RAD_S, "rad/s", lo_open=True
        )
        try:
            self.joint_ranges_deg, self.joint_ranges_rad = check_joint_ranges(joint_ranges_deg, self.n_joints)
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        opts = _check_options(dict(options))
        self.acceleration_rad_s2 = opts["acceleration_rad_s2"]
        self.stop_deceleration_rad_s2 = opts["stop_deceleration_rad_s2"]
        self.watchdog_hz = opts["watchdog_hz"]
        self.stale_after_s = opts["stale_after_s"]
        self._clock, self._sleep = opts["clock"], opts["sleep"]
        self._closed = False
        self._stamp: float | None = None  # the newest sample's RTDE timestamp (s) and when it was first seen
        self._stamp_seen_s = 0.0
        self._last_q: np.ndarray | None = None  # the last accepted reading (rad) and when it was taken
        self._last_q_s = 0.0
        self._owned: list[Callable[[], None]] = []  # what close() runs after speedStop, for the interfaces made here
        # import what is needed before connecting anything, so that a missing install fails first
        rtde = {
            m: import_extra(m) for m, given in (("rtde_receive", receive), ("rtde_control", control)) if given is None
        }
        try:
            self._receive = receive if receive is not None else self._connect(rtde["rtde_receive"].RTDEReceiveInterface)
            self._control = control if control is not None else self._connect(rtde["rtde_control"].RTDEControlInterface)
            if not self._control.setWatchdog(self.watchdog_hz):
                raise RobotSafetyStop(f"UR at {host}: setWatchdog({self.watchdog_hz:g} Hz) was refused")
            self._check_safety()
        except BaseException:
            self._closed = True
            self._release()
            raise

    # --- RobotArm ------------------------------------------------------------------------
    def read_joints(self) -> np.ndarray:
        """Angles (rad) of the controlled joints, in the order of ``joints``; SensorError (the arm stopped) if the
        sample is stale or impossible (see the module's docstring)."""
        with self._stop_on_error():
            self._check_open()
            self._control.kickWatchdog()
            return self._read()

    def send_velocity(self, qdot: np.ndarray) -> None:
        """Command the controlled joints' velocities (rad/s) until the next command, after the safety checks."""
        with self._stop_on_error():
            self._check_open()
            qd = self._check_command(qdot)
            self._check_safety()
            if not self._control.isConnected():
                raise RobotSafetyStop(f"UR at {self.host}: the RTDE control link is down (isConnected() is False)")
            full = np.zeros(N_UR_JOINTS)
            full[list(self.joints)] = safe_velocity(self._read(), qd, self.joint_ranges_rad, self.max_joint_speed_rad_s)
            if not self._control.speedJ(full.tolist(), self.acceleration_rad_s2, 0.0):
                raise RobotSafetyStop(
                    f"UR at {self.host} refused speedJ: the ur_rtde control script is not running "
                    "(watchdog expired, program stopped on the teach pendant, or the robot is not in remote control)"
                )
            self._control.kickWatchdog()

    def wait(self, duration_s: float) -> None:
        """Let ``duration_s`` (s) of real time pass, kicking the watchdog at least twice per watchdog period and
        checking the readings as often (the arm keeps its last command meanwhile)."""
        duration_s = _in_range("wait duration_s", duration_s, 0.0, math.inf, "s", lo_open=False)
        with self._stop_on_error():
            self._check_open()
            deadline = self._clock() + duration_s
            while True:
                self._control.kickWatchdog()
                self._read()
                left = deadline - self._clock()
                if left <= 0:
                    return
                self._sleep(min(left, 0.5 / self.watchdog_hz))

    def stop(self) -> None:
        """Decelerate every joint to rest (``speedStop`` at ``stop_deceleration_rad_s2``); a no-op once closed."""
        if not self._closed:
            self._control.speedStop(self.stop_deceleration_rad_s2)

    # --- lifetime ------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the arm; for interfaces made from ``host``, also stop the ur_rtde script and disconnect."""
        if self._closed:
            return
        self._closed = True
        try:
            self._control.speedStop(self.stop_deceleration_rad_s2)
        finally:
            self._release()

    def __enter__(self) -> URArm:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # --- internals -----------------------------------------------------------------------
    def _connect(self, interface_class: Callable[[str], Any]) -> Any:
        """An ur_rtde interface connected to ``host``; close() will stop its script (control) and disconnect it.

        The controller must first answer an RTDE handshake (:func:`probe_rtde`): ur_rtde's constructors hold the
        GIL while they wait, so a silent peer would freeze the whole process, deadline included. An interface that
        connects after the deadline all the same is stopped and disconnected at once (:func:`release_interface`)."""
        probe_rtde(self.host, timeout_s=CONNECT_TIMEOUT_S, port=RTDE_PORT)
        try:
            interface = call_within(
                lambda: interface_class(self.host), CONNECT_TIMEOUT_S, "dmsnn-ur-connect", on_late=release_interface
            )
        except DeadlinePassed as exc:
            raise DeviceNotFound(
                f"the UR controller at {self.host} did not complete the {interface_class.__name__} connection within "
                f"{CONNECT_TIMEOUT_S:g} s ({exc}; the address answers but is not an RTDE server, or the controller "
                "hangs); a connection that completes later is stopped and released"
            ) from exc
        except RuntimeError as exc:
            raise DeviceNotFound(
                f"cannot connect {interface_class.__name__} to the UR controller at {self.host} ({exc}): check "
                "the network, that the robot is powered on with brakes released, and that it is in remote control "
                "(e-Series)"
            ) from exc
        if hasattr(interface, "stopScript"):  # the control interface: end the script it uploaded
            self._owned.append(interface.stopScript)
        self._owned.append(interface.disconnect)
        return interface

    def _release(self) -> None:
        for call in self._owned:
            call()
        self._owned.clear()

    @contextmanager
    def _stop_on_error(self) -> Iterator[None]:
        """Any exception, KeyboardInterrupt included, stops the arm (speedStop) before propagating."""
        try:
            yield
        except BaseException as exc:
            if not self._closed:
                try:
                    self._control.speedStop(self.stop_deceleration_rad_s2)
                except Exception as stop_exc:  # the original error matters more; keep both
                    exc.add_note(f"speedStop after this error failed too: {stop_exc!r}")
            raise

    def _check_open(self) -> None:
        if self._closed:
            raise DmsnnError(f"URArm at {self.host} is closed")

    def _check_command(self, qdot: np.ndarray) -> np.ndarray:
        try:
            qd = np.asarray(qdot, dtype=float)
        except (TypeError, ValueError) as exc:
            raise UnsafeCommand(f"qdot must be {self.n_joints} numbers (rad/s); got {qdot!r}") from exc
        if qd.shape != (self.n_joints,):
            raise UnsafeCommand(
                f"qdot must hold {self.n_joints} velocities (rad/s), one per controlled joint {list(self.joints)}; "
                f"got shape {qd.shape}"
            )
        bad = [j for j, v in zip(self.joints, qd) if not math.isfinite(v)]
        if bad:
            raise UnsafeCommand(
                f"qdot is not finite for joint index(es) {bad}: {qd.tolist()} rad/s; the arm was stopped"
            )
        return qd

    def _read(self) -> np.ndarray:
        """The controlled joints' angles (rad) from a fresh, possible sample; SensorError naming what is wrong."""
        where, now = f"UR at {self.host}", self._clock()
        self._check_fresh(where, now)
        raw = self._receive.getActualQ()
        try:
            q = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise SensorError(
                f"{where}: getActualQ returned {raw!r}; expected {N_UR_JOINTS} joint angles (rad)"
            ) from None
        if q.shape != (N_UR_JOINTS,):
            raise SensorError(
                f"{where}: getActualQ returned shape {q.shape}; expected {N_UR_JOINTS} joint angles (rad)"
            )
        sel = q[list(self.joints)]
        bad = [j for j, v in zip(self.joints, sel) if not math.isfinite(v)]
        if bad:
            raise SensorError(f"{where}: joint angle of joint index(es) {bad} is not finite: {sel.tolist()} rad")
        span = np.array([JOINT_SPAN_RAD[j] for j in self.joints])
        bad = [j for j, v, s in zip(self.joints, sel, span) if abs(v) > s]
        if bad:
            raise SensorError(
                f"{where}: joint angle of joint index(es) {bad} is outside the joint's span of +-365 deg: "
                f"{sel.tolist()} rad; the reading is impossible"
            )
        if self._last_q is not None:
            reach = MAX_PHYSICAL_SPEED_RAD_S * max(now - self._last_q_s, 0.0) + JUMP_SLACK_RAD
            bad = [j for j, d in zip(self.joints, np.abs(sel - self._last_q)) if d > reach]
            if bad:
                raise SensorError(
                    f"{where}: joint index(es) {bad} jumped from {self._last_q.tolist()} to {sel.tolist()} rad in "
                    f"{now - self._last_q_s:.3f} s, more than a UR joint turns ({MAX_PHYSICAL_SPEED_RAD_S:.2f} rad/s "
                    f"+ {JUMP_SLACK_RAD:g} rad); the reading is impossible"
                )
        self._last_q, self._last_q_s = sel, now
        return sel

    def _check_fresh(self, where: str, now: float) -> None:
        """SensorError unless the receive link is up and its newest sample's timestamp moves forward: ur_rtde keeps
        serving its last sample when the stream stops, and that sample would guard the ranges against a frozen
        angle. ``now``: this read's time on the local clock (s)."""
        if not self._receive.isConnected():
            raise SensorError(
                f"{where}: the RTDE receive link is down (isConnected() is False); its last sample is stale"
            )
        stamp = self._receive.getTimestamp()
        if not isinstance(stamp, int | float) or isinstance(stamp, bool) or not math.isfinite(stamp):
            raise SensorError(f"{where}: getTimestamp returned {stamp!r}; expected a finite time (s)")
        if self._stamp is not None:
            if stamp < self._stamp:
                raise SensorError(
                    f"{where}: the sample's timestamp went back from {self._stamp:.3f} s to {stamp:.3f} s (the "
                    "controller restarted, or the stream is corrupt)"
                )
            if stamp == self._stamp and now - self._stamp_seen_s > self.stale_after_s:
                raise SensorError(
                    f"{where}: the joint readings are stale: the sample's timestamp {stamp:.3f} s has not advanced "
                    f"for {now - self._stamp_seen_s:.3f} s (more than stale_after_s = {self.stale_after_s:g} s); the "
                    "RTDE stream stopped"
                )
        if stamp != self._stamp:
            self._stamp, self._stamp_seen_s = float(stamp), now

    def _check_safety(self) -> None:
        where = f"UR at {self.host}"
        if self._receive.isEmergencyStopped():
            raise RobotSafetyStop(
                f"{where} is emergency-stopped: release the button, then reset it on the teach pendant"
            )
        if self._receive.isProtectiveStopped():
            raise RobotSafetyStop(
                f"{where} is in a protective stop (collision or safety limit): clear it on the teach pendant"
            )
        mode = int(self._receive.getSafetyMode())
        if mode not in MOVING_SAFETY_MODES:
            raise RobotSafetyStop(
                f"{where} is in safety mode {SAFETY_MODES.get(mode, 'unknown')} ({mode}); it cannot move"
            )
