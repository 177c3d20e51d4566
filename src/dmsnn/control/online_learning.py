"""Online adaptation: the DMSNN keeps learning from the robot's own motion while it servos.

Every control period yields a true sample of the inverse differential map, whatever the
network's current error: the posture θ, the task velocity ẋ the sensor saw over the
period, and the joint velocity θ̇ that produced it. :class:`AdaptiveDmsnnController`
collects these samples (:class:`VelocityPairs`), keeps the most recent ones in a
:class:`ReplayBuffer`, and after each period runs ``iterations_per_period`` ordinary STDP
training iterations on samples drawn from the buffer, on a *learner* copy of the network
whose changed weights are then copied into the network that controls. Learner and controller are
separate simulators, so learning never perturbs the neuron state the readout depends on.

Each sample is presented as the controller presents its queries (the model's presentation,
:mod:`dmsnn.training.presentation`): ẋ in the coordinates the bundles code, ẋ and θ̇ scaled together
to the model's reference speed (exact: the map is linear in the velocity), and the sign of ẋ and θ̇
flipped on a random half of the draws (the map is odd in the velocity; flipping removes
the posture-dependent mean of servo motions, which always head toward the targets).
Four gates keep what the network teaches itself honest (each measured, docs/adaptation.md):

- an observed speed below ``min_speed_m_s``: mostly sensor noise;
- an observed speed below ``min_speed_ratio`` x the commanded one: on a redundant arm
  mostly null-space motion, which rescaling to the reference speed would amplify into a
  self-reinforcing drift;
- a posture outside the trained joint ranges, where the joint codes saturate;
- a direction within ``min_error_deg`` of the commanded one: nothing to correct, and learning
  there anyway shifts each input neuron's weights toward where servo motions happen to go
  (unperturbed paths became 3x less straight over 300 targets).

The learner's teaching current is ``teacher_current`` (training uses
``network.drive.teacher_current``): a trained network's own input drive competes with the
teacher, and a stronger teacher restores the balance that training from zero had.

With ``coding_rate`` > 0 the coding T in front of the bundles is refitted too, from the same
periods (past the speed and range gates): the code z = T ẋ_cmd the network was asked, and the ẋ
the sensor saw, correct T's inverse by Broyden's rank-1 rule (:func:`refit_coding_inverse`). A
sensor turned or rescaled after training changes the map by a linear transform of ẋ, which STDP on
the posture-coded weights must relearn cell by cell; the refit absorbs it in T, and the trained
weights stay right (docs/shape.md, "Adaptation"). The samples are coded when they are replayed, so
STDP always learns in the current coding.
No model, no teacher beyond the robot's own motion: only the encoders and the sensor.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol, runtime_checkable

import numpy as np

from ..engine import simulator_for
from ..model.layouts import theta_name
from ..model.trained import TrainedModel
from ..settings import OnlineLearningSettings, section
from .controllers import DmsnnController, check_reading


@runtime_checkable
class Learner(Protocol):
    """A controller that learns from what the loop measures after each command."""

    def observe(self, q: np.ndarray, x: np.ndarray, time_s: float) -> None:
        """The joint angles q (rad) and the sensed task position x (m) at ``time_s`` (s), once per control period."""


class VelocityPairs:
    """(θ, ẋ, θ̇, ẋ_cmd) samples from consecutive measurements (q, x, t), one per control period.

    θ is the posture at the start of the interval; ẋ and θ̇ are finite differences of q and x
    passed through the same first-order filter (``filter_lambda``, 1 = none), and ẋ_cmd is the
    commanded task velocity through that filter too. The visual loop filters the camera position
    (the paper's filter); filtering the encoder angles alike keeps ẋ ≈ J θ̇ exact to first order
    even when θ̇ changes from one period to the next, and filtering the command alike makes
    ẋ = ẋ_cmd exactly when every command was carried out (the gates compare the two). A gap of
    more than 1.5 periods (a lost frame, a new trial) or a missing command restarts the pairing,
    from rest.
    """

    def __init__(self, period_s: float, filter_lambda: float = 1.0) -> None:
        if not 0 < filter_lambda <= 1:
            raise ValueError(f"filter_lambda must be in (0, 1], got {filter_lambda}")
        self.period_s = period_s
        self.lam = filter_lambda
        self.reset()

    def reset(self) -> None:
        # q, filtered q, filtered x, filtered command, t
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float] | None = None

    def __call__(
        self, q: np.ndarray, x: np.ndarray, time_s: float, commanded: np.ndarray | None
    ) -> tuple[np.ndarray, ...] | None:
        """The sample that ends at this measurement, or None (the first one, or after a gap).

        ``commanded``: the task velocity (m/s) commanded over the period that ends here."""
        last = self._last
        if last is None or commanded is None or not 0 < time_s - last[4] <= 1.5 * self.period_s:
            self._last = (q.copy(), q.copy(), x.copy(), np.zeros_like(x), time_s)
            return None
        q_raw, q_f, x_f, v_f, t_last = last
        q_new = q_f + self.lam * (q - q_f)
        x_new = x_f + self.lam * (x - x_f)
        v_new = v_f + self.lam * (commanded - v_f)
        dt = time_s - t_last
        self._last = (q.copy(), q_new, x_new, v_new, time_s)
        return q_raw, (x_new - x_f) / dt, (q_new - q_f) / dt, v_new


class ReplayBuffer:
    """The ``capacity`` most recent samples (θ, ẋ, θ̇ as observed), overwritten oldest first."""

    def __init__(self, capacity: int, n_joints: int, task_dim: int) -> None:
        self.theta = np.zeros((capacity, n_joints))
        self.xdot = np.zeros((capacity, task_dim))
        self.thetadot = np.zeros((capacity, n_joints))
        self.capacity = capacity
        self.added = 0

    def __len__(self) -> int:
        return min(self.added, self.capacity)

    def add(self, theta: np.ndarray, xdot: np.ndarray, thetadot: np.ndarray) -> None:
        k = self.added % self.capacity
        self.theta[k], self.xdot[k], self.thetadot[k] = theta, xdot, thetadot
        self.added += 1

    def draw(self, rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``k`` samples drawn uniformly with replacement, ẋ and θ̇ sign-flipped together on a random half."""
        idx = rng.integers(0, len(self), k)
        sign = np.where(rng.random(k) < 0.5, -1.0, 1.0)[:, None]
        return self.theta[idx], sign * self.xdot[idx], sign * self.thetadot[idx]


def refit_coding_inverse(inverse: np.ndarray, z: np.ndarray, xdot: np.ndarray, rate: float) -> np.ndarray:
    """The coding's inverse D (task_dim, coded) corrected after one period: the network was asked the code ``z``
    (the command carried out, as the bundles coded it) and the sensor saw ``xdot`` (m/s). D + rate (xdot - D z)
    z^T / |z|^2 (Broyden's rank-1 rule, the forward way) moves D z toward what the code made the task do, and leaves
    codes orthogonal to z alone. The coding is pinv(D): trained, D = pinv(T); for a sensor turned by an orthogonal
    M after training, D converges to M pinv(T) and the coding to T M^T, the trained coding of the new sensor."""
    return inverse + rate / float(z @ z) * np.outer(xdot - inverse @ z, z)


class AdaptiveDmsnnController(DmsnnController):
    """:class:`DmsnnController` that learns online from every observed period (see the module docstring).

    ``period_s``: the control period the loop observes at (default ``control.period_ms``);
    ``filter_lambda``: the first-order filter applied to the observed positions and angles (the
    visual loop passes ``vision.filter_lambda``; exact kinematic sensing needs none). The adapted
    weights persist across :meth:`reset` (a new trial); :meth:`adapted_model` returns them as a model.
    """

    name = "dmsnn-adapting"

    def __init__(
        self,
        model: TrainedModel,
        settings: OnlineLearningSettings | None = None,
        period_s: float | None = None,
        filter_lambda: float = 1.0,
    ) -> None:
        super().__init__(model)
        self.settings = settings if settings is not None else OnlineLearningSettings.from_config(model.config)
        period = period_s if period_s is not None else section(model.config, "control").period_ms / 1e3
        self.pairs = VelocityPairs(period, filter_lambda)
        self.buffer = ReplayBuffer(self.settings.buffer_size, self.n_joints, self.task_dim)
        drive = replace(self.spec.drive, teacher_current=self.settings.teacher_current)
        self.learner_spec = replace(self.spec, drive=drive)
        self.learner = simulator_for(model.config["engine"], self.learner_spec, model.weights)
        self._inputs = self.layout.training_encoder(self.learner_spec)  # training's currents of one sample
        self._teacher = self.layout.teacher_encoder(self.learner_spec)
        self.learner.compile()
        self._steps = self.spec.timing.steps_per_iteration
        self._rng = np.random.default_rng(self.settings.seed)
        self.iterations_learned = 0
        self.coding_refits = 0  # periods that refitted the coding (coding_rate > 0)
        ranges = np.array([model.ranges[theta_name(k)] for k in range(self.n_joints)])
        self._theta_lo, self._theta_hi = ranges[:, 0], ranges[:, 1]
        self._commanded: np.ndarray | None = None  # task velocity (m/s) whose period ends at the next observation
        self._returned = np.zeros(self.n_joints)  # the joint velocity the last command returned
        self._cos_max = np.cos(np.radians(self.settings.min_error_deg))
        self._coding_inverse = np.linalg.pinv(self.presentation.xdot_transform)  # refitted when coding_rate > 0

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        out = super().command(q, v_desired)
        self._commanded = np.array(v_desired, dtype=float)
        self._returned = np.array(out, dtype=float)
        return out

    def carried_out(self, qdot: np.ndarray) -> None:
        """What a loop that limits its moves did with the last command: ``qdot`` (rad/s, or the joints' units/s).

        The gates compare the observed task velocity with the command carried out, taken as k x v_desired with k the
        least-squares fraction of the returned joint velocity in ``qdot``. That is exact for a command shrunk
        uniformly (the map is linear in the velocity). A command the limits turned (clipped in some joints only)
        differs from its part k by that turn, so the direction gate lets it through: it is a true sample of a
        move the network did not ask for."""
        if self._commanded is None:
            return
        ret = self._returned
        norm2 = float(ret @ ret)
        if norm2 > 0:
            self._commanded = float(np.asarray(qdot, dtype=float) @ ret) / norm2 * self._commanded

    def reset(self, q: np.ndarray) -> None:
        """A new trial: fresh control-network state and sample pairing; the learned weights and buffer stay."""
        super().reset(q)
        self.pairs.reset()
        self._commanded = None

    def observe(self, q: np.ndarray, x: np.ndarray, time_s: float) -> None:
        """Learn from the period that ends at this measurement of q (rad) and x (m) (see :class:`Learner`)."""
        q = check_reading("q", q, self.n_joints)
        x = check_reading("x", x, self.task_dim)
        sample = self.pairs(q, x, float(time_s), self._commanded)
        self._commanded = None
        if sample is None:
            return
        theta, xdot, thetadot, commanded = sample
        observed, wanted = float(np.linalg.norm(xdot)), float(np.linalg.norm(commanded))
        floor = max(self.settings.min_speed_m_s, 1e-12)
        if observed < floor or observed < self.settings.min_speed_ratio * wanted:
            return
        if np.any(theta < self._theta_lo) or np.any(theta > self._theta_hi):
            return
        if self.settings.coding_rate > 0:
            self._refit_coding(xdot, commanded)
        if self.settings.min_error_deg > 0 and xdot @ commanded > self._cos_max * observed * wanted:
            return
        self.buffer.add(theta, xdot, thetadot)
        self._learn(self.settings.iterations_per_period)

    def _refit_coding(self, xdot: np.ndarray, commanded: np.ndarray) -> None:
        z = self.presentation.xdot_transform @ commanded
        if not float(z @ z) > 0:
            return
        self._coding_inverse = refit_coding_inverse(self._coding_inverse, z, xdot, self.settings.coding_rate)
        self.presentation = replace(self.presentation, xdot_transform=np.linalg.pinv(self._coding_inverse))
        self.coding_refits += 1

    def _learn(self, k: int) -> None:
        if k == 0:
            return
        theta, xdot, thetadot = self.buffer.draw(self._rng, k)
        ext = np.empty((k, self.learner_spec.n_neurons))
        n_in = self.learner_spec.n_inputs
        for row, t, x, td in zip(ext, theta, xdot, thetadot):  # spec.input_currents / teacher_currents, bit for bit
            z, taught = self.presentation.taught(x, td)  # coded now: the coding may have been refitted since
            row[:n_in], row[n_in:] = self._inputs(t, z), self._teacher(taught, None)
        counts = self.learner.train(ext, self._steps)
        self.iterations_learned += k
        rows, cols = self.learner.lines_changed_by(counts)  # the control network gets just the changed weights
        self.sim.copy_weight_lines(self.learner, rows, cols, self.presentation.weight_scale)

    def adapted_model(self) -> TrainedModel:
        """The model with the weights (unscaled, as training stores them) and the coding learned so far."""
        learned = {"online_iterations": self.iterations_learned, "online_coding_refits": self.coding_refits}
        meta = {**self.model.meta, **learned}
        transform = self.presentation.xdot_transform.copy()
        return replace(self.model, weights=self.learner.weights.copy(), xdot_transform=transform, meta=meta)


def dmsnn_controller(
    model: TrainedModel, filter_lambda: float = 1.0, period_s: float | None = None, adapting: bool = False
) -> DmsnnController:
    """The model's controller: adapting when ``adapting`` or its ``control.online_learning.enabled`` is true (with
    that table's settings), else frozen.

    ``filter_lambda``: the sensor's first-order filter (the visual loop's ``vision.filter_lambda``); ``period_s``:
    the loop's period (s; default ``control.period_ms``)."""
    settings = OnlineLearningSettings.from_config(model.config)
    if adapting or settings.enabled:
        return AdaptiveDmsnnController(model, settings, period_s, filter_lambda)
    return DmsnnController(model)
