"""Controllers behind one interface: joint state + desired task velocity → joint velocity.

The servo loop and the metrics only see :class:`Controller`; the trained DMSNN, the
analytic resolved-rate baseline and the linear reference map all implement it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from ..engine import Simulator
from ..engine.encoder import InputEncoder
from ..errors import SensorError
from ..robots import Kinematics, regularized_pinv
from ..training.trainer import TrainedModel


def check_reading(name: str, value: np.ndarray, dim: int) -> np.ndarray:
    """Return ``value`` as a float vector of length ``dim``; SensorError on NaN/inf or wrong shape."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (dim,):
        raise SensorError(f"{name} must have shape ({dim},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SensorError(f"{name} contains NaN or inf: {arr.tolist()}")
    return arr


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

    def __init__(self, robot: Kinematics, eps: float = 1e-5, jacobian: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self.robot = robot
        self.eps = eps
        self.jacobian = jacobian if jacobian is not None else robot.jacobian

    def reset(self, q: np.ndarray) -> None:
        return None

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
        return None

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        check_reading("q", q, self.matrix.shape[0])
        return self.matrix @ check_reading("v_desired", v_desired, self.matrix.shape[1])


class DmsnnController:
    """The trained spiking network in the loop.

    Each control period the input bundles receive q and the desired velocity, in the
    coordinates the model's xdot bundles code (``model.xdot_transform``), rescaled to
    the training speed (the map is linear in xdot, so the decoded theta_dot is scaled
    back by ||v_d|| / reference speed); output neurons get their tonic bias; the network
    runs ``control.period_ms`` and theta_dot is decoded (central-neuron voting) from the
    output spikes of the last ``control.readout_ms``. A silent output bundle gives 0.
    """

    name = "dmsnn"

    def __init__(self, model: TrainedModel) -> None:
        self.model = model
        self.spec = model.spec
        ctrl = model.config["control"]
        dt = self.spec.timing.dt_ms
        self.period_steps = max(1, int(round(ctrl["period_ms"] / dt)))
        self.warmup_steps = int(round(ctrl["warmup_ms"] / dt))
        self.readout_periods = max(1, int(round(ctrl["readout_ms"] / ctrl["period_ms"])))
        self.sim = Simulator(self.spec, model.weights)
        self.encoder = InputEncoder(self.spec)
        self.bias = self.spec.bias_currents()
        self.n_joints = sum(1 for b in self.spec.outputs)
        self.task_dim = len(self.spec.inputs) - self.n_joints
        self._out = slice(self.spec.n_inputs, self.spec.n_neurons)
        self._centers = np.concatenate([b.codes[0].centers for b in self.spec.outputs])
        self._starts = np.cumsum([0] + [b.size for b in self.spec.outputs[:-1]])
        self._window: deque[np.ndarray] = deque(maxlen=self.readout_periods)
        self.silent_steps = 0

    def _external(self, q: np.ndarray, x_in: np.ndarray) -> np.ndarray:
        return np.concatenate([self.encoder(np.concatenate([q, x_in])), self.bias])

    def reset(self, q: np.ndarray) -> None:
        """Fresh network state; with warm-up, let it settle on (q, zero velocity) first."""
        self.sim.reset()
        self._window.clear()
        self.silent_steps = 0
        if self.warmup_steps:
            q = check_reading("q", q, self.n_joints)
            self.sim.run(self._external(q, np.zeros(self.task_dim)), self.warmup_steps)

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        q = check_reading("q", q, self.n_joints)
        v = self.model.xdot_transform @ check_reading("v_desired", v_desired, self.task_dim)
        speed = float(np.linalg.norm(v))
        ref = self.model.reference_speed_m_s
        x_in = v * (ref / speed) if speed > 0 else v
        raster = self.sim.run(self._external(q, x_in), self.period_steps)
        self._window.append(raster.counts(self.spec.n_neurons)[self._out])
        counts = np.sum(self._window, axis=0)
        # central-neuron voting per output bundle (Bundle.decode, vectorised over bundles)
        total = np.add.reduceat(counts, self._starts)
        vote = np.add.reduceat(counts * self._centers, self._starts)
        silent = total == 0
        self.silent_steps += int(silent.sum())
        out = np.where(silent, 0.0, vote / np.where(silent, 1, total))
        return out * (speed / ref)
