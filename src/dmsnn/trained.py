"""A trained DMSNN: its settings, bundle ranges, learned weights, presentation and the record of its robot.

Inert data, as the network description is: training makes one (:func:`dmsnn.training.train`), the model file
keeps it (:mod:`dmsnn.modelio`), the controllers read it. The robot it was trained on is given to it, or built from
its settings' ``[robot]`` (:func:`dmsnn.robots.make_robot`) when first asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .errors import ConfigError
from .model.kinematics import Kinematics
from .model.layouts import Layout
from .model.network import NetworkSpec
from .model.presentation import Presentation
from .model.weights import Weights
from .robots import make_robot
from .settings_tree import Settings

ATTACH_TOLERANCE_M = 1e-3  # attach_robot: largest forward-kinematics difference (m) at the recorded postures
RECORDED_POSTURES = 5  # training postures at which a model records its robot's forward kinematics


@dataclass(frozen=True, eq=False)
class PostureRecord:
    """The forward kinematics of the robot a model was trained on, at a few of its training postures.

    :meth:`TrainedModel.attach_robot` compares a robot's ``fk`` at these postures with the
    record, so that a robot of other geometry (link lengths, joint offsets, tool) is refused
    instead of servoing badly; saved with the model.
    """

    theta: np.ndarray  # (k, n_joints) rad: robot joint angles of training samples (before any layout transform)
    x: np.ndarray  # (k, task_dim) m: the training robot's fk at them

    @classmethod
    def of(cls, robot: Kinematics, theta: np.ndarray, k: int = RECORDED_POSTURES) -> PostureRecord:
        """``robot.fk`` at ``k`` postures spread evenly over the sample stream ``theta`` (n, n_joints)."""
        idx = np.unique(np.linspace(0, len(theta) - 1, min(k, len(theta))).round().astype(int))
        postures = np.array(theta[idx], dtype=float)
        return cls(postures, np.array([robot.fk(q) for q in postures], dtype=float))

    def largest_difference_m(self, robot: Kinematics) -> tuple[float, np.ndarray]:
        """The largest distance (m) between ``robot.fk`` and the record over the postures, and that posture."""
        x = np.array([robot.fk(q) for q in self.theta], dtype=float)
        if x.shape != self.x.shape:
            raise ConfigError(f"robot fk gives positions of shape {x.shape[1:]}, the model recorded {self.x.shape[1:]}")
        dist = np.linalg.norm(x - self.x, axis=1)
        dist = np.where(np.isfinite(dist), dist, np.inf)
        worst = int(np.argmax(dist))
        return float(dist[worst]), self.theta[worst]


@dataclass
class TrainedModel:
    """A trained DMSNN: its settings (:class:`~dmsnn.settings_tree.Settings`; a model file's header keeps them as
    the config dict, ``settings.to_dict()``), bundle ranges, weights and provenance.

    ``postures``: the training robot's forward kinematics at a few training postures, which
    :meth:`attach_robot` checks a robot against; None when the robot's fk was not the task
    space the model learned (training on recorded samples, e.g. a camera's image
    coordinates, :func:`train_samples`) or for model files saved before it was recorded.
    """

    settings: Settings
    ranges: dict[str, list[float]]
    weights: Weights
    reference_speed_m_s: float
    iterations: int
    linear_map: np.ndarray  # least-squares theta_dot ≈ A xdot on the same data, shape (n_joints, task_dim)
    # the xdot bundles code z = T xdot, shape (coded, task_dim): identity unless whitened or a subspace is coded
    xdot_transform: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    robot_object: Kinematics | None = field(default=None, repr=False)  # a robot given to train(); not saved
    postures: PostureRecord | None = field(default=None, repr=False)  # fk at training postures (attach_robot)
    _config_robot: Kinematics | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def robot(self) -> Kinematics:
        """The robot the model was trained on: the one given to :func:`train`, else the config's ``[robot]`` (built
        once, and checked against the recorded postures as :meth:`attach_robot` checks: a model file of an arm whose
        file has changed since training is refused)."""
        if self.robot_object is not None:
            return self.robot_object
        if "custom_robot" in self.meta:
            raise ConfigError(
                f"this model was trained on a custom robot ({self.meta['custom_robot']}) that its config "
                f"does not describe; "
                "attach it first: model.attach_robot(robot) (the command line cannot servo it)"
            )
        if self._config_robot is None:
            robot = make_robot(self.settings.robot)
            if robot.n_joints != self.n_joints:  # (its task may be no fk of it: a camera's image coordinates)
                raise ConfigError(
                    f"its config's robot has {robot.n_joints} joints; the model was trained for {self.n_joints}"
                )
            self._check_geometry(robot)
            self._config_robot = robot
        return self._config_robot

    def attach_robot(self, robot: Kinematics) -> TrainedModel:
        """Use ``robot`` for servoing (e.g. after loading a model trained on a custom robot); returns self.

        Refuses (ConfigError) a robot with another joint count or task dimension and, when the
        model records :attr:`postures`, one whose ``fk`` at those training postures differs from
        the training robot's by more than :data:`ATTACH_TOLERANCE_M` (another geometry: the
        learned map would be wrong for it). A model without the record gets the size check only.
        """
        if (robot.n_joints, robot.task_dim) != (self.n_joints, self.task_dim):
            raise ConfigError(
                f"robot has {robot.n_joints} joints and task dimension {robot.task_dim}; "
                f"the model was trained for {self.n_joints} and {self.task_dim}"
            )
        self._check_geometry(robot)
        self.robot_object = robot
        return self

    def _check_geometry(self, robot: Kinematics) -> None:
        """ConfigError unless ``robot.fk`` matches the recorded training postures within ATTACH_TOLERANCE_M."""
        if self.postures is None:
            return
        diff, q = self.postures.largest_difference_m(robot)
        if not diff <= ATTACH_TOLERANCE_M:
            trained = self.meta.get("robot", {}).get("sha256")
            now = robot.record() if trained and callable(getattr(robot, "record", None)) else None
            changed = ""
            if now is not None and now.get("sha256") != trained:
                changed = f" (its file {now['file']} has changed since training)"
            raise ConfigError(
                f"robot {robot!r} is not the robot this model was trained on{changed}: its forward kinematics "
                f"differs by up to {1e3 * diff:.1f} mm at the {len(self.postures.theta)} recorded training "
                f"postures (at theta = {np.round(np.rad2deg(q), 1).tolist()} deg; tolerance "
                f"{1e3 * ATTACH_TOLERANCE_M:g} mm); attach the arm it was trained on, or train a model for this one"
            )

    @property
    def n_joints(self) -> int:
        return int(self.linear_map.shape[0])

    @property
    def task_dim(self) -> int:
        return int(self.linear_map.shape[1])

    @property
    def layout(self) -> Layout:
        """The input layout of ``network.layout`` for this model's dimensions (built once, by its settings)."""
        return self.settings.layout_for(self.n_joints, self.task_dim)

    @cached_property
    def spec(self) -> NetworkSpec:
        """The network this model's weights belong to (built once, as :attr:`layout`)."""
        return self.settings.spec_for(self.ranges, self.n_joints, self.task_dim)

    @property
    def presentation(self) -> Presentation:
        """How a command or an observed pair is presented to this network (:mod:`.presentation`)."""
        return Presentation(self.xdot_transform, self.reference_speed_m_s, self.layout.control_weight_scale())
