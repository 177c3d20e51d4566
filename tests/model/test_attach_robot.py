"""attach_robot checks the robot's geometry (forward kinematics at recorded training postures), not only its sizes."""

import json
import re

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.errors import ConfigError, ModelFileError
from dmsnn.modelio import load_model, save_model
from dmsnn.robots import PlanarArm, make_robot
from dmsnn.settings_tree import load_settings
from dmsnn.trained import ATTACH_TOLERANCE_M, RECORDED_POSTURES, PostureRecord
from dmsnn.training import train
from dmsnn.training.datasets import paper_samples
from dmsnn.training.trainer import train_samples

RANGES = [[0.0, 90.0], [30.0, 120.0]]  # planar2dof's joint ranges (deg)


@pytest.fixture(scope="module")
def cfg():
    return load_config("planar2dof", ["training.iterations=60", "training.checkpoint_every=30"])


@pytest.fixture(scope="module")
def model(cfg):
    return train(load_settings(cfg)).model


def test_a_trained_model_records_fk_at_training_postures(cfg, model):
    rec = model.postures
    assert rec is not None and rec.theta.shape == (RECORDED_POSTURES, 2) and rec.x.shape == (RECORDED_POSTURES, 2)
    robot = make_robot(cfg["robot"])
    np.testing.assert_array_equal(rec.x, [robot.fk(q) for q in rec.theta])
    lo, hi = robot.joint_ranges_rad.T
    assert np.all((rec.theta >= lo) & (rec.theta <= hi))  # robot postures, not a layout's transformed values
    assert len(np.unique(rec.theta, axis=0)) == RECORDED_POSTURES  # spread over the samples


def test_the_right_robot_attaches(cfg, model):
    assert model.attach_robot(make_robot(cfg["robot"])).robot_object is not None
    same = PlanarArm([0.3, 0.3], RANGES)
    assert model.attach_robot(same).robot is same
    close = PlanarArm([0.3 + 0.2 * ATTACH_TOLERANCE_M, 0.3], RANGES)  # 0.2 mm longer: within the tolerance
    assert model.attach_robot(close).robot is close


def test_a_robot_with_other_link_lengths_is_refused_naming_the_difference(model):
    other = PlanarArm([0.35, 0.3], RANGES)
    worst = max(np.linalg.norm(other.fk(q) - x) for q, x in zip(model.postures.theta, model.postures.x))
    with pytest.raises(ConfigError, match=r"differs by up to (\d+\.\d) mm .* tolerance 1 mm") as err:
        model.attach_robot(other)
    assert float(re.search(r"up to (\d+\.\d) mm", str(err.value)).group(1)) == pytest.approx(1e3 * worst, abs=0.05)
    assert "PlanarArm" in str(err.value)
    assert model.robot_object is not other


def test_a_custom_robot_is_recorded_and_the_config_robot_is_refused_for_it():
    long_arm = PlanarArm([0.4, 0.3], RANGES)
    model = train(load_settings("planar2dof", ["training.iterations=20"]), robot=long_arm).model
    np.testing.assert_array_equal(model.postures.x, [long_arm.fk(q) for q in model.postures.theta])
    with pytest.raises(ConfigError, match="mm"):
        model.attach_robot(PlanarArm([0.3, 0.3], RANGES))
    assert model.attach_robot(long_arm).robot is long_arm


def test_a_saved_and_loaded_model_keeps_the_check(model, tmp_path):
    back = load_model(save_model(model, tmp_path / "m.npz"))
    np.testing.assert_array_equal(back.postures.theta, model.postures.theta)
    np.testing.assert_array_equal(back.postures.x, model.postures.x)
    with pytest.raises(ConfigError, match=r"differs by up to \d+\.\d mm"):
        back.attach_robot(PlanarArm([0.3, 0.35], RANGES))
    assert back.attach_robot(PlanarArm([0.3, 0.3], RANGES)).robot_object is not None


def _rewrite(src, dst, change):
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(dst, **arrays)


def test_an_old_format_model_without_its_posture_record_is_refused_naming_the_dmsnn_that_reads_it(model, tmp_path):
    path = save_model(model, tmp_path / "m.npz")

    def as_old(arrays, keep_record):  # format version 2: before the posture record (and network.layout) existed
        if not keep_record:
            del arrays["posture_theta"], arrays["posture_x"]
        header = json.loads(bytes(arrays["header"]).decode())
        header["format_version"] = 2
        del header["config"]["network"]["layout"]
        arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)

    _rewrite(path, tmp_path / "old.npz", lambda a: as_old(a, False))
    with pytest.raises(ModelFileError, match=r"format version 2\) has no posture record .*dmsnn 0\.17 reads it"):
        load_model(tmp_path / "old.npz")
    _rewrite(path, tmp_path / "kept.npz", lambda a: as_old(a, True))  # an older header with a record: read
    old = load_model(tmp_path / "kept.npz")
    np.testing.assert_array_equal(old.weights.exc, model.weights.exc)
    with pytest.raises(ConfigError, match=r"differs by up to"):
        old.attach_robot(PlanarArm([0.35, 0.3], RANGES))
    with pytest.raises(ConfigError, match="3 joints"):
        old.attach_robot(PlanarArm([0.2, 0.2, 0.2], [[0, 60], [20, 80], [20, 80]]))


def test_a_kinematic_model_without_its_posture_record_is_neither_saved_nor_loaded(model, cfg, tmp_path):
    path = save_model(model, tmp_path / "m.npz")
    _rewrite(path, tmp_path / "gone.npz", lambda a: (a.pop("posture_theta"), a.pop("posture_x")))
    with pytest.raises(ModelFileError, match="no posture record .* format version 4 must have: it was removed"):
        load_model(tmp_path / "gone.npz")
    robot = make_robot(cfg["robot"])
    samples = paper_samples(robot, 20, np.random.default_rng(3))
    plain = train_samples(load_settings(cfg), robot.joint_ranges_rad, samples).model
    with pytest.raises(ConfigError, match="saved with its posture record"):
        save_model(plain, tmp_path / "plain.npz")
    assert not (tmp_path / "plain.npz").exists()


def test_a_damaged_posture_record_is_refused(model, tmp_path):
    path = save_model(model, tmp_path / "m.npz")
    _rewrite(path, tmp_path / "half.npz", lambda a: a.pop("posture_x"))
    with pytest.raises(ModelFileError, match="posture_theta and posture_x"):
        load_model(tmp_path / "half.npz")
    _rewrite(path, tmp_path / "shape.npz", lambda a: a.update(posture_x=np.zeros((RECORDED_POSTURES, 3))))
    with pytest.raises(ModelFileError, match="posture record"):
        load_model(tmp_path / "shape.npz")
    _rewrite(path, tmp_path / "nan.npz", lambda a: a.update(posture_x=np.full((RECORDED_POSTURES, 2), np.nan)))
    with pytest.raises(ModelFileError, match="NaN"):
        load_model(tmp_path / "nan.npz")


def test_recorded_samples_record_nothing_unless_given_postures(cfg):
    """train_samples (e.g. a camera's babbling: velocities, no kinematic model of the task space) records nothing."""
    robot = make_robot(cfg["robot"])
    samples = paper_samples(robot, 20, np.random.default_rng(3))
    plain = train_samples(load_settings(cfg), robot.joint_ranges_rad, samples).model
    assert plain.postures is None
    assert plain.attach_robot(PlanarArm([0.35, 0.3], RANGES)).robot_object is not None
    rec = PostureRecord.of(robot, samples.theta)
    given = train_samples(load_settings(cfg), robot.joint_ranges_rad, samples, postures=rec).model
    assert given.postures is rec
    with pytest.raises(ConfigError, match="mm"):
        given.attach_robot(PlanarArm([0.35, 0.3], RANGES))
    with pytest.raises(ValueError, match="postures must hold"):
        cut = PostureRecord(rec.theta[:, :1], rec.x)
        train_samples(load_settings(cfg), robot.joint_ranges_rad, samples, postures=cut)
