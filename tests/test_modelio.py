"""Model save/load round trip, atomic writes and clear errors on corrupt or incompatible files."""

import json
import os
import zipfile

import numpy as np
import pytest
from paths import DATA

from dmsnn.errors import ModelFileError
from dmsnn.modelio import FORMAT_VERSION, load_model, save_model
from dmsnn.outputs import atomic_write, write_json, write_text
from dmsnn.settings_tree import load_settings
from dmsnn.training import train

MODELS_0_19 = DATA / "models-0.19"  # written by dmsnn 0.19.0 (tests/test_one_key.py)


@pytest.fixture(scope="module")
def model():
    return train(load_settings("planar2dof", ["training.iterations=60"])).model


def test_round_trip(model, tmp_path):
    path = save_model(model, tmp_path / "m.npz")
    back = load_model(path)
    np.testing.assert_array_equal(back.weights.exc, model.weights.exc)
    np.testing.assert_array_equal(back.weights.inh, model.weights.inh)
    np.testing.assert_array_equal(back.linear_map, model.linear_map)
    np.testing.assert_array_equal(back.xdot_transform, model.xdot_transform)
    assert back.settings == model.settings
    assert back.ranges == model.ranges
    assert back.iterations == model.iterations == 60
    assert back.spec == model.spec
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]  # no temporary files left


def test_truncated_file(model, tmp_path):
    path = save_model(model, tmp_path / "m.npz")
    data = path.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="corrupt"):
        load_model(tmp_path / "cut.npz")


def test_damaged_bytes_inside_the_file(model, tmp_path):
    data = bytearray(save_model(model, tmp_path / "m.npz").read_bytes())
    for start in (len(data) // 4, len(data) // 2):  # inside the compressed arrays
        bad = data.copy()
        bad[start : start + 64] = bytes(64)
        (tmp_path / "bad.npz").write_bytes(bytes(bad))
        with pytest.raises(ModelFileError, match="corrupt"):
            load_model(tmp_path / "bad.npz")


def test_missing_and_foreign_files(tmp_path):
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(tmp_path / "nope.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ModelFileError, match="not a dmsnn model"):
        load_model(tmp_path / "other.npz")


def _rewrite_arrays(src, dst, change):
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(dst, **arrays)


def _edit_header(arrays, change):
    header = json.loads(bytes(arrays["header"]).decode())
    change(header)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)


def _rewrite_header(src, dst, change):
    _rewrite_arrays(src, dst, lambda arrays: _edit_header(arrays, change))


def test_incompatible_version_and_invalid_config(model, tmp_path):
    path = save_model(model, tmp_path / "m.npz")
    _rewrite_header(path, tmp_path / "v.npz", lambda h: h.update(format_version=FORMAT_VERSION + 1))
    with pytest.raises(ModelFileError, match=f"format version {FORMAT_VERSION + 1}"):
        load_model(tmp_path / "v.npz")
    _rewrite_header(path, tmp_path / "c.npz", lambda h: h["config"]["network"].update(neurons_per_bundle=1))
    with pytest.raises(ModelFileError, match="neurons_per_bundle"):
        load_model(tmp_path / "c.npz")
    _rewrite_header(path, tmp_path / "s.npz", lambda h: h["config"]["network"].update(neurons_per_bundle=20))
    with pytest.raises(ModelFileError, match="do not fit"):
        load_model(tmp_path / "s.npz")


def test_version_1_file_reads_with_identity_transform(model, tmp_path):
    """Files written before xdot_transform existed coded xdot itself."""
    path = save_model(model, tmp_path / "m.npz")

    def old_header(header):
        header["format_version"] = 1
        del header["config"]["network"]["xdot_whitening"]

    def as_v1(arrays):
        del arrays["xdot_transform"]
        _edit_header(arrays, old_header)

    _rewrite_arrays(path, tmp_path / "v1.npz", as_v1)
    back = load_model(tmp_path / "v1.npz")
    np.testing.assert_array_equal(back.xdot_transform, np.eye(2))
    assert back.settings.get("network.xdot_whitening") is False


def test_a_file_from_before_the_input_floor_reads_with_no_floor(tmp_path):
    """A conjunctive model written by dmsnn < 0.7 was trained with every input current kept (a file of 0.19.0, whose
    [network.conjunctive] held the layout's floor, without it)."""
    path = MODELS_0_19 / "conjunctive.npz"
    assert load_model(path).spec.drive.input_floor == 0.05
    _rewrite_header(path, tmp_path / "old.npz", lambda h: h["config"]["network"]["conjunctive"].pop("input_floor"))
    back = load_model(tmp_path / "old.npz")
    assert back.spec.drive.input_floor == 0.0
    assert back.settings.get("network.drive.input_floor") == 0.0


def test_a_file_from_before_the_centres_margin_reads_with_the_centres_on_the_box(tmp_path):
    """A centres-code model written by dmsnn < 0.10 spread its centres over the joint box itself and drew its
    postures uniformly: read with both margins 0, so that it rebuilds the code it was trained with (a centres-code
    file of 0.19.0 without them)."""
    path = MODELS_0_19 / "conjunctive-set.npz"
    assert load_model(path).spec.inputs[0].codes[0].margin == 0.15

    def as_older(header):
        for key in ("centres_margin", "edge_margin"):
            header["config"]["network"]["conjunctive"].pop(key)

    _rewrite_header(path, tmp_path / "old.npz", as_older)
    back = load_model(tmp_path / "old.npz")
    assert back.spec.inputs[0].codes[0].margin == 0.0
    assert {k: back.settings.get("network.conjunctive")[k] for k in ("centres_margin", "edge_margin")} == {
        "centres_margin": 0.0,
        "edge_margin": 0.0,
    }


def test_bad_transform_is_rejected(model, tmp_path):
    path = save_model(model, tmp_path / "m.npz")
    _rewrite_arrays(path, tmp_path / "t.npz", lambda a: a.update(xdot_transform=np.eye(3)))
    with pytest.raises(ModelFileError, match=r"xdot_transform must be a finite \(2, 2\) matrix"):
        load_model(tmp_path / "t.npz")
    _rewrite_arrays(path, tmp_path / "n.npz", lambda a: a.update(xdot_transform=np.full((2, 2), np.nan)))
    with pytest.raises(ModelFileError, match="xdot_transform"):
        load_model(tmp_path / "n.npz")


def test_failed_write_keeps_old_file(model, tmp_path, monkeypatch):
    path = save_model(model, tmp_path / "m.npz")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(RuntimeError):
        save_model(model, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]
    assert zipfile.is_zipfile(path)


def test_write_json_nan_as_null(tmp_path):
    p = write_json(tmp_path / "r.json", {"a": float("nan"), "b": np.float64(1.5), "c": np.arange(2)})
    assert json.loads(p.read_text()) == {"a": None, "b": 1.5, "c": [0, 1]}


def test_text_write_replaces_whole_or_not_at_all(tmp_path):
    path = write_text(tmp_path / "report.md", "old report\n")
    assert write_text(path, "new report\n").read_text() == "new report\n"

    def half_then_fail(fh):
        fh.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(path, half_then_fail)
    assert path.read_text() == "new report\n"
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a: a["w_exc"].__setitem__((0, 0), np.nan), "weights contain NaN or inf"),
        (lambda a: a["w_inh"].__setitem__((1, 1), np.inf), "weights contain NaN or inf"),
        (lambda a: a["w_exc"].__setitem__((0, 0), 9.0), r"excitatory in \[.*9.*\] \(allowed \[0, 4\]\)"),
        (lambda a: a["w_inh"].__setitem__((0, 0), 0.5), r"inhibitory .* \(allowed \[-4, 0\]\)"),
        (
            lambda a: _edit_header(a, lambda h: h.update(reference_speed_m_s=0.0)),
            "reference_speed_m_s must be a finite number > 0",
        ),
        (lambda a: a["linear_map"].__setitem__((0, 0), np.nan), "linear_map contains NaN or inf"),
    ],
)
def test_bad_values_are_refused_at_load(model, tmp_path, change, message):
    path = save_model(model, tmp_path / "m.npz")
    _rewrite_arrays(path, tmp_path / "bad.npz", change)
    with pytest.raises(ModelFileError, match=message):
        load_model(tmp_path / "bad.npz")


def test_directory_and_random_file_messages(tmp_path):
    with pytest.raises(ModelFileError, match="is a directory, not a model file"):
        load_model(tmp_path)
    (tmp_path / "random.npz").write_bytes(np.random.default_rng(0).bytes(500))
    with pytest.raises(ModelFileError, match=r"not a NumPy \.npz archive") as info:
        load_model(tmp_path / "random.npz")
    assert "pickle" not in str(info.value)


def test_written_files_respect_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        mode = write_text(tmp_path / "a.txt", "x").stat().st_mode & 0o777
    finally:
        os.umask(old)
    assert mode == 0o640
    os.umask(0o002)
    try:
        assert write_json(tmp_path / "b.json", {"a": 1}).stat().st_mode & 0o777 == 0o664
    finally:
        os.umask(old)


def test_files_before_the_world_key_get_the_world_they_were_trained_in(tmp_path):
    """dmsnn < 0.8 chose the world from the robot kind: a UR3 model without a posture record was trained on camera
    babbling (its task space is the camera's); every other model is of the kinematic world."""
    path = save_model(train(load_settings("ur3-kinematic", ["training.iterations=20"])).model, tmp_path / "m.npz")
    assert load_model(path).settings.get("world.kind") == "kinematic"

    def older(arrays, keep_postures):
        _edit_header(arrays, lambda h: h["config"].pop("world"))
        if not keep_postures:
            arrays.pop("posture_theta")
            arrays.pop("posture_x")

    _rewrite_arrays(path, tmp_path / "kin.npz", lambda a: older(a, True))
    assert load_model(tmp_path / "kin.npz").settings.get("world.kind") == "kinematic"
    _rewrite_arrays(path, tmp_path / "cam.npz", lambda a: older(a, False))
    assert load_model(tmp_path / "cam.npz").settings.get("world.kind") == "camera"
