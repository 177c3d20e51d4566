"""Controllers behind one interface: joint state + desired task velocity → joint velocity.

The servo loop and the metrics only see :class:`Controller`; the trained DMSNN, the
analytic resolved-rate baseline and the linear reference map all implement it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..engine import Raster, simulator_for
from ..errors import SensorError
from ..model.layouts import VotingDecoder
from ..robots import Kinematics, regularized_pinv
from ..trained import TrainedModel
from .activity import Activity, synaptic_fanout


def check_reading(name: str, value: np.ndarray, dim: int) -> np.ndarray:
    """Return ``value`` as a float vector of length ``dim``; SensorError on NaN/inf or wrong shape."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (dim,):
        raise SensorError(f"{name} must have shape ({dim},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SensorError(f"{name} contains NaN or inf: {arr.tolist()}")
    return arr


@runtime_checkable
class NetworkRunner(Protocol):
    """What the controller needs of a simulator: a fresh state, and runs under a constant current. A
    :class:`~dmsnn.engine.Simulator` is one; so is another simulator's run of an exported file (:mod:`dmsnn.export`)."""

    def reset(self) -> None:
        """Every neuron at rest, no pending synaptic current."""

    def run(self, external: np.ndarray, n_steps: int) -> Raster:
        """``n_steps`` steps under ``external`` (n_neurons,) current (mV/ms); the spikes, steps from the run's start."""


@runtime_checkable
class Controller(Protocol):
    """Maps (joint angles q [rad], desired task velocity v_d [m/s]) to joint velocity [rad/s]."""

    name: str

    def reset(self, q: np.ndarray) -> None:
        """Start a new trial at joint configuration ``q``."""

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        """Joint velocity to apply during the next control period."""


class PinvController:
    """Conventional resolved-rate control with the known model: theta_dot = J#(q) v_d.

    ``jacobian`` maps q to the task Jacobian; by default the robot's own (task = its fk),
    for visual servoing the camera model times the robot Jacobian.
    """

    name = "pinv"

    def __init__(
        self, robot: Kinematics, eps: float = 1e-5, jacobian: Callable[[np.ndarray], np.ndarray] | None = None
    ) -> None:
        self.robot = robot
        self.eps = eps
        self.jacobian = jacobian if jacobian is not None else robot.jacobian

    def reset(self, q: np.ndarray) -> None:
        check_reading("q", q, self.robot.n_joints)

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        q = check_reading("q", q, self.robot.n_joints)
        jac = self.jacobian(q)
        v = check_reading("v_desired", v_desired, jac.shape[0])
        return regularized_pinv(jac, self.eps) @ v


class LinearMapController:
    """The best theta-independent linear map theta_dot = A v_d (least squares on the training data).

    A reference row: with separate 1-D bundles the DMSNN output is additive over bundles,
    so this is what it can at best learn about the v_d → theta_dot relation on average.
    """

    name = "linear"

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix = np.asarray(matrix, dtype=float)

    def reset(self, q: np.ndarray) -> None:
        check_reading("q", q, self.matrix.shape[0])

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        check_reading("q", q, self.matrix.shape[0])
        return self.matrix @ check_reading("v_desired", v_desired, self.matrix.shape[1])


@dataclass(frozen=True)
class PeriodActivity:
    """The network during one control period, for an observer: each spike's time ``spike_ms`` (ms since the
    period started) and global neuron index ``neurons`` (inputs first: indices below ``n_inputs``), and the value
    decoded from each output bundle ``decoded`` (the bundles' own units, before the presentation's rescaling)."""

    spike_ms: np.ndarray
    neurons: np.ndarray
    n_inputs: int
    decoded: np.ndarray


class DmsnnController:
    """The trained spiking network in the loop.

    Each control period the input bundles receive q and the desired velocity as the model presents
    it (``model.presentation``: in the coordinates the xdot bundles code, rescaled to the training
    speed; the map is linear in xdot, so the decoded theta_dot is scaled back), coded as the model's
    layout says; output neurons get their tonic bias; the network runs ``control.period_ms`` and
    theta_dot is decoded (central-neuron voting) from the output spikes of the last
    ``control.readout_ms``. A silent output bundle gives 0. Before the first command of a trial the network settles
    ``control.warmup_ms`` on the reset posture (see :attr:`Layout.settles_on_command`). ``last_period``: the
    spikes and decoded values of the last command's period (:class:`PeriodActivity`; None before the first).

    ``runner``: the simulator to run the network on (default: the model's ``[engine]`` with its control weights).
    :attr:`activity` counts the spikes and synaptic events of the current trial (:mod:`.activity`).
    """

    name = "dmsnn"

    def __init__(self, model: TrainedModel, runner: NetworkRunner | None = None) -> None:
        self.model = model
        self.layout = model.layout
        self.spec = model.spec
        ctrl = model.settings.control
        dt = self.spec.timing.dt_ms
        self.period_steps = max(1, int(round(ctrl.period_ms / dt)))
        self.warmup_steps = int(round(ctrl.warmup_ms / dt))
        self.readout_periods = max(1, int(round(ctrl.readout_ms / ctrl.period_ms)))
        self.presentation = model.presentation
        weights = self.presentation.control_weights(model.weights)
        self.sim = runner if runner is not None else simulator_for(model.settings.get("engine"), self.spec, weights)
        fanout = synaptic_fanout(weights.exc, weights.inh, self.spec.lateral_matrix())
        self.activity = Activity(self.spec.n_inputs, fanout, dt)
        self.encoder = self.layout.encoder(self.spec)
        self.decoder = VotingDecoder(self.spec)
        self.bias = self.spec.bias_currents()
        self.n_joints, self.task_dim = model.n_joints, model.task_dim
        self._out = slice(self.spec.n_inputs, self.spec.n_neurons)
        self._window: deque[np.ndarray] = deque(maxlen=self.readout_periods)
        self._warmup_q: np.ndarray | None = None
        self.silent_steps = 0
        self.last_period: PeriodActivity | None = None

    def external_currents(self, q: np.ndarray, x_in: np.ndarray) -> np.ndarray:
        """The current of every neuron (mV/ms) for posture ``q`` and the presented velocity ``x_in``: the encoded
        inputs, then the outputs' tonic bias."""
        return np.concatenate([self.encoder(q, x_in), self.bias])

    def reset(self, q: np.ndarray) -> None:
        """Fresh network state; the warm-up (if any) runs at the first command, on this posture."""
        self.sim.reset()
        self._window.clear()
        self.activity.clear()
        self.silent_steps = 0
        self.last_period = None
        q = check_reading("q", q, self.n_joints)
        self._warmup_q = q if self.warmup_steps else None

    def _settle(self, q: np.ndarray, x_in: np.ndarray) -> None:
        """The warm-up: on (q, 0), or on (q, first command) with its spikes in the readout window (layout's choice)."""
        self._warmup_q = None
        if not self.layout.settles_on_command:
            raster = self.sim.run(self.external_currents(q, np.zeros_like(x_in)), self.warmup_steps)
            self.activity.add(raster, self.warmup_steps, warmup=True)
            return
        ext = self.external_currents(q, x_in)
        for start in range(0, self.warmup_steps, self.period_steps):
            n_steps = min(self.period_steps, self.warmup_steps - start)
            raster = self.sim.run(ext, n_steps)
            self.activity.add(raster, n_steps, warmup=True)
            self._window.append(raster.counts(self.spec.n_neurons)[self._out])

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        q = check_reading("q", q, self.n_joints)
        x_in, back = self.presentation.command(check_reading("v_desired", v_desired, self.task_dim))
        if self._warmup_q is not None:
            self._settle(self._warmup_q, x_in)
        raster = self.sim.run(self.external_currents(q, x_in), self.period_steps)
        self.activity.add(raster, self.period_steps)
        self._window.append(raster.counts(self.spec.n_neurons)[self._out])
        out, silent = self.decoder(np.sum(self._window, axis=0))
        self.silent_steps += int(silent.sum())
        dt = self.spec.timing.dt_ms
        self.last_period = PeriodActivity(raster.steps * dt, raster.neurons, self.spec.n_inputs, out)
        return out * back
