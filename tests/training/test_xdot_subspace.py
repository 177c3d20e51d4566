"""Coding the reachable subspace of a task larger than the arm (``network.xdot_subspace``): the projection's maths
against closed forms, the coded dimension everywhere a network is sized, training and control on a 3-joint arm
whose task is 6 numbers, and a saved model's round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control.controllers import DmsnnController
from dmsnn.errors import ConfigError, ModelFileError
from dmsnn.model.from_config import coded_dim
from dmsnn.modelio import load_model, save_model
from dmsnn.robots import PlanarArm
from dmsnn.settings_tree import load_settings
from dmsnn.training.datasets import Samples
from dmsnn.training.memory import network_size
from dmsnn.training.presentation_fit import regression_transform, subspace_transform, whitening_transform
from dmsnn.training.trainer import fit_linear_map, train


class PointsArm(PlanarArm):
    """A 3-link planar arm whose task is the three link ends (6 numbers from 3 joints), as an object's shape seen
    at points is: the velocities it makes span at most 3 of the 6 directions."""

    workspace_reach_m = None

    @property
    def task_dim(self) -> int:
        return 6

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.joint_positions(q)[1:].ravel()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        angles = np.cumsum(q)
        jac = np.zeros((6, 3))
        for point in range(3):  # link end `point` moves with joints 0..point
            for j in range(point + 1):
                dx = -np.sum(self.link_lengths_m[j : point + 1] * np.sin(angles[j : point + 1]))
                dy = np.sum(self.link_lengths_m[j : point + 1] * np.cos(angles[j : point + 1]))
                jac[2 * point : 2 * point + 2, j] = dx, dy
        return jac


ROBOT = PointsArm([0.3, 0.25, 0.2], [[0, 90], [30, 120], [-60, 30]])


def _rank3(n: int, seed: int = 0) -> np.ndarray:
    """Velocities (m/s) in a random 3-dimensional subspace of R^6, of unequal spread."""
    rng = np.random.default_rng(seed)
    basis = np.linalg.qr(rng.standard_normal((6, 3)))[0]
    return (rng.standard_normal((n, 3)) * [0.05, 0.02, 0.005]) @ basis.T


def test_the_jacobian_of_the_test_arm_is_its_fk_derivative():
    q = np.deg2rad([30.0, 60.0, -20.0])
    eps = 1e-6
    numeric = np.stack([(ROBOT.fk(q + d) - ROBOT.fk(q - d)) / (2 * eps) for d in np.eye(3) * eps], axis=1)
    np.testing.assert_allclose(ROBOT.jacobian(q), numeric, atol=1e-8)


def test_the_subspace_is_the_span_of_the_velocities_and_whitened_there():
    x = _rank3(4000)
    t = subspace_transform(x, 3, whiten=True)
    z = x @ t.T
    moment = z.T @ z / len(z)
    np.testing.assert_allclose(moment, moment[0, 0] * np.eye(3), atol=1e-12 * moment[0, 0] + 1e-15)
    np.testing.assert_allclose(np.mean(np.sum(z**2, axis=1)), np.mean(np.sum(x**2, axis=1)), rtol=1e-12)
    # nothing of the velocities is lost: the rows span the data's subspace (projection onto it returns x)
    basis = np.linalg.qr(t.T)[0]
    np.testing.assert_allclose(x @ basis @ basis.T, x, atol=1e-14)


def test_without_whitening_the_rows_are_orthonormal_principal_directions_largest_first():
    x = _rank3(4000, seed=1)
    t = subspace_transform(x, 2, whiten=False)
    np.testing.assert_allclose(t @ t.T, np.eye(2), atol=1e-12)
    z = x @ t.T
    assert np.var(z[:, 0]) > np.var(z[:, 1])
    assert np.all(t[np.arange(2), np.argmax(np.abs(t), axis=1)] > 0)  # the fixed sign: largest component positive


def test_a_subspace_the_velocities_do_not_fill_is_refused():
    with pytest.raises(ValueError, match=r"xdot_subspace = 4 needs task velocities along 4 directions; .* only 3"):
        subspace_transform(_rank3(500), 4, whiten=True)


def test_full_whitening_of_such_velocities_is_refused_and_points_to_the_subspace():
    with pytest.raises(ValueError, match='network.xdot_subspace = "joints"'):
        whitening_transform(_rank3(500))


def _weak_joint_babbling(n: int = 4000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint velocities and task velocities of an arm whose task Jacobian turns with posture: joints 1 and 2 move
    the task along unit directions that turn by up to 0.15 rad over 4 postures (within e1-e2 and e3-e4), joint 3
    along e6 only, 100x less (as a gripper's pitch moves a cable's shape). Returns (thetadot, xdot, weak column)."""
    rng = np.random.default_rng(3)
    eye = np.eye(6)
    weak = 0.01 * eye[5]
    phi = rng.choice(np.linspace(-0.15, 0.15, 4), n)
    thetadot = rng.standard_normal((n, 3))
    strong1 = np.cos(phi)[:, None] * eye[0] + np.sin(phi)[:, None] * eye[1]
    strong2 = np.cos(phi)[:, None] * eye[2] + np.sin(phi)[:, None] * eye[3]
    xdot = thetadot[:, :1] * strong1 + thetadot[:, 1:2] * strong2 + thetadot[:, 2:] * weak
    return thetadot, xdot, weak


def test_principal_directions_miss_a_weak_joint_that_the_regression_basis_codes_as_itself():
    """The principal directions after the first two follow how the strong joints' directions turn (variance about
    1e-2), not the weak joint's (1e-4): the weak joint's task motion is coded as nothing. The regression basis
    (the rows of the least-squares map) codes it exactly as the weak joint's own velocity."""
    thetadot, xdot, weak = _weak_joint_babbling()
    principal = subspace_transform(xdot, 3, whiten=False)
    assert np.linalg.norm(principal @ weak) < 1e-3 * np.linalg.norm(weak)  # sampling leaves a trace of it
    linear = fit_linear_map(Samples(np.zeros_like(thetadot), xdot, thetadot))
    np.testing.assert_allclose(regression_transform(linear, xdot, whiten=False) @ weak, [0, 0, 1], atol=1e-3)


def test_the_whitened_regression_basis_decorrelates_the_coded_velocities_at_their_rms_speed():
    thetadot, xdot, weak = _weak_joint_babbling()
    linear = fit_linear_map(Samples(np.zeros_like(thetadot), xdot, thetadot))
    t = regression_transform(linear, xdot, whiten=True)
    z = xdot @ t.T
    moment = z.T @ z / len(z)
    np.testing.assert_allclose(moment, moment[0, 0] * np.eye(3), atol=1e-12 * moment[0, 0])
    unwhitened = xdot @ linear.T
    np.testing.assert_allclose(np.mean(np.sum(z**2, axis=1)), np.mean(np.sum(unwhitened**2, axis=1)), rtol=1e-12)
    assert np.linalg.norm(t @ weak) > 0.5 * np.linalg.norm(t @ np.eye(6)[0])  # the weak joint seen as strongly


def test_the_regression_basis_codes_one_coordinate_per_joint():
    cfg = load_config("planar3link", ['network.xdot_subspace="joints"', 'network.xdot_basis="regression"'])
    assert coded_dim(cfg, 3, 6) == 3
    for sub in ('"full"', "2"):
        cfg = load_config("planar3link", [f"network.xdot_subspace={sub}", 'network.xdot_basis="regression"'])
        with pytest.raises(ConfigError, match=r'xdot_basis = "regression" codes one coordinate per joint \(3\)'):
            coded_dim(cfg, 3, 6)


@pytest.mark.parametrize(("value", "expected"), [("full", 6), ("joints", 3), (2, 2), (6, 6)])
def test_coded_dim(value, expected):
    cfg = load_config("planar3link", [f"network.xdot_subspace={value!r}".replace("'", '"')])
    assert coded_dim(cfg, 3, 6) == expected


def test_a_count_above_the_task_dimension_is_refused():
    cfg = load_config("planar3link", ["network.xdot_subspace=7"])
    with pytest.raises(ConfigError, match="xdot_subspace = 7 is more than the task's 6 dimensions"):
        coded_dim(cfg, 3, 6)


@pytest.mark.parametrize("layout", ["separate", "conjunctive"])
def test_the_network_is_sized_by_the_coded_dimension(layout):
    full = load_config("planar3link", [f'network.layout="{layout}"', "network.conjunctive.directions=20"])
    sub = load_config("planar3link", [f'network.layout="{layout}"', 'network.xdot_subspace="joints"'])
    same = load_config("planar3link", [f'network.layout="{layout}"'])
    assert network_size(load_settings(sub), 3, 6) == network_size(load_settings(same), 3, 3)
    if layout == "separate":  # one bundle per coded coordinate
        n = full["network"]["neurons_per_bundle"]
        assert network_size(load_settings(full), 3, 6)[0] - network_size(load_settings(sub), 3, 6)[0] == 3 * n


@pytest.fixture(scope="module")
def subspace_model():
    cfg = load_config(
        "planar3link",
        ["training.iterations=3000", 'training.data="babbling"', 'network.layout="conjunctive"',
         'network.xdot_subspace="joints"', "network.xdot_whitening=true"],
    )  # fmt: skip
    return train(load_settings(cfg), robot=ROBOT).model


def test_training_codes_the_projected_velocities_and_control_presents_commands_the_same_way(subspace_model):
    model = subspace_model
    assert model.xdot_transform.shape == (3, 6) and model.task_dim == 6 and model.linear_map.shape == (3, 6)
    assert model.layout.task.velocity_dim == 3
    ctl = DmsnnController(model)
    q = np.deg2rad([40.0, 70.0, -10.0])
    v = ROBOT.jacobian(q) @ np.array([0.2, -0.1, 0.15])
    x_in, back = model.presentation.command(v)
    np.testing.assert_allclose(np.linalg.norm(x_in), model.reference_speed_m_s, rtol=1e-12)
    np.testing.assert_allclose(back * model.reference_speed_m_s, np.linalg.norm(model.xdot_transform @ v))
    ctl.reset(q)
    out = ctl.command(q, v)
    assert out.shape == (3,) and np.all(np.isfinite(out))


def test_a_subspace_model_round_trips_and_a_square_transform_is_refused_for_it(subspace_model, tmp_path: Path):
    path = save_model(subspace_model, tmp_path / "m.npz")
    back = load_model(path)
    np.testing.assert_array_equal(back.xdot_transform, subspace_model.xdot_transform)
    np.testing.assert_array_equal(back.weights.exc, subspace_model.weights.exc)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["xdot_transform"] = np.eye(6)
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ModelFileError, match=r"xdot_transform must be a finite \(3, 6\) matrix, got shape \(6, 6\)"):
        load_model(tmp_path / "bad.npz")


def test_learning_on_the_subspace_points_the_arm_the_right_way(subspace_model):
    """End to end on a small but real case: the network's command moves the six numbers along the asked velocity
    (task-space cosine, median over 20 random postures and reachable velocities, seeded)."""
    rng = np.random.default_rng(5)
    ctl = DmsnnController(subspace_model)
    cosines = []
    for _ in range(20):
        q = ROBOT.sample_joints(rng, 1)[0]
        qd = rng.standard_normal(3)
        v = ROBOT.jacobian(q) @ (0.3 * qd / np.linalg.norm(qd))
        ctl.reset(q)
        out = [ctl.command(q, v) for _ in range(3)][-1]
        moved = ROBOT.jacobian(q) @ out
        cosines.append(moved @ v / (np.linalg.norm(moved) * np.linalg.norm(v) + 1e-12))
    assert np.median(cosines) > 0.8
