"""Whitened xdot coding: the transform's maths, that training and control use it consistently."""

import dataclasses

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control.controllers import DmsnnController
from dmsnn.robots import make_robot
from dmsnn.settings_tree import load_settings
from dmsnn.training.datasets import Samples
from dmsnn.training.presentation_fit import whitening_transform
from dmsnn.training.trainer import mirrored, train_samples


def correlated(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    mix = np.array([[0.04, 0.0, 0.0], [0.01, 0.03, 0.0], [0.012, -0.004, 0.01]])
    return rng.standard_normal((n, 3)) @ mix.T


def test_whitening_decorrelates_and_keeps_rms_speed():
    x = correlated(5000)
    t = whitening_transform(x)
    moment = x.T @ x / len(x)
    np.testing.assert_allclose(t, t.T, atol=1e-15)  # ZCA: the symmetric root
    np.testing.assert_allclose(t @ moment @ t.T, np.trace(moment) / 3 * np.eye(3), atol=1e-12)
    z = x @ t.T
    np.testing.assert_allclose(np.mean(np.sum(z**2, axis=1)), np.mean(np.sum(x**2, axis=1)), rtol=1e-12)


def test_whitening_of_uncorrelated_isotropic_data_is_nearly_identity():
    x = np.random.default_rng(1).standard_normal((200_000, 2)) * 0.05
    np.testing.assert_allclose(whitening_transform(x), np.eye(2), atol=0.01)


def test_marginal_regressions_add_up_to_the_joint_map_only_after_whitening():
    """Why the option exists: additive per-bundle learning recovers the joint least-squares map
    when the coded velocities are uncorrelated, and misses it when they are correlated."""
    x = correlated(20000, seed=2)
    true_map = np.array([[20.0, 1.0, -5.0], [-3.0, 15.0, 30.0]])  # theta_dot = A x
    thetadot = x @ true_map.T

    def additive_map(t: np.ndarray) -> np.ndarray:
        z = x @ t.T
        marginal = (thetadot.T @ z) / np.sum(z**2, axis=0)  # E[theta_dot | z_k] = b_k z_k, one bundle at a time
        return marginal @ t  # back to xdot coordinates

    np.testing.assert_allclose(additive_map(whitening_transform(x)), true_map, rtol=1e-9, atol=1e-9)
    assert np.abs(additive_map(np.eye(3)) - true_map).max() > 5.0


def test_whitening_rejects_an_axis_that_never_moves():
    x = correlated(100)
    x[:, 2] = 0.0
    with pytest.raises(ValueError, match="network.xdot_whitening"):
        whitening_transform(x)


def planar_samples(n: int) -> tuple[dict, Samples]:
    overrides = [
        f"training.iterations={n}",
        f"training.checkpoint_every={n}",
        "training.mirror_velocities=true",
        'network.xdot_range="data"',
    ]
    cfg = load_config("planar2dof", overrides)
    rng = np.random.default_rng(3)
    theta = rng.uniform([0.0, 0.6], [1.5, 2.0], (n, 2))
    xdot = correlated(n, seed=4)[:, :2]
    return cfg, Samples(theta, xdot, xdot @ np.array([[5.0, 1.0], [-2.0, 7.0]]).T)


@pytest.mark.parametrize("whiten", [False, True])
def test_training_codes_the_transformed_velocities(whiten):
    cfg, samples = planar_samples(40)
    cfg["network"]["xdot_whitening"] = whiten
    model = train_samples(load_settings(cfg), make_robot(cfg["robot"]).joint_ranges_rad, samples).model
    flipped = mirrored(samples, np.random.default_rng(cfg["training"]["seed"] + 1))
    expected = whitening_transform(flipped.xdot) if whiten else np.eye(2)
    np.testing.assert_allclose(model.xdot_transform, expected)
    coded = flipped.xdot @ expected.T
    for k in range(2):
        assert model.ranges[f"xdot{k + 1}"] == pytest.approx([coded[:, k].min(), coded[:, k].max()])
    assert model.reference_speed_m_s == pytest.approx(np.median(np.linalg.norm(coded, axis=1)))
    np.testing.assert_allclose(model.linear_map, np.linalg.lstsq(flipped.xdot, flipped.thetadot, rcond=None)[0].T)


def test_controller_feeds_the_network_the_transformed_command():
    cfg, samples = planar_samples(40)
    model = train_samples(load_settings(cfg), make_robot(cfg["robot"]).joint_ranges_rad, samples).model
    t = np.array([[1.2, 0.3], [0.3, 0.8]])
    q, v = np.array([0.7, 1.2]), np.array([0.03, -0.01])
    plain, transformed = DmsnnController(model), DmsnnController(dataclasses.replace(model, xdot_transform=t))
    plain.reset(q)
    transformed.reset(q)
    for _ in range(3):
        np.testing.assert_array_equal(transformed.command(q, v), plain.command(q, t @ v))


def open_loop_gains(model, postures: int = 10, speed: float = 0.03) -> np.ndarray:
    """Median gain of J theta_dot along each commanded task axis (1 = exact), true Jacobian, fixed postures."""
    robot, ctrl = model.robot, DmsnnController(model)
    gains = [[] for _ in range(robot.task_dim)]
    for q in robot.sample_joints(np.random.default_rng(5), postures):
        jac = robot.jacobian(q)
        for k in range(robot.task_dim):
            for sign in (1.0, -1.0):
                v = np.zeros(robot.task_dim)
                v[k] = sign * speed
                ctrl.reset(q)
                for _ in range(10):
                    qdot = ctrl.command(q, v)
                gains[k].append((jac @ qdot) @ v / speed**2)
    return np.median(gains, axis=1)


@pytest.mark.slow
def test_whitening_restores_the_weak_axis_of_ur3_spatial_babbling():
    """End to end, the failure whitening fixes: joint-space babbling of the 4-DOF UR3 (kinematic,
    base frame, no rendering) moves x (the camera's depth axis) little and in step with y, so
    without whitening the network barely drives x; with it, x gets a gain like the other axes.

    Measured x gains (training seed 0 unless said), without / with whitening: 0.042 / 0.265 (0.5.1), 0.122 / 0.256
    (0.6.0: the UR3 from its DH table rounds its forward kinematics differently, by 5e-15 m/s in the babbled
    velocities, which a spiking network turns into another run), seeds 1 and 2 0.022 / 0.279 and 0.013 / 0.299.
    The unwhitened gain varies with rounding; the whitened one does not, so the assertions hold the effect with
    margin on both: the whitened x gain above 0.2 and at least 1.8x the unwhitened one, and the weakest axis lifted
    1.5x."""
    from dmsnn.training import train

    gains = {}
    for whiten in (False, True):
        overrides = [
            'training.data="babbling"',
            f"network.xdot_whitening={str(whiten).lower()}",
            "training.checkpoint_every=9000",
        ]
        model = train(load_settings("ur3-spatial", overrides)).model
        if whiten:
            assert not np.allclose(model.xdot_transform, np.eye(3))
        gains[whiten] = open_loop_gains(model)
    assert gains[True][0] > 0.2 and gains[True][0] > 1.8 * gains[False][0], gains
    assert gains[True].min() > 1.5 * gains[False].min(), gains
